/* Stiff and extreme cases (issue 4): every method that casts the exact
 * surface (boxes, plain, maxmip, all with no_lod = 1) against the
 * double-precision reference (ref_cast from the terrain box's entry), on rays
 * along the axes and through cell corners, grazing rays, cliffs, flat, offset
 * and scaled terrain, voids, odd sizes and extreme cameras.
 *
 * Every case is a function named as the case; it renders one camera with the
 * three methods and prints one line with its name and figures. Per method:
 * identical hit/miss on >= 99.9% of pixels, relative depth error <= 1e-4 on
 * >= 99.9% of the pixels both hit; no NaN depth; every colour channel in the
 * range the shader can produce (NaN would saturate to 0, inf to 255) and
 * alpha 255; every ray strictly within its walk's loop bound (one that reaches
 * it was cut off). A case where float32 cannot meet that states a looser
 * bound in its own code, with the reason and the measured figures. The
 * renderer bugs this suite found (rays along a box face, the maxmip walk at
 * node corners, a too loose end-of-ray tolerance, far cameras and high
 * offsets losing float32's digits) are fixed (docs/PRECISION.md); their cases
 * say so where they stand. At the end, a table of every case and method.
 * TB_STIFF_DEBUG=1 prints the pixels whose rays reach the loop bound. */
#define _DEFAULT_SOURCE
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "test.h"
#include "testlib.h"

static tb_cl g_cl;
static int g_failed; /* cases with a method failing */

/* ------------------------------------------------------------ result table */

typedef struct row {
    char name[72];
    const char *method;
    long pixels;
    double hm_pct, p999, rmax;
    unsigned steps, bound;
    char status[40];
} row;

static row g_rows[1024];
static int g_nrows;

/* ------------------------------------------------------------------ scenes */

/* One DEM on the device and in the reference's view (ts), with the DEM. */
typedef struct scene {
    const char *what;
    tb_dem dem;
    double sx, sy, sz;
    tl_scene ts;
} scene;

/* Takes dem over (it is freed by scene_close). */
static void scene_open(scene *s, const char *what, tb_dem *dem, double sx, double sy, double sz)
{
    memset(s, 0, sizeof *s);
    s->what = what;
    s->dem = *dem;
    memset(dem, 0, sizeof *dem);
    s->sx = sx;
    s->sy = sy;
    s->sz = sz;
    tb_dem_update_stats(&s->dem);
    tl_scene_open(&s->ts, &g_cl, &s->dem, sx, sy, sz, what);
}

static void scene_close(scene *s)
{
    tl_scene_close(&s->ts);
    tb_dem_free(&s->dem);
}

/* Height of the exact surface at grid point (u, v) in world units (double,
 * from the reference grid), NaN over a void cell. */
static double surf_h(const scene *s, double u, double v)
{
    int W = s->dem.width, H = s->dem.height;
    int a = (int)floor(u), c = (int)floor(v);
    if (a > W - 2) a = W - 2;
    if (c > H - 2) c = H - 2;
    if (a < 0) a = 0;
    if (c < 0) c = 0;
    double fs = u - a, fq = v - c;
    const float *z = s->ts.grid;
    double h00 = z[(size_t)c * W + a], h10 = z[(size_t)c * W + a + 1];
    double h01 = z[(size_t)(c + 1) * W + a], h11 = z[(size_t)(c + 1) * W + a + 1];
    return (1 - fq) * ((1 - fs) * h00 + fs * h10) + fq * ((1 - fs) * h01 + fs * h11);
}

/* --------------------------------------------------------------- DEMs */

typedef double (*height_fn)(int u, int v, int W, int H);

/* A DEM from a function of the grid point (u, v) (row v = 0 south, as the
 * device holds it), raw values, sx = sy = sz = 1. */
static void dem_fn(tb_dem *dem, int W, int H, height_fn f)
{
    tb_error err = {0};
    memset(dem, 0, sizeof *dem);
    CHECK(tb_dem_alloc(dem, W, H, "stiff", &err) == TB_OK);
    for (int v = 0; v < H; v++)
        for (int u = 0; u < W; u++) dem->h[(size_t)(H - 1 - v) * W + u] = (float)f(u, v, W, H);
    dem->sx = dem->sy = dem->sz = 1;
    tb_dem_update_stats(dem);
}

/* Sets grid point (u, v) of a DEM (row 0 north in dem->h). */
static void dem_set(tb_dem *dem, int u, int v, float val)
{
    dem->h[(size_t)(dem->height - 1 - v) * dem->width + u] = val;
}

static tb_camera cam_at(double ex, double ey, double ez, double ax, double ay, double az, double fov, int w, int h)
{
    tb_camera c = {.eye = {ex, ey, ez}, .at = {ax, ay, az}, .up = {0, 0, 1}, .fov = fov, .w = w, .h = h};
    return c;
}

/* ------------------------------------------------------------ the check */

typedef struct limits {
    double rel_tol;  /* relative depth error allowed ... */
    double bad_frac; /* ... on all but this fraction of the pixels both hit */
    double hm_frac;  /* fraction of pixels whose hit/miss may differ */
} limits;

static const limits STRICT = {1e-4, 0.001, 0.001};

enum { EXPECT_ANY = -1, EXPECT_ALL_MISS = 0, EXPECT_SOME_HIT = 1 };

static const tb_method METHODS[3] = {TB_METHOD_BOXES, TB_METHOD_PLAIN, TB_METHOD_MAXMIP};

/* The walks' loop bounds (kernels/raycast.cl): the DDA of A and B
 * 2 (CW0 + CH0) + 4 steps; the max-mipmap descent of C (CW0 + CH0 + 4) (L + 2)
 * nodes, L its top level. */
static unsigned step_bound(const scene *s, tb_method m)
{
    long cw0 = s->dem.width - 1, ch0 = s->dem.height - 1;
    if (m == TB_METHOD_MAXMIP) return (unsigned)((cw0 + ch0 + 4) * (s->ts.r.mip.nlevels - 1 + 2));
    return (unsigned)(2 * (cw0 + ch0) + 4);
}

/* Renders cam with the three exact methods and checks each against the
 * reference. lim: the bounds (STRICT unless the case says why not); expect:
 * EXPECT_ALL_MISS also requires the reference and every method to miss
 * everywhere, EXPECT_SOME_HIT that the reference hits somewhere (so the case
 * tests something). Returns 1 when every method passed. */
static int run_case(scene *s, const char *name, const tb_camera *cam, limits lim, int expect)
{
    tb_error err = {0};
    long n = (long)cam->w * cam->h;
    double *ref = malloc((size_t)n * sizeof *ref);
    float *depth = malloc((size_t)n * sizeof *depth), *clean = malloc((size_t)n * sizeof *clean);
    uint8_t *rgba = malloc((size_t)n * 4);
    uint32_t *steps = malloc((size_t)n * sizeof *steps);
    CHECK(ref && depth && clean && rgba && steps);

    ref_camera rc = tl_to_ref_camera(cam);
    long ref_hits = 0;
    for (int py = 0; py < cam->h; py++)
        for (int px = 0; px < cam->w; px++) {
            long i = (long)py * cam->w + px;
            ref[i] = INFINITY;
            if (!s->ts.has_cells) continue;
            /* From t = 0: ref_cast starts at its own terrain-box entry, whose
             * z slab it widens against rounding. (Passing the unwidened slab
             * entry, as test-methods.c does, loses hits where the box has no
             * height: a flat DEM seen from above, where the entry's t lands a
             * rounding beyond the plane.) */
            double o[3], d[3];
            ref_pixel_ray(&rc, s->sx, s->sy, px, py, o, d);
            ref[i] = ref_cast(&s->ts.rt, &s->ts.rm, o, d, 0, 0.0, NULL);
            ref_hits += isfinite(ref[i]) != 0;
        }
    if ((expect == EXPECT_ALL_MISS && ref_hits) || (expect == EXPECT_SOME_HIT && !ref_hits)) {
        fprintf(stderr, "%s: the reference hits %ld pixels; the case expects %s\n", name, ref_hits,
                expect == EXPECT_ALL_MISS ? "none" : "some");
        exit(1);
    }

    char line[1024];
    int len = snprintf(line, sizeof line, "%s: dem %dx%d, image %dx%d, ref hits %ld", name, s->dem.width,
                       s->dem.height, cam->w, cam->h, ref_hits);
    int all_ok = 1;
    for (int mi = 0; mi < 3; mi++) {
        tb_render_params p = {.method = METHODS[mi], .tau = 16, .lod_factor = 4, .no_lod = 1, .march_step = 1,
                              .sun = {0.3, 0.4, 0.8660254}};
        tb_frame_stats st;
        int frame_ok = tb_renderer_frame(&s->ts.r, cam, &p, &st, &err) == TB_OK &&
                       tb_renderer_read(&s->ts.r, rgba, depth, steps, &err) == TB_OK;
        if (frame_ok) tl_scene_check_paged(&s->ts, cam, &p, depth, name); /* A again, through a tile pool */
        if (frame_ok) tl_scene_check_cellwalk(&s->ts, cam, &p, depth, name); /* and by the cell walk */
        long nan_depth = 0, bad_colour = 0, at_bound = 0;
        unsigned max_steps = 0, bound = step_bound(s, p.method);
        tl_depth_cmp c = {0};
        if (frame_ok) {
            for (long i = 0; i < n; i++) {
                const uint8_t *px = rgba + 4 * i;
                if (px[3] != 255) bad_colour++;
                for (int k = 0; k < 3; k++)
                    if (px[k] < 8 || px[k] > 250) bad_colour++;
                if (steps[i] > max_steps) max_steps = steps[i];
                if (steps[i] >= bound) {
                    at_bound++;
                    if (getenv("TB_STIFF_DEBUG"))
                        printf("  debug %s [%s] pixel (%ld, %ld) at the step bound: depth %g, ref %g\n", name,
                               tb_method_name(p.method), i % cam->w, i / cam->w, depth[i], ref[i]);
                }
                clean[i] = depth[i];
                if (isnan(depth[i])) {
                    nan_depth++;
                    clean[i] = isfinite(ref[i]) ? INFINITY : 0.0f; /* counts as a hit/miss difference */
                }
            }
            c = tl_compare_depth(clean, ref, n, lim.rel_tol);
        } else {
            printf("%s [%s]: frame failed: %s\n", name, tb_method_name(p.method), err.msg);
        }
        double hm = n ? (double)c.hitmiss_diff / n : 0, bad = c.both_hit ? (double)c.rel_bad / c.both_hit : 0;
        int ok = frame_ok && hm <= lim.hm_frac && bad <= lim.bad_frac && nan_depth == 0 && bad_colour == 0 &&
                 at_bound == 0 && (expect != EXPECT_ALL_MISS || c.hits_a == 0);
        all_ok &= ok;
        if (len < (int)sizeof line)
            len += snprintf(line + len, sizeof line - len,
                            " | %s: hits %ld, hit/miss differ %ld (%.3f%%), rel>%.0e %ld, p99.9 %.2e, max %.2e, "
                            "steps %u/%u%s%s",
                            tb_method_name(p.method), c.hits_a, c.hitmiss_diff, 100 * hm, lim.rel_tol, c.rel_bad,
                            c.rel_p999, c.rel_max, max_steps, bound, nan_depth ? ", NaN depth" : "",
                            bad_colour ? ", bad colour" : "");
        if (nan_depth || bad_colour || at_bound)
            len += snprintf(line + len, sizeof line - len > 0 ? sizeof line - len : 0,
                            " (NaN %ld, colour %ld, at bound %ld)", nan_depth, bad_colour, at_bound);
        CHECK(g_nrows < (int)(sizeof g_rows / sizeof g_rows[0]));
        row *rw = &g_rows[g_nrows++];
        snprintf(rw->name, sizeof rw->name, "%s", name);
        rw->method = tb_method_name(p.method);
        rw->pixels = n;
        rw->hm_pct = 100 * hm;
        rw->p999 = c.rel_p999;
        rw->rmax = c.rel_max;
        rw->steps = max_steps;
        rw->bound = bound;
        int looser = lim.rel_tol != STRICT.rel_tol || lim.bad_frac != STRICT.bad_frac || lim.hm_frac != STRICT.hm_frac;
        snprintf(rw->status, sizeof rw->status, "%s%s", ok ? "ok" : "FAIL", looser ? " (looser)" : "");
    }
    if (!all_ok) g_failed++;
    printf("%s%s\n", all_ok ? "" : "FAIL: ", line);
    fflush(stdout);
    free(ref);
    free(depth);
    free(clean);
    free(rgba);
    free(steps);
    return all_ok;
}

/* ---------------------------------------------------------- the cases */

/* Every case is a function named as the case; it renders one camera and
 * prints one line (run_case). A group opens the scene its cases share. */
#define RUN(s, cam, lim, expect) run_case((s), __func__, &(cam), (lim), (expect))

static tb_camera vertical_cam(double x, double y, double z_from, double z_to, double fov, int w, int h)
{
    tb_camera c = cam_at(x, y, z_from, x, y, z_to, fov, w, h);
    c.up[0] = 0, c.up[1] = 1, c.up[2] = 0;
    return c;
}

/* Expects tb_renderer_frame to refuse the camera with TB_ECAMERA. */
static void expect_ecamera(scene *s, const char *name, const tb_camera *c)
{
    tb_error err = {0};
    tb_frame_stats st;
    for (int mi = 0; mi < 3; mi++) {
        tb_render_params p = {.method = METHODS[mi], .tau = 16, .lod_factor = 4, .no_lod = 1, .sun = {0, 0, 1}};
        CHECK_INT_EQ(tb_renderer_frame(&s->ts.r, c, &p, &st, &err), TB_ECAMERA);
    }
    printf("%s: TB_ECAMERA on every method (%s)\n", name, err.msg);
}

/* ---- rays with a zero direction component
 * The centre column of an odd-width image (or a 1-column image) of a camera
 * whose eye and look-at share x (or y) has d.x (d.y) exactly 0: on a grid
 * line (the ray runs along cell edges) or mid-cell; horizontal (d.z = 0 too);
 * in the terrain box's side faces. */

static double axis_top(const scene *s) { return s->dem.max + 20; }

static void axis_x_on_grid_line_1col(scene *s)
{
    tb_camera c = cam_at(-10, 20, axis_top(s), 40, 20, 10, 50, 1, 90);
    RUN(s, c, STRICT, EXPECT_SOME_HIT);
}

static void axis_x_on_grid_line_odd(scene *s)
{
    tb_camera c = cam_at(-10, 20, axis_top(s), 40, 20, 10, 50, 63, 35);
    RUN(s, c, STRICT, EXPECT_SOME_HIT);
}

static void axis_x_mid_cell_1col(scene *s)
{
    tb_camera c = cam_at(-10, 20.5, axis_top(s), 40, 20.5, 10, 50, 1, 90);
    RUN(s, c, STRICT, EXPECT_SOME_HIT);
}

static void axis_y_on_grid_line_1col(scene *s)
{
    tb_camera c = cam_at(30, -10, axis_top(s), 30, 30, 10, 50, 1, 90);
    RUN(s, c, STRICT, EXPECT_SOME_HIT);
}

static void axis_y_on_grid_line_odd(scene *s)
{
    tb_camera c = cam_at(30, -10, axis_top(s), 30, 30, 10, 50, 63, 35);
    RUN(s, c, STRICT, EXPECT_SOME_HIT);
}

static void axis_y_mid_cell_1col(scene *s)
{
    tb_camera c = cam_at(30.5, -10, axis_top(s), 30.5, 30, 10, 50, 1, 90);
    RUN(s, c, STRICT, EXPECT_SOME_HIT);
}

static void axis_x_reverse_1col(scene *s)
{
    tb_camera c = cam_at(80, 24, axis_top(s), 30, 24, 10, 50, 1, 90);
    RUN(s, c, STRICT, EXPECT_SOME_HIT);
}

static void axis_y_reverse_1col(scene *s)
{
    tb_camera c = cam_at(32, 70, axis_top(s), 32, 20, 10, 50, 1, 90);
    RUN(s, c, STRICT, EXPECT_SOME_HIT);
}

/* The centre pixel's d = (1, 0, 0) exactly: zero y and z components. */
static void axis_x_horizontal_odd(scene *s)
{
    tb_camera c = cam_at(-10, 20, 25, 40, 20, 25, 30, 31, 31);
    RUN(s, c, STRICT, EXPECT_SOME_HIT);
}

static void axis_y_horizontal_odd(scene *s)
{
    tb_camera c = cam_at(32, -10, 25, 32, 40, 25, 30, 31, 31);
    RUN(s, c, STRICT, EXPECT_SOME_HIT);
}

/* The rays lie in the terrain box's face u = 0 (v = 0): these work. */
static void along_west_edge_1col(scene *s)
{
    tb_camera c = cam_at(0, -10, axis_top(s), 0, 30, 10, 50, 1, 90);
    RUN(s, c, STRICT, EXPECT_SOME_HIT);
}

static void along_south_edge_1col(scene *s)
{
    tb_camera c = cam_at(-10, 0, axis_top(s), 40, 0, 10, 50, 1, 90);
    RUN(s, c, STRICT, EXPECT_SOME_HIT);
}

/* In the face u = W-1 (v = H-1), with d.x = +0 (d.y = +0): every ray missed
 * until tb_ray_box learnt that a zero component inside the slab constrains
 * nothing (the face bug). */
static void along_east_edge_1col(scene *s)
{
    tb_camera c = cam_at(64, -10, axis_top(s), 64, 30, 10, 50, 1, 90);
    RUN(s, c, STRICT, EXPECT_SOME_HIT);
}

static void along_north_edge_1col(scene *s)
{
    tb_camera c = cam_at(-10, 48, axis_top(s), 40, 48, 10, 50, 1, 90);
    RUN(s, c, STRICT, EXPECT_SOME_HIT);
}

static void group_axis_parallel(void)
{
    scene s;
    tb_dem dem;
    tl_dem_hills(&dem, 65, 49, 20, 0, 41);
    scene_open(&s, "hills 65x49", &dem, 1, 1, 1);
    axis_x_on_grid_line_1col(&s);
    axis_x_on_grid_line_odd(&s);
    axis_x_mid_cell_1col(&s);
    axis_y_on_grid_line_1col(&s);
    axis_y_on_grid_line_odd(&s);
    axis_y_mid_cell_1col(&s);
    axis_x_reverse_1col(&s);
    axis_y_reverse_1col(&s);
    axis_x_horizontal_odd(&s);
    axis_y_horizontal_odd(&s);
    along_west_edge_1col(&s);
    along_south_edge_1col(&s);
    along_east_edge_1col(&s);
    along_north_edge_1col(&s);
    scene_close(&s);
}

/* ---- straight down (up = 0,1,0) and straight up
 * The centre pixel of an odd image has d = (0, 0, -+1); its row and column
 * have zero components. Eye over a cell corner, a cell edge, a cell centre;
 * a 1-pixel image casts the vertical ray alone. The rays with |x| = |y| run
 * diagonally through grid corners (63x35 with 60 degrees: pixel (18, 30)). */

static void straight_down_corner(scene *s)
{
    tb_camera c = vertical_cam(32, 24, s->dem.max + 30, 0, 60, 63, 35);
    RUN(s, c, STRICT, EXPECT_SOME_HIT);
}

static void straight_down_corner_1px(scene *s)
{
    tb_camera c = vertical_cam(32, 24, s->dem.max + 30, 0, 60, 1, 1);
    RUN(s, c, STRICT, EXPECT_SOME_HIT);
}

static void straight_down_edge(scene *s)
{
    tb_camera c = vertical_cam(32, 24.5, s->dem.max + 30, 0, 60, 63, 35);
    RUN(s, c, STRICT, EXPECT_SOME_HIT);
}

static void straight_down_edge_1px(scene *s)
{
    tb_camera c = vertical_cam(32, 24.5, s->dem.max + 30, 0, 60, 1, 1);
    RUN(s, c, STRICT, EXPECT_SOME_HIT);
}

static void straight_down_centre(scene *s)
{
    tb_camera c = vertical_cam(32.5, 24.5, s->dem.max + 30, 0, 60, 63, 35);
    RUN(s, c, STRICT, EXPECT_SOME_HIT);
}

static void straight_down_centre_1px(scene *s)
{
    tb_camera c = vertical_cam(32.5, 24.5, s->dem.max + 30, 0, 60, 1, 1);
    RUN(s, c, STRICT, EXPECT_SOME_HIT);
}

/* From below the terrain (under zmin), looking up: hits from below. */
static void straight_up_below_corner(scene *s)
{
    tb_camera c = vertical_cam(32, 24, s->dem.min - 30, s->dem.max + 30, 60, 63, 35);
    RUN(s, c, STRICT, EXPECT_SOME_HIT);
}

static void straight_up_below_edge(scene *s)
{
    tb_camera c = vertical_cam(32, 24.5, s->dem.min - 30, s->dem.max + 30, 60, 63, 35);
    RUN(s, c, STRICT, EXPECT_SOME_HIT);
}

static void straight_up_below_centre(scene *s)
{
    tb_camera c = vertical_cam(32.5, 24.5, s->dem.min - 30, s->dem.max + 30, 60, 63, 35);
    RUN(s, c, STRICT, EXPECT_SOME_HIT);
}

/* Under the surface but inside the terrain box (above zmin). */
static void straight_up_under_surface_in_box(scene *s)
{
    double h = surf_h(s, 20.5, 30.25);
    CHECK(h - 2 > s->dem.min);
    tb_camera c = vertical_cam(20.5, 30.25, h - 2, s->dem.max + 30, 60, 63, 35);
    RUN(s, c, STRICT, EXPECT_SOME_HIT);
}

/* Straight down with the default up (0,0,1): parallel, an error. */
static void straight_down_default_up_ecamera(scene *s)
{
    tb_camera c = cam_at(32, 24, s->dem.max + 30, 32, 24, 0, 60, 63, 35);
    expect_ecamera(s, __func__, &c);
}

static void group_vertical(void)
{
    scene s;
    tb_dem dem;
    tl_dem_hills(&dem, 65, 49, 20, 0, 42);
    scene_open(&s, "hills 65x49", &dem, 1, 1, 1);
    straight_down_corner(&s);
    straight_down_corner_1px(&s);
    straight_down_edge(&s);
    straight_down_edge_1px(&s);
    straight_down_centre(&s);
    straight_down_centre_1px(&s);
    straight_up_below_corner(&s);
    straight_up_below_edge(&s);
    straight_up_below_centre(&s);
    straight_up_under_surface_in_box(&s);
    straight_down_default_up_ecamera(&s);
    scene_close(&s);
}

/* ---- eyes exactly on cell corners (integer coordinates), cell edges, box
 * faces (a tau = 16 boundary; the terrain box's top face z = zmax and bottom
 * face z = zmin, as float as the device has them; its corner); rays through
 * every grid corner on their way. */

static void eye_on_cell_corner(scene *s)
{
    tb_camera c = cam_at(10, 12, s->dem.max + 15, 60, 50, 0, 60, 97, 55);
    RUN(s, c, STRICT, EXPECT_SOME_HIT);
}

/* Its centre column runs diagonally through grid corners (d.x = d.y). */
static void eye_on_cell_corner_back(scene *s)
{
    tb_camera c = cam_at(80, 70, s->dem.max + 15, 20, 10, 0, 60, 97, 55);
    RUN(s, c, STRICT, EXPECT_SOME_HIT);
}

static void eye_on_cell_edge_u(scene *s)
{
    tb_camera c = cam_at(10, 12.5, s->dem.max + 15, 60, 50, 0, 60, 97, 55);
    RUN(s, c, STRICT, EXPECT_SOME_HIT);
}

static void eye_on_cell_edge_v(scene *s)
{
    tb_camera c = cam_at(10.5, 12, s->dem.max + 15, 60, 50, 0, 60, 97, 55);
    RUN(s, c, STRICT, EXPECT_SOME_HIT);
}

/* u = 32, v = 48: a corner of the tau boxes, on the terrain box's top face. */
static void eye_on_box_corner_top_face(scene *s)
{
    tb_camera c = cam_at(32, 48, s->ts.rm.zmax, 70, 20, s->ts.rm.zmin, 70, 97, 55);
    RUN(s, c, STRICT, EXPECT_SOME_HIT);
}

static void eye_on_box_face_u16(scene *s)
{
    tb_camera c = cam_at(16, 40.3, s->dem.max + 15, 70, 20, s->ts.rm.zmin, 70, 97, 55);
    RUN(s, c, STRICT, EXPECT_SOME_HIT);
}

static void eye_on_terrain_box_corner(scene *s)
{
    tb_camera c = cam_at(0, 0, s->ts.rm.zmax, 96, 80, s->ts.rm.zmin, 60, 97, 55);
    RUN(s, c, STRICT, EXPECT_SOME_HIT);
}

static void eye_on_terrain_box_bottom(scene *s)
{
    tb_camera c = cam_at(48, 40, s->ts.rm.zmin, 80, 70, s->ts.rm.zmax, 80, 97, 55);
    RUN(s, c, STRICT, EXPECT_SOME_HIT);
}

/* The centre column diagonal in (u, v) from a grid corner: through every
 * grid corner it passes. */
static void diagonal_through_corners(scene *s)
{
    tb_camera c = cam_at(5, 5, s->dem.max + 15, 85, 85, 0, 40, 31, 31);
    RUN(s, c, STRICT, EXPECT_SOME_HIT);
}

static void diagonal_through_corners_neg(scene *s)
{
    tb_camera c = cam_at(90, 75, s->dem.max + 15, 20, 5, 0, 40, 31, 31);
    RUN(s, c, STRICT, EXPECT_SOME_HIT);
}

static void group_edges_corners(void)
{
    scene s;
    tb_dem dem;
    tl_dem_hills(&dem, 97, 81, 20, 0, 43);
    scene_open(&s, "hills 97x81", &dem, 1, 1, 1);
    eye_on_cell_corner(&s);
    eye_on_cell_corner_back(&s);
    eye_on_cell_edge_u(&s);
    eye_on_cell_edge_v(&s);
    eye_on_box_corner_top_face(&s);
    eye_on_box_face_u16(&s);
    eye_on_terrain_box_corner(&s);
    eye_on_terrain_box_bottom(&s);
    diagonal_through_corners(&s);
    diagonal_through_corners_neg(&s);
    scene_close(&s);
}

/* ---- grazing rays */

/* A sharp ridge along u at v = 32 (a tent, crest 50); a plateau at 100. */
static double h_ridge(int u, int v, int W, int H)
{
    (void)u, (void)W, (void)H;
    return fmax(0.0, 50.0 - 10.0 * abs(v - 32));
}

static double h_plateau(int u, int v, int W, int H)
{
    (void)W, (void)H;
    return (u >= 20 && u <= 100 && v >= 10 && v <= 50) ? 100.0 : 0.0;
}

static double h_plane(int u, int v, int W, int H)
{
    (void)W, (void)H;
    return 0.25 * u + 0.125 * v + 3;
}

/* Across the crest, 1e-3 above it. */
static void grazing_ridge_across(scene *s)
{
    tb_camera c = cam_at(64, -40, 50.001, 64, 100, 49.99, 20, 127, 71);
    RUN(s, c, STRICT, EXPECT_SOME_HIT);
}

/* Along the crest, descending onto it at 1 degree. */
static void grazing_ridge_along(scene *s)
{
    tb_camera c = cam_at(-30, 32, 52, 140, 32, 49, 10, 127, 71);
    RUN(s, c, STRICT, EXPECT_SOME_HIT);
}

/* The centre row horizontal at exactly the crest's height: every ray of it
 * touches the crest tangentially (f has a double zero there), and the only
 * hits are such touches. Whether and where a tangent ray hits is decided by
 * rounding: the kernel counts |f| <= 4e-6 (...) as a hit in a ray's first
 * cell (DESIGN.md, "Rounding at the ends"), the reference only an exact
 * zero. So hit/miss is checked as usual, the depth of the few tangent hits
 * only reported (measured: 5 of 6 off by 1e-3 to 0.13, unchanged with a
 * tighter tolerance). */
static void grazing_ridge_along_at_crest(scene *s)
{
    tb_camera c = cam_at(-30, 32, 50, 140, 32, 50, 10, 127, 71);
    limits tangent = {1e-4, 1.0, 0.001};
    RUN(s, c, tangent, EXPECT_SOME_HIT);
}

static void grazing_plateau(scene *s)
{
    tb_camera c = cam_at(-30, 30.3, 100.01, 200, 30.3, 100, 8, 127, 71);
    RUN(s, c, STRICT, EXPECT_SOME_HIT);
}

/* Eye at the plateau's height: the centre row (d.z = 0) lies in its plane,
 * the terrain box's top face (the face bug: the row missed). */
static void grazing_plateau_in_plane(scene *s)
{
    tb_camera c = cam_at(-30, 30.3, 100, 200, 30.3, 100, 8, 127, 71);
    RUN(s, c, STRICT, EXPECT_SOME_HIT);
}

/* On the plateau, off the grid: exactly on the surface (f = 0 exactly at the
 * eye), so every ray hits at t = 0. */
static void camera_on_plateau_surface(scene *s)
{
    tb_camera c = cam_at(60.3, 30.7, 100, 90, 40, 90, 60, 64, 36);
    RUN(s, c, STRICT, EXPECT_SOME_HIT);
}

/* 0.05 above a plane of heights 30 to 100, looking along it: the far hits
 * (t ~ 150) meet it at ~3e-4 rad. The kernel's f = ray z - patch height
 * carries a few ulp of |z|, and an error dz in f moves the root by
 * dz / sin(angle). With absolute heights (ulp 7.6e-6 at 64) that was 7e-4 of
 * t and the case needed a 1e-3 bound (p99.9 1.0e-4, 0.11% of hits above
 * 1e-4); stored from their median (|z| <= 35) it meets the strict one
 * (p99.9 4.0e-5, max 8.1e-5). */
static void grazing_plane_low(scene *s)
{
    double h = surf_h(s, 100, 100);
    tb_camera c = cam_at(100, 100, h + 0.05, 250, 180, h_plane(250, 180, 0, 0) + 0.05, 20, 160, 90);
    RUN(s, c, STRICT, EXPECT_SOME_HIT);
}

static void group_grazing(void)
{
    scene s;
    tb_dem dem;
    dem_fn(&dem, 129, 65, h_ridge);
    scene_open(&s, "ridge 129x65", &dem, 1, 1, 1);
    grazing_ridge_across(&s);
    grazing_ridge_along(&s);
    grazing_ridge_along_at_crest(&s);
    scene_close(&s);

    dem_fn(&dem, 121, 61, h_plateau);
    scene_open(&s, "plateau 121x61", &dem, 1, 1, 1);
    grazing_plateau(&s);
    grazing_plateau_in_plane(&s);
    camera_on_plateau_surface(&s);
    scene_close(&s);

    dem_fn(&dem, 257, 257, h_plane);
    scene_open(&s, "plane 257^2", &dem, 1, 1, 1);
    grazing_plane_low(&s);
    scene_close(&s);
}

/* ---- cliffs */

static double h_zero(int u, int v, int W, int H)
{
    (void)u, (void)v, (void)W, (void)H;
    return 0;
}

static double h_stairs(int u, int v, int W, int H)
{
    (void)v, (void)W, (void)H;
    return 20.0 * (u / 5);
}

static double h_checker(int u, int v, int W, int H)
{
    (void)W, (void)H;
    return ((u + v) & 1) ? 65535.0 : 0.0;
}

static double h_wall(int u, int v, int W, int H)
{
    (void)u, (void)W, (void)H;
    return v == 20 ? 1000.0 : 0.0;
}

/* A one-sample spike of 65535 (the raw uint16 range) on 0, 33x33. */
static void spike_scene(scene *s, double sz)
{
    tb_dem dem;
    dem_fn(&dem, 33, 33, h_zero);
    dem_set(&dem, 16, 16, 65535);
    scene_open(s, "spike 33x33", &dem, 1, 1, sz);
}

/* From the side, low: the plain and the spike's flanks, near vertical. */
static void spike_side(scene *s, const char *name)
{
    tb_camera c = cam_at(16 - 40, 16 - 50, 30, 16, 16, 10, 60, 160, 90);
    run_case(s, name, &c, STRICT, EXPECT_SOME_HIT);
}

/* From the side at 90% of its height: the needle's tip, 0.2 texels wide. */
static void spike_tip(scene *s, const char *name)
{
    double top = 65535 * s->sz;
    tb_camera c = cam_at(16 - 4, 16 - 5, 0.9 * top, 16, 16, 0.9 * top, 20, 160, 90);
    run_case(s, name, &c, STRICT, EXPECT_SOME_HIT);
}

/* From above: the flanks seen steeply, the plain around. */
static void spike_above(scene *s, const char *name)
{
    tb_camera c = cam_at(14.3, 13.1, 100, 16, 16, 0, 40, 120, 90);
    run_case(s, name, &c, STRICT, EXPECT_SOME_HIT);
}

static void spike_65535_sz1(scene *s) { spike_side(s, __func__); }
static void spike_65535_sz1_tip(scene *s) { spike_tip(s, __func__); }
static void spike_65535_sz1_above(scene *s) { spike_above(s, __func__); }
static void spike_65535_sz0_01(scene *s) { spike_side(s, __func__); }
static void spike_65535_sz0_01_tip(scene *s) { spike_tip(s, __func__); }
static void spike_65535_sz0_01_above(scene *s) { spike_above(s, __func__); }

/* Stairs: 20 up every 5 samples, each riser within one cell. */
static void stairs_up(scene *s)
{
    tb_camera c = cam_at(-20, 20.3, 60, 100, 20.3, 300, 60, 160, 90);
    RUN(s, c, STRICT, EXPECT_SOME_HIT);
}

static void stairs_side(scene *s)
{
    tb_camera c = cam_at(50, -40, 500, 50, 20, 200, 70, 160, 90);
    RUN(s, c, STRICT, EXPECT_SOME_HIT);
}

/* Samples alternating 0 and 65535: every cell a saddle of the full range. */
static void checkerboard_0_65535(scene *s)
{
    tb_camera c = cam_at(-24, -34, 30000, 16, 16, 30000, 60, 160, 90);
    RUN(s, c, STRICT, EXPECT_SOME_HIT);
}

static void checkerboard_0_65535_above(scene *s)
{
    tb_camera c = cam_at(16.2, 15.7, 65535 + 200, 16, 16, 0, 20, 120, 90);
    RUN(s, c, STRICT, EXPECT_SOME_HIT);
}

/* A wall one sample thick (v = 20) and 1000 high on 0. */
static void thin_tall_wall(scene *s)
{
    tb_camera c = cam_at(31.7, -30, 10, 31.7, 20, 300, 60, 160, 90);
    RUN(s, c, STRICT, EXPECT_SOME_HIT);
}

static void thin_tall_wall_along(scene *s)
{
    tb_camera c = cam_at(-5, 20, 900, 70, 20, 100, 40, 160, 90);
    RUN(s, c, STRICT, EXPECT_SOME_HIT);
}

static void group_cliffs(void)
{
    scene s;
    spike_scene(&s, 1);
    spike_65535_sz1(&s);
    spike_65535_sz1_tip(&s);
    spike_65535_sz1_above(&s);
    scene_close(&s);
    spike_scene(&s, 0.01);
    spike_65535_sz0_01(&s);
    spike_65535_sz0_01_tip(&s);
    spike_65535_sz0_01_above(&s);
    scene_close(&s);

    tb_dem dem;
    dem_fn(&dem, 101, 41, h_stairs);
    scene_open(&s, "stairs 101x41", &dem, 1, 1, 1);
    stairs_up(&s);
    stairs_side(&s);
    scene_close(&s);

    dem_fn(&dem, 33, 33, h_checker);
    scene_open(&s, "checker 33x33", &dem, 1, 1, 1);
    checkerboard_0_65535(&s);
    checkerboard_0_65535_above(&s);
    scene_close(&s);

    dem_fn(&dem, 64, 41, h_wall);
    scene_open(&s, "wall 64x41", &dem, 1, 1, 1);
    thin_tall_wall(&s);
    thin_tall_wall_along(&s);
    scene_close(&s);
}

/* ---- flat terrain (zmin = zmax: a terrain box of no height), terrain below
 * zero, heights scaled by 1000 and 1e-4, anisotropic texels */

static double h_flat(int u, int v, int W, int H)
{
    (void)u, (void)v, (void)W, (void)H;
    return 7;
}

static void flat_oblique(scene *s)
{
    tb_camera c = cam_at(-20, -30, 40, 32, 32, 7, 60, 160, 90);
    RUN(s, c, STRICT, EXPECT_SOME_HIT);
}

static void flat_straight_down(scene *s)
{
    tb_camera c = vertical_cam(32.5, 32.5, 20, 0, 60, 63, 35);
    RUN(s, c, STRICT, EXPECT_SOME_HIT);
}

static void flat_grazing(scene *s)
{
    tb_camera c = cam_at(-5, 30, 7.01, 80, 30, 7, 10, 160, 90);
    RUN(s, c, STRICT, EXPECT_SOME_HIT);
}

/* The centre row in the plane, which is the terrain box's top face (the
 * face bug: the row missed). */
static void flat_in_plane(scene *s)
{
    tb_camera c = cam_at(-5, 30, 7, 80, 30, 7, 10, 161, 91);
    RUN(s, c, STRICT, EXPECT_SOME_HIT);
}

/* Heights -1000 to -900: stored from their median (host/stages/terrain.c), they
 * cost nothing (max rel 3.9e-6; 0.24 when stored absolute, with the old
 * end-of-ray tolerance). */
static void below_zero(scene *s)
{
    tb_camera c = tl_camera_orbit(&s->dem, 1, 1, 1, 30, 20, 0.5, 160, 90);
    RUN(s, c, STRICT, EXPECT_SOME_HIT);
}

/* Heights 20000 to 20100, the camera close (depths ~80). Stored absolute,
 * ulp(20000) = 0.002 and f = ray z - patch height cancelled to a few of
 * those: p99.9 3.2e-4 and 3.7e-4, so this case needed a 1e-3 bound. Stored
 * from their median, as now, the heights keep the relief's digits: the
 * strict check holds (p99.9 1.7e-6 and 3.9e-6). */
static void high_offset_20000(scene *s)
{
    tb_camera c = tl_camera_orbit(&s->dem, 1, 1, 1, 30, 20, 0.5, 160, 90);
    RUN(s, c, STRICT, EXPECT_SOME_HIT);
}

static void high_offset_20000_low(scene *s)
{
    tb_camera c = tl_camera_orbit(&s->dem, 1, 1, 1, 140, 4, 0.4, 160, 90);
    RUN(s, c, STRICT, EXPECT_SOME_HIT);
}

/* Raw amplitude 2, sz = 1000: slopes of thousands per texel. */
static void sz_1000(scene *s)
{
    tb_camera c = tl_camera_orbit(&s->dem, 1, 1, 1000, 30, 25, 0.5, 160, 90);
    c.fov = 60;
    RUN(s, c, STRICT, EXPECT_SOME_HIT);
}

/* Raw amplitude 30, sz = 1e-4: relief of 0.01 over 129 texels. */
static void sz_1em4(scene *s)
{
    tb_camera c = cam_at(-10, -5, 3, 64, 48, 0, 40, 160, 90);
    RUN(s, c, STRICT, EXPECT_SOME_HIT);
}

static void sz_1em4_grazing(scene *s)
{
    double h0 = surf_h(s, 5, 48.2);
    tb_camera c = cam_at(5, 48.2, h0 + 0.003, 128, 48.2, h0 - 0.007, 10, 160, 90);
    RUN(s, c, STRICT, EXPECT_SOME_HIT);
}

/* Texels of 50 by 0.5 world units. */
static void anisotropic_sx50_sy0_5(scene *s)
{
    tb_camera c = tl_camera_orbit(&s->dem, s->sx, s->sy, 1, 35, 20, 0.6, 160, 90);
    RUN(s, c, STRICT, EXPECT_SOME_HIT);
}

static void anisotropic_sx50_sy0_5_low(scene *s)
{
    tb_camera c = tl_camera_orbit(&s->dem, s->sx, s->sy, 1, 95, 3, 0.3, 160, 90);
    RUN(s, c, STRICT, EXPECT_SOME_HIT);
}

static void group_flat_and_scale(void)
{
    scene s;
    tb_dem dem;
    dem_fn(&dem, 65, 65, h_flat);
    scene_open(&s, "flat 65^2", &dem, 1, 1, 1);
    flat_oblique(&s);
    flat_straight_down(&s);
    flat_grazing(&s);
    flat_in_plane(&s);
    scene_close(&s);

    tl_dem_hills(&dem, 129, 97, 30, 0, 44);
    for (int i = 0; i < 129 * 97; i++) dem.h[i] -= 1000;
    scene_open(&s, "below zero 129x97", &dem, 1, 1, 1);
    below_zero(&s);
    scene_close(&s);

    tl_dem_hills(&dem, 129, 97, 30, 0, 44);
    for (int i = 0; i < 129 * 97; i++) dem.h[i] += 20000;
    scene_open(&s, "high offset 129x97", &dem, 1, 1, 1);
    high_offset_20000(&s);
    high_offset_20000_low(&s);
    scene_close(&s);

    tl_dem_hills(&dem, 129, 97, 2, 0, 45);
    scene_open(&s, "hills sz 1000", &dem, 1, 1, 1000);
    sz_1000(&s);
    scene_close(&s);

    tl_dem_hills(&dem, 129, 97, 30, 0, 46);
    scene_open(&s, "hills sz 1e-4", &dem, 1, 1, 1e-4);
    sz_1em4(&s);
    sz_1em4_grazing(&s);
    scene_close(&s);

    tl_dem_hills(&dem, 129, 97, 30, 0, 47);
    scene_open(&s, "hills anisotropic", &dem, 50, 0.5, 1);
    anisotropic_sx50_sy0_5(&s);
    anisotropic_sx50_sy0_5_low(&s);
    scene_close(&s);
}

/* ---- voids */

static double h_cliff(int u, int v, int W, int H)
{
    (void)v, (void)W, (void)H;
    return u >= 32 ? 300.0 : 0.0;
}

static void voids_isolated(scene *s)
{
    tb_camera c = tl_camera_orbit(&s->dem, 1, 1, 1, 20, 30, 0.6, 160, 90);
    RUN(s, c, STRICT, EXPECT_SOME_HIT);
}

static void voids_isolated_low(scene *s)
{
    tb_camera c = tl_camera_orbit(&s->dem, 1, 1, 1, 200, 4, 0.4, 160, 90);
    RUN(s, c, STRICT, EXPECT_SOME_HIT);
}

/* Void rows v = 40, 41 and 70, void column u = 64. */
static void void_rows(scene *s)
{
    tb_camera c = tl_camera_orbit(&s->dem, 1, 1, 1, 10, 25, 0.6, 160, 90);
    RUN(s, c, STRICT, EXPECT_SOME_HIT);
}

/* A column of rays (d.x = 0) along the void column: no surface there. */
static void void_rows_along_void_column(scene *s)
{
    tb_camera c = cam_at(64, -20, 60, 64, 60, 20, 60, 1, 90);
    RUN(s, c, STRICT, EXPECT_ANY);
}

/* Along the void rows, between them (d.y = 0, v = 40.5). */
static void void_rows_along_void_row(scene *s)
{
    tb_camera c = cam_at(-20, 40.5, 60, 80, 40.5, 20, 60, 1, 90);
    RUN(s, c, STRICT, EXPECT_ANY);
}

/* Voids on the top of a 300 cliff beside it, and at its foot. */
static void void_next_to_cliff(scene *s)
{
    tb_camera c = cam_at(-30, -20, 250, 40, 20, 50, 60, 160, 90);
    RUN(s, c, STRICT, EXPECT_SOME_HIT);
}

static void void_next_to_cliff_from_top(scene *s)
{
    tb_camera c = cam_at(100, 20.5, 400, 20, 20.5, 0, 60, 160, 90);
    RUN(s, c, STRICT, EXPECT_SOME_HIT);
}

/* A 21x21 hole: rays go down through it, on under the surface around it
 * (no walls) and hit its underside where they cross it from below. */
static void void_hole_straight_down(scene *s)
{
    tb_camera c = vertical_cam(60.3, 40.2, s->dem.max + 20, 0, 70, 63, 35);
    RUN(s, c, STRICT, EXPECT_SOME_HIT);
}

static void void_hole_oblique(scene *s)
{
    tb_camera c = cam_at(40, 20, s->dem.max + 20, 64, 44, s->dem.min, 50, 160, 90);
    RUN(s, c, STRICT, EXPECT_SOME_HIT);
}

static void all_void(scene *s)
{
    tb_camera c = cam_at(-10, -10, 30, 18, 14, 0, 60, 64, 36);
    RUN(s, c, STRICT, EXPECT_ALL_MISS);
}

static void everest_orbit(scene *s)
{
    tb_camera c = tl_camera_orbit(&s->dem, s->sx, s->sy, 1, 15, 25, 0.8, 160, 90);
    RUN(s, c, STRICT, EXPECT_SOME_HIT);
}

static void everest_low(scene *s)
{
    tb_camera c = tl_camera_orbit(&s->dem, s->sx, s->sy, 1, 250, 3, 0.35, 160, 90);
    RUN(s, c, STRICT, EXPECT_SOME_HIT);
}

static void group_voids(void)
{
    scene s;
    tb_dem dem;
    tl_dem_hills(&dem, 129, 97, 25, 23, 47);
    scene_open(&s, "hills 129x97, voids", &dem, 1, 1, 1);
    voids_isolated(&s);
    voids_isolated_low(&s);
    scene_close(&s);

    tl_dem_hills(&dem, 129, 97, 25, 0, 48);
    for (int u = 0; u < 129; u++) dem_set(&dem, u, 40, NAN), dem_set(&dem, u, 41, NAN), dem_set(&dem, u, 70, NAN);
    for (int v = 0; v < 97; v++) dem_set(&dem, 64, v, NAN);
    scene_open(&s, "hills 129x97, void rows", &dem, 1, 1, 1);
    void_rows(&s);
    void_rows_along_void_column(&s);
    void_rows_along_void_row(&s);
    scene_close(&s);

    dem_fn(&dem, 65, 41, h_cliff);
    for (int u = 32; u <= 40; u++)
        for (int v = 10; v <= 30; v++) dem_set(&dem, u, v, NAN);
    for (int u = 27; u <= 30; u++)
        for (int v = 5; v <= 15; v++) dem_set(&dem, u, v, NAN);
    scene_open(&s, "cliff 65x41, voids", &dem, 1, 1, 1);
    void_next_to_cliff(&s);
    void_next_to_cliff_from_top(&s);
    scene_close(&s);

    tl_dem_hills(&dem, 129, 97, 25, 0, 49);
    for (int u = 50; u <= 70; u++)
        for (int v = 30; v <= 50; v++) dem_set(&dem, u, v, NAN);
    scene_open(&s, "hills 129x97, hole", &dem, 1, 1, 1);
    void_hole_straight_down(&s);
    void_hole_oblique(&s);
    scene_close(&s);

    tl_dem_hills(&dem, 37, 29, 25, 0, 49);
    for (int i = 0; i < 37 * 29; i++) dem.h[i] = NAN;
    scene_open(&s, "all void 37x29", &dem, 1, 1, 1);
    all_void(&s);
    scene_close(&s);

    if (tl_dem_shared(&dem, "osgearth/mt_everest_90m.tif")) {
        printf("everest: %dx%d, %zu voids, sx %.2f sy %.2f\n", dem.width, dem.height, dem.nodata_count, dem.sx,
               dem.sy);
        scene_open(&s, "everest", &dem, dem.sx, dem.sy, 1);
        everest_orbit(&s);
        everest_low(&s);
        scene_close(&s);
    } else {
        printf("SKIP: everest_orbit, everest_low (osgearth/mt_everest_90m.tif not in the shared data folder)\n");
    }
}

/* ---- DEM sizes */

static void size_scene(scene *s, int w, int h, double amp, unsigned seed)
{
    tb_dem dem;
    tl_dem_hills(&dem, w, h, amp, 0, seed);
    scene_open(s, "size", &dem, 1, 1, 1);
}

/* The tiny DEMs seen from beside a corner, so they fill part of the image. */
static void tiny_size(const char *name, int w, int h, int expect)
{
    scene s;
    size_scene(&s, w, h, 10, 50 + (unsigned)w * 7 + (unsigned)h);
    tb_camera c = cam_at(-1.5, -2.5, 30, 0.5 * (w - 1), 0.5 * (h - 1), 10, 40, 64, 36);
    run_case(&s, name, &c, STRICT, expect);
    scene_close(&s);
}

static void orbit_size(const char *name, int w, int h, double amp, int iw, int ih)
{
    scene s;
    size_scene(&s, w, h, amp, 50 + (unsigned)w * 7 + (unsigned)h);
    tb_camera c = tl_camera_orbit(&s.dem, 1, 1, 1, 25, 30, 0.7, iw, ih);
    run_case(&s, name, &c, STRICT, EXPECT_SOME_HIT);
    scene_close(&s);
}

static void size_1x1(void) { tiny_size(__func__, 1, 1, EXPECT_ALL_MISS); } /* no cells */
static void size_2x2(void) { tiny_size(__func__, 2, 2, EXPECT_SOME_HIT); }
static void size_3x5(void) { tiny_size(__func__, 3, 5, EXPECT_SOME_HIT); }
static void size_211x97(void) { orbit_size(__func__, 211, 97, 30, 160, 90); }
static void size_601x13(void) { orbit_size(__func__, 601, 13, 10, 160, 90); }
static void size_13x601(void) { orbit_size(__func__, 13, 601, 10, 160, 90); }

static void size_1201sq(scene *s)
{
    tb_camera c = tl_camera_orbit(&s->dem, 1, 1, 1, 25, 30, 0.7, 160, 90);
    RUN(s, c, STRICT, EXPECT_SOME_HIT);
}

static void size_1201sq_low(scene *s)
{
    tb_camera c = tl_camera_orbit(&s->dem, 1, 1, 1, 200, 2, 0.3, 160, 90);
    RUN(s, c, STRICT, EXPECT_SOME_HIT);
}

static void size_4097sq(scene *s)
{
    tb_camera c = tl_camera_orbit(&s->dem, 1, 1, 1, 25, 30, 0.7, 16, 9);
    RUN(s, c, STRICT, EXPECT_SOME_HIT);
}

/* Long grazing rays over thousands of cells. */
static void size_4097sq_low(scene *s)
{
    tb_camera c = tl_camera_orbit(&s->dem, 1, 1, 1, 70, 1, 0.2, 16, 9);
    RUN(s, c, STRICT, EXPECT_SOME_HIT);
}

static void group_sizes(void)
{
    size_1x1();
    size_2x2();
    size_3x5();
    size_211x97();
    size_601x13();
    size_13x601();
    scene s;
    size_scene(&s, 1201, 1201, 150, 54);
    size_1201sq(&s);
    size_1201sq_low(&s);
    scene_close(&s);
    size_scene(&s, 4097, 4097, 400, 55);
    size_4097sq(&s);
    size_4097sq_low(&s);
    scene_close(&s);
}

/* ---- cameras */

/* Under the surface (inside the terrain box), looking level and up. */
static void camera_below_surface(scene *s)
{
    double h = surf_h(s, 64.3, 64.6);
    tb_camera c = cam_at(64.3, 64.6, h - 3, 100, 90, h - 3, 90, 160, 90);
    RUN(s, c, STRICT, EXPECT_SOME_HIT);
}

static void camera_below_surface_up(scene *s)
{
    double h = surf_h(s, 64.3, 64.6);
    tb_camera c = cam_at(64.3, 64.6, h - 3, 100, 90, h + 10, 90, 160, 90);
    RUN(s, c, STRICT, EXPECT_SOME_HIT);
}

/* On a sample: the surface passes exactly through the eye, so every ray
 * hits at t = 0 (f = 0 there in float and in double). */
static void camera_on_surface_sample(scene *s)
{
    float hs = s->ts.grid[(size_t)64 * s->dem.width + 64];
    tb_camera c = cam_at(64, 64, hs, 100, 90, hs - 10, 90, 160, 90);
    RUN(s, c, STRICT, EXPECT_SOME_HIT);
}

/* 1e-3 above the surface, off the grid. Every depth is proportional to that
 * height, which float32 holds to about an ulp of the eye's z and of the patch
 * height there (h ~ 45, stored as h - zref: ulp 1.9e-6 to 3.8e-6, several
 * of them in the patch evaluation): relative error up to ~4 ulp(h) / 1e-3 =
 * 1.5e-2 on every pixel alike (measured: 7.1e-3 on all). The bound is
 * computed from the ulp of h. */
static void camera_1em3_above_surface(scene *s)
{
    double h = surf_h(s, 40.37, 70.11);
    tb_camera c = cam_at(40.37, 70.11, h + 1e-3, 100, 90, h - 10, 90, 160, 90);
    limits near = {4 * (nextafterf((float)h, INFINITY) - (float)h) / 1e-3, 0.001, 0.001};
    RUN(s, c, near, EXPECT_SOME_HIT);
}

static void camera_looking_away(scene *s)
{
    tb_camera c = cam_at(64, 64, s->dem.max + 10, 64, 0, s->dem.max + 200, 60, 160, 90);
    RUN(s, c, STRICT, EXPECT_ALL_MISS);
}

static void camera_outside_looking_away(scene *s)
{
    tb_camera c = cam_at(-50, -50, 300, -100, -100, 400, 60, 160, 90);
    RUN(s, c, STRICT, EXPECT_ALL_MISS);
}

static void fov_0_1(scene *s)
{
    tb_camera c = tl_camera_orbit(&s->dem, 1, 1, 1, 30, 30, 0.8, 160, 90);
    c.fov = 0.1;
    RUN(s, c, STRICT, EXPECT_SOME_HIT);
}

static void fov_170_down(scene *s)
{
    tb_camera c = vertical_cam(64, 64, s->dem.max + 5, 0, 170, 160, 90);
    RUN(s, c, STRICT, EXPECT_SOME_HIT);
}

static void fov_170_oblique(scene *s)
{
    tb_camera c = cam_at(10, 10, s->dem.max + 5, 100, 100, 20, 170, 160, 90);
    RUN(s, c, STRICT, EXPECT_SOME_HIT);
}

/* up 1e-6 rad off the view direction (and off its opposite): a valid, if
 * badly conditioned, basis. */
static tb_camera up_off_cam(double angle, double sign)
{
    double e[3] = {10, 20, 90}, a[3] = {70, 90, 10};
    double f[3] = {a[0] - e[0], a[1] - e[1], a[2] - e[2]}, nf = sqrt(f[0] * f[0] + f[1] * f[1] + f[2] * f[2]);
    for (int i = 0; i < 3; i++) f[i] /= nf;
    double p[3] = {-f[1], f[0], 0}, np = sqrt(p[0] * p[0] + p[1] * p[1]); /* perpendicular to f */
    tb_camera c = cam_at(e[0], e[1], e[2], a[0], a[1], a[2], 50, 160, 90);
    for (int i = 0; i < 3; i++) c.up[i] = sign * cos(angle) * f[i] + sin(angle) * p[i] / np;
    return c;
}

static void up_1em6_off_view(scene *s)
{
    tb_camera c = up_off_cam(1e-6, 1);
    RUN(s, c, STRICT, EXPECT_SOME_HIT);
}

static void up_1em6_off_minus_view(scene *s)
{
    tb_camera c = up_off_cam(1e-6, -1);
    RUN(s, c, STRICT, EXPECT_SOME_HIT);
}

/* Exactly parallel (the view vector itself, its opposite) and eye == at. */
static void up_parallel_ecamera(scene *s)
{
    tb_camera c = up_off_cam(0, 1);
    for (int i = 0; i < 3; i++) c.up[i] = c.at[i] - c.eye[i];
    expect_ecamera(s, "up_parallel_to_view_ecamera", &c);
    for (int i = 0; i < 3; i++) c.up[i] = c.eye[i] - c.at[i];
    expect_ecamera(s, "up_antiparallel_to_view_ecamera", &c);
    c.up[0] = 0, c.up[1] = 0, c.up[2] = 1;
    for (int i = 0; i < 3; i++) c.at[i] = c.eye[i];
    expect_ecamera(s, "eye_equals_at_ecamera", &c);
}

static void image_1x1(scene *s)
{
    tb_camera c = tl_camera_orbit(&s->dem, 1, 1, 1, 30, 30, 0.5, 1, 1);
    RUN(s, c, STRICT, EXPECT_SOME_HIT);
}

static void image_7x3(scene *s)
{
    tb_camera c = tl_camera_orbit(&s->dem, 1, 1, 1, 30, 30, 0.5, 7, 3);
    RUN(s, c, STRICT, EXPECT_SOME_HIT);
}

static void group_cameras(void)
{
    scene s;
    tb_dem dem;
    tl_dem_hills(&dem, 129, 129, 30, 0, 60);
    scene_open(&s, "hills 129^2", &dem, 1, 1, 1);
    camera_below_surface(&s);
    camera_below_surface_up(&s);
    camera_on_surface_sample(&s);
    camera_1em3_above_surface(&s);
    camera_looking_away(&s);
    camera_outside_looking_away(&s);
    fov_0_1(&s);
    fov_170_down(&s);
    fov_170_oblique(&s);
    up_1em6_off_view(&s);
    up_1em6_off_minus_view(&s);
    up_parallel_ecamera(&s);
    image_1x1(&s);
    image_7x3(&s);
    scene_close(&s);
}

/* ---- far cameras
 * At distance dist from the middle of a 257^2 DEM, elevation 15 degrees,
 * with the field of view that frames it. */
static tb_camera far_camera(const scene *s, double dist)
{
    double X = (s->dem.width - 1) * s->sx, Y = (s->dem.height - 1) * s->sy;
    double cx = 0.5 * X, cy = 0.5 * Y, cz = 0.5 * (s->dem.min + s->dem.max) * s->sz;
    double el = 15 * M_PI / 180, az = 20 * M_PI / 180;
    double diag = sqrt(X * X + Y * Y);
    return cam_at(cx + dist * cos(el) * sin(az), cy - dist * cos(el) * cos(az), cz + dist * sin(el), cx, cy, cz,
                  2 * atan(0.5 * diag / dist) * 180 / M_PI, 160, 90);
}

/* 30 m texels (7.7 km, heights to about 900 m). Rays starting at the eye
 * carried its float32 position (ulp 1 m at 1e7) and their directions' ulp
 * (6e-8 rad, 0.6 m at the DEM) into the terrain: max rel 7.6e-5 and 0.014%
 * of hit/miss flips at 1e7. Rays now start on a plane just before the
 * terrain box (host/stages/camera.c), the eye's distance added back in the depth:
 * max rel 2.2e-7 at 1e7, no flips. */
static void far_1e5(scene *s)
{
    tb_camera c = far_camera(s, 1e5);
    RUN(s, c, STRICT, EXPECT_SOME_HIT);
}

static void far_1e6(scene *s)
{
    tb_camera c = far_camera(s, 1e6);
    RUN(s, c, STRICT, EXPECT_SOME_HIT);
}

static void far_1e7(scene *s)
{
    tb_camera c = far_camera(s, 1e7);
    RUN(s, c, STRICT, EXPECT_SOME_HIT);
}

/* 1-unit texels (the DEM 257 units wide, relief about 35): the eye is 30
 * times farther in texels. */
static void far_1e5_unit_texels(scene *s)
{
    tb_camera c = far_camera(s, 1e5);
    RUN(s, c, STRICT, EXPECT_SOME_HIT);
}

static void far_1e6_unit_texels(scene *s)
{
    tb_camera c = far_camera(s, 1e6);
    RUN(s, c, STRICT, EXPECT_SOME_HIT);
}

/* At 1e7 texels a ray from the float32 eye was off by about a texel at the
 * DEM (the eye's ulp 0.25 to 1 texel, the direction's 0.6 texel): 0.37% to
 * 0.40% of the pixels flipped hit/miss at silhouettes and this case needed
 * a 1% bound. Starting on the plane before the box, each ray is off by
 * 1e-7 of the box instead: strict, no flips, max rel 1.1e-7. */
static void far_1e7_unit_texels(scene *s)
{
    tb_camera c = far_camera(s, 1e7);
    RUN(s, c, STRICT, EXPECT_SOME_HIT);
}

static void group_far(void)
{
    scene s;
    tb_dem dem;
    tl_dem_hills(&dem, 257, 257, 300, 0, 61);
    scene_open(&s, "hills 257^2, 30 m", &dem, 30, 30, 1);
    far_1e5(&s);
    far_1e6(&s);
    far_1e7(&s);
    scene_close(&s);

    tl_dem_hills(&dem, 257, 257, 10, 0, 61);
    scene_open(&s, "hills 257^2, 1 m", &dem, 1, 1, 1);
    far_1e5_unit_texels(&s);
    far_1e6_unit_texels(&s);
    far_1e7_unit_texels(&s);
    scene_close(&s);
}

/* ---------------------------------------------------------------- main */

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + ts.tv_nsec * 1e-9;
}

int main(void)
{
    double t0 = now_s();
    tl_open_device(&g_cl);
    group_axis_parallel();
    group_vertical();
    group_edges_corners();
    group_grazing();
    group_cliffs();
    group_flat_and_scale();
    group_voids();
    group_sizes();
    group_cameras();
    group_far();

    printf("\n%-36s %-7s %7s %12s %10s %10s %16s  %s\n", "case", "method", "pixels", "hit/miss %", "p99.9 rel",
           "max rel", "max steps/bound", "status");
    for (int i = 0; i < g_nrows; i++) {
        const row *r = &g_rows[i];
        char sb[32];
        snprintf(sb, sizeof sb, "%u/%u", r->steps, r->bound);
        printf("%-36s %-7s %7ld %12.4f %10.2e %10.2e %16s  %s\n", r->name, r->method, r->pixels, r->hm_pct, r->p999,
               r->rmax, sb, r->status);
    }
    printf("\n%d case/method rows; %d cases failed; %.1f s\n", g_nrows, g_failed, now_s() - t0);
    tb_cl_close(&g_cl);
    CHECK_INT_EQ(g_failed, 0);
    return 0;
}
