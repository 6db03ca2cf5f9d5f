#define _DEFAULT_SOURCE /* M_PI */
/* The ambient-occlusion stage against a double-precision reference written
 * here. For each pixel the ray cast hit: the hit point from the device's
 * depth along the double pixel ray, on the exact (level-0) surface; the
 * patch's upward normal there and the stage's direction set (kernels/ao.cl:
 * N cosine-weighted Fibonacci directions in Frisvad's frame around it,
 * turned by the pixel index's lowbias32 hash), every ray started eps above
 * the surface (the shadow stage's rule) and walked cell by cell in double
 * (every level-0 cell, no mipmap) up to the radius, the minimum of its
 * height above each bilinear patch taken exactly (the quadratic's ends and
 * vertex): blocked iff it reaches 0. The device's count of unblocked rays
 * must equal the reference's but for rays near a flip (the minimum within
 * eps of 0, or the decision changing within 1e-5 of the radius), which may
 * go either way; a hit within 1e-4 texels of an edge between cells of
 * different slope (two normals) is not compared, only counted; a miss must
 * be NaN. An LOD hit over a void cell has no level-0 surface: the stage
 * starts its rays from the hit's own (LOD) surface, the height and gradient
 * the ray cast wrote, and so does the reference there.
 * Analytic cases: a plane (flat and tilted) is never occluded (exactly 1); a
 * trench 4 cells wide and D deep with one-cell ramps: from its floor a ray
 * is blocked iff its rise over the run to the nearer ramp's top is at most
 * D (known per direction of the set), and with a radius shorter than the
 * way to the ramps nothing is; the shade stage's ambient term is the AO's
 * fraction (sun below the terrain: ambient light alone). Both height formats,
 * hills with voids, and a crop of a real SRTM tile. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "test.h"
#include "testlib.h"

#define GOLDEN_ANGLE 2.39996322972865332

/* The heights the device holds (tl_device_grid: row 0 south). */
typedef struct grid {
    const float *z;
    int W, H;
    double sx, sy, zmin, zmax;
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

/* kernels/ao.cl's tb_ao_rotation, in double. */
static double ao_rotation(unsigned pix)
{
    uint32_t x = pix;
    x ^= x >> 16;
    x *= 0x7feb352du;
    x ^= x >> 15;
    x *= 0x846ca68bu;
    x ^= x >> 16;
    return (double)(x >> 8) * (2 * M_PI / 16777216.0);
}

/* Direction k of n around the unit normal nrm (world), for rotation rot. */
static void ao_direction(int k, int n, double rot, const double nrm[3], double out[3])
{
    double uk = (k + 0.5) / n, rr = sqrt(uk), lz = sqrt(1 - uk), phi = k * GOLDEN_ANGLE + rot;
    double nx = nrm[0], ny = nrm[1], nz = nrm[2];
    double ka = 1 / (1 + nz), kb = -nx * ny * ka;
    double t1[3] = {1 - nx * nx * ka, kb, -nx}, t2[3] = {kb, 1 - ny * ny * ka, -ny};
    for (int i = 0; i < 3; i++) out[i] = rr * cos(phi) * t1[i] + rr * sin(phi) * t2[i] + lz * nrm[i];
}

/* The minimum over t in [0, t_end] of the height of o + t d (grid space)
 * above the surface, walking every cell it crosses: +inf if it crosses no
 * cell with four valid corners. */
static double min_clearance(const grid *g, const double o[3], const double d[3], double t_end)
{
    int cw0 = g->W - 1, ch0 = g->H - 1;
    double u = o[0], v = o[1];
    int a = (int)floor(u), c = (int)floor(v);
    if (d[0] < 0 && a == u) a--;
    if (d[1] < 0 && c == v) c--;
    a = clampi(a, 0, cw0 - 1);
    c = clampi(c, 0, ch0 - 1);
    double t = 0, gmin = INFINITY;
    for (;;) {
        double tu = d[0] > 0 ? (a + 1 - u) / d[0] : d[0] < 0 ? (a - u) / d[0] : INFINITY;
        double tv = d[1] > 0 ? (c + 1 - v) / d[1] : d[1] < 0 ? (c - v) / d[1] : INFINITY;
        double tn = fmin(fmin(tu, tv), fmax(t_end, t));
        double h[4];
        if (cell_corners(g, a, c, h)) {
            double s0 = u - a, q0 = v - c, ds = d[0], dq = d[1];
            double bb = h[1] - h[0], cc = h[2] - h[0], ee = h[0] - h[1] - h[2] + h[3];
            double k0 = o[2] - (h[0] + bb * s0 + cc * q0 + ee * s0 * q0);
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
        if (tn >= t_end) break;
        if (tu <= tv) a += d[0] > 0 ? 1 : -1;
        if (tv <= tu) c += d[1] > 0 ? 1 : -1;
        if (a < 0 || a >= cw0 || c < 0 || c >= ch0) break;
        t = tn;
    }
    return gmin;
}

typedef struct ref_ao {
    int skip;      /* not compared: 1 on an edge between cells of different slope, 2 in a void cell with no own surface */
    int own;       /* an LOD hit over a void cell, started from its own surface */
    int unblocked; /* rays the reference finds unblocked, near ones excluded */
    int near;      /* rays within rounding of a flip */
} ref_ao;

/* The reference for a hit at grid point (u, v) of pixel pix seen along the
 * world direction wd; reach and zabs as the stage's eps rule. own: the hit's
 * own surface as the ray cast wrote it (height above zref, gradient per grid
 * unit in u and v), which the stage starts from where level 0 has none. */
static ref_ao ref_pixel(const grid *g, double u, double v, unsigned pix, const double wd[3], int n, double radius,
                        double reach, double zabs, const float own[3])
{
    ref_ao r = {0};
    int cw0 = g->W - 1, ch0 = g->H - 1;
    u = fmin(fmax(u, 0), cw0);
    v = fmin(fmax(v, 0), ch0);
    int ha = clampi((int)floor(u), 0, cw0 - 1), hc = clampi((int)floor(v), 0, ch0 - 1);
    double z0 = NAN, gx = 0, gy = 0;
    int first = 1;
    for (int c = hc - 1; c <= hc + 1; c++)
        for (int a = ha - 1; a <= ha + 1; a++) {
            double h[4];
            if (a < 0 || c < 0 || a >= cw0 || c >= ch0 || !cell_corners(g, a, c, h)) continue;
            double s = u - a, q = v - c;
            if (s < -1e-4 || s > 1 + 1e-4 || q < -1e-4 || q > 1 + 1e-4) continue;
            s = fmin(fmax(s, 0), 1);
            q = fmin(fmax(q, 0), 1);
            double ax = ((h[1] - h[0]) * (1 - q) + (h[3] - h[2]) * q) / g->sx;
            double ay = ((h[2] - h[0]) * (1 - s) + (h[3] - h[1]) * s) / g->sy;
            if (a == ha && c == hc) {
                z0 = (h[0] * (1 - s) + h[1] * s) * (1 - q) + (h[2] * (1 - s) + h[3] * s) * q;
                gx = ax;
                gy = ay;
            }
            if (!first && (fabs(ax - gx) > 1e-6 * (1 + fabs(gx)) || fabs(ay - gy) > 1e-6 * (1 + fabs(gy)))) r.skip = 1;
            if (a == ha && c == hc) first = 0;
        }
    if (isnan(z0) || first) {
        if (!own || isnan(own[0])) {
            r.skip = 2;
            return r;
        }
        z0 = own[0];
        gx = own[1] / g->sx;
        gy = own[2] / g->sy;
        r.own = 1;
        r.skip = 0; /* one patch, the LOD's: no edge between slopes */
    }
    double il = 1 / sqrt(gx * gx + gy * gy + 1), nrm[3] = {-gx * il, -gy * il, il};
    if (wd[0] * nrm[0] + wd[1] * nrm[1] + wd[2] * nrm[2] >= 0) { /* the underside: not cast */
        r.unblocked = n;
        return r;
    }
    double eps = 1e-5 * (zabs + reach * (1 + sqrt(gx * gx + gy * gy)));
    double o[3] = {u, v, z0 + eps}, rot = ao_rotation(pix);
    for (int k = 0; k < n; k++) {
        double w[3];
        ao_direction(k, n, rot, nrm, w);
        double d[3] = {w[0] / g->sx, w[1] / g->sy, w[2]};
        /* Beyond the terrain box's top (its bottom, lowered by eps as the
         * stage's) nothing blocks it. */
        double tz = d[2] > 0 ? (g->zmax - o[2]) / d[2] : d[2] < 0 ? (g->zmin - eps - o[2]) / d[2] : INFINITY;
        double lo = min_clearance(g, o, d, fmin(fmax(tz, 0), radius * (1 - 1e-5)));
        double hi = min_clearance(g, o, d, fmin(fmax(tz, 0), radius * (1 + 1e-5)));
        if ((lo > 0) != (hi > 0) || fabs(lo) < 0.5 * eps) r.near++;
        else r.unblocked += lo > 0;
    }
    return r;
}

typedef struct counts {
    long hits, skipped, over_void, own, occluded, bad, rays_near;
    double ao_sum;
} counts;

/* Renders cam and compares the AO with the reference pixel by pixel. */
static counts check_frame(tb_renderer *r, const tb_dem *dem, const tb_camera *cam, tb_method m, int no_lod,
                          const char *what)
{
    tb_error err = {0};
    tb_render_params p = {.method = m, .tau = 16, .lod_factor = 4, .no_lod = no_lod, .march_step = 1};
    tb_sun_direction(315, 45, p.sun);
    tb_frame_stats st;
    CHECK(tb_renderer_frame(r, cam, &p, &st, &err) == TB_OK);
    size_t npix = (size_t)cam->w * cam->h;
    float *depth = malloc(npix * sizeof *depth), *ao = malloc(npix * sizeof *ao);
    CHECK(depth && ao);
    CHECK(tb_renderer_read(r, NULL, depth, NULL, &err) == TB_OK);
    CHECK(tb_renderer_read_ao(r, ao, &err) == TB_OK);
    float *surf = tl_read_surf(r); /* written whenever AO is on */
    tb_frame_consts fc = tl_read_view(r);
    ref_camera rc = tl_to_ref_camera(cam);
    const tb_terrain *t = &r->terrain;
    float *z = tl_device_grid(dem, t);
    grid g = {z, t->W, t->H, t->sx, t->sy, t->zmin, t->zmax};
    double zabs = fmax(fabs(t->zmin), fabs(t->zmax));
    int n = r->ao.rays;
    double radius = r->ao.radius;
    counts k = {0};
    for (int py = 0; py < cam->h; py++)
        for (int px = 0; px < cam->w; px++) {
            size_t i = (size_t)py * cam->w + px;
            if (!isfinite(depth[i])) {
                if (!isnan(ao[i]) && k.bad++ < 3) printf("  %s: pixel (%d, %d) missed but its AO is %g\n", what, px, py, ao[i]);
                continue;
            }
            k.hits++;
            double o[3], d[3];
            ref_pixel_ray(&rc, t->sx, t->sy, px, py, o, d);
            double u = o[0] + depth[i] * d[0], v = o[1] + depth[i] * d[1];
            double t0 = tl_ray_start(&fc, cam, px, py), th = depth[i] - t0;
            double reach = fabs(th) + fabs(o[0] + t0 * d[0]) * t->sx + fabs(o[1] + t0 * d[1]) * t->sy;
            double wd[3] = {d[0] * t->sx, d[1] * t->sy, d[2]};
            float own[3] = {surf[i], surf[npix + i], surf[2 * npix + i]};
            ref_ao want = ref_pixel(&g, u, v, (unsigned)i, wd, n, radius, reach, zabs, own);
            k.own += want.own;
            if (want.skip) {
                k.skipped += want.skip == 1;
                k.over_void += want.skip == 2;
                continue;
            }
            double got = ao[i] * n; /* an exact count / n: within rounding of an integer */
            k.ao_sum += ao[i];
            k.occluded += ao[i] < 1;
            k.rays_near += want.near;
            if (!(got >= want.unblocked - 1e-3 && got <= want.unblocked + want.near + 1e-3)) {
                if (k.bad++ < 5)
                    printf("  %s: pixel (%d, %d) at (%.4f, %.4f): %g of %d rays unblocked, reference %d (+%d near)\n",
                           what, px, py, u, v, got, n, want.unblocked, want.near);
            }
        }
    printf("%-30s %-6s %-5s %dx%d, %d rays, radius %g: %ld hits (%ld on slope edges), %ld occluded, mean AO %.4f, "
           "%ld rays near a flip, %ld bad%s\n",
           what, tb_method_name(m), no_lod ? "exact" : "lod", cam->w, cam->h, n, radius, k.hits, k.skipped,
           k.occluded, k.ao_sum / fmax(1, k.hits - k.skipped - k.over_void), k.rays_near, k.bad,
           k.over_void ? " (LOD hits over void cells without a surface not compared)" : "");
    if (k.own) printf("  %ld LOD hits over void cells, compared from their own surface\n", k.own);
    if (no_lod) CHECK_INT_EQ(k.over_void + k.own, 0);
    CHECK_INT_EQ(k.over_void, 0); /* the ray cast writes every hit's surface */
    CHECK_INT_EQ(k.bad, 0);
    CHECK_LE(k.skipped, 0.05 * k.hits + 5);
    free(z);
    free(surf);
    free(depth);
    free(ao);
    return k;
}

static void open_renderer(tb_renderer *r, tb_cl *cl, const tb_dem *dem, double s[3], tb_heights heights, int rays,
                          double radius)
{
    tb_error err = {0};
    tb_shade_opts so = {.ao_rays = rays, .ao_radius = radius};
    if (tb_renderer_init_with(r, cl, dem, s[0], s[1], s[2], &(tb_renderer_opts){.shade = &so, .heights = heights},
                              &err) != TB_OK) {
        printf("renderer: %s\n", err.msg);
        exit(1);
    }
}

/* A camera straight above (x, y), up = north. */
static tb_camera camera_above(double x, double y, double z, int w, int h, double fov)
{
    tb_camera c = {.eye = {x, y, z}, .at = {x, y, 0}, .up = {0, 1, 0}, .fov = fov, .w = w, .h = h};
    return c;
}

static void dem_fill(tb_dem *dem, int W, int H, const char *name, double sx, double sy)
{
    tb_error err = {0};
    CHECK(tb_dem_alloc(dem, W, H, name, &err) == TB_OK);
    dem->sx = sx;
    dem->sy = sy;
    dem->sz = 1;
}

/* A plane is never occluded: AO exactly 1 at every hit, flat and tilted. */
static void test_plane(tb_cl *cl)
{
    const int N = 97;
    for (int tilt = 0; tilt < 2; tilt++) {
        tb_dem dem;
        dem_fill(&dem, N, N, "plane", 10, 10);
        for (int rr = 0; rr < N; rr++)
            for (int c = 0; c < N; c++) dem.h[(size_t)rr * N + c] = tilt ? (float)(0.5 * c + 3 * rr + 100) : 100.0f;
        tb_dem_update_stats(&dem);
        tb_renderer r;
        double s[3] = {10, 10, 1};
        open_renderer(&r, cl, &dem, s, TB_HEIGHTS_AUTO, 16, 300);
        tb_camera cams[2] = {camera_above(480, 480, 3000, 96, 80, 40), tl_camera_orbit(&dem, 10, 10, 1, 30, 20, 0.6, 120, 72)};
        for (int ci = 0; ci < 2; ci++) {
            counts k = check_frame(&r, &dem, &cams[ci], TB_METHOD_BOXES, 1, tilt ? "tilted plane" : "flat plane");
            CHECK_GE(k.hits, 1000);
            CHECK_INT_EQ(k.occluded, 0);
        }
        tb_renderer_release(&r);
        tb_dem_free(&dem);
    }
}

/* A trench along y (grid space: columns 18 to 22 at 0, columns up to 17
 * and from 23 at D, one-cell ramps between; sx = sy = 1): from the floor at
 * u a ray going -x (+x) with world direction w is blocked iff its rise over
 * the run to the ramp's top, u - 17 (23 - u), is at most D (both the ray
 * and the ramp are linear in x there, and beyond the top the plateau is
 * flat). Rays within 1e-3 of that flip are not counted. A radius of 0.9
 * reaches no ramp from u in [19, 21]: AO 1 there. With the sun straight
 * below (no direct light on the floor), the shaded colour is the ambient
 * light times the AO. */
static void test_trench(tb_cl *cl, tb_heights heights, const char *fmt)
{
    const int W = 41, H = 121;
    const double D = 6;
    tb_dem dem;
    dem_fill(&dem, W, H, "trench", 1, 1);
    for (int rr = 0; rr < H; rr++)
        for (int c = 0; c < W; c++) dem.h[(size_t)rr * W + c] = c >= 18 && c <= 22 ? 0.0f : (float)D;
    tb_dem_update_stats(&dem);
    double s[3] = {1, 1, 1};
    tb_error err = {0};
    for (int pass = 0; pass < 2; pass++) {
        double radius = pass ? 0.9 : 60;
        tb_renderer r;
        open_renderer(&r, cl, &dem, s, heights, 16, radius);
        CHECK_INT_EQ(r.terrain.z16, heights == TB_HEIGHTS_AUTO);
        tb_camera cam = camera_above(20, 60, 60, 64, 48, 8);
        char what[64];
        snprintf(what, sizeof what, "trench, %s, radius %g", fmt, radius);
        check_frame(&r, &dem, &cam, TB_METHOD_BOXES, 1, what);
        size_t npix = (size_t)cam.w * cam.h;
        float *depth = malloc(npix * sizeof *depth), *ao = malloc(npix * sizeof *ao);
        CHECK(depth && ao);
        CHECK(tb_renderer_read(&r, NULL, depth, NULL, &err) == TB_OK);
        CHECK(tb_renderer_read_ao(&r, ao, &err) == TB_OK);
        ref_camera rc = tl_to_ref_camera(&cam);
        long floor_px = 0, wrong = 0, partial = 0;
        for (int py = 0; py < cam.h; py++)
            for (int px = 0; px < cam.w; px++) {
                size_t i = (size_t)py * cam.w + px;
                double o[3], d[3];
                ref_pixel_ray(&rc, 1, 1, px, py, o, d);
                double u = o[0] + depth[i] * d[0];
                if (!isfinite(depth[i]) || u < 18.2 || u > 21.8) continue;
                if (pass && (u < 19 || u > 21)) continue;
                floor_px++;
                int want = 0, near = 0;
                double rot = ao_rotation((unsigned)i), nrm[3] = {0, 0, 1};
                for (int k = 0; k < 16; k++) {
                    double w[3];
                    ao_direction(k, 16, rot, nrm, w);
                    double run = w[0] < 0 ? u - 17 : 23 - u, rise = w[2] / fabs(w[0]) * run;
                    /* Where it reaches the floor's edge (the ramp's foot). */
                    double edge_t = (w[0] < 0 ? u - 18 : 22 - u) / fabs(w[0]);
                    int blocked = rise <= D && (!pass || edge_t < radius);
                    if (fabs(rise - D) < 1e-3 || (pass && fabs(edge_t - radius) < 1e-3)) near++;
                    else want += !blocked;
                }
                double got = ao[i] * 16;
                if (!(got >= want - 1e-3 && got <= want + near + 1e-3) && wrong++ < 3)
                    printf("  trench %s: pixel (%d, %d) at u %.4f: %g of 16 unblocked, analytic %d (+%d near)\n", fmt,
                           px, py, u, got, want, near);
                partial += ao[i] < 1;
            }
        printf("trench %s, radius %g: %ld floor pixels, %ld occluded, %ld disagree with the analytic count\n", fmt,
               radius, floor_px, partial, wrong);
        CHECK_GE(floor_px, 200);
        CHECK_INT_EQ(wrong, 0);
        if (pass) CHECK_INT_EQ(partial, 0);
        else CHECK_GE(partial, floor_px / 2);
        if (!pass) {
            /* The ambient term: the sun straight down lights no floor, so
             * the colour is the unlit colour times 0.25 AO; a renderer
             * without AO gives it times 0.25. */
            uint8_t *with = malloc(npix * 4), *without = malloc(npix * 4);
            CHECK(with && without);
            tb_render_params p = {.method = TB_METHOD_BOXES, .tau = 16, .lod_factor = 4, .no_lod = 1,
                                  .march_step = 1, .sun = {0, 0, -1}};
            tb_frame_stats st;
            CHECK(tb_renderer_frame(&r, &cam, &p, &st, &err) == TB_OK);
            CHECK(tb_renderer_read(&r, with, NULL, NULL, &err) == TB_OK);
            CHECK(tb_renderer_read_ao(&r, ao, &err) == TB_OK);
            tb_renderer plain;
            open_renderer(&plain, cl, &dem, s, heights, 0, 0);
            CHECK(plain.ao.k == NULL);
            CHECK(tb_renderer_frame(&plain, &cam, &p, &st, &err) == TB_OK);
            CHECK(tb_renderer_read(&plain, without, NULL, NULL, &err) == TB_OK);
            long dark = 0, off = 0;
            for (size_t i = 0; i < npix; i++) {
                if (!isfinite(depth[i])) continue;
                for (int ch = 0; ch < 3; ch++) {
                    double want = ao[i] * without[4 * i + ch];
                    if (fabs(with[4 * i + ch] - want) > 1.01 && off++ < 3)
                        printf("  trench %s: pixel %zu channel %d: %d with AO %g, %d without\n", fmt, i, ch,
                               with[4 * i + ch], ao[i], without[4 * i + ch]);
                }
                dark += ao[i] < 0.8 && with[4 * i + 1] + 3 < without[4 * i + 1];
            }
            printf("trench %s: shading: %ld pixels darker by the AO, %ld channels off\n", fmt, dark, off);
            CHECK_INT_EQ(off, 0);
            CHECK_GE(dark, 100);
            tb_renderer_release(&plain);
            free(with);
            free(without);
        }
        free(depth);
        free(ao);
        tb_renderer_release(&r);
    }
    tb_dem_free(&dem);
}

/* Rolling hills with voids (float heights), two views, exact and LOD hits. */
static void test_hills(tb_cl *cl)
{
    tb_dem dem;
    tl_dem_hills(&dem, 201, 161, 60, 37, 5);
    double s[3] = {30, 30, 1};
    tb_renderer r;
    open_renderer(&r, cl, &dem, s, TB_HEIGHTS_AUTO, 16, 400);
    CHECK_INT_EQ(r.terrain.z16, 0);
    tb_camera c1 = tl_camera_orbit(&dem, 30, 30, 1, 20, 35, 0.7, 96, 72);
    tb_camera c2 = tl_camera_orbit(&dem, 30, 30, 1, 200, 10, 0.5, 101, 53);
    counts k = check_frame(&r, &dem, &c1, TB_METHOD_BOXES, 1, "hills, float");
    CHECK_GE(k.occluded, k.hits / 10);
    check_frame(&r, &dem, &c2, TB_METHOD_BOXES, 1, "hills, float");
    k = check_frame(&r, &dem, &c2, TB_METHOD_MAXMIP, 0, "hills, float, LOD hits");
    CHECK_GE(k.own, 50); /* the frame this is for: LOD hits over void cells (213 when written) */
    tb_renderer_release(&r);
    tb_dem_free(&dem);
}

/* A 241 x 241 crop of an SRTM tile: 16-bit heights (its default) and float32. */
static void test_srtm(tb_cl *cl)
{
    tb_dem full, dem;
    if (!tl_dem_shared(&full, "srtm3_california/N36W117.hgt")) exit(1); /* a skip is a failure */
    const int n = 241, r0 = 600, c0 = 500;
    dem_fill(&dem, n, n, "N36W117 crop", full.sx, full.sy);
    dem.sz = full.sz;
    for (int rr = 0; rr < n; rr++)
        memcpy(dem.h + (size_t)rr * n, full.h + (size_t)(r0 + rr) * full.width + c0, n * sizeof *dem.h);
    tb_dem_update_stats(&dem);
    for (int f = 0; f < 2; f++) {
        tb_heights hf = f ? TB_HEIGHTS_FLOAT : TB_HEIGHTS_AUTO;
        tb_renderer r;
        double s[3] = {dem.sx, dem.sy, dem.sz};
        open_renderer(&r, cl, &dem, s, hf, 16, 0); /* the default radius */
        CHECK_INT_EQ(r.terrain.z16, !f);
        CHECK_NEAR(r.ao.radius, fmax((n - 1) * dem.sx, (n - 1) * dem.sy) / 32, 1e-3 * r.ao.radius);
        tb_camera cam = tl_camera_orbit(&dem, dem.sx, dem.sy, dem.sz, 160, 30, 0.6, 80, 60);
        counts k = check_frame(&r, &dem, &cam, TB_METHOD_BOXES, 1, f ? "N36W117 crop, float32" : "N36W117 crop, int16");
        CHECK_GE(k.occluded, k.hits / 50);
        tb_renderer_release(&r);
    }
    tb_dem_free(&dem);
    tb_dem_free(&full);
}

int main(void)
{
    tb_cl cl;
    tl_open_device(&cl);
    test_plane(&cl);
    test_trench(&cl, TB_HEIGHTS_AUTO, "int16");
    test_trench(&cl, TB_HEIGHTS_FLOAT, "float32");
    test_hills(&cl);
    test_srtm(&cl);
    tb_cl_close(&cl);
    return 0;
}
