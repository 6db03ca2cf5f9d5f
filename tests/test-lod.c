/* The default LOD opens no cracks and loses no more than it must (issues 4
 * and 9). Each scene is rendered with the paper's LOD (tau 16, lod factor 4)
 * by A (boxes) and C (maxmip) on the device, and exactly by the
 * double-precision reference (ref_cast, level 0). The LOD surface the device
 * should cast is the reference's: its own split of the view (ref_split) and
 * DESIGN.md's coarse surfaces. A pixel the exact render hits and the LOD
 * render misses is one of
 *   - a moved silhouette: the LOD's coarser surface lowered a ridge or an
 *     edge, so the sky behind it reaches further; such a pixel is joined to
 *     a pixel the exact render misses too by a 4-connected path of LOD
 *     misses;
 *   - a coarse void: not so joined, and its ray passes through a void cell
 *     of the LOD surface (a coarse cell with a nodata corner, docs/DESIGN.md,
 *     so one void sample opens a hole 2^m texels wide at level m) before it
 *     is ever under the surface, and may fall through it. A block no leaf of
 *     the reference covers is not void, and the device's own level map is
 *     not consulted: a hole from a dropped leaf is never excused;
 *   - a crack: neither; a ray slipped through the LOD surface (between boxes
 *     or regions of different levels), with terrain all around it.
 * Separately, "under LOD surface" counts lost pixels of any class whose ray
 * goes under the (non-void) LOD surface away from a void and from the DEM's
 * edge: the surface or a wall between levels should have stopped it (a lost
 * ring along a silhouette is joined to the sky, but its rays hit the LOD
 * surface). Cracks and under must be 0; moved silhouettes (count and reach),
 * coarse voids and the pixels the LOD hits where the exact render misses
 * (silhouettes moved outwards, void samples the coarse grid skips) must stay
 * within the bounds of the table below, per scene and view. Figures go to
 * docs/PRECISION.md. TB_LOD_DUMP=1 writes a picture of each view,
 * TB_LOD_DEBUG=1 prints every lost pixel. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "test.h"
#include "testlib.h"

typedef struct lod_figures {
    long pixels, exact_hits, lost, sil, voids, under, cracks, gained;
    int reach;      /* largest path length from a moved silhouette pixel to the true sky */
    int max_level;  /* the coarsest level a box was cast on */
} lod_figures;

/* Breadth-first from every pixel both renders miss, through pixels the LOD
 * render misses; dist[i] = path length, -1 where not reached. */
static void sky_distance(const float *lod, const double *exact, int w, int h, int *dist)
{
    long n = (long)w * h, head = 0, tail = 0;
    long *queue = malloc((size_t)n * sizeof *queue);
    CHECK(queue != NULL);
    for (long i = 0; i < n; i++) {
        dist[i] = -1;
        if (!isfinite(lod[i]) && !isfinite(exact[i])) {
            dist[i] = 0;
            queue[tail++] = i;
        }
    }
    while (head < tail) {
        long i = queue[head++];
        int x = (int)(i % w), y = (int)(i / w);
        const int nx[4] = {x - 1, x + 1, x, x}, ny[4] = {y, y, y - 1, y + 1};
        for (int k = 0; k < 4; k++) {
            if (nx[k] < 0 || nx[k] >= w || ny[k] < 0 || ny[k] >= h) continue;
            long j = (long)ny[k] * w + nx[k];
            if (dist[j] >= 0 || isfinite(lod[j])) continue;
            dist[j] = dist[i] + 1;
            queue[tail++] = j;
        }
    }
    free(queue);
}

/* The frame's LOD surface as the reference defines it: the level map of the
 * reference's own split (ref_split, ref_level_map) over the world grid. The
 * device's level map is not used: a leaf the device's split dropped must show
 * up as a hole in the picture, not move the surface the picture is judged by. */
typedef struct lod_surface {
    const ref_terrain *t;
    const int *map;
    int map_w, map_h, ltau;
} lod_surface;

/* The LOD surface over grid point (u, v): returns 1 where it is void (the
 * level-m cell holding the point has a nodata corner, DESIGN.md "Coarse
 * surfaces"), else 0 and its height in *z. A block no leaf covers (-1) is NOT
 * void: the reference drops only nodes outside the frustum, which no ray of
 * the image enters, and nodes whose samples are all nodata, void at every
 * level; it is judged at level 0. */
static int lod_surface_at(const lod_surface *s, double u, double v, double *z)
{
    const ref_terrain *t = s->t;
    int cw0 = t->W - 1, ch0 = t->H - 1;
    u = fmin(fmax(u, 0), cw0);
    v = fmin(fmax(v, 0), ch0);
    int i = (int)fmin(floor(u), cw0 - 1), j = (int)fmin(floor(v), ch0 - 1);
    double ext[4], cz[4];
    if (!tl_lod_patch(t, s->map, s->map_w, 1 << s->ltau, 0, i, j, ext, cz)) return 1;
    *z = tl_patch_height(ext, cz, u, v);
    return 0;
}

/* Where a ray the LOD render misses went, walked through the terrain box in
 * steps of 1/4 texel (a coarse cell is at least one texel wide):
 *   WALK_UNDER: it passes under the non-void LOD surface, not straight out
 *     of a void cell: the surface (or a wall between levels) should have
 *     stopped it, so the LOD render lost a pixel its own surface hits;
 *   WALK_VOID: it passes through a void cell of the LOD surface, and so may
 *     fall through the hole (straight out of a void under the surface, or
 *     over voids only and out of the box);
 *   WALK_ABOVE: it stays above the LOD surface everywhere: the LOD surface is
 *     lower here than the exact one (a moved silhouette).
 * "Under" means by more than 1e-4 of the terrain's relief (plus 1e-6 of its
 * height): far above the float32 rounding of a device hit, far below what a
 * lost pixel away from the silhouette means (a pixel's footprint). */
enum { WALK_ABOVE, WALK_VOID, WALK_UNDER };
static int lod_walk(const lod_surface *s, const ref_mipmap *rm, const double o[3], const double d[3])
{
    double lo[3] = {0, 0, rm->zmin}, hi[3] = {s->t->W - 1, s->t->H - 1, rm->zmax}, t0, t1;
    if (!ref_ray_box(o, d, lo, hi, &t0, &t1)) return WALK_ABOVE;
    double tol = 1e-4 * (rm->zmax - rm->zmin) + 1e-6 * fmax(fabs(rm->zmax), fabs(rm->zmin));
    double dt = fmin(0.25 / fmax(hypot(d[0], d[1]), 1e-300), (t1 - t0) / 256);
    int seen_void = 0, prev_void = 0;
    for (long k = 0;; k++) {
        double t = fmin(t0 + k * dt, t1), z;
        if (lod_surface_at(s, o[0] + t * d[0], o[1] + t * d[1], &z)) {
            seen_void = prev_void = 1;
        } else {
            /* At the box entry, under the LOD surface or within tol of it:
             * the ray came in through the DEM's side, which has no wall (the
             * LOD edge stands higher than the exact one), or it grazes the
             * edge; nothing sure to hit, as for any moved silhouette. */
            if (k == 0 && o[2] + t * d[2] < z + tol) return WALK_ABOVE;
            if (o[2] + t * d[2] < z - tol) return prev_void ? WALK_VOID : WALK_UNDER;
            prev_void = 0;
        }
        if (t >= t1 || dt <= 0) break;
    }
    return seen_void ? WALK_VOID : WALK_ABOVE;
}

/* Classifies the lost pixels (see the top). The exact render's rays come
 * from rc (sx, sy per texel). */
static lod_figures compare(const float *lod, const double *exact, const lod_surface *s, const ref_mipmap *rm,
                           const ref_camera *rc, double sx, double sy, int w, int h)
{
    lod_figures f = {.pixels = (long)w * h};
    int *dist = malloc((size_t)f.pixels * sizeof *dist);
    CHECK(dist != NULL);
    sky_distance(lod, exact, w, h, dist);
    for (long i = 0; i < f.pixels; i++) {
        int eh = isfinite(exact[i]) != 0, lh = isfinite(lod[i]) != 0;
        f.exact_hits += eh;
        f.gained += lh && !eh;
        if (!eh || lh) continue;
        f.lost++;
        double o[3], d[3];
        ref_pixel_ray(rc, sx, sy, (int)(i % w), (int)(i / w), o, d);
        int walk = lod_walk(s, rm, o, d);
        f.under += walk == WALK_UNDER;
        if (dist[i] >= 0) {
            f.sil++;
            if (dist[i] > f.reach) f.reach = dist[i];
        } else if (walk == WALK_VOID) {
            f.voids++;
        } else {
            f.cracks++;
        }
        if (getenv("TB_LOD_DEBUG"))
            printf("  lost pixel (%ld, %ld) walk %d dist %d: exact hit at u %.2f v %.2f, depth %g\n", i % w, i / w,
                   walk, dist[i], o[0] + exact[i] * d[0], o[1] + exact[i] * d[1], exact[i]);
    }
    free(dist);
    return f;
}

/* TB_LOD_DUMP=1: a PPM per view, in the working directory: black both
 * miss, grey both hit, blue moved silhouette, red hole, green LOD only. */
static void dump(const char *name, const char *view, const float *lod, const double *exact, int w, int h)
{
    char path[256];
    snprintf(path, sizeof path, "lod-%s-%s.ppm", strrchr(name, '/') ? strrchr(name, '/') + 1 : name, view);
    for (char *c = path; *c; c++)
        if (*c == ' ' || *c == '^') *c = '_';
    int *dist = malloc((size_t)w * h * sizeof *dist);
    CHECK(dist != NULL);
    sky_distance(lod, exact, w, h, dist);
    FILE *f = fopen(path, "wb");
    CHECK(f != NULL);
    fprintf(f, "P6 %d %d 255\n", w, h);
    for (long i = 0; i < (long)w * h; i++) {
        int eh = isfinite(exact[i]) != 0, lh = isfinite(lod[i]) != 0;
        unsigned char px[3] = {0, 0, 0};
        if (eh && lh) px[0] = px[1] = px[2] = 128;
        else if (eh) px[dist[i] < 0 ? 0 : 2] = 255;
        else if (lh) px[1] = 255;
        fwrite(px, 1, 3, f);
    }
    fclose(f);
    free(dist);
}

static int max_cast_level(tb_renderer *r)
{
    long nb = r->split.nboxes;
    cl_int4 *leaves = malloc((size_t)(nb ? nb : 1) * sizeof *leaves);
    CHECK(leaves != NULL);
    if (nb)
        CHECK(clEnqueueReadBuffer(r->cl->queue, r->split.leaves, CL_TRUE, 0, (size_t)nb * sizeof *leaves, leaves, 0,
                                  NULL, NULL) == CL_SUCCESS);
    int m = 0;
    for (long i = 0; i < nb; i++)
        if (leaves[i].s[3] > m) m = leaves[i].s[3];
    free(leaves);
    return m;
}

/* What each scene and view may lose, from the table measured in
 * docs/PRECISION.md ("LOD: no cracks", PoCL pthread; A and C agree on every
 * figure, so one row serves both). The test allows
 *   counts (moved silhouette, coarse void, LOD hits beyond): measured x 1.5
 *     + 8 pixels;
 *   reach: measured + 2 pixels;
 * and asks the exact render (the reference, host double: the same on every
 * device) to hit within 0.5% of the recorded count, so that the bounds are
 * applied to the scene they were measured on.
 * Why that margin: every one of these pixels sits where a float comparison
 * decides (a ray grazing a ridge or a coarse cell's edge), so another OpenCL
 * implementation's rounding (PoCL basic, Intel's CPU runtime) can flip a
 * few of them, and each flip can extend a path to the sky by a pixel at
 * either end (+2 reach); x 1.5 + 8 covers that with room (PoCL basic gave
 * the same figures as pthread) and still fails a renderer that loses a ring
 * along its silhouettes: a skyline is a few hundred pixels long, so a ring
 * two pixels deep takes 390 to 1040 more pixels and broke the bound of all
 * 36 renders when planted (PRECISION.md). A thinner ring, or rays let through
 * the LOD surface, are caught whatever the bounds: cracks and "under LOD
 * surface" must be 0. */
typedef struct lod_bound {
    const char *scene, *view;
    long exact_hits, sil;
    int reach;
    long voids, gained;
} lod_bound;

static const lod_bound bounds[] = {
    {"procedural 1025^2", "oblique", 10279, 13, 1, 0, 12},
    {"procedural 1025^2", "low", 10528, 93, 1, 0, 13},
    {"procedural 1025^2", "grazing", 20398, 74, 1, 0, 0},
    {"procedural 2049x1537", "oblique", 9168, 21, 1, 0, 6},
    {"procedural 2049x1537", "low", 8275, 125, 2, 0, 14},
    {"procedural 2049x1537", "grazing", 19243, 136, 2, 0, 0},
    {"procedural 1025^2, voids", "oblique", 10036, 116, 4, 313, 391},
    {"procedural 1025^2, voids", "low", 12266, 220, 7, 305, 464},
    {"procedural 1025^2, voids", "grazing", 18238, 265, 5, 156, 441},
    {"puget_sound/ps_height_1k.png", "oblique", 10405, 7, 1, 0, 7},
    {"puget_sound/ps_height_1k.png", "low", 11467, 31, 1, 0, 12},
    {"puget_sound/ps_height_1k.png", "grazing", 18680, 51, 1, 0, 1},
    {"osgearth/mt_everest_90m.tif", "oblique", 10761, 577, 8, 83, 252},
    {"osgearth/mt_everest_90m.tif", "low", 15753, 682, 12, 96, 203},
    {"osgearth/mt_everest_90m.tif", "grazing", 15683, 411, 6, 17, 26},
    {"derived/sierra_4096.tif", "oblique", 10856, 5, 1, 0, 3},
    {"derived/sierra_4096.tif", "low", 13543, 14, 1, 0, 10},
    {"derived/sierra_4096.tif", "grazing", 18913, 6, 1, 0, 1},
};

static long count_bound(long measured) { return measured + (measured + 1) / 2 + 8; }

/* Checks f against the row for (scene, view); prints one line per figure out
 * of bounds and returns the number of them. */
static int check_bounds(const char *scene, const char *view, const lod_figures *f)
{
    const lod_bound *b = NULL;
    for (size_t i = 0; i < sizeof bounds / sizeof bounds[0]; i++)
        if (!strcmp(bounds[i].scene, scene) && !strcmp(bounds[i].view, view)) b = &bounds[i];
    if (!b) {
        printf("  FAIL %s %s: no bounds in the table\n", scene, view);
        return 1;
    }
    int bad = 0;
    if (labs(f->exact_hits - b->exact_hits) * 200 > b->exact_hits) {
        printf("  FAIL %s %s: exact hits %ld, the bounds were measured at %ld\n", scene, view, f->exact_hits,
               b->exact_hits);
        bad++;
    }
    const struct { const char *what; long got, measured, bound; } c[] = {
        {"moved silhouette", f->sil, b->sil, count_bound(b->sil)},
        {"reach px", f->reach, b->reach, b->reach + 2},
        {"coarse void", f->voids, b->voids, count_bound(b->voids)},
        {"LOD hits beyond", f->gained, b->gained, count_bound(b->gained)}};
    for (size_t i = 0; i < sizeof c / sizeof c[0]; i++)
        if (c[i].got > c[i].bound) {
            printf("  FAIL %s %s: %s %ld > bound %ld (measured %ld)\n", scene, view, c[i].what, c[i].got, c[i].bound,
                   c[i].measured);
            bad++;
        }
    return bad;
}

static int g_failed;

static void check_scene(tb_cl *cl, const tb_dem *dem, double sx, double sy, double sz, const char *name)
{
    tb_error err = {0};
    tl_scene sc;
    tl_scene_open(&sc, cl, dem, sx, sy, sz, name);
    CHECK(sc.has_cells);
    /* Azimuth, elevation, distance (tl_camera_orbit): the whole DEM, a low
     * view towards the horizon (the coarsest levels far away), a grazing one. */
    static const struct { double az, el, dist; const char *what; } views[] = {
        {0, 25, 0.9, "oblique"}, {30, 6, 0.6, "low"}, {150, 2, 0.35, "grazing"}};
    enum { W = 256, H = 144 };
    static double exact[W * H];
    static float lod[W * H];
    for (size_t v = 0; v < sizeof views / sizeof views[0]; v++) {
        tb_camera cam = tl_camera_orbit(dem, sx, sy, sz, views[v].az, views[v].el, views[v].dist, W, H);
        ref_camera rc = tl_to_ref_camera(&cam);
        for (int py = 0; py < H; py++)
            for (int px = 0; px < W; px++) {
                double o[3], d[3];
                ref_pixel_ray(&rc, sx, sy, px, py, o, d);
                exact[py * W + px] = ref_cast(&sc.rt, &sc.rm, o, d, 0, 0.0, NULL);
            }
        /* The reference's split of this view: the LOD surface A and C must cast. */
        ref_leaf *leaves = NULL;
        long nleaves = ref_split(&sc.rt, &sc.rm, &rc, 16, 4, 0, &leaves);
        CHECK(nleaves > 0);
        lod_surface ls = {&sc.rt, NULL, 0, 0, 4};
        ls.map = ref_level_map(leaves, nleaves, sc.rt.W, sc.rt.H, 16, &ls.map_w, &ls.map_h);
        CHECK(ls.map != NULL);
        free(leaves);
        static const tb_method methods[2] = {TB_METHOD_BOXES, TB_METHOD_MAXMIP};
        for (int mi = 0; mi < 2; mi++) {
            tb_render_params p = {.method = methods[mi], .tau = 16, .lod_factor = 4, .sun = {0, 0, 1}};
            tb_frame_stats st;
            if (tb_renderer_frame(&sc.r, &cam, &p, &st, &err) || tb_renderer_read(&sc.r, NULL, lod, NULL, &err)) {
                fprintf(stderr, "%s: %s\n", name, err.msg);
                exit(1);
            }
            tl_scene_check_paged(&sc, &cam, &p, lod, name); /* A's LOD frame again, through a tile pool */
            tl_scene_check_cellwalk(&sc, &cam, &p, lod, name); /* and by the cell walk */
            lod_figures f = compare(lod, exact, &ls, &sc.rm, &rc, sx, sy, W, H);
            if (getenv("TB_LOD_DUMP") && mi == 0) dump(name, views[v].what, lod, exact, W, H);
            f.max_level = max_cast_level(&sc.r);
            int ok = f.cracks == 0 && f.under == 0 && f.exact_hits > 0 && f.max_level > 0;
            printf("%-28s %-8s %-6s levels 0..%d  exact hits %5ld  LOD misses them %4ld (%.3f%%): silhouette %4ld "
                   "reach %2d px, coarse void %3ld, under LOD surface %ld, cracks %ld | LOD hits beyond %3ld (%.3f%%)%s\n",
                   name, views[v].what, tb_method_name(p.method), f.max_level, f.exact_hits, f.lost,
                   100.0 * f.lost / f.pixels, f.sil, f.reach, f.voids, f.under, f.cracks, f.gained,
                   100.0 * f.gained / f.pixels, ok ? "" : "  FAIL");
            g_failed += !ok + check_bounds(name, views[v].what, &f);
        }
        free((void *)ls.map);
    }
    /* These views fly over boxes wherever the DEM has no voids (the fly-over
     * is built only then): the check above is not vacuous. */
    if (sc.r.terrain.novoid && !(sc.fly_steps < sc.cells_steps)) {
        fprintf(stderr, "%s: the fly-over saved no step (%.0f against %.0f)\n", name, sc.fly_steps, sc.cells_steps);
        g_failed++;
    }
    tl_scene_close(&sc);
}

/* A fly-over that leaves its node within rounding of a cell corner must
 * resume in the cell the cell walk is in there, not the one the exit point
 * rounds into: on these two views (found by a search over 120 random
 * cameras, the benchmarks' scales; 400x225, default LOD) a fly-over that
 * took its next cell from the position changed one pixel each. */
static void check_corners(tb_cl *cl, const tb_dem *dem)
{
    static const double cams[][6] = {{105692, 144640, 4122, 96407.13271911134, 148241.36267500964, 3215.6741980221987},
                                     {267521, 263830, 5485, 258235.81297439005, 260902.39177631034, 3201.491298893443}};
    tl_scene sc;
    tl_scene_open(&sc, cl, dem, 73.4, 92.6, 1, "sierra_4096 at the benchmarks' scales");
    CHECK(sc.r.terrain.novoid);
    enum { W = 400, H = 225 };
    static float depth[W * H];
    for (size_t i = 0; i < sizeof cams / sizeof cams[0]; i++) {
        tb_camera cam = {{cams[i][0], cams[i][1], cams[i][2]}, {cams[i][3], cams[i][4], cams[i][5]}, {0, 0, 1}, 60, W, H};
        tb_render_params p = {.method = TB_METHOD_BOXES, .tau = 16, .lod_factor = 4, .sun = {0, 0, 1}};
        tb_frame_stats st;
        tb_error err = {0};
        if (tb_renderer_frame(&sc.r, &cam, &p, &st, &err) || tb_renderer_read(&sc.r, NULL, depth, NULL, &err)) {
            fprintf(stderr, "corner view %zu: %s\n", i, err.msg);
            exit(1);
        }
        tl_scene_check_cellwalk(&sc, &cam, &p, depth, "fly-over exits at cell corners");
        printf("fly-over exits at cell corners, view %zu: the cell walk's depth, bit for bit\n", i);
    }
    tl_scene_close(&sc);
}

/* An exact frame's lanes never consult the level map (one_level,
 * host/stages/raycast.h), so none may start in a block the split dropped: on
 * the high view of bench/views.txt, 6 rays of the bottom row enter their
 * first box at a point that rounds into such a neighbour, and a lane that
 * started skipped there walked holes to the end and missed. The row's hits
 * and misses must be the reference's. */
static void check_exact_start(tb_cl *cl, const tb_dem *dem)
{
    tl_scene sc;
    tl_scene_open(&sc, cl, dem, 73.4, 92.6, 1, "sierra_4096, the high view exact");
    enum { W = 1600, H = 900 };
    static float depth[W * H];
    tb_camera cam = {{150000, -120000, 160000}, {150000, 190000, 1500}, {0, 0, 1}, 50, W, H};
    tb_render_params p = {.method = TB_METHOD_BOXES, .tau = 16, .lod_factor = 4, .no_lod = 1, .sun = {0, 0, 1}};
    tb_frame_stats st;
    tb_error err = {0};
    if (tb_renderer_frame(&sc.r, &cam, &p, &st, &err) || tb_renderer_read(&sc.r, NULL, depth, NULL, &err)) {
        fprintf(stderr, "exact start: %s\n", err.msg);
        exit(1);
    }
    ref_camera rc = tl_to_ref_camera(&cam);
    long hits = 0, wrong = 0;
    for (int px = 0; px < W; px++) {
        double o[3], d[3];
        ref_pixel_ray(&rc, 73.4, 92.6, px, H - 1, o, d);
        int ref_hit = isfinite(ref_cast(&sc.rt, &sc.rm, o, d, 0, 0.0, NULL));
        hits += ref_hit;
        wrong += ref_hit != (isfinite(depth[(size_t)(H - 1) * W + px]) != 0);
    }
    /* (the row's far corners pass beside the DEM: 13 of its rays miss) */
    int ok = hits > W / 2 && wrong == 0;
    printf("exact frame, high view, bottom row: %ld of %d rays hit in the reference, %ld differ on the device%s\n",
           hits, W, wrong, ok ? "" : "  FAIL");
    g_failed += !ok;
    tl_scene_close(&sc);
}

int main(void)
{
    tb_cl cl;
    tl_open_device(&cl);
    tb_error err = {0};
    tb_dem dem;
    CHECK(tb_dem_procedural(1025, 1025, 1, &dem, &err) == TB_OK);
    check_scene(&cl, &dem, dem.sx, dem.sy, dem.sz, "procedural 1025^2");
    tb_dem_free(&dem);
    CHECK(tb_dem_procedural(2049, 1537, 7, &dem, &err) == TB_OK);
    check_scene(&cl, &dem, dem.sx, dem.sy, dem.sz, "procedural 2049x1537");
    tb_dem_free(&dem);
    /* Synthetic voids: every 97th sample, on the procedural terrain. */
    CHECK(tb_dem_procedural(1025, 1025, 3, &dem, &err) == TB_OK);
    for (size_t i = 0; i < (size_t)dem.width * dem.height; i += 97) dem.h[i] = NAN;
    tb_dem_update_stats(&dem);
    check_scene(&cl, &dem, dem.sx, dem.sy, dem.sz, "procedural 1025^2, voids");
    tb_dem_free(&dem);
    static const struct { const char *rel; double sx, sy, sz; } real[] = {
        {"puget_sound/ps_height_1k.png", 160, 160, 0.1},
        {"osgearth/mt_everest_90m.tif", 0, 0, 1}, /* voids */
        {"derived/sierra_4096.tif", 0, 0, 1}};
    for (size_t i = 0; i < sizeof real / sizeof real[0]; i++) {
        if (!tl_dem_shared(&dem, real[i].rel)) continue;
        double sx = real[i].sx ? real[i].sx : dem.sx, sy = real[i].sy ? real[i].sy : dem.sy;
        check_scene(&cl, &dem, sx, sy, real[i].sz, real[i].rel);
        if (strstr(real[i].rel, "sierra")) {
            check_corners(&cl, &dem);
            check_exact_start(&cl, &dem);
        }
        tb_dem_free(&dem);
    }
    tb_cl_close(&cl);
    CHECK_INT_EQ(g_failed, 0);
    return 0;
}
