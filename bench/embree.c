/* tb-embree: Embree 3 as a CPU peer of terrabox on the same terrain, camera
 * and rays. The DEM (terrabox's loaders, its scales and voids) becomes an
 * RTC_GEOMETRY_TYPE_GRID geometry, two triangles per cell, in SCENE.md's
 * world coordinates; terrabox's primary rays (SCENE.md's pixel-ray formula,
 * double precision, from the eye) are cast in 4x4-pixel tiles as coherent
 * rtcIntersect16 packets, or one by one with --single, tiles split over
 * pthreads. Reports BVH build time and memory, the median frame time, and
 * with --ref the error against terrabox's exact depth map.
 *
 *   tb-embree --view low --ref exact_low.tif --json
 *   tb-embree --view ground --single --threads 1
 *   tb-embree --dem X.tif --eye 1,2,3 --at 4,5,6 --fov 45 --depth d.tif
 *
 * where exact_low.tif comes from `terrabox render DEM $scale <view> --no-lod
 * --depth exact_low.tif` (bench/views.txt has the views). A frame covers ray
 * set-up and traversal for the whole image into host memory, as terrabox's
 * frame covers its device work up to the finished image (SCENE.md, Timing);
 * the build is once per DEM, like terrabox's mipmap. Embree's TBB threads
 * build the BVH; the frames run on this program's own threads only, so
 * --threads sets exactly how many cores cast rays.
 *
 * The surfaces differ a little by design: Embree's two triangles per cell
 * against terrabox's bilinear patch (the same at the corners, within a
 * fraction of a cell's relief in between), so --ref measures that
 * difference, not an error of either. */
#define _GNU_SOURCE /* M_PI, pthread, sysconf */
#include <embree3/rtcore.h>
#include <getopt.h>
#include <math.h>
#include <pthread.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "args.h"
#include "clock.h"
#include "benchlib.h"
#include "image_io.h"

#define MAX_FRAMES 99
#define MAX_BUILDS 9
#define TILE 4     /* 4x4 pixels: one rtcIntersect16 packet */
/* Cells per side of one RTCGrid. Embree drops any of its 2x2-cell
 * sub-grids that has a non-finite vertex, so a void cannot simply be NaN in
 * one grid over the whole DEM; tiles without a void are one grid each, a
 * tile with one is cut into runs of valid cells per row. Even, so the 2x2
 * sub-grids fall where one whole-DEM grid would put them. */
#define GRID_CELLS 64

typedef struct eb_opts {
    const char *dem, *view, *depth, *ref;
    char dem_buf[1024];
    double sx, sy, sz;
    int has_sx, has_sy, has_sz, has_eye, has_at;
    tb_camera cam;
    int frames, builds, threads, single, json, help;
    enum RTCBuildQuality quality;
    int robust, compact;
} eb_opts;

/* Embree's allocations as its memory monitor reports them (from any of its
 * build threads, hence atomics): bytes now and the most at any time. */
typedef struct eb_mem {
    _Atomic long long cur, peak;
} eb_mem;

/* The terrain as Embree sees it: one vertex per DEM sample in file order
 * (index r * W + c), and the grids that cover the valid cells. */
typedef struct eb_terrain {
    float *verts;             /* 3 floats per vertex and 4 of padding: Embree reads 16 bytes at a time */
    struct RTCGrid *grids;
    size_t nverts, ngrids, grids_cap;
    size_t valid_cells, void_cells;
    double bytes;             /* of verts and grids, which we allocate and Embree shares */
} eb_terrain;

/* One frame's work, shared by the worker threads (which only read it but
 * for next_row and their own pixels of depth). */
typedef struct eb_job {
    RTCScene scene;
    const tb_camera *cam;
    const tb_view *view;
    int single, tiles_x, tiles_y;
    _Atomic int next_row;     /* the next row of tiles to take */
    float *depth;             /* w*h, row 0 at the top: distance from the eye, +inf on a miss */
} eb_job;

typedef struct eb_result {
    double build_ms, frame_ms, peak_mib, resident_mib, hit_fraction;
    int have_ref;
    bl_errors e; /* against --ref */
} eb_result;

/* ---- command line ---------------------------------------------------- */

static void usage(FILE *out)
{
    char names[256];
    bl_view_names("|", names, sizeof names);
    fprintf(out,
            "usage: tb-embree [--dem FILE] [--sx S --sy S --sz S] [--view V | --eye X,Y,Z --at X,Y,Z --fov DEG]\n"
            "                 [--size WxH] [--frames N] [--builds N] [--threads N] [--single]\n"
            "                 [--quality low|medium|high] [--robust] [--compact]\n"
            "                 [--depth OUT.tif] [--ref EXACT.tif] [--json]\n"
            "\n"
            "Embree 3 on terrabox's terrain and primary rays: the DEM as a grid geometry\n"
            "(two triangles per cell, voids left out), coherent rtcIntersect16 packets over\n"
            "4x4-pixel tiles (or rtcIntersect1 with --single) on --threads pthreads.\n"
            "\n"
            "  --dem FILE          DEM (default: derived/sierra_4096.tif in $TERRABOX_DATA,\n"
            "                      else ../shared/data of the source)\n"
            "  --sx --sy --sz S    world units per column, per row, per raw unit (default:\n"
            "                      bench/views.txt's scale for the default DEM, else the file's)\n"
            "  --view V            %s: bench/views.txt's cameras (default low)\n"
            "  --eye --at --fov    a camera of your own instead (up is 0,0,1)\n"
            "  --size WxH          image size (default 1600x900)\n"
            "  --frames N          timed frames after one warm-up, median reported (default 5)\n"
            "  --builds N          BVH builds timed, median reported (default 3)\n"
            "  --threads N         threads casting rays (default: online CPUs)\n"
            "  --single            rtcIntersect1 per pixel instead of rtcIntersect16 per tile\n"
            "  --quality Q         BVH build quality (default high)\n"
            "  --robust, --compact RTC_SCENE_FLAG_ROBUST, _COMPACT (default: neither)\n"
            "  --depth OUT.tif     the last frame's depth (float32, distance from the eye,\n"
            "                      +inf on a miss), as terrabox render --depth writes it\n"
            "  --ref EXACT.tif     compare with terrabox's depth map of the same view\n"
            "                      (terrabox render ... --no-lod --depth EXACT.tif)\n"
            "  --json              one JSON object on stdout instead of the text report\n"
            "\n"
            "Exit status: 0 success, 1 failure, 2 usage error.\n",
            names);
}

/* A number within [lo, hi] (tb_arg_double checks that it is one). */
static tb_status parse_num(const char *opt, const char *s, double lo, double hi, double *v, tb_error *err)
{
    tb_status st = tb_arg_double(opt, s, v, err);
    if (!st && !(*v >= lo && *v <= hi))
        st = tb_fail(err, TB_EUSAGE, "%s: '%s' is not a number in [%g, %g]", opt, s, lo, hi);
    return st;
}

enum { O_DEM = 256, O_SX, O_SY, O_SZ, O_VIEW, O_EYE, O_AT, O_FOV, O_SIZE, O_FRAMES, O_BUILDS, O_THREADS,
       O_SINGLE, O_QUALITY, O_ROBUST, O_COMPACT, O_DEPTH, O_REF, O_JSON };

static tb_status parse_opt(int c, const char *arg, eb_opts *o, tb_error *err)
{
    switch (c) {
    case 'h': o->help = 1; return TB_OK;
    case O_DEM: o->dem = arg; return TB_OK;
    case O_SX: o->has_sx = 1; return parse_num("--sx", arg, 1e-12, 1e12, &o->sx, err);
    case O_SY: o->has_sy = 1; return parse_num("--sy", arg, 1e-12, 1e12, &o->sy, err);
    case O_SZ: o->has_sz = 1; return parse_num("--sz", arg, 1e-12, 1e12, &o->sz, err);
    case O_VIEW: o->view = arg; return TB_OK;
    case O_EYE: o->has_eye = 1; return tb_arg_vec3("--eye", arg, o->cam.eye, err);
    case O_AT: o->has_at = 1; return tb_arg_vec3("--at", arg, o->cam.at, err);
    case O_FOV: return parse_num("--fov", arg, 1e-6, 179.999999, &o->cam.fov, err);
    case O_SIZE: return tb_arg_size(arg, &o->cam.w, &o->cam.h, err);
    case O_FRAMES: return tb_arg_int("--frames", arg, 1, MAX_FRAMES, &o->frames, err);
    case O_BUILDS: return tb_arg_int("--builds", arg, 1, MAX_BUILDS, &o->builds, err);
    case O_THREADS: return tb_arg_int("--threads", arg, 1, 1024, &o->threads, err);
    case O_SINGLE: o->single = 1; return TB_OK;
    case O_QUALITY:
        if (!strcmp(arg, "low")) o->quality = RTC_BUILD_QUALITY_LOW;
        else if (!strcmp(arg, "medium")) o->quality = RTC_BUILD_QUALITY_MEDIUM;
        else if (!strcmp(arg, "high")) o->quality = RTC_BUILD_QUALITY_HIGH;
        else return tb_fail(err, TB_EUSAGE, "--quality: '%s' is not low, medium or high", arg);
        return TB_OK;
    case O_ROBUST: o->robust = 1; return TB_OK;
    case O_COMPACT: o->compact = 1; return TB_OK;
    case O_DEPTH: o->depth = arg; return TB_OK;
    case O_REF: o->ref = arg; return TB_OK;
    case O_JSON: o->json = 1; return TB_OK;
    }
    return TB_OK;
}

/* The camera: a named view, or --eye and --at (and --fov) given together. */
static tb_status parse_camera(eb_opts *o, tb_error *err)
{
    if (o->has_eye != o->has_at) return tb_fail(err, TB_EUSAGE, "--eye and --at go together");
    if (o->has_eye && o->view) return tb_fail(err, TB_EUSAGE, "--view or --eye/--at, not both");
    if (!o->has_eye) {
        double fov = o->cam.fov;
        tb_status s = bl_view_named(o->view ? o->view : "low", &o->cam, err);
        if (s) return s;
        if (fov > 0) o->cam.fov = fov; /* an explicit --fov overrides the view's */
        if (!o->view) o->view = "low";
    } else {
        o->cam.up[0] = o->cam.up[1] = 0;
        o->cam.up[2] = 1;
        if (!(o->cam.fov > 0)) o->cam.fov = 60;
        o->view = "custom";
    }
    tb_view v;
    return tb_camera_view(&o->cam, &v, err);
}

static tb_status parse_opts(int argc, char **argv, eb_opts *o, tb_error *err)
{
    static const struct option lo[] = {
        {"help", no_argument, 0, 'h'},          {"dem", required_argument, 0, O_DEM},
        {"sx", required_argument, 0, O_SX},     {"sy", required_argument, 0, O_SY},
        {"sz", required_argument, 0, O_SZ},     {"view", required_argument, 0, O_VIEW},
        {"eye", required_argument, 0, O_EYE},   {"at", required_argument, 0, O_AT},
        {"fov", required_argument, 0, O_FOV},   {"size", required_argument, 0, O_SIZE},
        {"frames", required_argument, 0, O_FRAMES}, {"builds", required_argument, 0, O_BUILDS},
        {"threads", required_argument, 0, O_THREADS}, {"single", no_argument, 0, O_SINGLE},
        {"quality", required_argument, 0, O_QUALITY}, {"robust", no_argument, 0, O_ROBUST},
        {"compact", no_argument, 0, O_COMPACT}, {"depth", required_argument, 0, O_DEPTH},
        {"ref", required_argument, 0, O_REF},   {"json", no_argument, 0, O_JSON},
        {0, 0, 0, 0}};
    memset(o, 0, sizeof *o);
    o->frames = 5;
    o->builds = 3;
    o->quality = RTC_BUILD_QUALITY_HIGH;
    o->cam.w = 1600;
    o->cam.h = 900;
    long ncpu = sysconf(_SC_NPROCESSORS_ONLN);
    o->threads = ncpu > 0 ? (int)ncpu : 1;
    opterr = 0;
    int c;
    tb_status s = TB_OK;
    while (!s && (c = getopt_long(argc, argv, ":h", lo, NULL)) != -1) {
        if (c == ':') return tb_fail(err, TB_EUSAGE, "%s needs a value", argv[optind - 1]);
        if (c == '?') return tb_fail(err, TB_EUSAGE, "unknown option '%s' (see tb-embree --help)", argv[optind - 1]);
        s = parse_opt(c, optarg, o, err);
    }
    if (s || o->help) return s;
    if (optind < argc) return tb_fail(err, TB_EUSAGE, "unexpected argument '%s' (see tb-embree --help)", argv[optind]);
    if (!o->dem) {
        const char *data = getenv("TERRABOX_DATA");
        snprintf(o->dem_buf, sizeof o->dem_buf, "%s/derived/sierra_4096.tif",
                 data && *data ? data : TB_SOURCE_DIR "/../shared/data");
        o->dem = o->dem_buf;
        /* The views are the paper DEM's world metres: its scales go with them. */
        double sx, sy, sz;
        if ((s = bl_views_scale(&sx, &sy, &sz, err))) return s;
        if (!o->has_sx) o->sx = sx, o->has_sx = 1;
        if (!o->has_sy) o->sy = sy, o->has_sy = 1;
        if (!o->has_sz) o->sz = sz, o->has_sz = 1;
    }
    if ((s = parse_camera(o, err))) return s;
    if (o->depth) s = tb_check_writable(o->depth, err);
    return s;
}

/* ---- terrain --------------------------------------------------------- */

/* Vertex (c, r) of the DEM at SCENE.md's world position: X = c sx,
 * Y = (H - 1 - r) sy, Z = h sz (row 0 north). Voids stay NaN; no grid
 * reaches them. */
static tb_status terrain_vertices(const tb_dem *dem, double sx, double sy, double sz, eb_terrain *t, tb_error *err)
{
    t->nverts = (size_t)dem->width * dem->height;
    t->verts = malloc((3 * t->nverts + 4) * sizeof *t->verts);
    if (!t->verts) return tb_fail(err, TB_ENOMEM, "tb-embree: cannot allocate %zu vertices", t->nverts);
    for (int r = 0; r < dem->height; r++)
        for (int c = 0; c < dem->width; c++) {
            size_t i = (size_t)r * dem->width + c;
            t->verts[3 * i + 0] = (float)(c * sx);
            t->verts[3 * i + 1] = (float)((dem->height - 1 - r) * sy);
            t->verts[3 * i + 2] = (float)(dem->h[i] * sz);
        }
    memset(t->verts + 3 * t->nverts, 0, 4 * sizeof *t->verts);
    return TB_OK;
}

static tb_status add_grid(eb_terrain *t, const tb_dem *dem, int c0, int r0, int cells_w, int cells_h, tb_error *err)
{
    if (t->ngrids == t->grids_cap) {
        size_t cap = t->grids_cap ? 2 * t->grids_cap : 1024;
        struct RTCGrid *g = realloc(t->grids, cap * sizeof *g);
        if (!g) return tb_fail(err, TB_ENOMEM, "tb-embree: cannot allocate %zu grids", cap);
        t->grids = g;
        t->grids_cap = cap;
    }
    t->grids[t->ngrids++] = (struct RTCGrid){.startVertexID = (unsigned)((size_t)r0 * dem->width + c0),
                                      .stride = (unsigned)dem->width,
                                      .width = (unsigned short)(cells_w + 1),
                                      .height = (unsigned short)(cells_h + 1)};
    return TB_OK;
}

/* A cell is part of the surface when none of its four corners is a void
 * (SCENE.md: a nodata sample removes the four cells around it). */
static int cell_valid(const tb_dem *dem, int c, int r)
{
    const float *h = dem->h + (size_t)r * dem->width + c;
    return !isnan(h[0]) && !isnan(h[1]) && !isnan(h[dem->width]) && !isnan(h[dem->width + 1]);
}

/* The grids of one tile of cells [c0, c0 + cw) x [r0, r0 + ch): the whole
 * tile when every cell is valid, else each row's runs of valid cells. */
static tb_status tile_grids(eb_terrain *t, const tb_dem *dem, int c0, int r0, int cw, int ch, tb_error *err)
{
    size_t valid = 0;
    for (int r = r0; r < r0 + ch; r++)
        for (int c = c0; c < c0 + cw; c++) valid += cell_valid(dem, c, r);
    t->valid_cells += valid;
    t->void_cells += (size_t)cw * ch - valid;
    if (valid == (size_t)cw * ch) return add_grid(t, dem, c0, r0, cw, ch, err);
    tb_status s = TB_OK;
    for (int r = r0; r < r0 + ch && !s; r++)
        for (int c = c0; c < c0 + cw && !s;) {
            int run = 0;
            while (c + run < c0 + cw && cell_valid(dem, c + run, r)) run++;
            if (run) s = add_grid(t, dem, c, r, run, 1, err);
            c += run ? run : 1;
        }
    return s;
}

static tb_status terrain_build(const tb_dem *dem, double sx, double sy, double sz, eb_terrain *t, tb_error *err)
{
    memset(t, 0, sizeof *t);
    if (dem->width < 2 || dem->height < 2)
        return tb_fail(err, TB_EFORMAT, "tb-embree: a %dx%d DEM has no cell", dem->width, dem->height);
    tb_status s = terrain_vertices(dem, sx, sy, sz, t, err);
    for (int r = 0; r < dem->height - 1 && !s; r += GRID_CELLS)
        for (int c = 0; c < dem->width - 1 && !s; c += GRID_CELLS) {
            int cw = dem->width - 1 - c < GRID_CELLS ? dem->width - 1 - c : GRID_CELLS;
            int ch = dem->height - 1 - r < GRID_CELLS ? dem->height - 1 - r : GRID_CELLS;
            s = tile_grids(t, dem, c, r, cw, ch, err);
        }
    if (!s && t->ngrids == 0) s = tb_fail(err, TB_EFORMAT, "tb-embree: the DEM has no valid cell (all voids)");
    t->bytes = (3.0 * t->nverts + 4) * sizeof *t->verts + (double)t->ngrids * sizeof *t->grids;
    return s;
}

static void terrain_free(eb_terrain *t)
{
    free(t->verts);
    free(t->grids);
}

/* ---- Embree ---------------------------------------------------------- */

static bool mem_monitor(void *ptr, ssize_t bytes, bool post)
{
    eb_mem *m = ptr;
    long long cur = atomic_fetch_add(&m->cur, (long long)bytes) + bytes;
    long long peak = atomic_load(&m->peak);
    while (cur > peak && !atomic_compare_exchange_weak(&m->peak, &peak, cur)) {
    }
    return true; /* never refuse an allocation: we measure, we do not limit */
}

static tb_status embree_check(RTCDevice dev, const char *what, tb_error *err)
{
    enum RTCError e = rtcGetDeviceError(dev);
    if (e == RTC_ERROR_NONE) return TB_OK;
    static const char *names[] = {"none", "unknown", "invalid argument", "invalid operation", "out of memory",
                                  "unsupported CPU", "cancelled"};
    return tb_fail(err, e == RTC_ERROR_OUT_OF_MEMORY ? TB_ENOMEM : TB_ECL, "tb-embree: %s failed: Embree error %s",
                   what, (unsigned)e < sizeof names / sizeof names[0] ? names[e] : "?");
}

/* One scene of the terrain's grids, committed; *ms gets the commit (the BVH
 * build) time. The buffers are shared: Embree reads ours, so the build
 * allocates only its BVH. */
static tb_status scene_build(RTCDevice dev, const eb_terrain *t, const eb_opts *o, RTCScene *out, double *ms,
                             tb_error *err)
{
    RTCScene scene = rtcNewScene(dev);
    RTCGeometry g = rtcNewGeometry(dev, RTC_GEOMETRY_TYPE_GRID);
    tb_status s = embree_check(dev, "rtcNewScene/rtcNewGeometry(GRID)", err);
    if (s) goto done;
    /* Static terrain, built once: no DYNAMIC. */
    rtcSetSceneFlags(scene, (o->robust ? RTC_SCENE_FLAG_ROBUST : 0) | (o->compact ? RTC_SCENE_FLAG_COMPACT : 0));
    rtcSetSceneBuildQuality(scene, o->quality);
    rtcSetGeometryBuildQuality(g, o->quality);
    rtcSetSharedGeometryBuffer(g, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, t->verts, 0, 3 * sizeof(float),
                               t->nverts);
    rtcSetSharedGeometryBuffer(g, RTC_BUFFER_TYPE_GRID, 0, RTC_FORMAT_GRID, t->grids, 0, sizeof(struct RTCGrid),
                               t->ngrids);
    rtcCommitGeometry(g);
    rtcAttachGeometry(scene, g);
    if ((s = embree_check(dev, "setting up the grid geometry", err))) goto done;
    double t0 = tb_now_ms();
    rtcCommitScene(scene);
    *ms = tb_now_ms() - t0;
    s = embree_check(dev, "rtcCommitScene (the BVH build)", err);
done:
    rtcReleaseGeometry(g);
    if (s) rtcReleaseScene(scene);
    else *out = scene;
    return s;
}

/* o->builds builds, each scene released before the next so that memory
 * peaks do not add up; the last one is kept for the frames. */
static tb_status scenes_build(RTCDevice dev, const eb_terrain *t, const eb_opts *o, RTCScene *scene,
                              double *median_ms, tb_error *err)
{
    double ms[MAX_BUILDS];
    *scene = NULL;
    for (int b = 0; b < o->builds; b++) {
        if (*scene) rtcReleaseScene(*scene);
        *scene = NULL;
        tb_status s = scene_build(dev, t, o, scene, &ms[b], err);
        if (s) return s;
    }
    *median_ms = bl_median(ms, o->builds);
    return TB_OK;
}

/* ---- rays ------------------------------------------------------------ */

/* SCENE.md's ray through pixel (i, j), in double precision, as float for
 * Embree; *len is the float direction's length, to turn Embree's t into a
 * distance (the float rounding leaves it a few 1e-8 off 1). */
static void pixel_ray(const tb_camera *cam, const tb_view *v, int i, int j, float d[3], double *len)
{
    double x = (2.0 * (i + 0.5) / cam->w - 1.0) * v->tanx;
    double y = (1.0 - 2.0 * (j + 0.5) / cam->h) * v->tany;
    double dd[3], n = 0, nf = 0;
    for (int k = 0; k < 3; k++) {
        dd[k] = v->f[k] + x * v->r[k] + y * v->u[k];
        n += dd[k] * dd[k];
    }
    n = sqrt(n);
    for (int k = 0; k < 3; k++) {
        d[k] = (float)(dd[k] / n);
        nf += (double)d[k] * d[k];
    }
    *len = sqrt(nf);
}

static void cast_tile16(const eb_job *job, struct RTCIntersectContext *ctx, int tx, int ty)
{
    const tb_camera *cam = job->cam;
    struct RTCRayHit16 rh __attribute__((aligned(64)));
    int valid[16] __attribute__((aligned(64)));
    double len[16];
    for (int k = 0; k < 16; k++) {
        int i = tx * TILE + k % TILE, j = ty * TILE + k / TILE;
        valid[k] = i < cam->w && j < cam->h ? -1 : 0;
        float d[3] = {0, 0, 1};
        len[k] = 1;
        if (valid[k]) pixel_ray(cam, job->view, i, j, d, &len[k]);
        rh.ray.org_x[k] = (float)cam->eye[0];
        rh.ray.org_y[k] = (float)cam->eye[1];
        rh.ray.org_z[k] = (float)cam->eye[2];
        rh.ray.dir_x[k] = d[0];
        rh.ray.dir_y[k] = d[1];
        rh.ray.dir_z[k] = d[2];
        rh.ray.tnear[k] = 0;
        rh.ray.tfar[k] = INFINITY;
        rh.ray.time[k] = 0;
        rh.ray.mask[k] = ~0u;
        rh.ray.id[k] = (unsigned)k;
        rh.ray.flags[k] = 0;
        rh.hit.geomID[k] = RTC_INVALID_GEOMETRY_ID;
    }
    rtcIntersect16(valid, job->scene, ctx, &rh);
    for (int k = 0; k < 16; k++) {
        int i = tx * TILE + k % TILE, j = ty * TILE + k / TILE;
        if (!valid[k]) continue;
        job->depth[(size_t)j * cam->w + i] =
            rh.hit.geomID[k] != RTC_INVALID_GEOMETRY_ID ? (float)(rh.ray.tfar[k] * len[k]) : INFINITY;
    }
}

static void cast_tile1(const eb_job *job, struct RTCIntersectContext *ctx, int tx, int ty)
{
    const tb_camera *cam = job->cam;
    for (int j = ty * TILE; j < ty * TILE + TILE && j < cam->h; j++)
        for (int i = tx * TILE; i < tx * TILE + TILE && i < cam->w; i++) {
            float d[3];
            double len;
            pixel_ray(cam, job->view, i, j, d, &len);
            struct RTCRayHit rh = {.ray = {.org_x = (float)cam->eye[0], .org_y = (float)cam->eye[1],
                                    .org_z = (float)cam->eye[2], .dir_x = d[0], .dir_y = d[1], .dir_z = d[2],
                                    .tnear = 0, .tfar = INFINITY, .mask = ~0u},
                            .hit = {.geomID = RTC_INVALID_GEOMETRY_ID}};
            rtcIntersect1(job->scene, ctx, &rh);
            job->depth[(size_t)j * cam->w + i] =
                rh.hit.geomID != RTC_INVALID_GEOMETRY_ID ? (float)(rh.ray.tfar * len) : INFINITY;
        }
}

/* A worker: rows of tiles from the shared counter until none is left. Rows,
 * not single tiles: a row of 400 tiles is enough work to make the atomic's
 * cost nothing, and 225 rows still balance 2..16 threads. */
static void *worker(void *arg)
{
    eb_job *job = arg;
    struct RTCIntersectContext ctx;
    rtcInitIntersectContext(&ctx);
    /* Primary rays of neighbouring pixels: coherent, for the packets and
     * (for a fair comparison, the same hint) the single rays. */
    ctx.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
    for (int ty; (ty = atomic_fetch_add(&job->next_row, 1)) < job->tiles_y;)
        for (int tx = 0; tx < job->tiles_x; tx++) {
            if (job->single) cast_tile1(job, &ctx, tx, ty);
            else cast_tile16(job, &ctx, tx, ty);
        }
    return NULL;
}

/* One frame on n threads; returns its wall time (ms), or a negative value
 * if a thread cannot be started. */
static double frame(eb_job *job, int n)
{
    pthread_t th[1024];
    double t0 = tb_now_ms();
    atomic_store(&job->next_row, 0);
    int started = 0;
    for (; started < n - 1; started++)
        if (pthread_create(&th[started], NULL, worker, job)) break;
    worker(job); /* this thread is the n-th */
    for (int k = 0; k < started; k++) pthread_join(th[k], NULL);
    return started == n - 1 ? tb_now_ms() - t0 : -1;
}

static tb_status frames_time(eb_job *job, const eb_opts *o, double *median_ms, tb_error *err)
{
    double ms[MAX_FRAMES];
    for (int f = -1; f < o->frames; f++) { /* frame -1: the untimed warm-up (page faults, caches) */
        double t = frame(job, o->threads);
        if (t < 0) return tb_fail(err, TB_ENOMEM, "tb-embree: cannot start %d threads (pthread_create)", o->threads);
        if (f >= 0) ms[f] = t;
    }
    *median_ms = bl_median(ms, o->frames);
    return TB_OK;
}

/* ---- error against terrabox's exact depth ---------------------------- */

/* The reference depth map, read before any work so that a wrong --ref
 * fails fast. */
static tb_status read_ref(const char *path, int w, int h, float **ref, tb_error *err)
{
    int rw, rh;
    tb_error e = {0};
    if (tb_read_tiff_float(path, &rw, &rh, ref, &e)) return tb_fail(err, e.status, "--ref: %s", e.msg);
    if (rw != w || rh != h) {
        free(*ref);
        *ref = NULL;
        return tb_fail(err, TB_EUSAGE, "--ref %s: %dx%d, but the image is %dx%d (--size)", path, rw, rh, w, h);
    }
    return TB_OK;
}

static tb_status compare_ref(const float *ref, const float *depth, int w, int h, bl_errors *e, tb_error *err)
{
    if (bl_depth_errors(depth, ref, (size_t)w * h, e))
        return tb_fail(err, TB_ENOMEM, "tb-embree: cannot allocate the error buffer");
    return TB_OK;
}

/* ---- report ---------------------------------------------------------- */

static const char *quality_name(enum RTCBuildQuality q)
{
    return q == RTC_BUILD_QUALITY_LOW ? "low" : q == RTC_BUILD_QUALITY_MEDIUM ? "medium" : "high";
}

static void report(const eb_opts *o, const tb_dem *dem, const eb_terrain *t, const eb_result *r, const char *ver,
                   int native16)
{
    const tb_camera *c = &o->cam;
    const char *mode = o->single ? "single" : "packet16";
    if (o->json) {
        printf("{\"tool\": \"tb-embree\", \"embree\": \"%s\", \"native_ray16\": %d, \"dem\": \"%s\", "
               "\"dem_size\": \"%dx%d\", \"sx\": %g, \"sy\": %g, \"sz\": %g, \"view\": \"%s\", "
               "\"eye\": [%g, %g, %g], \"at\": [%g, %g, %g], \"fov\": %g, \"size\": \"%dx%d\", "
               "\"grids\": %zu, \"void_cells\": %zu, \"quality\": \"%s\", \"robust\": %d, \"compact\": %d, "
               "\"builds\": %d, \"build_ms\": %.1f, \"memory_mib\": %.1f, \"resident_mib\": %.1f, "
               "\"mode\": \"%s\", \"threads\": %d, \"frames\": %d, \"frame_ms\": %.2f, \"hit_fraction\": %.6f",
               ver, native16, o->dem, dem->width, dem->height, o->sx, o->sy, o->sz, o->view, c->eye[0], c->eye[1],
               c->eye[2], c->at[0], c->at[1], c->at[2], c->fov, c->w, c->h, t->ngrids, t->void_cells,
               quality_name(o->quality), o->robust, o->compact, o->builds, r->build_ms, r->peak_mib,
               r->resident_mib, mode, o->threads, o->frames, r->frame_ms, r->hit_fraction);
        if (r->have_ref)
            printf(", \"ref\": \"%s\", \"wrong_hitmiss\": %.6f, \"median_rel\": %.3g, \"p99_rel\": %.3g, "
                   "\"max_rel\": %.3g, \"bad\": %.6f",
                   o->ref, r->e.wrong, r->e.med_rel, r->e.p99_rel, r->e.max_rel, r->e.bad);
        printf("}\n");
        return;
    }
    printf("tb-embree, Embree %s (native ray16: %s)\n", ver, native16 ? "yes" : "no");
    printf("DEM %s %dx%d, sx %g sy %g sz %g: %zu grids, %zu void cells\n", o->dem, dem->width, dem->height, o->sx,
           o->sy, o->sz, t->ngrids, t->void_cells);
    printf("view %s: eye %g,%g,%g at %g,%g,%g fov %g, %dx%d\n", o->view, c->eye[0], c->eye[1], c->eye[2], c->at[0],
           c->at[1], c->at[2], c->fov, c->w, c->h);
    printf("build: quality %s%s%s, median of %d: %.1f ms; memory: peak %.1f MiB, resident %.1f MiB "
           "(BVH and Embree's own, plus our %.1f MiB of vertices and grids)\n",
           quality_name(o->quality), o->robust ? ", robust" : "", o->compact ? ", compact" : "", o->builds,
           r->build_ms, r->peak_mib, r->resident_mib, t->bytes / 1048576.0);
    printf("frame: %s, %d threads, median of %d: %.2f ms (%.2f Mrays/s); hit fraction %.4f\n", mode, o->threads,
           o->frames, r->frame_ms, (double)c->w * c->h / (r->frame_ms * 1e3), r->hit_fraction);
    if (r->have_ref)
        printf("against %s: wrong hit/miss %.4f%%, relative depth median %.3g p99 %.3g max %.3g, bad %.4f%%\n",
               o->ref, 100 * r->e.wrong, r->e.med_rel, r->e.p99_rel, r->e.max_rel, 100 * r->e.bad);
}

/* ---- main ------------------------------------------------------------ */

static int fail(const tb_error *err)
{
    fprintf(stderr, "tb-embree: %s\n", err->msg);
    return tb_status_exit_code(err->status);
}

/* Device, build and frames: everything after the terrain is ready. */
static tb_status run(const eb_opts *o, const tb_dem *dem, const eb_terrain *t, const float *ref, tb_error *err)
{
    eb_mem mem = {0};
    eb_result r = {0};
    RTCScene scene = NULL;
    float *depth = malloc((size_t)o->cam.w * o->cam.h * sizeof *depth);
    if (!depth) return tb_fail(err, TB_ENOMEM, "tb-embree: cannot allocate the depth image");
    RTCDevice dev = rtcNewDevice("verbose=0");
    if (!dev) {
        free(depth);
        return tb_fail(err, TB_ECL, "tb-embree: rtcNewDevice failed (Embree error %d)", (int)rtcGetDeviceError(NULL));
    }
    rtcSetDeviceMemoryMonitorFunction(dev, mem_monitor, &mem);
    tb_status s = TB_OK;
    if (rtcGetDeviceProperty(dev, RTC_DEVICE_PROPERTY_BACKFACE_CULLING_ENABLED))
        s = tb_fail(err, TB_ECL, "tb-embree: this Embree culls back faces; SCENE.md's surface is two-sided");
    if (!s) s = scenes_build(dev, t, o, &scene, &r.build_ms, err);
    tb_view view;
    if (!s) s = tb_camera_view(&o->cam, &view, err);
    if (!s) {
        r.peak_mib = (atomic_load(&mem.peak) + t->bytes) / 1048576.0;
        r.resident_mib = (atomic_load(&mem.cur) + t->bytes) / 1048576.0;
        eb_job job = {.scene = scene, .cam = &o->cam, .view = &view, .single = o->single, .depth = depth,
                      .tiles_x = (o->cam.w + TILE - 1) / TILE, .tiles_y = (o->cam.h + TILE - 1) / TILE};
        s = frames_time(&job, o, &r.frame_ms, err);
    }
    size_t n = (size_t)o->cam.w * o->cam.h, hits = 0;
    for (size_t i = 0; !s && i < n; i++) hits += isfinite(depth[i]);
    r.hit_fraction = (double)hits / n;
    if (!s && ref) s = compare_ref(ref, depth, o->cam.w, o->cam.h, &r.e, err), r.have_ref = 1;
    if (!s && o->depth) s = tb_write_tiff_float(o->depth, o->cam.w, o->cam.h, depth, err);
    if (!s) {
        char ver[32];
        snprintf(ver, sizeof ver, "%d.%d.%d", (int)rtcGetDeviceProperty(dev, RTC_DEVICE_PROPERTY_VERSION_MAJOR),
                 (int)rtcGetDeviceProperty(dev, RTC_DEVICE_PROPERTY_VERSION_MINOR),
                 (int)rtcGetDeviceProperty(dev, RTC_DEVICE_PROPERTY_VERSION_PATCH));
        report(o, dem, t, &r, ver, (int)rtcGetDeviceProperty(dev, RTC_DEVICE_PROPERTY_NATIVE_RAY16_SUPPORTED));
    }
    if (scene) rtcReleaseScene(scene);
    rtcReleaseDevice(dev);
    free(depth);
    return s;
}

int main(int argc, char **argv)
{
    eb_opts o;
    tb_error err = {0};
    if (parse_opts(argc, argv, &o, &err)) return fail(&err);
    if (o.help) {
        usage(stdout);
        return 0;
    }
    tb_dem dem = {0};
    eb_terrain t = {0};
    float *ref = NULL;
    tb_status s = o.ref ? read_ref(o.ref, o.cam.w, o.cam.h, &ref, &err) : TB_OK;
    if (!s) s = tb_dem_load(o.dem, &dem, &err);
    if (!s) {
        /* Explicit scales, else the file's (SCENE.md), as terrabox render takes them. */
        if (!o.has_sx) o.sx = dem.sx;
        if (!o.has_sy) o.sy = dem.sy;
        if (!o.has_sz) o.sz = dem.sz;
        s = terrain_build(&dem, o.sx, o.sy, o.sz, &t, &err);
    }
    if (!s) s = run(&o, &dem, &t, ref, &err);
    free(ref);
    terrain_free(&t);
    tb_dem_free(&dem);
    return s ? fail(&err) : 0;
}
