/* The default LOD opens no cracks (issue 4). Each scene is rendered with the
 * paper's LOD (tau 16, lod factor 4) by A (boxes) and C (maxmip) on the
 * device, and exactly by the double-precision reference (ref_cast, level 0).
 * A pixel the exact render hits and the LOD render misses is one of
 *   - a moved silhouette: the LOD's coarser surface lowered a ridge or an
 *     edge, so the sky behind it reaches further; such a pixel is joined to
 *     a pixel the exact render misses too by a 4-connected path of LOD
 *     misses;
 *   - a coarse void: the ray passes over a cell of the LOD surface that is
 *     void (a coarse cell with a nodata corner is void, docs/DESIGN.md, so
 *     one void sample opens a hole 2^m texels wide at level m) and may fall
 *     through it;
 *   - a crack: neither; a ray slipped through the LOD surface (between boxes
 *     or regions of different levels), with terrain all around it.
 * Cracks must be 0. The others are counted, moved silhouettes with how far
 * (in path steps) they reach into the exact render's terrain, and so are the
 * pixels the LOD hits where the exact render misses (silhouettes moved
 * outwards, void samples the coarse grid skips). Figures go to
 * docs/PRECISION.md. TB_LOD_DUMP=1 writes a picture of each view. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "test.h"
#include "testlib.h"

typedef struct lod_figures {
    long pixels, exact_hits, lost, voids, cracks, gained;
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

/* The frame's LOD surface: the level map (split.h) over the world grid. */
typedef struct lod_surface {
    const ref_terrain *t;
    const int *map;
    int map_w, map_h, ltau;
} lod_surface;

/* 1 when the LOD surface is void over grid point (u, v): the level-m cell
 * holding it has a nodata corner (m from the level map; -1, no leaf, counts
 * as void too: nothing there can be hit). */
static int lod_void_at(const lod_surface *s, double u, double v)
{
    int cw0 = s->t->W - 1, ch0 = s->t->H - 1;
    int i = (int)fmin(fmax(floor(u), 0), cw0 - 1), j = (int)fmin(fmax(floor(v), 0), ch0 - 1);
    int bi = i >> s->ltau, bj = j >> s->ltau;
    if (bi >= s->map_w || bj >= s->map_h) return 1;
    int m = s->map[bj * s->map_w + bi];
    if (m < 0) return 1;
    int a = i >> m, b = j >> m;
    for (int c = 0; c < 4; c++) {
        int x = ((a + (c & 1)) << m), y = ((b + (c >> 1)) << m);
        x = x < s->t->W - 1 ? x : s->t->W - 1;
        y = y < s->t->H - 1 ? y : s->t->H - 1;
        if (isnan(s->t->z[(size_t)y * s->t->W + x])) return 1;
    }
    return 0;
}

/* 1 when the ray o + t d passes over a void cell of the LOD surface inside
 * the terrain box (sampled every 1/4 texel: the void cells are whole
 * level-m cells, at least one texel wide). */
static int ray_meets_lod_void(const lod_surface *s, const ref_mipmap *rm, const double o[3], const double d[3])
{
    double lo[3] = {0, 0, rm->zmin}, hi[3] = {s->t->W - 1, s->t->H - 1, rm->zmax}, t0, t1;
    if (!ref_ray_box(o, d, lo, hi, &t0, &t1)) return 0;
    double dt = 0.25 / fmax(hypot(d[0], d[1]), 1e-12);
    for (double t = t0; t <= t1; t += dt)
        if (lod_void_at(s, o[0] + t * d[0], o[1] + t * d[1])) return 1;
    return lod_void_at(s, o[0] + t1 * d[0], o[1] + t1 * d[1]);
}

/* The exact render's rays come from rc (sx, sy per texel). */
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
        if (eh && !lh) {
            f.lost++;
            if (dist[i] >= 0) {
                if (dist[i] > f.reach) f.reach = dist[i];
            } else {
                double o[3], d[3];
                ref_pixel_ray(rc, sx, sy, (int)(i % w), (int)(i / w), o, d);
                if (ray_meets_lod_void(s, rm, o, d)) {
                    f.voids++;
                } else {
                    f.cracks++;
                    if (getenv("TB_LOD_DEBUG"))
                        printf("  crack at pixel (%ld, %ld): exact hit at u %.2f v %.2f, depth %g\n", i % w, i / w,
                               o[0] + exact[i] * d[0], o[1] + exact[i] * d[1], exact[i]);
                }
            }
        }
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

static int *read_levelmap(tb_renderer *r)
{
    size_t n = (size_t)r->split.map_w * r->split.map_h;
    int *map = malloc(n * sizeof *map + 1);
    CHECK(map != NULL);
    if (n)
        CHECK(clEnqueueReadBuffer(r->cl->queue, r->split.levelmap, CL_TRUE, 0, n * sizeof *map, map, 0, NULL, NULL) ==
              CL_SUCCESS);
    return map;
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
        static const tb_method methods[2] = {TB_METHOD_BOXES, TB_METHOD_MAXMIP};
        for (int mi = 0; mi < 2; mi++) {
            tb_render_params p = {.method = methods[mi], .tau = 16, .lod_factor = 4, .sun = {0, 0, 1}};
            tb_frame_stats st;
            if (tb_renderer_frame(&sc.r, &cam, &p, &st, &err) || tb_renderer_read(&sc.r, NULL, lod, NULL, &err)) {
                fprintf(stderr, "%s: %s\n", name, err.msg);
                exit(1);
            }
            int *map = read_levelmap(&sc.r);
            lod_surface ls = {&sc.rt, map, sc.r.split.map_w, sc.r.split.map_h, sc.r.split.ltau};
            lod_figures f = compare(lod, exact, &ls, &sc.rm, &rc, sx, sy, W, H);
            free(map);
            if (getenv("TB_LOD_DUMP") && mi == 0) dump(name, views[v].what, lod, exact, W, H);
            f.max_level = max_cast_level(&sc.r);
            int ok = f.cracks == 0 && f.exact_hits > 0 && f.max_level > 0;
            printf("%-28s %-8s %-6s levels 0..%d  exact hits %5ld  LOD misses them %4ld (%.3f%%): silhouette %4ld "
                   "reach %2d px, coarse void %3ld, cracks %ld | LOD hits beyond %3ld (%.3f%%)%s\n",
                   name, views[v].what, tb_method_name(p.method), f.max_level, f.exact_hits, f.lost,
                   100.0 * f.lost / f.pixels, f.lost - f.voids - f.cracks, f.reach, f.voids, f.cracks, f.gained,
                   100.0 * f.gained / f.pixels, ok ? "" : "  FAIL");
            g_failed += !ok;
        }
    }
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
        tb_dem_free(&dem);
    }
    tb_cl_close(&cl);
    CHECK_INT_EQ(g_failed, 0);
    return 0;
}
