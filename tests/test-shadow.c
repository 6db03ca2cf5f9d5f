#define _DEFAULT_SOURCE /* M_PI */
/* The shadow stage's mask against a double-precision reference written
 * here: for each pixel the ray cast hit, the hit point from the device's
 * depth along the double pixel ray, moved onto the exact surface; a sun at
 * or below the horizon, or the patch there facing away from it, shadows it;
 * otherwise the sun ray, started eps above it (the stage's rule,
 * kernels/occlusion.h), is walked cell by cell (every level-0 cell, no mipmap)
 * and the minimum of its height above each bilinear patch taken exactly
 * (the quadratic's ends and vertex). Lit iff that minimum stays above 0.
 * A pixel whose decision is within a margin of flipping (the minimum within
 * eps/2 of 0: the sun ray grazing a ridge; |n . sun| < 1e-4; a hit within
 * 1e-4 texels of an edge between cells that disagree on facing) may differ:
 * those are counted and bounded (<= 0.5% of the hits); every other pixel
 * must agree, and a miss must be NaN.
 * Analytic cases: a block on flat ground casts a shadow hgt / tan(altitude)
 * long along the sun's azimuth (within a cell), for two azimuths; a plane
 * casts none; a sun below the horizon shadows every hit. Both height
 * formats (16-bit and float) and real SRTM tiles at a low sun. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "test.h"
#include "testlib.h"

/* The heights the device holds (tl_device_grid: row 0 south, device frame). */
typedef struct grid {
    const float *z;
    int W, H;
    double sx, sy;
} grid;

static int cell_corners(const grid *g, int a, int c, double h[4])
{
    const float *z = g->z;
    int W = g->W;
    h[0] = z[(size_t)c * W + a];
    h[1] = z[(size_t)c * W + a + 1];
    h[2] = z[(size_t)(c + 1) * W + a];
    h[3] = z[(size_t)(c + 1) * W + a + 1];
    return !(isnan(h[0]) || isnan(h[1]) || isnan(h[2]) || isnan(h[3]));
}

static int clampi(int x, int lo, int hi)
{
    return x < lo ? lo : x > hi ? hi : x;
}

/* The reference decision for a hit at grid point (u, v): 1 lit, 0 shadow;
 * *near set where float arithmetic may decide the other way. eps as the
 * stage's rule, from reach (R in kernels/occlusion.h) and zabs = max|z|.
 * own: the hit's own surface as the ray cast wrote it (height above zref,
 * gradient per grid unit in u and v), which the stage starts from where
 * level 0 has no surface (an LOD hit over a void cell: *from_own set). */
static int ref_lit(const grid *g, double u, double v, const double sun[3], double reach, double zabs, double zmax,
                   const float own[3], int *near, int *from_own)
{
    *near = 0;
    *from_own = 0;
    if (!(sun[2] > 0)) return 0;
    int cw0 = g->W - 1, ch0 = g->H - 1;
    u = fmin(fmax(u, 0), cw0);
    v = fmin(fmax(v, 0), ch0);
    /* Facing: every cell within 1e-4 texels of the point must agree. */
    int facing = -1, ha = clampi((int)floor(u), 0, cw0 - 1), hc = clampi((int)floor(v), 0, ch0 - 1);
    double z0 = NAN, slope = 0;
    for (int c = hc - 1; c <= hc + 1; c++)
        for (int a = ha - 1; a <= ha + 1; a++) {
            double h[4];
            if (a < 0 || c < 0 || a >= cw0 || c >= ch0 || !cell_corners(g, a, c, h)) continue;
            double s = u - a, q = v - c;
            if (s < -1e-4 || s > 1 + 1e-4 || q < -1e-4 || q > 1 + 1e-4) continue;
            s = fmin(fmax(s, 0), 1);
            q = fmin(fmax(q, 0), 1);
            double gx = ((h[1] - h[0]) * (1 - q) + (h[3] - h[2]) * q) / g->sx;
            double gy = ((h[2] - h[0]) * (1 - s) + (h[3] - h[1]) * s) / g->sy;
            double ns = (sun[2] - gx * sun[0] - gy * sun[1]) / sqrt(1 + gx * gx + gy * gy);
            if (fabs(ns) < 1e-4) *near = 1;
            int f = ns > 0;
            if (facing >= 0 && f != facing) *near = 1;
            facing = f;
            if (a == ha && c == hc) {
                z0 = (h[0] * (1 - s) + h[1] * s) * (1 - q) + (h[2] * (1 - s) + h[3] * s) * q;
                slope = sqrt(gx * gx + gy * gy);
            }
        }
    if (facing < 0 || isnan(z0)) { /* a hit in a void cell: only an LOD surface has one, and no exact patch */
        if (!own || isnan(own[0])) {
            *near = 2;
            return 1;
        }
        double gx = own[1] / g->sx, gy = own[2] / g->sy;
        double ns = (sun[2] - gx * sun[0] - gy * sun[1]) / sqrt(1 + gx * gx + gy * gy);
        z0 = own[0];
        slope = sqrt(gx * gx + gy * gy);
        facing = ns > 0;
        if (fabs(ns) < 1e-4) *near = 1;
        *from_own = 1;
    }
    if (!facing) return 0;
    double eps = 1e-5 * (zabs + reach * (1 + slope));
    double d[3] = {sun[0] / g->sx, sun[1] / g->sy, sun[2]};
    double t_top = (zmax - z0 - eps) / d[2]; /* beyond it the ray is above every sample */
    int a = (int)floor(u), c = (int)floor(v);
    if (d[0] < 0 && a == u) a--;
    if (d[1] < 0 && c == v) c--;
    a = clampi(a, 0, cw0 - 1);
    c = clampi(c, 0, ch0 - 1);
    double t = 0, gmin = INFINITY;
    for (;;) {
        double tu = d[0] > 0 ? (a + 1 - u) / d[0] : d[0] < 0 ? (a - u) / d[0] : INFINITY;
        double tv = d[1] > 0 ? (c + 1 - v) / d[1] : d[1] < 0 ? (c - v) / d[1] : INFINITY;
        double tn = fmin(fmin(tu, tv), fmax(t_top, t));
        double h[4];
        if (cell_corners(g, a, c, h)) {
            double s0 = u - a, q0 = v - c, ds = d[0], dq = d[1];
            double bb = h[1] - h[0], cc = h[2] - h[0], ee = h[0] - h[1] - h[2] + h[3];
            /* z0 + eps + dz t - patch(s0 + ds t, q0 + dq t) = k0 + k1 t + k2 t^2 */
            double k0 = z0 + eps - (h[0] + bb * s0 + cc * q0 + ee * s0 * q0);
            double k1 = d[2] - (bb * ds + cc * dq + ee * (s0 * dq + q0 * ds));
            double k2 = -ee * ds * dq;
            double ends[3] = {t, tn, k2 != 0 ? -k1 / (2 * k2) : t};
            for (int i = 0; i < 3; i++) {
                double x = ends[i];
                if (x < t || x > tn) continue;
                double gv = k0 + x * (k1 + x * k2);
                if (gv < gmin) gmin = gv;
            }
        }
        if (tn >= t_top) break;
        if (tu <= tv) a += d[0] > 0 ? 1 : -1;
        if (tv <= tu) c += d[1] > 0 ? 1 : -1;
        if (a < 0 || a >= cw0 || c < 0 || c >= ch0) break;
        t = tn;
    }
    if (fabs(gmin) < 0.5 * eps) *near = 1;
    return gmin > 0;
}

typedef struct counts {
    long hits, shadowed, near, near_diff, bad, over_void, own;
} counts;

/* Renders cam with the sun at (az, alt) degrees and compares the mask with
 * the reference pixel by pixel. */
static counts check_frame(tb_renderer *r, const tb_dem *dem, const tb_camera *cam, tb_method m, int no_lod, double az,
                          double alt, const char *what)
{
    tb_error err = {0};
    tb_render_params p = {.method = m, .tau = 16, .lod_factor = 4, .no_lod = no_lod, .march_step = 1};
    tb_sun_direction(az, alt, p.sun);
    tb_frame_stats st;
    CHECK(tb_renderer_frame(r, cam, &p, &st, &err) == TB_OK);
    size_t n = (size_t)cam->w * cam->h;
    float *depth = malloc(n * sizeof *depth), *mask = malloc(n * sizeof *mask);
    CHECK(depth && mask);
    CHECK(tb_renderer_read(r, NULL, depth, NULL, &err) == TB_OK);
    CHECK(tb_renderer_read_shadow(r, mask, &err) == TB_OK);
    float *surf = tl_read_surf(r); /* written whenever shadows are on */
    tb_frame_consts fc = tl_read_view(r);
    double sun[3] = {fc.sun.s[0], fc.sun.s[1], fc.sun.s[2]}; /* the device's, rounded to float */
    ref_camera rc = tl_to_ref_camera(cam);
    const tb_terrain *t = &r->terrain;
    float *z = tl_device_grid(dem, t);
    grid g = {z, t->W, t->H, t->sx, t->sy};
    double zabs = fmax(fabs(t->zmin), fabs(t->zmax));
    counts k = {0};
    for (int py = 0; py < cam->h; py++)
        for (int px = 0; px < cam->w; px++) {
            size_t i = (size_t)py * cam->w + px;
            if (!isfinite(depth[i])) {
                if (!isnan(mask[i]) && k.bad++ < 3)
                    printf("  %s: pixel (%d, %d) missed but its mask is %g\n", what, px, py, mask[i]);
                continue;
            }
            k.hits++;
            double o[3], d[3];
            ref_pixel_ray(&rc, t->sx, t->sy, px, py, o, d);
            double u = o[0] + depth[i] * d[0], v = o[1] + depth[i] * d[1];
            double t0 = tl_ray_start(&fc, cam, px, py), th = depth[i] - t0;
            double reach = fabs(th) + fabs(o[0] + t0 * d[0]) * t->sx + fabs(o[1] + t0 * d[1]) * t->sy;
            float own[3] = {surf[i], surf[n + i], surf[2 * n + i]};
            int near, from_own, want = ref_lit(&g, u, v, sun, reach, zabs, t->zmax, own, &near, &from_own);
            k.own += from_own;
            k.shadowed += mask[i] == 0;
            k.near += near == 1;
            k.over_void += near == 2;
            if (mask[i] != 0 && mask[i] != 1) {
                if (k.bad++ < 3) printf("  %s: pixel (%d, %d) mask %g is neither 0 nor 1\n", what, px, py, mask[i]);
            } else if ((mask[i] == 1) != want && near != 2) {
                if (near) k.near_diff++;
                else if (k.bad++ < 3)
                    printf("  %s: pixel (%d, %d) at (%.4f, %.4f): mask %g, reference %s\n", what, px, py, u, v,
                           mask[i], want ? "lit" : "shadow");
            }
        }
    printf("%-34s %-6s %-5s sun %5.1f/%5.1f %dx%d: %ld hits, %ld shadowed, %ld near a flip (%ld differ), %ld bad%s\n",
           what, tb_method_name(m), no_lod ? "exact" : "lod", az, alt, cam->w, cam->h, k.hits, k.shadowed, k.near,
           k.near_diff, k.bad, k.over_void ? " (LOD hits over void cells without a surface not compared)" : "");
    if (k.own) printf("  %ld LOD hits over void cells, compared from their own surface\n", k.own);
    if (no_lod) CHECK_INT_EQ(k.over_void + k.own, 0);
    CHECK_INT_EQ(k.over_void, 0); /* the ray cast writes every hit's surface */
    CHECK_INT_EQ(k.bad, 0);
    CHECK_LE(k.near_diff, 0.005 * (k.hits - k.over_void));
    free(z);
    free(surf);
    free(depth);
    free(mask);
    return k;
}

static void open_renderer(tb_renderer *r, tb_cl *cl, const tb_dem *dem, double sx, double sy, double sz,
                          tb_heights heights)
{
    tb_error err = {0};
    tb_shade_opts so = {.shadows = 1};
    if (tb_renderer_init_with(r, cl, dem, sx, sy, sz, &(tb_renderer_opts){.shade = &so, .heights = heights}, &err) != TB_OK) {
        printf("renderer: %s\n", err.msg);
        exit(1);
    }
}

/* A camera straight above (u, v) of the grid, up = north. */
static tb_camera camera_above(double x, double y, double z, int w, int h, double fov)
{
    tb_camera c = {.eye = {x, y, z}, .at = {x, y, 0}, .up = {0, 1, 0}, .fov = fov, .w = w, .h = h};
    return c;
}

/* A block hgt high over [b0, b1]^2 samples of flat ground: from the west
 * (azimuth 270) its shadow falls east of the top's east edge, from the
 * south (180) north of its north edge, hgt / tan(alt) long. Every ground
 * hit in the block's span on that side must be shadowed nearer than a cell
 * short of that length and lit farther than a cell beyond it; the shadow's
 * measured length is within a cell of it. */
static void test_block(tb_cl *cl, tb_heights heights, const char *fmt)
{
    const int N = 161, b0 = 60, b1 = 100; /* rows flip to v = N - 1 - row: symmetric, so the same in grid space */
    const double hgt = 40, sx = 10, sy = 8, alt = 20;
    tb_dem dem;
    tb_error err = {0};
    CHECK(tb_dem_alloc(&dem, N, N, "block", &err) == TB_OK);
    for (int rr = 0; rr < N; rr++)
        for (int c = 0; c < N; c++) dem.h[(size_t)rr * N + c] = rr >= b0 && rr <= b1 && c >= b0 && c <= b1 ? hgt : 0;
    dem.sx = sx;
    dem.sy = sy;
    dem.sz = 1;
    tb_dem_update_stats(&dem);
    tb_renderer r;
    open_renderer(&r, cl, &dem, sx, sy, 1, heights);
    CHECK_INT_EQ(r.terrain.z16, heights == TB_HEIGHTS_AUTO);
    double L = hgt / tan(alt * M_PI / 180);
    /* Rows: DEM row rr is grid v = N - 1 - rr; the block is symmetric. */
    tb_camera cam = camera_above(0.5 * (N - 1) * sx, 0.5 * (N - 1) * sy, 4000, 320, 320, 40);
    for (int dir = 0; dir < 2; dir++) {
        double az = dir == 0 ? 270 : 180;
        char what[64];
        snprintf(what, sizeof what, "block, %s heights", fmt);
        check_frame(&r, &dem, &cam, TB_METHOD_BOXES, 1, az, alt, what);
        /* The analytic length, from the mask and the depth. */
        size_t n = (size_t)cam.w * cam.h;
        float *depth = malloc(n * sizeof *depth), *mask = malloc(n * sizeof *mask);
        CHECK(depth && mask);
        CHECK(tb_renderer_read(&r, NULL, depth, NULL, &err) == TB_OK);
        CHECK(tb_renderer_read_shadow(&r, mask, &err) == TB_OK);
        ref_camera rc = tl_to_ref_camera(&cam);
        double s = dir == 0 ? sx : sy, edge = b1 * s; /* the top's far edge, world */
        double longest = 0;
        long ground = 0, wrong = 0;
        for (int py = 0; py < cam.h; py++)
            for (int px = 0; px < cam.w; px++) {
                size_t i = (size_t)py * cam.w + px;
                if (!isfinite(depth[i])) continue;
                double o[3], d[3];
                ref_pixel_ray(&rc, sx, sy, px, py, o, d);
                double u = o[0] + depth[i] * d[0], v = o[1] + depth[i] * d[1];
                double along = (dir == 0 ? u : v) * s, across = dir == 0 ? v : u;
                /* Ground beyond the block's ramp, inside its span across. */
                if (along < (b1 + 1) * s + 1e-6 || across < b0 + 1 || across > b1 - 1) continue;
                ground++;
                double x = along - edge;
                if (mask[i] == 0 && x > longest) longest = x;
                if ((x < L - s && mask[i] != 0) || (x > L + s && mask[i] != 1)) wrong++;
            }
        printf("block %s: sun from %g at %g: shadow %.2f long, hgt / tan(alt) = %.2f (cell %g); %ld ground pixels, "
               "%ld wrong\n", fmt, az, alt, longest, L, s, ground, wrong);
        CHECK_GE(ground, 1000);
        CHECK_INT_EQ(wrong, 0);
        CHECK_NEAR(longest, L, s);
        free(depth);
        free(mask);
    }
    /* A sun below the horizon: every hit in shadow. */
    counts k = check_frame(&r, &dem, &cam, TB_METHOD_BOXES, 1, 270, -5, "block, sun below the horizon");
    CHECK_INT_EQ(k.shadowed, k.hits);
    CHECK_GE(k.hits, 1000);
    tb_renderer_release(&r);
    tb_dem_free(&dem);
}

/* A plane casts no shadow: flat, and tilted towards the sun. */
static void test_plane(tb_cl *cl)
{
    const int N = 129;
    tb_error err = {0};
    for (int tilt = 0; tilt < 2; tilt++) {
        tb_dem dem;
        CHECK(tb_dem_alloc(&dem, N, N, "plane", &err) == TB_OK);
        for (int rr = 0; rr < N; rr++)
            for (int c = 0; c < N; c++) dem.h[(size_t)rr * N + c] = tilt ? (float)(0.25 * c + 100) : 100.0f;
        dem.sx = dem.sy = 10;
        dem.sz = 1;
        tb_dem_update_stats(&dem);
        tb_renderer r;
        open_renderer(&r, cl, &dem, 10, 10, 1, TB_HEIGHTS_FLOAT);
        tb_camera cams[2] = {camera_above(640, 640, 3000, 200, 160, 45), tl_camera_orbit(&dem, 10, 10, 1, 30, 12, 0.6, 200, 120)};
        /* Rising east (c grows east): it faces a sun in the west. */
        double suns[3][2] = {{270, 45}, {250, 20}, {300, 5}};
        for (int ci = 0; ci < 2; ci++)
            for (int si = 0; si < 3; si++) {
                counts k = check_frame(&r, &dem, &cams[ci], TB_METHOD_MAXMIP, 1, suns[si][0], suns[si][1],
                                       tilt ? "tilted plane" : "flat plane");
                CHECK_INT_EQ(k.shadowed, 0);
                CHECK_GE(k.hits, 1000);
            }
        tb_renderer_release(&r);
        tb_dem_free(&dem);
    }
}

/* Rolling hills with voids (float heights), several views and suns. */
static void test_hills(tb_cl *cl)
{
    tb_dem dem;
    tl_dem_hills(&dem, 301, 257, 60, 37, 5);
    tb_renderer r;
    open_renderer(&r, cl, &dem, 30, 30, 1, TB_HEIGHTS_AUTO);
    CHECK_INT_EQ(r.terrain.z16, 0);
    struct { double az, el, dist; int w, h; } views[] = {{20, 25, 0.7, 160, 120}, {200, 8, 0.5, 203, 97}};
    double suns[3][2] = {{315, 45}, {135, 12}, {80, 4}};
    long shadowed = 0, hits = 0;
    for (size_t v = 0; v < 2; v++) {
        tb_camera cam = tl_camera_orbit(&dem, 30, 30, 1, views[v].az, views[v].el, views[v].dist, views[v].w, views[v].h);
        for (int si = 0; si < 3; si++) {
            counts k = check_frame(&r, &dem, &cam, TB_METHOD_BOXES, 1, suns[si][0], suns[si][1], "hills, float");
            shadowed += k.shadowed;
            hits += k.hits;
        }
        /* LOD hits: the mask is still the exact surface's at their footprint. */
        counts kl = check_frame(&r, &dem, &cam, TB_METHOD_MAXMIP, 0, 135, 12, "hills, float, LOD hits");
        CHECK_GE(kl.own, 50); /* the frame this is for: LOD hits over void cells */
        check_frame(&r, &dem, &cam, TB_METHOD_PLAIN, 1, 80, 4, "hills, float");
    }
    CHECK_GE(shadowed, hits / 20); /* both decisions exercised */
    CHECK_LE(shadowed, hits - hits / 20);
    tb_renderer_release(&r);
    tb_dem_free(&dem);
}

/* Real SRTM tiles at a low sun: 16-bit heights (the default for them) and
 * float32. */
static void test_srtm(tb_cl *cl)
{
    tb_dem dem;
    if (!tl_dem_shared(&dem, "srtm3_california/N36W117.hgt")) exit(1); /* a skip is a failure */
    for (int f = 0; f < 2; f++) {
        tb_heights hf = f ? TB_HEIGHTS_FLOAT : TB_HEIGHTS_AUTO;
        tb_renderer r;
        open_renderer(&r, cl, &dem, dem.sx, dem.sy, dem.sz, hf);
        CHECK_INT_EQ(r.terrain.z16, !f);
        tb_camera cam = tl_camera_orbit(&dem, dem.sx, dem.sy, dem.sz, 160, 20, 0.45, 192, 128);
        const char *what = f ? "N36W117.hgt, float32" : "N36W117.hgt, int16";
        counts k = check_frame(&r, &dem, &cam, TB_METHOD_BOXES, 1, 300, 10, what);
        CHECK_GE(k.shadowed, k.hits / 50);
        check_frame(&r, &dem, &cam, TB_METHOD_BOXES, 0, 120, 10, what);
        tb_renderer_release(&r);
    }
    tb_dem_free(&dem);
}

int main(void)
{
    tb_cl cl;
    tl_open_device(&cl);
    test_block(&cl, TB_HEIGHTS_AUTO, "int16");
    test_block(&cl, TB_HEIGHTS_FLOAT, "float32");
    test_plane(&cl);
    test_hills(&cl);
    test_srtm(&cl);
    tb_cl_close(&cl);
    return 0;
}
