#define _DEFAULT_SOURCE /* M_PI */
/* The shade stage's colours equal a double-precision host implementation of
 * its formula (an elevation ramp lit by the sun, two-sided; a sky gradient on
 * a miss), computed from what the ray cast left for it: the depth and the
 * surface planes (height above zref, gradient). Channels may differ by one
 * step of 255 where float32 rounds across a truncation boundary, and no more.
 * Images whose width is not a multiple of the kernels' sixteen lanes check
 * that every lane of a row's last group lands on its own pixel; A's lane walk
 * and C's scalar walk both feed the stage. In exact frames the surface planes
 * themselves are checked too: the height and the bilinear patch's gradient
 * at the hit point, from the host's grid. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "test.h"
#include "testlib.h"

static double clamp01(double x)
{
    return x < 0 ? 0 : x > 1 ? 1 : x;
}

static double mixd(double a, double b, double t)
{
    return a + (b - a) * t;
}

/* The ramp: green lowland, brown, rock, snow (kernels/shade.cl). */
static double ramp(double e, double lo, double mid, double rock, double snow)
{
    if (e < 0.4) return mixd(lo, mid, e / 0.4);
    if (e < 0.75) return mixd(mid, rock, (e - 0.4) / 0.35);
    return mixd(rock, snow, (e - 0.75) / 0.25);
}

/* convert_uchar_sat of x * 255 + 0.5: truncation, saturated. */
static int to_byte(double x)
{
    double v = floor(x * 255 + 0.5);
    return v < 0 ? 0 : v > 255 ? 255 : (int)v;
}

static void reference_colour(const ref_camera *rc, const tb_terrain *t, const double sun[3], int px, int py,
                             float depth, float zh, float hs, float hq, int rgb[3])
{
    double o[3], d[3];
    ref_pixel_ray(rc, t->sx, t->sy, px, py, o, d);
    double dw[3] = {d[0] * t->sx, d[1] * t->sy, d[2]}; /* unit, world */
    double c[3];
    if (isfinite(depth)) {
        double n[3] = {-hs / t->sx, -hq / t->sy, 1};
        double nl = sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
        for (int k = 0; k < 3; k++) n[k] /= nl;
        if (n[0] * dw[0] + n[1] * dw[1] + n[2] * dw[2] > 0)
            for (int k = 0; k < 3; k++) n[k] = -n[k];
        double e = t->zmax > t->zmin ? clamp01((zh - t->zmin) / (t->zmax - t->zmin)) : 0.5;
        double lambert = fmax(n[0] * sun[0] + n[1] * sun[1] + n[2] * sun[2], 0);
        double lit = 0.25 + 0.75 * lambert;
        c[0] = ramp(e, 0.23, 0.48, 0.55, 0.95) * lit;
        c[1] = ramp(e, 0.38, 0.42, 0.53, 0.95) * lit;
        c[2] = ramp(e, 0.17, 0.28, 0.50, 0.97) * lit;
    } else {
        double k = clamp01(dw[2]);
        c[0] = mixd(0.78, 0.36, k);
        c[1] = mixd(0.86, 0.55, k);
        c[2] = mixd(0.94, 0.84, k);
    }
    for (int k = 0; k < 3; k++) rgb[k] = to_byte(c[k]);
}

/* Whether (zh, hs, hq) is the surface at grid point (u, v): the height and
 * gradient of the bilinear patch of a cell holding it (on an edge, either). */
static int surface_matches(const float *g, int W, int H, double u, double v, float zh, float hs, float hq)
{
    for (int c = (int)floor(v) - 1; c <= (int)floor(v) + 1; c++)
        for (int a = (int)floor(u) - 1; a <= (int)floor(u) + 1; a++) {
            if (a < 0 || c < 0 || a >= W - 1 || c >= H - 1) continue;
            double s = u - a, q = v - c, eps = 1e-3;
            if (s < -eps || s > 1 + eps || q < -eps || q > 1 + eps) continue;
            double h00 = g[(size_t)c * W + a], h10 = g[(size_t)c * W + a + 1];
            double h01 = g[(size_t)(c + 1) * W + a], h11 = g[(size_t)(c + 1) * W + a + 1];
            double gz = (h00 * (1 - s) + h10 * s) * (1 - q) + (h01 * (1 - s) + h11 * s) * q;
            double gs = (h10 - h00) * (1 - q) + (h11 - h01) * q;
            double gq = (h01 - h00) * (1 - s) + (h11 - h10) * s;
            if (fabs(zh - gz) <= 1e-3 * (1 + fabs(gz)) && fabs(hs - gs) <= 1e-3 * (1 + fabs(gs)) &&
                fabs(hq - gq) <= 1e-3 * (1 + fabs(gq)))
                return 1;
        }
    return 0;
}

static void check_view(tb_renderer *r, const tb_dem *dem, const tb_camera *cam, tb_method m, int no_lod,
                       const char *what)
{
    tb_error err = {0};
    /* The sun of --sun-azimuth 135 --sun-altitude asin(1/sqrt(3)): from the
     * south-east, (1, -1, 1) / sqrt(3) (test_sun_direction checks that). */
    tb_render_params p = {.method = m, .tau = 16, .lod_factor = 4, .no_lod = no_lod, .march_step = 1};
    tb_sun_direction(135, asin(1 / sqrt(3.0)) * 180 / M_PI, p.sun);
    tb_frame_stats st;
    CHECK(tb_renderer_frame(r, cam, &p, &st, &err) == TB_OK);
    size_t n = (size_t)cam->w * cam->h;
    uint8_t *rgba = malloc(n * 4);
    float *depth = malloc(n * sizeof *depth), *surf = malloc(3 * n * sizeof *surf);
    CHECK(rgba && depth && surf);
    CHECK(tb_renderer_read(r, rgba, depth, NULL, &err) == TB_OK);
    CHECK(clEnqueueReadBuffer(r->cl->queue, r->raycast.surf, CL_TRUE, 0, 3 * n * sizeof *surf, surf, 0, NULL, NULL) ==
          CL_SUCCESS);
    tb_frame_consts fc = tl_read_view(r);
    double sun[3] = {fc.sun.s[0], fc.sun.s[1], fc.sun.s[2]};
    ref_camera rc = tl_to_ref_camera(cam);
    float *grid = tl_device_grid(dem, &r->terrain);
    long hits = 0, off1 = 0, bad = 0, worst = 0, bad_surf = 0;
    for (int py = 0; py < cam->h; py++)
        for (int px = 0; px < cam->w; px++) {
            size_t i = (size_t)py * cam->w + px;
            int want[3];
            reference_colour(&rc, &r->terrain, sun, px, py, depth[i], surf[i], surf[n + i], surf[2 * n + i], want);
            hits += isfinite(depth[i]) != 0;
            int pixel_bad = rgba[4 * i + 3] != 255;
            for (int k = 0; k < 3; k++) {
                int dv = abs((int)rgba[4 * i + k] - want[k]);
                if (dv > worst) worst = dv;
                off1 += dv == 1;
                pixel_bad |= dv > 1;
            }
            if (no_lod && isfinite(depth[i])) {
                double o[3], d[3], t = depth[i]; /* the reference ray starts at the eye */
                ref_pixel_ray(&rc, r->terrain.sx, r->terrain.sy, px, py, o, d);
                if (!surface_matches(grid, dem->width, dem->height, o[0] + t * d[0], o[1] + t * d[1], surf[i],
                                     surf[n + i], surf[2 * n + i]) &&
                    bad_surf++ < 3)
                    printf("  %s: pixel (%d, %d): surface %g, gradient %g, %g is not the patch's at the hit\n", what,
                           px, py, surf[i], surf[n + i], surf[2 * n + i]);
            }
            if (pixel_bad && bad++ < 3)
                printf("  %s: pixel (%d, %d) is %d,%d,%d,%d, expected %d,%d,%d,255\n", what, px, py, rgba[4 * i],
                       rgba[4 * i + 1], rgba[4 * i + 2], rgba[4 * i + 3], want[0], want[1], want[2]);
        }
    printf("%-30s %-6s %-6s %dx%d: %ld hits, %ld channels off by 1, %ld bad pixels (worst %ld), %ld bad surface\n",
           what, tb_method_name(m), no_lod ? "exact" : "lod", cam->w, cam->h, hits, off1, bad, worst, bad_surf);
    CHECK_INT_EQ(bad, 0);
    CHECK_INT_EQ(bad_surf, 0);
    /* Both branches of the formula are exercised. */
    CHECK_GE(hits, (long)n / 10);
    CHECK_GE((long)n - hits, (long)n / 10);
    free(rgba);
    free(depth);
    free(surf);
    free(grid);
}

/* gdaldem's convention (azimuth clockwise from north = +Y, altitude above
 * the horizon) against vectors worked out by hand. */
static void test_sun_direction(void)
{
    const struct { double az, alt, x, y, z; } c[] = {
        {315, 45, -0.5, 0.5, 0.70710678118654752}, /* gdaldem's default: from the north-west */
        {90, 0, 1, 0, 0},                          /* east, on the horizon */
        {180, 30, 0, -0.86602540378443865, 0.5},   /* south */
        {0, 90, 0, 0, 1},                          /* overhead: the azimuth does not matter */
        {-45, 45, -0.5, 0.5, 0.70710678118654752}, /* -45 is 315 */
        {135, 35.264389682754654, 0.57735026918962576, -0.57735026918962576, 0.57735026918962576}};
    for (size_t i = 0; i < sizeof c / sizeof c[0]; i++) {
        double v[3];
        tb_sun_direction(c[i].az, c[i].alt, v);
        CHECK_NEAR(v[0], c[i].x, 1e-15);
        CHECK_NEAR(v[1], c[i].y, 1e-15);
        CHECK_NEAR(v[2], c[i].z, 1e-15);
    }
    printf("sun directions: gdaldem's azimuth and altitude\n");
}

int main(void)
{
    test_sun_direction();
    tb_cl cl;
    tl_open_device(&cl);
    tb_error err = {0};
    tb_dem dem;
    tl_dem_hills(&dem, 401, 301, 60, 37, 11); /* with voids */
    tb_renderer r;
    CHECK(tb_renderer_init(&r, &cl, &dem, 30, 30, 1, &err) == TB_OK);
    struct { double az, el, dist; int w, h; const char *what; } views[] = {
        {20, 8, 0.7, 203, 97, "low, towards the horizon"}, {130, 20, 0.5, 160, 90, "oblique, from the north-east"},
        {250, 3, 0.3, 17, 33, "grazing, a 17-pixel row"}};
    for (size_t v = 0; v < sizeof views / sizeof views[0]; v++) {
        tb_camera cam = tl_camera_orbit(&dem, 30, 30, 1, views[v].az, views[v].el, views[v].dist, views[v].w, views[v].h);
        for (int exact = 0; exact < 2; exact++) {
            check_view(&r, &dem, &cam, TB_METHOD_BOXES, exact, views[v].what);
            check_view(&r, &dem, &cam, TB_METHOD_MAXMIP, exact, views[v].what);
        }
    }
    tb_renderer_release(&r);
    tb_dem_free(&dem);
    tb_cl_close(&cl);
    return 0;
}
