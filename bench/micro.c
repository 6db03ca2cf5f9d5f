/* tb-micro: one microbenchmark per kernel stage, each on inputs that isolate
 * it and against a bound that judges it:
 *   mipmap    the reduction's bytes per second against a plain device copy
 *             of the same bytes (mb_copy, kernels/microbench.cl);
 *   split     tb_split_run's whole loop, and its classify kernel level by
 *             level (nodes in per level, nodes per second);
 *   raster    tb_raster_run on the split's boxes: boxes and pixels per second;
 *   ray cast  methods A (boxes) and B (plain) through tb_renderer_frame:
 *             steps and rays per second, and as a multiple of the floor
 *             (mb_cell_test: one ray set-up and one cell test per pixel).
 * Each: one untimed warm-up (first-launch compilation, allocation, page
 * faults), then N timed runs; medians and minima of the device time (OpenCL
 * profiling events) and of host wall time. Every result is checked before it
 * is printed; a failed check is an error. Prints a table, and with --json
 * writes every figure for bench/compare. */
#define _POSIX_C_SOURCE 200809L
#define _DEFAULT_SOURCE /* M_PI */
#include <getopt.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "renderer.h"
#include "clock.h"
#include "views.h"

#define MAX_RUNS 99
#define IMG_W 1600
#define IMG_H 900
#define TAU 16
#define LOD_FACTOR 4.0
#define FOV 60.0
/* A device result that fails its check exits like an OpenCL failure (1). */
#define CHECK_FAILED TB_ECL

typedef struct opts {
    const char *dem, *json, *device, *view;
    double sx, sy, sz;
    int has_sx, has_sy, has_sz, paper, runs, help;
} opts;

/* Samples of the timed runs of one benchmark. */
typedef struct timing {
    double dev[MAX_RUNS], wall[MAX_RUNS];
    int n;
} timing;

/* Their medians and minima, milliseconds. */
typedef struct timed {
    double dev_med, dev_min, wall_med, wall_min;
} timed;

typedef struct level_res {
    int k;
    unsigned nodes, leaves;
    timed t;                 /* split_classify alone */
} level_res;

typedef struct results {
    int mip_levels;
    double mip_bytes;        /* unique bytes read and written over all levels */
    float mip_top;
    timed mip, copy;
    double copy_bytes;
    int passes;
    unsigned boxes;
    unsigned raster_boxes; /* the boxes the rasterizer took: leaves' or their children's */
    double nodes;            /* nodes classified over all passes */
    timed split;
    int nlev;
    level_res lev[TB_MIP_MAX_LEVELS];
    unsigned binned;
    double raster_cover;     /* plain-hit pixels whose first box is entered at or before the hit */
    timed raster;
    timed cast[2];           /* by tb_method; wall = whole frame */
    double steps[2], hit_frac[2];
    unsigned steps_max[2];
    timed floor;
    double floor_match;      /* plain-hit pixels whose depth the floor reproduces */
} results;

/* Everything the benchmarks share: device, renderer, camera, and the
 * benchmark's own kernels and buffers. */
typedef struct micro {
    int runs;
    tb_cl cl;
    int have_cl, have_r;
    tb_renderer r;
    tb_camera cam;
    const char *view;
    tb_split_params sp;      /* packed camera and the split's settings */
    tb_render_params rp;
    tb_frame_stats st;
    char platform_version[256], device_version[256], c_version[256];
    cl_uint compute_units;
    cl_program prog;
    cl_kernel k_copy, k_cell;
    cl_mem copy_src, copy_dst, near_t, cell_out;
    cl_uint copy_n;
    cl_float4 *copy_host;
    cl_mem c_nodes, c_counts, c_flags; /* the classify census (census below) */
    size_t c_nodes_cap, c_counts_cap, c_flags_cap;
    cl_uint c_n;
    uint8_t *c_flags_host;     /* the decisions read back */
    size_t c_flags_host_cap;
    size_t npix;
    float *depth, *plain_depth, *entry_t, *cell_host;
    uint32_t *steps;
    cl_int *entry_box;
} micro;

typedef tb_status (*run_fn)(micro *m, int arg, double *dev_ms, tb_error *err);

/* ---- command line ---------------------------------------------------- */

static void usage(FILE *out)
{
    char names[256];
    double sx = 0, sy = 0, sz = 0;
    bl_views_scale(&sx, &sy, &sz, NULL);
    bl_view_names("|", names, sizeof names);
    fprintf(out,
          "usage: tb-micro [--dem FILE | --paper] [--sx S --sy S --sz S] [--view V]\n"
          "                [--runs N] [--json OUT.json] [--device N|NAME]\n"
          "\n"
          "Kernel microbenchmarks at 1600x900, tau 16: the mipmap reduction against a\n"
          "device copy of the same bytes, the split loop and its classify kernel per\n"
          "level, the rasterizer on the split's boxes, the ray cast of methods boxes and\n"
          "plain against a floor kernel (one ray set-up and one cell test per pixel).\n"
          "One untimed warm-up, then N timed runs; medians and minima of device time\n"
          "(profiling events) and host wall time. Every result is checked first.\n"
          "\n"
          "  --dem FILE        DEM (default: the procedural terrain, 2049x2049, 30 m)\n"
          "  --paper           the paper's DEM: DATA/derived/sierra_4096.tif with\n"
          "                    --sx %g --sy %g --sz %g and the low view\n"
          "                    (DATA: $TERRABOX_DATA, else ../shared/data of the source)\n"
          "  --sx --sy --sz S  world units per column, per row, per raw height unit\n"
          "                    (default: from the file's georeferencing, else 1)\n"
          "  --view V          %s: bench/views.txt's views (compiled in), in\n"
          "                    world coordinates of the paper DEM; orbit: from the DEM's\n"
          "                    extent (default: low with --paper, else orbit)\n"
          "  --runs N          timed runs per benchmark, 1..99 (default 7)\n"
          "  --json FILE       also write every figure as JSON (bench/compare A B)\n"
          "  --device N|NAME   OpenCL device, as `terrabox devices` lists them\n"
          "\n"
          "Environment: TB_COMMIT overrides the commit recorded at configure time.\n"
          "Exit status: 0 success, 1 failure (a failed check included), 2 usage error.\n",
          sx, sy, sz, names);
}

static tb_status parse_pos(const char *opt, const char *s, double *v, tb_error *err)
{
    char *end;
    *v = strtod(s, &end);
    if (end == s || *end || !(*v > 0 && *v < 1e12))
        return tb_fail(err, TB_EUSAGE, "%s: '%s' is not a number in (0, 1e12)", opt, s);
    return TB_OK;
}

enum { O_DEM = 256, O_PAPER, O_SX, O_SY, O_SZ, O_VIEW, O_RUNS, O_JSON, O_DEVICE };

static tb_status parse_opt(int c, const char *arg, opts *o, tb_error *err)
{
    char *end;
    switch (c) {
    case 'h': o->help = 1; return TB_OK;
    case O_DEM: o->dem = arg; return TB_OK;
    case O_PAPER: o->paper = 1; return TB_OK;
    case O_SX: o->has_sx = 1; return parse_pos("--sx", arg, &o->sx, err);
    case O_SY: o->has_sy = 1; return parse_pos("--sy", arg, &o->sy, err);
    case O_SZ: o->has_sz = 1; return parse_pos("--sz", arg, &o->sz, err);
    case O_VIEW: {
        tb_camera cam;
        tb_status s = strcmp(arg, "orbit") ? bl_view_named(arg, &cam, err) : TB_OK;
        if (s) return s;
        o->view = arg;
        return TB_OK;
    }
    case O_RUNS:
        o->runs = (int)strtol(arg, &end, 10);
        if (end == arg || *end || o->runs < 1 || o->runs > MAX_RUNS)
            return tb_fail(err, TB_EUSAGE, "--runs: '%s' is not an integer in [1, %d]", arg, MAX_RUNS);
        return TB_OK;
    case O_JSON: o->json = arg; return TB_OK;
    case O_DEVICE: o->device = arg; return TB_OK;
    }
    return TB_OK;
}

static tb_status parse_opts(int argc, char **argv, opts *o, tb_error *err)
{
    static const struct option lo[] = {
        {"help", no_argument, 0, 'h'}, {"dem", required_argument, 0, O_DEM}, {"paper", no_argument, 0, O_PAPER},
        {"sx", required_argument, 0, O_SX}, {"sy", required_argument, 0, O_SY}, {"sz", required_argument, 0, O_SZ},
        {"view", required_argument, 0, O_VIEW}, {"runs", required_argument, 0, O_RUNS},
        {"json", required_argument, 0, O_JSON}, {"device", required_argument, 0, O_DEVICE}, {0, 0, 0, 0}};
    memset(o, 0, sizeof *o);
    o->runs = 7;
    opterr = 0;
    int c;
    tb_status s = TB_OK;
    while (!s && (c = getopt_long(argc, argv, ":h", lo, NULL)) != -1) {
        if (c == ':') return tb_fail(err, TB_EUSAGE, "%s needs a value", argv[optind - 1]);
        if (c == '?') return tb_fail(err, TB_EUSAGE, "unknown option '%s' (see tb-micro --help)", argv[optind - 1]);
        s = parse_opt(c, optarg, o, err);
    }
    if (s) return s;
    if (optind < argc) return tb_fail(err, TB_EUSAGE, "unexpected argument '%s' (see tb-micro --help)", argv[optind]);
    if (!o->view) o->view = o->paper ? "low" : "orbit";
    return TB_OK;
}

/* ---- statistics and timing ------------------------------------------- */

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

/* Median of n values (sorted in a copy; the samples stay in run order). */
static double median(const double *v, int n)
{
    double s[MAX_RUNS];
    memcpy(s, v, (size_t)n * sizeof *s);
    qsort(s, (size_t)n, sizeof *s, cmp_double);
    return n % 2 ? s[n / 2] : 0.5 * (s[n / 2 - 1] + s[n / 2]);
}

static double minimum(const double *v, int n)
{
    double m = v[0];
    for (int i = 1; i < n; i++) m = v[i] < m ? v[i] : m;
    return m;
}

static timed summarize(const timing *t)
{
    return (timed){median(t->dev, t->n), minimum(t->dev, t->n), median(t->wall, t->n), minimum(t->wall, t->n)};
}

/* One untimed warm-up, then m->runs timed runs of fn. fn returns with the
 * queue drained and its kernels' device time in *dev_ms; wall time is taken
 * around it. */
static tb_status bench(micro *m, run_fn fn, int arg, timing *t, tb_error *err)
{
    double dev = 0;
    tb_status s = fn(m, arg, &dev, err);
    t->n = 0;
    for (int i = 0; i < m->runs && !s; i++) {
        dev = 0;
        double t0 = tb_now_ms();
        s = fn(m, arg, &dev, err);
        t->wall[i] = tb_now_ms() - t0;
        t->dev[i] = dev;
        t->n++;
    }
    return s;
}

/* ---- set-up ---------------------------------------------------------- */

static const char *data_dir(void)
{
    const char *d = getenv("TERRABOX_DATA");
    return d && *d ? d : TB_DEFAULT_DATA_DIR;
}

/* From the DEM's extent alone, the paper's low view as it sits on
 * sierra_4096: from the south-south-east, 0.8 half-diagonals from the centre
 * and 15% of the relief above the highest sample, looking at the centre at
 * 70% of the relief: across the whole terrain to the horizon. */
static void orbit_view(tb_camera *c, double xmax, double ymax, double zmin, double zmax)
{
    double cx = 0.5 * xmax, cy = 0.5 * ymax, radius = 0.4 * hypot(xmax, ymax), az = -66.0 * M_PI / 180.0;
    double relief = fmax(zmax - zmin, 1e-3 * radius);
    *c = (tb_camera){.eye = {cx + radius * cos(az), cy + radius * sin(az), zmax + 0.15 * relief},
                     .at = {cx, cy, zmin + 0.7 * relief}, .up = {0, 0, 1}, .fov = FOV, .w = IMG_W, .h = IMG_H};
}

static tb_status load_dem(opts *o, tb_dem *dem, char *path, size_t len, tb_error *err)
{
    if (o->paper) {
        if (!o->dem) snprintf(path, len, "%s/derived/sierra_4096.tif", data_dir());
        double sx, sy, sz;
        tb_status s = bl_views_scale(&sx, &sy, &sz, err);
        if (s) return s;
        if (!o->has_sx) o->sx = sx, o->has_sx = 1;
        if (!o->has_sy) o->sy = sy, o->has_sy = 1;
        if (!o->has_sz) o->sz = sz, o->has_sz = 1;
    }
    if (o->dem) snprintf(path, len, "%s", o->dem);
    if (o->dem || o->paper) return tb_dem_load(path, dem, err);
    snprintf(path, len, "procedural");
    return tb_dem_procedural(2049, 2049, 1, dem, err);
}

static tb_status device_info(micro *m, tb_error *err)
{
    TB_CL_TRY(clGetPlatformInfo(m->cl.platform, CL_PLATFORM_VERSION, sizeof m->platform_version,
                                m->platform_version, NULL), "device", err);
    TB_CL_TRY(clGetDeviceInfo(m->cl.device, CL_DEVICE_VERSION, sizeof m->device_version, m->device_version, NULL),
              "device", err);
    TB_CL_TRY(clGetDeviceInfo(m->cl.device, CL_DEVICE_OPENCL_C_VERSION, sizeof m->c_version, m->c_version, NULL),
              "device", err);
    TB_CL_TRY(clGetDeviceInfo(m->cl.device, CL_DEVICE_MAX_COMPUTE_UNITS, sizeof m->compute_units,
                              &m->compute_units, NULL), "device", err);
    return TB_OK;
fail:
    return TB_ECL;
}

static tb_status alloc_host(micro *m, tb_error *err)
{
    m->npix = (size_t)IMG_W * IMG_H;
    m->depth = malloc(m->npix * sizeof *m->depth);
    m->plain_depth = malloc(m->npix * sizeof *m->plain_depth);
    m->entry_t = malloc(m->npix * sizeof *m->entry_t);
    m->cell_host = malloc(m->npix * sizeof *m->cell_host);
    m->steps = malloc(m->npix * sizeof *m->steps);
    m->entry_box = malloc(m->npix * sizeof *m->entry_box);
    if (!m->depth || !m->plain_depth || !m->entry_t || !m->cell_host || !m->steps || !m->entry_box)
        return tb_fail(err, TB_ENOMEM, "tb-micro: cannot allocate the per-pixel host buffers");
    return TB_OK;
}

/* Device, renderer (uploads the DEM and builds the mipmap once), the
 * benchmark's kernels, and the fixed camera of every benchmark. */
static tb_status setup(micro *m, const opts *o, const tb_dem *dem, tb_error *err)
{
    double sx = o->has_sx ? o->sx : dem->sx, sy = o->has_sy ? o->sy : dem->sy, sz = o->has_sz ? o->sz : dem->sz;
    if (!(sx > 0) || !(sy > 0) || !(sz > 0)) sx = sy = sz = 1;
    m->runs = o->runs;
    m->view = o->view;
    tb_status s = TB_OK;
    m->cam = (tb_camera){.w = IMG_W, .h = IMG_H};
    /* A named view: bench/views.txt's camera of the paper DEM (world metres). */
    if (strcmp(o->view, "orbit")) s = bl_view_named(o->view, &m->cam, err);
    else orbit_view(&m->cam, (dem->width - 1) * sx, (dem->height - 1) * sy, isnan(dem->min) ? 0 : dem->min * sz,
                    isnan(dem->max) ? 0 : dem->max * sz);
    tb_view view;
    if (!s) s = tb_camera_view(&m->cam, &view, err);
    if (!s) s = tb_cl_open(&m->cl, o->device, err);
    if (s) return s;
    m->have_cl = 1;
    if ((s = device_info(m, err)) || (s = tb_renderer_init(&m->r, &m->cl, dem, sx, sy, sz, err))) return s;
    m->have_r = 1;
    if (m->r.mip.nlevels == 0 || m->r.mip.top == -INFINITY)
        return tb_fail(err, TB_EFORMAT, "tb-micro: the DEM has no surface (no non-void cell) to benchmark");
    m->rp = (tb_render_params){.tau = TAU, .lod_factor = LOD_FACTOR,
                               .sun = {0.4082482904638631, 0.4082482904638631, 0.8164965809277261}};
    /* Every stage timed on its own reads this view; full frames upload the same. */
    if ((s = tb_renderer_view(&m->r, &m->cam, m->rp.sun, err))) return s;
    m->sp = (tb_split_params){.frame = m->r.frame, .w = IMG_W, .h = IMG_H, .tau = TAU, .lod_factor = LOD_FACTOR,
                              .subboxes = 1}; /* a frame's split: the rasterizer's boxes too */
    s = tb_cl_build(&m->cl, "microbench", tb_terrain_options(&m->r.terrain), &m->prog, err);
    if (!s) s = tb_cl_kernel(m->prog, "mb_copy", "microbench", &m->k_copy, err);
    if (!s) s = tb_cl_kernel(m->prog, "mb_cell_test", "microbench", &m->k_cell, err);
    if (!s) s = alloc_host(m, err);
    return s;
}

static void release(micro *m)
{
    cl_mem bufs[] = {m->copy_src, m->copy_dst, m->near_t, m->cell_out, m->c_nodes, m->c_counts, m->c_flags};
    for (size_t i = 0; i < sizeof bufs / sizeof bufs[0]; i++)
        if (bufs[i]) clReleaseMemObject(bufs[i]);
    if (m->k_copy) clReleaseKernel(m->k_copy);
    if (m->k_cell) clReleaseKernel(m->k_cell);
    if (m->prog) clReleaseProgram(m->prog);
    if (m->have_r) tb_renderer_release(&m->r);
    if (m->have_cl) tb_cl_close(&m->cl);
    free(m->copy_host);
    free(m->c_flags_host);
    free(m->depth);
    free(m->plain_depth);
    free(m->entry_t);
    free(m->cell_host);
    free(m->steps);
    free(m->entry_box);
}

/* ---- mipmap against copy --------------------------------------------- */

/* The launches of tb_mipmap_build (host/stages/mipmap.c), replayed on the
 * renderer's own kernels and buffer, so that the kernels alone are timed and
 * not the program build and read-back around them. */
static tb_status run_mipmap(micro *m, int arg, double *dev, tb_error *err)
{
    const tb_terrain *t = &m->r.terrain;
    tb_mipmap *mm = &m->r.mip;
    int f = mm->first, step = 1 << f;
    size_t g[2] = {(size_t)mm->cw[f], (size_t)mm->ch[f]};
    tb_status s = tb_cl_args(mm->k_base, "mipmap", err, 7, sizeof(cl_mem), &t->z, sizeof(int), &t->W, sizeof(int),
                             &t->H, sizeof(int), &step, sizeof(cl_mem), &mm->buf, sizeof(int), &mm->cw[f], sizeof(int),
                             &mm->ch[f]);
    if (!s) s = tb_cl_run(&m->cl, mm->k_base, 2, g, NULL, dev, "mipmap", err);
    for (int k = f + 1; k < mm->nlevels && !s; k++) {
        size_t gk[2] = {(size_t)mm->cw[k], (size_t)mm->ch[k]};
        cl_uint src = (cl_uint)mm->offset[k - 1], dst = (cl_uint)mm->offset[k];
        s = tb_cl_args(mm->k_reduce, "mipmap", err, 7, sizeof(cl_mem), &mm->buf, sizeof(cl_uint), &src, sizeof(int),
                       &mm->cw[k - 1], sizeof(int), &mm->ch[k - 1], sizeof(cl_uint), &dst, sizeof(int), &mm->cw[k],
                       sizeof(int), &mm->ch[k]);
        if (!s) s = tb_cl_run(&m->cl, mm->k_reduce, 2, gk, NULL, dev, "mipmap", err);
    }
    if (!s) s = tb_cl_finish(&m->cl, "mipmap", err);
    return s;
}

/* Bytes each level must move at least: the heights once and the first
 * stored level once for the base, then each level read once and its parent
 * written once. */
static double mipmap_bytes(const tb_mipmap *mm, const tb_terrain *t)
{
    int f = mm->first;
    double size = t->z16 ? 2.0 : 4.0;
    double b = size * t->W * t->H + size * mm->cw[f] * mm->ch[f];
    for (int k = f + 1; k < mm->nlevels; k++)
        b += size * ((double)mm->cw[k - 1] * mm->ch[k - 1] + (double)mm->cw[k] * mm->ch[k]);
    return b;
}

/* The first stored level against the host, as docs/DESIGN.md defines it
 * (a level-0 cell is the max of its corners that are not nodata, -inf when
 * all four are; a level-l node the max over its cells, so the max of the
 * samples they touch), and the top level against the DEM's max over
 * non-void samples (tb_terrain.zmax): every sample is a corner of some
 * cell, so the two must be equal. Exact: a max rounds nothing. */
static tb_status check_mipmap(micro *m, results *res, tb_error *err)
{
    const tb_terrain *t = &m->r.terrain;
    const tb_mipmap *mm = &m->r.mip;
    int f = mm->first, step = 1 << f;
    size_t cw = (size_t)mm->cw[f], ch = (size_t)mm->ch[f], W = (size_t)t->W, H = (size_t)t->H, bad = 0;
    size_t zbytes = t->z16 ? sizeof(cl_short) : sizeof(float);
    float *z = malloc(W * H * sizeof *z), *l0 = malloc(cw * ch * sizeof *l0), top = -INFINITY;
    tb_status s = z && l0 ? TB_OK : tb_fail(err, TB_ENOMEM, "mipmap check: cannot allocate the levels");
    cl_int e = s ? CL_SUCCESS : clEnqueueReadBuffer(m->cl.queue, t->z, CL_TRUE, 0, W * H * zbytes, z, 0, NULL, NULL);
    if (e != CL_SUCCESS)
        s = tb_fail(err, TB_ECL, "mipmap check: clEnqueueReadBuffer(heights) failed: %s", tb_cl_error_name(e));
    /* Shorts decoded as the kernels decode them (common.h), last first: in place. */
    for (size_t i = W * H; t->z16 && !s && i-- > 0;) {
        cl_short q = ((const cl_short *)z)[i];
        z[i] = q == -32768 ? NAN : (float)q * t->zq;
    }
    if (!s) s = tb_mipmap_read(&m->cl, mm, f, l0, err);
    if (!s) s = tb_mipmap_read(&m->cl, mm, mm->nlevels - 1, &top, err);
    for (size_t j = 0; j < ch && !s; j++)
        for (size_t i = 0; i < cw; i++) {
            float e0 = -INFINITY;
            for (size_t y = j * step; y <= j * step + step && y < H; y++)
                for (size_t x = i * step; x <= i * step + step && x < W; x++)
                    if (!isnan(z[y * W + x])) e0 = fmaxf(e0, z[y * W + x]);
            bad += l0[j * cw + i] != e0;
        }
    free(z);
    free(l0);
    if (s) return s;
    res->mip_top = top;
    if (bad)
        return tb_fail(err, CHECK_FAILED, "check failed: mipmap level %d differs from the host in %zu cells", f, bad);
    if (top != t->zmax)
        return tb_fail(err, CHECK_FAILED, "check failed: mipmap top %.9g, DEM max over non-void samples %.9g", top,
                       t->zmax);
    return TB_OK;
}

static tb_status run_copy(micro *m, int arg, double *dev, tb_error *err)
{
    size_t g = m->copy_n;
    tb_status s = tb_cl_args(m->k_copy, "copy", err, 3, sizeof(cl_mem), &m->copy_src, sizeof(cl_mem), &m->copy_dst,
                             sizeof(cl_uint), &m->copy_n);
    if (!s) s = tb_cl_run(&m->cl, m->k_copy, 1, &g, NULL, dev, "copy", err);
    if (!s) s = tb_cl_finish(&m->cl, "copy", err);
    return s;
}

/* Source and destination for a copy moving `bytes` in all (half read, half
 * written); the source holds distinct finite values, so the check below
 * sees a shifted or partial copy. */
static tb_status setup_copy(micro *m, double bytes, tb_error *err)
{
    size_t n = (size_t)ceil(bytes / (2.0 * sizeof(cl_float4))), size = n * sizeof(cl_float4);
    if (size > m->cl.max_alloc || n > 0xffffffffu)
        return tb_fail(err, TB_ELIMIT, "copy: %zu bytes exceed the device's max allocation", size);
    m->copy_host = malloc(size);
    if (!m->copy_host) return tb_fail(err, TB_ENOMEM, "copy: cannot allocate %zu bytes", size);
    for (size_t i = 0; i < n; i++)
        for (int c = 0; c < 4; c++) m->copy_host[i].s[c] = (float)(i % 4000000) + 0.25f * c;
    cl_int e;
    m->copy_src = clCreateBuffer(m->cl.context, CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR, size, m->copy_host, &e);
    TB_CL_TRY(e, "copy", err);
    m->copy_dst = clCreateBuffer(m->cl.context, CL_MEM_WRITE_ONLY, size, NULL, &e);
    TB_CL_TRY(e, "copy", err);
    m->copy_n = (cl_uint)n;
    return TB_OK;
fail:
    return TB_ECL;
}

/* The destination equals the source, byte for byte. */
static tb_status check_copy(micro *m, tb_error *err)
{
    size_t size = (size_t)m->copy_n * sizeof(cl_float4);
    void *back = malloc(size);
    if (!back) return tb_fail(err, TB_ENOMEM, "copy check: cannot allocate %zu bytes", size);
    cl_int e = clEnqueueReadBuffer(m->cl.queue, m->copy_dst, CL_TRUE, 0, size, back, 0, NULL, NULL);
    int same = e == CL_SUCCESS && memcmp(back, m->copy_host, size) == 0;
    free(back);
    if (e != CL_SUCCESS)
        return tb_fail(err, TB_ECL, "copy check: clEnqueueReadBuffer failed: %s", tb_cl_error_name(e));
    return same ? TB_OK : tb_fail(err, CHECK_FAILED, "check failed: the copy's destination differs from its source");
}

static tb_status bench_mipmap(micro *m, results *res, tb_error *err)
{
    timing t;
    tb_status s = bench(m, run_mipmap, 0, &t, err);
    if (!s) s = check_mipmap(m, res, err);
    if (s) return s;
    res->mip = summarize(&t);
    res->mip_levels = m->r.mip.nlevels - m->r.mip.first; /* the levels built */
    res->mip_bytes = mipmap_bytes(&m->r.mip, &m->r.terrain);
    s = setup_copy(m, res->mip_bytes, err);
    if (!s) s = bench(m, run_copy, 0, &t, err);
    if (!s) s = check_copy(m, err);
    res->copy = summarize(&t);
    res->copy_bytes = 2.0 * m->copy_n * sizeof(cl_float4);
    return s;
}

/* ---- ray cast (first: its plain depth checks the other stages) -------- */

static tb_status run_cast(micro *m, int method, double *dev, tb_error *err)
{
    m->rp.method = (tb_method)method;
    tb_status s = tb_renderer_frame(&m->r, &m->cam, &m->rp, &m->st, err);
    *dev = m->st.raycast_ms;
    return s;
}

/* Every ray within the kernel's step bound, and some hit. For method A
 * also the rasterizer's verdict: a pixel without a first box casts no step,
 * one with a box at least one. */
static tb_status check_cast(micro *m, tb_method meth, results *res, tb_error *err)
{
    const char *name = tb_method_name(meth);
    tb_status s = tb_renderer_read(&m->r, NULL, m->depth, m->steps, err);
    if (s) return s;
    if (meth == TB_METHOD_BOXES)
        TB_CL_TRY(clEnqueueReadBuffer(m->cl.queue, m->r.raster.entry_box, CL_TRUE, 0, m->npix * sizeof(cl_int),
                                      m->entry_box, 0, NULL, NULL), "raycast check", err);
    uint32_t bound = (uint32_t)(2 * (m->r.terrain.W - 1 + m->r.terrain.H - 1) + 4), smax = 0;
    size_t hits = 0, over = 0, inconsistent = 0;
    double sum = 0;
    for (size_t i = 0; i < m->npix; i++) {
        sum += m->steps[i];
        smax = m->steps[i] > smax ? m->steps[i] : smax;
        over += m->steps[i] > bound;
        hits += isfinite(m->depth[i]) != 0;
        if (meth == TB_METHOD_BOXES) inconsistent += (m->entry_box[i] < 0) != (m->steps[i] == 0);
    }
    if (over) return tb_fail(err, CHECK_FAILED, "check failed: raycast %s: %zu rays exceed %u steps", name, over, bound);
    if (!hits) return tb_fail(err, CHECK_FAILED, "check failed: raycast %s: no ray hits the terrain", name);
    if (inconsistent)
        return tb_fail(err, CHECK_FAILED, "check failed: raycast %s: %zu pixels whose steps disagree with their first box",
                       name, inconsistent);
    res->steps[meth] = sum;
    res->steps_max[meth] = smax;
    res->hit_frac[meth] = (double)hits / m->npix;
    return TB_OK;
fail:
    return TB_ECL;
}

static tb_status bench_casts(micro *m, results *res, tb_error *err)
{
    const tb_method order[2] = {TB_METHOD_PLAIN, TB_METHOD_BOXES};
    tb_status s = TB_OK;
    for (int i = 0; i < 2 && !s; i++) {
        timing t;
        s = bench(m, run_cast, order[i], &t, err);
        if (!s) s = check_cast(m, order[i], res, err);
        res->cast[order[i]] = summarize(&t);
        if (!s && order[i] == TB_METHOD_PLAIN) memcpy(m->plain_depth, m->depth, m->npix * sizeof *m->depth);
    }
    return s;
}

/* ---- split ----------------------------------------------------------- */

static tb_status run_split(micro *m, int arg, double *dev, tb_error *err)
{
    tb_status s = tb_split_run(&m->cl, &m->r.split, &m->r.scan, &m->r.terrain, &m->r.mip, &m->sp, dev, err);
    if (!s) s = tb_cl_finish(&m->cl, "split", err);
    return s;
}

static int log2_int(int v)
{
    int l = 0;
    while ((1 << (l + 1)) <= v) l++;
    return l;
}

/* split_classify of level k on the m->c_n nodes in m->c_nodes, with the
 * arguments host/stages/split.c gives it. */
static tb_status run_classify(micro *m, int k, double *dev, tb_error *err)
{
    const tb_mipmap *mm = &m->r.mip;
    const tb_split_params *p = &m->sp;
    cl_uint off_k = (cl_uint)mm->offset[k];
    int kc = k > 0 ? k - 1 : 0, ltau = log2_int(p->tau), cw0 = mm->cw[0], ch0 = mm->ch[0];
    cl_uint off_c = (cl_uint)mm->offset[kc];
    float zmin = m->r.terrain.zmin, area = (float)tb_split_area(p);
    size_t g = m->c_n;
    tb_status s = tb_cl_args(m->r.split.k_classify, "split", err, 20, sizeof(cl_mem), &m->c_nodes, sizeof(cl_uint),
                             &m->c_n, sizeof(int), &k, sizeof(cl_mem), &mm->buf, sizeof(float), &m->r.terrain.zq,
                             sizeof(cl_uint), &off_k, sizeof(int),
                             &mm->cw[k], sizeof(cl_uint), &off_c, sizeof(int), &mm->cw[kc], sizeof(int), &mm->ch[kc],
                             sizeof(int), &cw0, sizeof(int), &ch0, sizeof(float), &zmin, sizeof(cl_mem), &p->frame,
                             sizeof(int), &p->w, sizeof(int), &p->h, sizeof(float),
                             &area, sizeof(int), &ltau, sizeof(cl_mem), &m->c_counts,
                             sizeof(cl_mem), &m->c_flags);
    if (!s) s = tb_cl_run(&m->cl, m->r.split.k_classify, 1, &g, NULL, dev, "split", err);
    if (!s) s = tb_cl_finish(&m->cl, "split", err);
    return s;
}

static tb_status grow_host(void **p, size_t *cap, size_t n, size_t elem, tb_error *err)
{
    if (n <= *cap) return TB_OK;
    void *q = realloc(*p, n * 2 * elem);
    if (!q) return tb_fail(err, TB_ENOMEM, "split census: cannot allocate %zu bytes", n * 2 * elem);
    *p = q;
    *cap = n * 2;
    return TB_OK;
}

/* Classifies the n nodes of level k (timed), then reads the decisions back:
 * leaves are counted, children of split nodes go to next. */
static tb_status census_level(micro *m, int k, const cl_int2 *nodes, size_t n, cl_int2 **next, size_t *next_cap,
                              size_t *nnext, level_res *lev, tb_error *err)
{
    static const char *ST = "split census";
    tb_status s = tb_cl_reserve(&m->cl, &m->c_nodes, &m->c_nodes_cap, n * sizeof(cl_int2), ST, err);
    if (!s) s = tb_cl_reserve(&m->cl, &m->c_counts, &m->c_counts_cap, 2 * n * sizeof(cl_uint), ST, err);
    if (!s) s = tb_cl_reserve(&m->cl, &m->c_flags, &m->c_flags_cap, n, ST, err);
    if (!s) s = grow_host((void **)&m->c_flags_host, &m->c_flags_host_cap, n, 1, err);
    if (!s) s = grow_host((void **)next, next_cap, 4 * n, sizeof(cl_int2), err);
    if (s) return s;
    TB_CL_TRY(clEnqueueWriteBuffer(m->cl.queue, m->c_nodes, CL_TRUE, 0, n * sizeof(cl_int2), nodes, 0, NULL, NULL),
              ST, err);
    m->c_n = (cl_uint)n;
    timing t;
    if ((s = bench(m, run_classify, k, &t, err))) return s;
    uint8_t *flags = m->c_flags_host;
    TB_CL_TRY(clEnqueueReadBuffer(m->cl.queue, m->c_flags, CL_TRUE, 0, n, flags, 0, NULL, NULL), ST, err);
    *lev = (level_res){.k = k, .nodes = (unsigned)n, .t = summarize(&t)};
    *nnext = 0;
    for (size_t i = 0; i < n; i++) {
        lev->leaves += flags[i] == 16; /* TB_FLAG_LEAF of split.cl */
        for (int c = 0; c < 4; c++)
            if (flags[i] != 16 && (flags[i] & (1u << c)))
                (*next)[(*nnext)++] = (cl_int2){{2 * nodes[i].s[0] + (c & 1), 2 * nodes[i].s[1] + (c >> 1)}};
    }
    return TB_OK;
fail:
    return TB_ECL;
}

/* The nodes in per level, which tb_split_run does not expose: the split's
 * own split_classify kernel, run level by level from the root on node
 * lists compacted on the host, each level's launch timed on its own. */
static tb_status census(micro *m, results *res, tb_error *err)
{
    size_t n = 1, cap = 1, next_cap = 0, nnext = 0;
    cl_int2 *nodes = malloc(sizeof *nodes), *next = NULL;
    if (!nodes) return tb_fail(err, TB_ENOMEM, "split census: out of memory");
    nodes[0] = (cl_int2){{0, 0}};
    tb_status s = TB_OK;
    res->nlev = 0;
    res->nodes = 0;
    for (int k = m->r.mip.nlevels - 1; k >= 0 && n > 0 && !s; k--) {
        s = census_level(m, k, nodes, n, &next, &next_cap, &nnext, &res->lev[res->nlev], err);
        if (s) break;
        res->nodes += n;
        res->nlev++;
        cl_int2 *tmp = nodes;
        size_t tcap = cap;
        nodes = next, cap = next_cap, n = nnext;
        next = tmp, next_cap = tcap;
    }
    free(nodes);
    free(next);
    return s;
}

/* The census takes the loop's decisions: the same passes and, level by
 * level, the same number of leaves as tb_split_run's boxes. */
static tb_status check_split(micro *m, const results *res, tb_error *err)
{
    unsigned nb = m->r.split.nboxes, per[TB_MIP_MAX_LEVELS] = {0};
    if (nb == 0) return tb_fail(err, CHECK_FAILED, "check failed: the split produced no box");
    cl_int4 *leaves = malloc(nb * sizeof *leaves);
    if (!leaves) return tb_fail(err, TB_ENOMEM, "split check: out of memory");
    cl_int e = clEnqueueReadBuffer(m->cl.queue, m->r.split.leaves, CL_TRUE, 0, nb * sizeof *leaves, leaves, 0, NULL,
                                   NULL);
    for (unsigned i = 0; i < nb && e == CL_SUCCESS; i++)
        if (leaves[i].s[0] >= 0 && leaves[i].s[0] < TB_MIP_MAX_LEVELS) per[leaves[i].s[0]]++;
    free(leaves);
    if (e != CL_SUCCESS) return tb_fail(err, TB_ECL, "split check: clEnqueueReadBuffer failed: %s", tb_cl_error_name(e));
    unsigned total = 0;
    for (int i = 0; i < res->nlev; i++) {
        total += res->lev[i].leaves;
        if (per[res->lev[i].k] != res->lev[i].leaves)
            return tb_fail(err, CHECK_FAILED, "check failed: split level %d: %u boxes from the loop, %u from the census",
                           res->lev[i].k, per[res->lev[i].k], res->lev[i].leaves);
    }
    if (total != nb || res->nlev != m->r.split.passes)
        return tb_fail(err, CHECK_FAILED, "check failed: split: loop %u boxes in %d passes, census %u in %d",
                       nb, m->r.split.passes, total, res->nlev);
    return TB_OK;
}

static tb_status bench_split(micro *m, results *res, tb_error *err)
{
    timing t;
    tb_status s = bench(m, run_split, 0, &t, err);
    if (!s) s = census(m, res, err);
    if (!s) s = check_split(m, res, err);
    res->split = summarize(&t);
    res->passes = m->r.split.passes;
    res->boxes = m->r.split.nboxes;
    return s;
}

/* ---- rasterizer ------------------------------------------------------ */

static tb_status run_raster(micro *m, int arg, double *dev, tb_error *err)
{
    unsigned nb;
    cl_mem boxes = tb_split_raster_list(&m->r.split, &nb);
    tb_status s = tb_raster_run(&m->cl, &m->r.raster, &m->r.scan, boxes, nb, m->r.frame, IMG_W, IMG_H, 0, dev, err);
    if (!s) s = tb_cl_finish(&m->cl, "raster", err);
    return s;
}

/* Every first box is a box of the split's raster list or -1; and the boxes bound the
 * surface, so every pixel the plain cast hits has a first box, entered at
 * or before the hit (the frustum never drops the box of a visible point). */
static tb_status check_raster(micro *m, results *res, tb_error *err)
{
    cl_command_queue q = m->cl.queue;
    TB_CL_TRY(clEnqueueReadBuffer(q, m->r.raster.entry_box, CL_TRUE, 0, m->npix * sizeof(cl_int), m->entry_box, 0,
                                  NULL, NULL), "raster check", err);
    TB_CL_TRY(clEnqueueReadBuffer(q, m->r.raster.entry_t, CL_TRUE, 0, m->npix * sizeof(float), m->entry_t, 0, NULL,
                                  NULL), "raster check", err);
    size_t out_of_range = 0, hits = 0, covered = 0;
    unsigned nb;
    tb_split_raster_list(&m->r.split, &nb);
    for (size_t i = 0; i < m->npix; i++) {
        int b = m->entry_box[i];
        out_of_range += b < -1 || b >= (int)nb;
        if (!isfinite(m->plain_depth[i])) continue;
        hits++;
        covered += b >= 0 && m->entry_t[i] <= m->plain_depth[i] * (1.0f + 1e-4f);
    }
    res->raster_cover = hits ? (double)covered / hits : 0;
    if (out_of_range)
        return tb_fail(err, CHECK_FAILED, "check failed: raster: %zu pixels name a box that does not exist", out_of_range);
    if (m->r.raster.binned == 0 || res->raster_cover < 0.999)
        return tb_fail(err, CHECK_FAILED, "check failed: raster: %u box-tile pairs, %.4f%% of the plain hits covered",
                       m->r.raster.binned, 100 * res->raster_cover);
    return TB_OK;
fail:
    return TB_ECL;
}

static tb_status bench_raster(micro *m, results *res, tb_error *err)
{
    timing t;
    tb_status s = bench(m, run_raster, 0, &t, err);
    if (!s) s = check_raster(m, res, err);
    res->raster = summarize(&t);
    res->binned = m->r.raster.binned;
    res->raster_boxes = m->r.split.raster_boxes;
    return s;
}

/* ---- floor ----------------------------------------------------------- */

static tb_status run_floor(micro *m, int arg, double *dev, tb_error *err)
{
    const tb_terrain *t = &m->r.terrain;
    int w = IMG_W, h = IMG_H;
    tb_status s = tb_cl_args(m->k_cell, "floor", err, 11, sizeof(cl_mem), &t->z, sizeof(float), &t->zq, sizeof(int), &t->W, sizeof(int), &t->H,
                             sizeof(cl_mem), &m->r.frame, sizeof(int), &w, sizeof(int), &h, sizeof(cl_mem),
                             &m->near_t, sizeof(float), &t->zmin, sizeof(float), &t->zmax, sizeof(cl_mem),
                             &m->cell_out);
    size_t g[2] = {(IMG_W + 15) / 16, IMG_H}, want[2] = {1, 16}; /* 16 pixels per work-item, as raycast_lanes on AVX-512 */
    if (!s) s = tb_cl_run(&m->cl, m->k_cell, 2, g, want, dev, "floor", err);
    if (!s) s = tb_cl_finish(&m->cl, "floor", err);
    return s;
}

/* For a pixel the plain cast hits, the floor tests the hit cell and must
 * find the same t. A ray the cast stops on a cell edge by its sign carry
 * may find no crossing in the one cell the floor takes, so 99.9% must agree
 * (measured: 99.99% and more on the procedural, Puget Sound and sierra DEMs). */
static tb_status check_floor(micro *m, results *res, tb_error *err)
{
    TB_CL_TRY(clEnqueueReadBuffer(m->cl.queue, m->cell_out, CL_TRUE, 0, m->npix * sizeof(float), m->cell_host, 0,
                                  NULL, NULL), "floor check", err);
    size_t hits = 0, same = 0;
    for (size_t i = 0; i < m->npix; i++) {
        float d = m->plain_depth[i];
        if (!isfinite(d)) continue;
        hits++;
        same += fabsf(m->cell_host[i] - d) <= 1e-4f * d;
    }
    res->floor_match = hits ? (double)same / hits : 0;
    if (res->floor_match < 0.999)
        return tb_fail(err, CHECK_FAILED, "check failed: floor: reproduces the plain depth on %.3f%% of its hits",
                       100 * res->floor_match);
    return TB_OK;
fail:
    return TB_ECL;
}

static tb_status bench_floor(micro *m, results *res, tb_error *err)
{
    cl_int e;
    size_t bytes = m->npix * sizeof(float);
    m->near_t = clCreateBuffer(m->cl.context, CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR, bytes, m->plain_depth, &e);
    TB_CL_TRY(e, "floor", err);
    m->cell_out = clCreateBuffer(m->cl.context, CL_MEM_WRITE_ONLY, bytes, NULL, &e);
    TB_CL_TRY(e, "floor", err);
    timing t;
    tb_status s = bench(m, run_floor, 0, &t, err);
    if (!s) s = check_floor(m, res, err);
    res->floor = summarize(&t);
    return s;
fail:
    return TB_ECL;
}

/* ---- output ---------------------------------------------------------- */

typedef struct meta {
    const char *commit, *dem_name;
    char date[32];
    int dem_w, dem_h;
} meta;

/* work per millisecond -> millions per second */
static double mrate(double work, double ms) { return ms > 0 ? work / ms * 1e-3 : 0; }
static double gbps(double bytes, double ms) { return ms > 0 ? bytes / ms * 1e-6 : 0; }

static void print_row(FILE *f, const char *name, const timed *t, const char *fig)
{
    fprintf(f, "%-30s %10.3f %10.3f %10.3f %10.3f  %s\n", name, t->dev_med, t->dev_min, t->wall_med, t->wall_min, fig);
}

static void print_header(FILE *f, const micro *m, const meta *mt)
{
    const tb_terrain *t = &m->r.terrain;
    fprintf(f, "tb-micro, commit %s, %s\n", mt->commit, mt->date);
    fprintf(f, "device: %s (%u compute units), driver %s; %s; %s\n", m->cl.device_name, m->compute_units,
            m->cl.driver_version, m->platform_version, m->c_version);
    fprintf(f, "DEM: %s %dx%d, sx %g sy %g sz %g; view %s: eye %g,%g,%g at %g,%g,%g fov %g; %dx%d, tau %d, lod %g\n",
            mt->dem_name, mt->dem_w, mt->dem_h, t->sx, t->sy, t->sz, m->view, m->cam.eye[0], m->cam.eye[1],
            m->cam.eye[2], m->cam.at[0], m->cam.at[1], m->cam.at[2], m->cam.fov, IMG_W, IMG_H, TAU, LOD_FACTOR);
    fprintf(f, "1 untimed warm-up, %d timed runs; device = OpenCL profiling events, wall = host clock\n\n", m->runs);
    fprintf(f, "%-30s %10s %10s %10s %10s  %s\n", "benchmark", "dev med ms", "dev min ms", "wall med", "wall min",
            "figure (from the median; best run in brackets)");
}

static void print_table(FILE *f, const micro *m, const results *r, const meta *mt)
{
    char fig[256], name[64];
    print_header(f, m, mt);
    snprintf(fig, sizeof fig, "%.2f GB/s (%.2f) of %.1f MB", gbps(r->mip_bytes, r->mip.dev_med),
             gbps(r->mip_bytes, r->mip.dev_min), r->mip_bytes * 1e-6);
    snprintf(name, sizeof name, "mipmap reduce (%d levels)", r->mip_levels);
    print_row(f, name, &r->mip, fig);
    snprintf(fig, sizeof fig, "%.2f GB/s (%.2f); mipmap/copy %.2f", gbps(r->copy_bytes, r->copy.dev_med),
             gbps(r->copy_bytes, r->copy.dev_min),
             gbps(r->mip_bytes, r->mip.dev_med) / gbps(r->copy_bytes, r->copy.dev_med));
    print_row(f, "copy, same bytes", &r->copy, fig);
    snprintf(fig, sizeof fig, "%.2f Mnodes/s device, %.2f wall; %.0f nodes -> %u boxes", mrate(r->nodes, r->split.dev_med),
             mrate(r->nodes, r->split.wall_med), r->nodes, r->boxes);
    snprintf(name, sizeof name, "split loop (%d passes)", r->passes);
    print_row(f, name, &r->split, fig);
    for (int i = 0; i < r->nlev; i++) {
        const level_res *l = &r->lev[i];
        snprintf(fig, sizeof fig, "%8u nodes %7u leaves  %7.2f Mnodes/s", l->nodes, l->leaves,
                 mrate(l->nodes, l->t.dev_med));
        snprintf(name, sizeof name, "  classify level %d", l->k);
        print_row(f, name, &l->t, fig);
    }
    snprintf(fig, sizeof fig, "%.3f Mboxes/s, %.1f Mpixels/s; %u boxes, %u box-tile pairs",
             mrate(r->raster_boxes, r->raster.dev_med), mrate((double)IMG_W * IMG_H, r->raster.dev_med), r->raster_boxes,
             r->binned);
    print_row(f, "raster", &r->raster, fig);
    for (int meth = 0; meth < 2; meth++) {
        double rays = (double)IMG_W * IMG_H;
        snprintf(fig, sizeof fig, "%.1f Msteps/s, %.2f Mrays/s; %.2f steps/ray (max %u), hits %.1f%%",
                 mrate(r->steps[meth], r->cast[meth].dev_med), mrate(rays, r->cast[meth].dev_med), r->steps[meth] / rays,
                 r->steps_max[meth], 100 * r->hit_frac[meth]);
        snprintf(name, sizeof name, "raycast %s (wall: frame)", tb_method_name((tb_method)meth));
        print_row(f, name, &r->cast[meth], fig);
    }
    snprintf(fig, sizeof fig, "%.2f Mrays/s", mrate((double)IMG_W * IMG_H, r->floor.dev_med));
    print_row(f, "floor: ray set-up + 1 cell", &r->floor, fig);
    for (int meth = 0; meth < 2; meth++)
        fprintf(f, "  raycast %-5s = %.2f floors per ray, %.3f floors per step\n", tb_method_name((tb_method)meth),
                r->cast[meth].dev_med / r->floor.dev_med,
                r->cast[meth].dev_med / r->floor.dev_med * IMG_W * IMG_H / r->steps[meth]);
    fprintf(f, "checks passed: mipmap first stored level = host, top %.6g = DEM max; copy = source; split census = loop "
            "(%u boxes); raster covers %.3f%% of plain hits; raycast step counts consistent; floor = plain depth "
            "on %.3f%% of hits\n",
            r->mip_top, r->boxes, 100 * r->raster_cover, 100 * r->floor_match);
}

static void json_string(FILE *f, const char *s)
{
    fputc('"', f);
    for (; *s; s++) {
        if (*s == '"' || *s == '\\') fprintf(f, "\\%c", *s);
        else if ((unsigned char)*s < 0x20) fprintf(f, "\\u%04x", *s);
        else fputc(*s, f);
    }
    fputc('"', f);
}

static void json_kv(FILE *f, const char *key, const char *val, int last)
{
    fprintf(f, "\"%s\": ", key);
    json_string(f, val);
    fputs(last ? "" : ", ", f);
}

/* "device_ms": {...}, "wall_ms": {...} of one benchmark */
static void json_timed(FILE *f, const timed *t, const char *wall_name)
{
    fprintf(f, "\"device_ms\": {\"median\": %.6g, \"min\": %.6g}, \"%s\": {\"median\": %.6g, \"min\": %.6g}",
            t->dev_med, t->dev_min, wall_name, t->wall_med, t->wall_min);
}

/* A derived figure; null where it is not finite (a rate over a time the
 * device's clock rounded to 0), since JSON has no inf. */
static void json_num(FILE *f, const char *key, double v)
{
    if (isfinite(v)) fprintf(f, "\"%s\": %.6g", key, v);
    else fprintf(f, "\"%s\": null", key);
}

/* "name": {"median": work/median time, "best": work/min time} (per second, in units of `scale`) */
static void json_rate(FILE *f, const char *name, double work, const timed *t, double scale)
{
    fprintf(f, ", \"%s\": {", name);
    json_num(f, "median", work / (t->dev_med * 1e-3) / scale);
    fputs(", ", f);
    json_num(f, "best", work / (t->dev_min * 1e-3) / scale);
    fputs("}", f);
}

static void json_meta(FILE *f, const micro *m, const meta *mt)
{
    const tb_terrain *t = &m->r.terrain;
    fputs("{\"tool\": \"tb-micro\", ", f);
    json_kv(f, "commit", mt->commit, 0);
    json_kv(f, "date", mt->date, 0);
    fputs("\n \"device\": {", f);
    json_kv(f, "name", m->cl.device_name, 0);
    json_kv(f, "platform", m->cl.platform_name, 0);
    json_kv(f, "platform_version", m->platform_version, 0);
    json_kv(f, "device_version", m->device_version, 0);
    json_kv(f, "opencl_c_version", m->c_version, 0);
    json_kv(f, "driver_version", m->cl.driver_version, 0);
    fprintf(f, "\"compute_units\": %u},\n \"setup\": {", m->compute_units);
    json_kv(f, "dem", mt->dem_name, 0);
    fprintf(f, "\"dem_size\": \"%dx%d\", \"sx\": %.9g, \"sy\": %.9g, \"sz\": %.9g, ", mt->dem_w, mt->dem_h, t->sx, t->sy,
            t->sz);
    json_kv(f, "view", m->view, 0);
    fprintf(f, "\"eye\": [%.9g, %.9g, %.9g], \"at\": [%.9g, %.9g, %.9g], \"fov\": %g, \"image\": \"%dx%d\", "
            "\"tau\": %d, \"lod_factor\": %g, \"warmup_runs\": 1, \"timed_runs\": %d},\n",
            m->cam.eye[0], m->cam.eye[1], m->cam.eye[2], m->cam.at[0], m->cam.at[1], m->cam.at[2], m->cam.fov, IMG_W,
            IMG_H, TAU, LOD_FACTOR, m->runs);
}

static void json_stages(FILE *f, const results *r)
{
    fprintf(f, " \"mipmap\": {\"levels\": %d, \"bytes\": %.0f, \"top\": %.9g, ", r->mip_levels, r->mip_bytes, r->mip_top);
    json_timed(f, &r->mip, "wall_ms");
    json_rate(f, "gb_per_s", r->mip_bytes, &r->mip, 1e9);
    fprintf(f, "},\n \"copy\": {\"bytes\": %.0f, ", r->copy_bytes);
    json_timed(f, &r->copy, "wall_ms");
    json_rate(f, "gb_per_s", r->copy_bytes, &r->copy, 1e9);
    fputs("},\n ", f);
    json_num(f, "mipmap_over_copy", (r->mip_bytes / r->mip.dev_med) / (r->copy_bytes / r->copy.dev_med));
    fputs(",\n", f);
    fprintf(f, " \"split\": {\"passes\": %d, \"nodes\": %.0f, \"boxes\": %u, ", r->passes, r->nodes, r->boxes);
    json_timed(f, &r->split, "wall_ms");
    json_rate(f, "mnodes_per_s", r->nodes, &r->split, 1e6);
    fputs(", ", f);
    json_num(f, "mnodes_per_s_wall", r->nodes / (r->split.wall_med * 1e-3) / 1e6);
    fputs(", \"levels\": {", f);
    for (int i = 0; i < r->nlev; i++) {
        const level_res *l = &r->lev[i];
        fprintf(f, "%s\n   \"%d\": {\"nodes\": %u, \"leaves\": %u, \"classify\": {", i ? "," : "", l->k, l->nodes,
                l->leaves);
        json_timed(f, &l->t, "wall_ms");
        json_rate(f, "mnodes_per_s", l->nodes, &l->t, 1e6);
        fputs("}}", f);
    }
    fprintf(f, "}},\n \"raster\": {\"boxes\": %u, \"binned\": %u, \"pixels\": %d, \"cover_fraction\": %.6g, ", r->raster_boxes,
            r->binned, IMG_W * IMG_H, r->raster_cover);
    json_timed(f, &r->raster, "wall_ms");
    json_rate(f, "mboxes_per_s", r->raster_boxes, &r->raster, 1e6);
    json_rate(f, "mpixels_per_s", (double)IMG_W * IMG_H, &r->raster, 1e6);
    fputs("},\n \"raycast\": {", f);
    for (int meth = 0; meth < 2; meth++) {
        double rays = (double)IMG_W * IMG_H;
        fprintf(f, "%s\n   \"%s\": {\"steps\": %.0f, \"steps_per_ray\": %.6g, \"steps_max\": %u, \"hit_fraction\": %.6g, ",
                meth ? "," : "", tb_method_name((tb_method)meth), r->steps[meth], r->steps[meth] / rays,
                r->steps_max[meth], r->hit_frac[meth]);
        json_timed(f, &r->cast[meth], "frame_wall_ms");
        json_rate(f, "msteps_per_s", r->steps[meth], &r->cast[meth], 1e6);
        json_rate(f, "mrays_per_s", rays, &r->cast[meth], 1e6);
        fputs(", ", f);
        json_num(f, "floors_per_ray", r->cast[meth].dev_med / r->floor.dev_med);
        fputs(", ", f);
        json_num(f, "floors_per_step", r->cast[meth].dev_med / r->floor.dev_med * rays / r->steps[meth]);
        fputs("}", f);
    }
    fprintf(f, "},\n \"floor\": {\"match_fraction\": %.6g, ", r->floor_match);
    json_timed(f, &r->floor, "wall_ms");
    json_rate(f, "mrays_per_s", (double)IMG_W * IMG_H, &r->floor, 1e6);
    fputs("}}\n", f);
}

/* ---- main ------------------------------------------------------------ */

static int fail(const tb_error *err)
{
    fprintf(stderr, "tb-micro: %s\n", err->msg);
    return tb_status_exit_code(err->status);
}

static void fill_meta(meta *mt, const char *dem_name, const tb_dem *dem)
{
    const char *c = getenv("TB_COMMIT");
    mt->commit = c && *c ? c : TB_COMMIT_CONFIGURED;
    mt->dem_name = dem_name;
    mt->dem_w = dem->width;
    mt->dem_h = dem->height;
    time_t now = time(NULL);
    struct tm tm;
    gmtime_r(&now, &tm);
    strftime(mt->date, sizeof mt->date, "%Y-%m-%dT%H:%M:%SZ", &tm);
}

/* Ray cast first: its plain depth checks the rasterizer and the floor. */
static tb_status run_all(micro *m, results *res, tb_error *err)
{
    tb_status s = bench_mipmap(m, res, err);
    if (!s) s = bench_casts(m, res, err);
    if (!s) s = bench_split(m, res, err);
    if (!s) s = bench_raster(m, res, err);
    if (!s) s = bench_floor(m, res, err);
    return s;
}

int main(int argc, char **argv)
{
    opts o;
    tb_error err = {0};
    if (parse_opts(argc, argv, &o, &err)) return fail(&err);
    if (o.help) {
        usage(stdout);
        return 0;
    }
    /* The JSON goes to a temporary file renamed at the end: a failure never
     * leaves a partial one, and an unwritable path fails before any work. */
    char tmp[4096] = "", path[4096];
    FILE *json = NULL;
    if (o.json) {
        snprintf(tmp, sizeof tmp, "%s.tmp%ld", o.json, (long)getpid());
        if (!(json = fopen(tmp, "w"))) {
            tb_fail(&err, TB_EIO, "%s: cannot write", o.json);
            return fail(&err);
        }
    }
    static micro m;
    static results res;
    tb_dem dem = {0};
    meta mt;
    tb_status s = load_dem(&o, &dem, path, sizeof path, &err);
    if (!s) s = setup(&m, &o, &dem, &err);
    if (!s) s = run_all(&m, &res, &err);
    if (!s) {
        fill_meta(&mt, path, &dem);
        print_table(stdout, &m, &res, &mt);
        if (json) {
            json_meta(json, &m, &mt);
            json_stages(json, &res);
        }
    }
    if (json && fclose(json) != 0 && !s) s = tb_fail(&err, TB_EIO, "%s: write failed", o.json);
    if (json && !s && rename(tmp, o.json) != 0) s = tb_fail(&err, TB_EIO, "%s: cannot rename %s to it", o.json, tmp);
    if (json && s) remove(tmp);
    release(&m);
    tb_dem_free(&dem);
    return s ? fail(&err) : 0;
}
