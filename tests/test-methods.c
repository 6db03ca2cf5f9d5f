/* End to end: with --no-lod, methods A (boxes), B (plain) and C (maxmip)
 * give the same depth map, and all match the exact double-precision
 * reference, on synthetic DEMs and on real ones from the shared data folder;
 * method march converges to B as its step shrinks. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "test.h"
#include "testlib.h"

static float *render_with(tb_renderer *r, const tb_camera *cam, const tb_render_params *p)
{
    tb_error err = {0};
    tb_frame_stats st;
    float *depth = malloc((size_t)cam->w * cam->h * sizeof *depth);
    CHECK(depth != NULL);
    if (tb_renderer_frame(r, cam, p, &st, &err) || tb_renderer_read(r, NULL, depth, NULL, &err)) {
        fprintf(stderr, "%s\n", err.msg);
        exit(1);
    }
    return depth;
}

static float *render_depth_step(tb_renderer *r, const tb_camera *cam, tb_method m, double step)
{
    tb_render_params p = {.method = m, .tau = 16, .lod_factor = 4, .no_lod = 1, .march_step = step, .sun = {0, 0, 1}};
    return render_with(r, cam, &p);
}

/* A (exact, and with the default LOD) and B at both lane widths, the
 * device's and the other (raycast.h): the same image to the bit, since each
 * lane computes its own ray's walk; and exact A with its work-groups in
 * other orders. The other tests run the device's width
 * only. The other width walks with 64-bit sample indices (the largest
 * grids'), the device's with the 32-bit ones every grid here gets. exact_a,
 * b: the device's width, exact. */
static int check_lanes(tb_renderer *r, const tb_camera *cam, const float *exact_a, const float *b, const char *name)
{
    int native = tb_raycast_lanes(r->cl, 0), other = native == 16 ? 8 : 16;
    size_t n = (size_t)cam->w * cam->h;
    int ok = 1;
    for (int k = 0; k < 3; k++) {
        tb_render_params p = {.method = k == 2 ? TB_METHOD_PLAIN : TB_METHOD_BOXES, .tau = 16, .lod_factor = 4,
                              .no_lod = k != 1, .march_step = 1, .sun = {0, 0, 1}};
        float *want = NULL;
        if (k == 1) {
            p.lanes = native;
            want = render_with(r, cam, &p);
        }
        p.lanes = other;
        p.index64 = 1;
        float *got = render_with(r, cam, &p);
        const float *ref = k == 0 ? exact_a : k == 1 ? want : b;
        size_t bad = 0;
        for (size_t i = 0; i < n; i++) bad += memcmp(&got[i], &ref[i], sizeof(float)) != 0;
        const char *what = k == 0 ? "exact A" : k == 1 ? "A" : "B";
        printf("%s: %s with %d lanes and 64-bit indices against %d lanes: %zu of %zu pixels differ\n", name, what,
               other, native, bad, n);
        ok &= bad == 0;
        free(got);
        free(want);
    }
    /* Exact A's work-groups in the orders of other compute-unit counts
     * (raycast.h's spread: 1 is image order; 3 and 7 leave remainders on
     * this 200x112 frame's 13 groups, 40 more classes than groups). Each
     * after a frame from another eye, so that a group cast twice and one
     * never cast leave that frame's depths behind. */
    int spreads[] = {1, 3, 7, 40};
    tb_camera other_eye = *cam;
    other_eye.eye[2] += 0.5 * hypot(cam->at[0] - cam->eye[0], cam->at[1] - cam->eye[1]);
    for (size_t k = 0; k < sizeof spreads / sizeof spreads[0]; k++) {
        tb_render_params p = {.method = TB_METHOD_BOXES, .tau = 16, .lod_factor = 4, .no_lod = 1, .march_step = 1,
                              .sun = {0, 0, 1}, .spread = spreads[k]};
        tb_render_params q = p;
        q.spread = 0;
        free(render_with(r, &other_eye, &q));
        float *got = render_with(r, cam, &p);
        size_t bad = 0;
        for (size_t i = 0; i < n; i++) bad += memcmp(&got[i], &exact_a[i], sizeof(float)) != 0;
        printf("%s: exact A with its work-groups spread by %d against the device's %u: %zu of %zu pixels differ\n",
               name, spreads[k], r->cl->guided_threads, bad, n);
        ok &= bad == 0;
        free(got);
    }
    return ok;
}

static float *render_depth(tb_renderer *r, const tb_camera *cam, tb_method m)
{
    return render_depth_step(r, cam, m, 1.0);
}

/* A camera on the ground: 3% of the height range above the surface at
 * (0.3, 0.2) of the footprint, looking across it towards (0.7, 0.9) and 2
 * degrees down, so that hills rise above the eye (ground cameras in
 * bench/RESULTS.md). */
static tb_camera ground_camera(const tb_dem *dem, double sx, double sy, double sz)
{
    double X = (dem->width - 1) * sx, Y = (dem->height - 1) * sy;
    tb_camera c = {.fov = 45, .w = 200, .h = 112, .up = {0, 0, 1}};
    c.eye[0] = 0.3 * X;
    c.eye[1] = 0.2 * Y;
    c.eye[2] = tb_dem_surface(dem, sx, sy, sz, c.eye[0], c.eye[1]) + 0.03 * (dem->max - dem->min) * sz;
    c.at[0] = 0.7 * X;
    c.at[1] = 0.9 * Y;
    c.at[2] = c.eye[2] - tan(2 * M_PI / 180) * hypot(c.at[0] - c.eye[0], c.at[1] - c.eye[1]);
    return c;
}

static int check_dem(tb_cl *cl, const tb_dem *dem, double sx, double sy, double sz, const char *name)
{
    tl_scene sc;
    tl_scene_open(&sc, cl, dem, sx, sy, sz, name);
    CHECK(sc.has_cells);
    tb_renderer *r = &sc.r;
    const ref_terrain *rt = &sc.rt;
    const ref_mipmap *rm = &sc.rm;
    int ok = 1;
    double views[][3] = {{0, 25, 0.9}, {30, 6, 0.45}, {200, 55, 0.5}};
    for (size_t v = 0; v < 4; v++) {
        tb_camera cam = v < 3 ? tl_camera_orbit(dem, sx, sy, sz, views[v][0], views[v][1], views[v][2], 200, 112)
                              : ground_camera(dem, sx, sy, sz);
        float *a = render_depth(r, &cam, TB_METHOD_BOXES), *b = render_depth(r, &cam, TB_METHOD_PLAIN);
        float *c = render_depth(r, &cam, TB_METHOD_MAXMIP);
        {
            char what[160];
            snprintf(what, sizeof what, "%s view %zu", name, v);
            tb_render_params pa = {.method = TB_METHOD_BOXES, .tau = 16, .lod_factor = 4, .no_lod = 1, .march_step = 1,
                                   .sun = {0, 0, 1}};
            tl_scene_check_paged(&sc, &cam, &pa, a, what); /* A's depth again, through a tile pool */
            tl_scene_check_cellwalk(&sc, &cam, &pa, a, what); /* and by the cell walk */
            ok &= check_lanes(r, &cam, a, b, what);         /* and at the other lane width */
        }
        long n = (long)cam.w * cam.h;
        {
            /* Exact A ran under the column bound where the DEM has no voids
             * (raycast.h): without it, the same hits and misses and depth
             * within float rounding, in as many steps or more. */
            tb_render_params pc = {.method = TB_METHOD_BOXES, .tau = 16, .lod_factor = 4, .no_lod = 1,
                                   .march_step = 1, .sun = {0, 0, 1}};
            tb_error err = {0};
            tb_frame_stats st;
            float *dc = malloc((size_t)n * sizeof *dc), *dn = malloc((size_t)n * sizeof *dn);
            uint32_t *sc_ = malloc((size_t)n * sizeof *sc_), *sn = malloc((size_t)n * sizeof *sn);
            CHECK(dc && dn && sc_ && sn);
            CHECK(!tb_renderer_frame(r, &cam, &pc, &st, &err) && !tb_renderer_read(r, NULL, dc, sc_, &err));
            CHECK_INT_EQ(st.column, dem->nodata_count == 0);
            pc.no_column = 1;
            CHECK(!tb_renderer_frame(r, &cam, &pc, &st, &err) && !tb_renderer_read(r, NULL, dn, sn, &err));
            CHECK_INT_EQ(st.column, 0);
            double steps_c = 0, steps_n = 0;
            for (long i = 0; i < n; i++) steps_c += sc_[i], steps_n += sn[i];
            char what[160];
            snprintf(what, sizeof what, "%s view %zu: exact A, column bound %s, vs without (steps %.2f vs %.2f)", name,
                     v, dem->nodata_count ? "off" : "on", steps_c / n, steps_n / n);
            double *dnd = malloc((size_t)n * sizeof *dnd);
            CHECK(dnd != NULL);
            for (long i = 0; i < n; i++) dnd[i] = dn[i];
            tl_depth_cmp cc = tl_compare_depth(dc, dnd, n, 1e-5);
            free(dnd);
            ok &= tl_depth_ok(what, &cc, 1e-5);
            CHECK(dem->nodata_count ? steps_c == steps_n : steps_c < steps_n);
            /* From the ground camera (an eye over the footprint: the rays
             * start at it, k = 0) the bound holds for the rays just above
             * the ground's silhouette as well, not only for those whose start
             * is far from the eye: it takes a fifth of the steps away at least. */
            if (v == 3 && !dem->nodata_count) CHECK(steps_c < 0.8 * steps_n);
            free(dc);
            free(dn);
            free(sc_);
            free(sn);
        }
        double *bd = malloc((size_t)n * sizeof *bd), *ex = malloc((size_t)n * sizeof *ex);
        CHECK(bd && ex);
        ref_camera rc = tl_to_ref_camera(&cam);
        double lo[3] = {0, 0, rm->zmin}, hi[3] = {dem->width - 1, dem->height - 1, rm->zmax};
        for (int py = 0; py < cam.h; py++)
            for (int px = 0; px < cam.w; px++) {
                long i = (long)py * cam.w + px;
                double o[3], d[3], tn, tf;
                ref_pixel_ray(&rc, sx, sy, px, py, o, d);
                ex[i] = ref_ray_box(o, d, lo, hi, &tn, &tf) ? ref_cast(rt, rm, o, d, 0, tn, NULL) : INFINITY;
                bd[i] = b[i];
            }
        char what[160];
        snprintf(what, sizeof what, "%s view %zu: boxes vs plain", name, v);
        tl_depth_cmp c_ = tl_compare_depth(a, bd, n, 1e-4);
        ok &= tl_depth_ok(what, &c_, 1e-4);
        snprintf(what, sizeof what, "%s view %zu: maxmip vs plain", name, v);
        c_ = tl_compare_depth(c, bd, n, 1e-4);
        ok &= tl_depth_ok(what, &c_, 1e-4);
        snprintf(what, sizeof what, "%s view %zu: boxes vs exact", name, v);
        c_ = tl_compare_depth(a, ex, n, 1e-4);
        ok &= tl_depth_ok(what, &c_, 1e-4);
        snprintf(what, sizeof what, "%s view %zu: plain vs exact", name, v);
        c_ = tl_compare_depth(b, ex, n, 1e-4);
        ok &= tl_depth_ok(what, &c_, 1e-4);
        {
            /* A LOD frame cast at level 0 from its own boxes (lod_exact_below,
             * renderer.h; a share of 1 switches every frame with a fine box):
             * the exact surface, also through a tile pool, which must then
             * hold level 0's tiles for the coarse leaves too. */
            tb_render_params pl = {.method = TB_METHOD_BOXES, .tau = 16, .lod_factor = 4, .lod_exact_below = 1,
                                   .march_step = 1, .sun = {0, 0, 1}};
            tb_error err = {0};
            tb_frame_stats st;
            float *l0 = malloc((size_t)n * sizeof *l0);
            CHECK(l0 != NULL);
            if (tb_renderer_frame(r, &cam, &pl, &st, &err) || tb_renderer_read(r, NULL, l0, NULL, &err)) {
                fprintf(stderr, "%s: %s\n", name, err.msg);
                exit(1);
            }
            CHECK(st.coarse_share >= 0 && st.coarse_share <= 1);
            CHECK_INT_EQ(st.level0_cast, st.coarse_share < 1);
            snprintf(what, sizeof what, "%s view %zu: LOD boxes cast at level 0 (coarse share %.3f) vs exact", name, v,
                     st.coarse_share);
            if (st.level0_cast) {
                c_ = tl_compare_depth(l0, ex, n, 1e-4);
                ok &= tl_depth_ok(what, &c_, 1e-4);
                tl_scene_check_paged(&sc, &cam, &pl, l0, what);
                tl_scene_check_cellwalk(&sc, &cam, &pl, l0, what);
            }
            free(l0);
        }
        free(a);
        free(c);
        free(b);
        free(bd);
        free(ex);
    }
    tl_scene_close(&sc);
    return ok;
}

/* DEMs with no surface (1x1, all void) render all sky on every method; a
 * flat 2x2 DEM seen from above is hit everywhere it covers, at the right t. */
static void check_degenerate(tb_cl *cl)
{
    tb_error err = {0};
    struct { int w, h, voids; double amp; int expect_hits; const char *what; } cases[] = {
        {1, 1, 0, 10, 0, "1x1"}, {7, 5, 1, 10, 0, "all void"}, {2, 2, 0, 0, 1, "flat 2x2"}};
    for (size_t k = 0; k < 3; k++) {
        tb_dem dem;
        tl_dem_hills(&dem, cases[k].w, cases[k].h, cases[k].amp, cases[k].voids, 1);
        if (cases[k].amp == 0)
            for (int i = 0; i < dem.width * dem.height; i++) dem.h[i] = 5;
        tb_dem_update_stats(&dem);
        tb_renderer r;
        CHECK(tb_renderer_init(&r, cl, &dem, 1, 1, 1, &err) == TB_OK);
        /* Straight down from 10 above the flat top (z = 5): depth 5 at the centre. */
        tb_camera cam = {.eye = {0.5, 0.5, 15}, .at = {0.5, 0.5, 0}, .up = {0, 1, 0}, .fov = 20, .w = 9, .h = 9};
        for (int m = 0; m < 2; m++) {
            tb_render_params p = {.method = m ? TB_METHOD_PLAIN : TB_METHOD_BOXES, .tau = 16, .lod_factor = 4,
                                  .sun = {0, 0, 1}};
            tb_frame_stats st;
            float depth[81];
            uint8_t rgba[81 * 4];
            CHECK(tb_renderer_frame(&r, &cam, &p, &st, &err) == TB_OK);
            CHECK(tb_renderer_read(&r, rgba, depth, NULL, &err) == TB_OK);
            long hits = 0;
            for (int i = 0; i < 81; i++) hits += isfinite(depth[i]) != 0;
            printf("%-10s %-6s hits %ld of 81\n", cases[k].what, tb_method_name(p.method), hits);
            if (cases[k].expect_hits) {
                CHECK_NEAR(depth[40], 10.0, 1e-4);
                CHECK_GE(hits, 1);
            } else {
                CHECK_INT_EQ(hits, 0);
            }
        }
        tb_renderer_release(&r);
        tb_dem_free(&dem);
    }
}

/* March against plain as the step shrinks: the pixels with the wrong hit/miss
 * or a depth off by more than 1e-4 must become fewer, and at 1/8 texel be
 * rare. (The worst pixels stay bad: a ray that steps over a thin crest hits
 * what lies behind it. That error is what march is for.) */
static void check_march(tb_cl *cl)
{
    tb_error err = {0};
    tb_dem dem;
    tl_dem_hills(&dem, 257, 193, 40, 0, 33);
    tb_renderer r;
    CHECK(tb_renderer_init(&r, cl, &dem, 1, 1, 1, &err) == TB_OK);
    tb_camera cam = tl_camera_orbit(&dem, 1, 1, 1, 20, 8, 0.6, 200, 112);
    long n = (long)cam.w * cam.h;
    float *b = render_depth(&r, &cam, TB_METHOD_PLAIN);
    double *bd = malloc((size_t)n * sizeof *bd);
    CHECK(bd != NULL);
    for (long i = 0; i < n; i++) bd[i] = b[i];
    double steps[] = {8, 4, 2, 1, 0.5, 0.125};
    long prev_wrong = n + 1, prev_bad = n + 1;
    for (size_t k = 0; k < sizeof steps / sizeof steps[0]; k++) {
        float *m = render_depth_step(&r, &cam, TB_METHOD_MARCH, steps[k]);
        tl_depth_cmp c = tl_compare_depth(m, bd, n, 1e-4);
        printf("march step %-6g vs plain: hit/miss differ %ld, depth off by > 1e-4 %ld, p99.9 rel %.2e\n", steps[k],
               c.hitmiss_diff, c.rel_bad, c.rel_p999);
        /* Convergence, with a little slack for the pixels one step flips. */
        CHECK_LE(c.hitmiss_diff, prev_wrong + n / 2000);
        CHECK_LE(c.rel_bad, prev_bad + n / 2000);
        prev_wrong = c.hitmiss_diff;
        prev_bad = c.rel_bad;
        free(m);
    }
    CHECK_LE(prev_wrong, n / 1000);
    CHECK_LE(prev_bad, n / 200);
    free(b);
    free(bd);
    tb_renderer_release(&r);
    tb_dem_free(&dem);
}

int main(void)
{
    tb_cl cl;
    tl_open_device(&cl);
    check_degenerate(&cl);
    check_march(&cl);
    int ok = 1;
    tb_dem dem;
    tl_dem_hills(&dem, 333, 257, 30, 0, 21);
    ok &= check_dem(&cl, &dem, 1, 1, 1, "hills 333x257");
    tb_dem_free(&dem);
    tb_error err;
    CHECK(tb_dem_procedural(513, 513, 1, &dem, &err) == TB_OK);
    ok &= check_dem(&cl, &dem, dem.sx, dem.sy, dem.sz, "procedural 513^2");
    tb_dem_free(&dem);
    struct { const char *rel; double sx, sy, sz; } real[] = {
        {"puget_sound/ps_height_1k.png", 160, 160, 0.1},
        {"pyhgtmap/N43E007.hgt", 0, 0, 1},          /* SRTM tile with voids; scale from the file */
        {"osgearth/mt_everest_90m.tif", 0, 0, 1}};  /* GeoTIFF with voids */
    for (size_t i = 0; i < sizeof real / sizeof real[0]; i++) {
        if (!tl_dem_shared(&dem, real[i].rel)) continue;
        double sx = real[i].sx ? real[i].sx : dem.sx, sy = real[i].sy ? real[i].sy : dem.sy;
        ok &= check_dem(&cl, &dem, sx, sy, real[i].sz, real[i].rel);
        tb_dem_free(&dem);
    }
    tb_cl_close(&cl);
    CHECK(ok);
    return 0;
}
