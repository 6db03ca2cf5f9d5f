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
 * at the hit point, from the host's grid.
 * The default look (smooth) takes the gradient from Horn's 3x3 differences
 * at the hit cell's four samples (one-sided at the DEM's edge), interpolated
 * bilinearly at the hit, from the host's grid in double; the patch's own
 * (surf) where a void is among them, and lit on the side of the patch the
 * ray sees, which on a grazing crest the smooth normal can get wrong. The
 * flat look (--shading flat) takes surf's gradient. A texture's bilinear colour (texel per sample or per
 * cell) replaces the ramp's; fog mixes the colour into the sky's by
 * 1 - 2^(-depth / dist). Both height formats (int16, float32) are seen. */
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

/* How a renderer shades, for the reference. */
typedef struct look {
    int smooth;
    const tb_texture *tex; /* north-first rows; cells: a texel per cell */
    double fog;            /* 0: none */
} look;

/* The shaded colour in [0, 1] (before rounding) with gradient (gs, gq) per
 * grid unit at the hit, lit on the side of the patch (ps, pq, its own
 * gradient) that the ray sees, base the surface's own colour (NULL: the
 * ramp). */
static void reference_rgb(const ref_camera *rc, const tb_terrain *t, const double sun[3], int px, int py, float depth,
                          float zh, double gs, double gq, double ps, double pq, const double *base, double fog,
                          double c[3])
{
    double o[3], d[3];
    ref_pixel_ray(rc, t->sx, t->sy, px, py, o, d);
    double dw[3] = {d[0] * t->sx, d[1] * t->sy, d[2]}; /* unit, world */
    double k = clamp01(dw[2]);
    double sky[3] = {mixd(0.78, 0.36, k), mixd(0.86, 0.55, k), mixd(0.94, 0.84, k)};
    if (isfinite(depth)) {
        double n[3] = {-gs / t->sx, -gq / t->sy, 1};
        double nl = sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
        for (int i = 0; i < 3; i++) n[i] /= nl;
        if (dw[2] - ps / t->sx * dw[0] - pq / t->sy * dw[1] > 0)
            for (int i = 0; i < 3; i++) n[i] = -n[i];
        double e = t->zmax > t->zmin ? clamp01((zh - t->zmin) / (t->zmax - t->zmin)) : 0.5;
        double lambert = fmax(n[0] * sun[0] + n[1] * sun[1] + n[2] * sun[2], 0);
        double lit = 0.25 + 0.75 * lambert;
        double b[3] = {ramp(e, 0.23, 0.48, 0.55, 0.95), ramp(e, 0.38, 0.42, 0.53, 0.95),
                       ramp(e, 0.17, 0.28, 0.50, 0.97)};
        for (int i = 0; i < 3; i++) c[i] = (base ? base[i] : b[i]) * lit;
    } else {
        for (int i = 0; i < 3; i++) c[i] = sky[i];
    }
    if (fog > 0) {
        double f = 1 - pow(2, -(double)depth / fog); /* 1 on a miss */
        for (int i = 0; i < 3; i++) c[i] = mixd(c[i], sky[i], f);
    }
}

static void reference_colour(const ref_camera *rc, const tb_terrain *t, const double sun[3], int px, int py,
                             float depth, float zh, float hs, float hq, int rgb[3])
{
    double c[3];
    reference_rgb(rc, t, sun, px, py, depth, zh, hs, hq, hs, hq, NULL, 0, c);
    for (int k = 0; k < 3; k++) rgb[k] = to_byte(c[k]);
}

/* Horn's gradient at sample (i, j) of the device grid g (row 0 south): the
 * (1, 2, 1)-weighted differences of the neighbouring columns (rows), over
 * their index span, indices clamped to the grid (one-sided at the edge).
 * NaN when a void is among the nine. */
static void horn(const float *g, int W, int H, int i, int j, double *gx, double *gy)
{
    int xl = i > 0 ? i - 1 : 0, xr = i < W - 1 ? i + 1 : W - 1;
    int yd = j > 0 ? j - 1 : 0, yu = j < H - 1 ? j + 1 : H - 1;
#define G(x, y) ((double)g[(size_t)(y) * W + (x)])
    *gx = ((G(xr, yd) + 2 * G(xr, j) + G(xr, yu)) - (G(xl, yd) + 2 * G(xl, j) + G(xl, yu))) / (4.0 * (xr - xl));
    *gy = ((G(xl, yu) + 2 * G(i, yu) + G(xr, yu)) - (G(xl, yd) + 2 * G(i, yd) + G(xr, yd))) / (4.0 * (yu - yd));
#undef G
}

/* Bilinear of v[b][a] (corner (a, b)) at (s, q). */
static double bilin(double v00, double v10, double v01, double v11, double s, double q)
{
    return (v00 * (1 - s) + v10 * s) * (1 - q) + (v01 * (1 - s) + v11 * s) * q;
}

/* The texture's bilinear colour at grid point (u, v): texel (c, r) of the
 * north-first image centred on grid (c + off, H_t - 1 - r + off), off 0.5
 * for a texel per cell; clamped to the edge texels. */
static void texture_at(const tb_texture *tx, double u, double v, double rgb[3])
{
    double off = tx->cells ? 0.5 : 0;
    double tu = fmin(fmax(u - off, 0), tx->w - 1), tv = fmin(fmax(v - off, 0), tx->h - 1);
    int i = (int)fmin(floor(tu), tx->w > 1 ? tx->w - 2 : 0), j = (int)fmin(floor(tv), tx->h > 1 ? tx->h - 2 : 0);
    int i1 = tx->w > 1 ? i + 1 : i, j1 = tx->h > 1 ? j + 1 : j;
    double s = tu - i, q = tv - j;
#define T(x, y, k) (tx->rgb[3 * ((size_t)(tx->h - 1 - (y)) * tx->w + (x)) + (k)] / 255.0)
    for (int k = 0; k < 3; k++) rgb[k] = bilin(T(i, j, k), T(i1, j, k), T(i, j1, k), T(i1, j1, k), s, q);
#undef T
}

/* The reference colour of the look lk at grid point (u, v) of a hit in cell
 * (a, c) at (s, q) in it (for a miss, any). */
static void look_colour(const look *lk, const float *g, const ref_camera *rc, const tb_terrain *t, const double sun[3],
                        int px, int py, float depth, float zh, float hs, float hq, int a, int c, double s, double q,
                        int rgb[3], int *crest)
{
    double gs = hs, gq = hq;
    if (lk->smooth && isfinite(depth)) {
        double gx[4], gy[4];
        for (int k = 0; k < 4; k++) horn(g, t->W, t->H, a + (k & 1), c + (k >> 1), &gx[k], &gy[k]);
        double bs = bilin(gx[0], gx[1], gx[2], gx[3], s, q), bq = bilin(gy[0], gy[1], gy[2], gy[3], s, q);
        if (!isnan(bs) && !isnan(bq)) gs = bs, gq = bq; /* else a void: the patch's */
    }
    /* Whether the smooth normal faces the other way along the ray than the
     * patch's: a grazing hit on a crest, where the side must be the patch's. */
    double o[3], d[3];
    ref_pixel_ray(rc, t->sx, t->sy, px, py, o, d);
    double dz = d[2], ex = d[0] * t->sx, ey = d[1] * t->sy; /* world direction */
    *crest = isfinite(depth) && (dz - gs / t->sx * ex - gq / t->sy * ey > 0) != (dz - hs / t->sx * ex - hq / t->sy * ey > 0);
    double base[3], col[3];
    if (lk->tex) texture_at(lk->tex, a + s, c + q, base);
    reference_rgb(rc, t, sun, px, py, depth, zh, gs, gq, hs, hq, lk->tex ? base : NULL, lk->fog, col);
    for (int k = 0; k < 3; k++) rgb[k] = to_byte(col[k]);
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

static long check_view(tb_renderer *r, const tb_dem *dem, const look *lk, const tb_camera *cam, tb_method m,
                       int no_lod, const char *what)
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
    float *depth = malloc(n * sizeof *depth);
    CHECK(rgba && depth);
    CHECK(tb_renderer_read(r, rgba, depth, NULL, &err) == TB_OK);
    float *surf = tl_read_surf(r);
    tb_frame_consts fc = tl_read_view(r);
    double sun[3] = {fc.sun.s[0], fc.sun.s[1], fc.sun.s[2]};
    ref_camera rc = tl_to_ref_camera(cam);
    float *grid = tl_device_grid(dem, &r->terrain);
    long hits = 0, off1 = 0, bad = 0, worst = 0, bad_surf = 0, unlike_flat = 0, crests = 0;
    for (int py = 0; py < cam->h; py++)
        for (int px = 0; px < cam->w; px++) {
            size_t i = (size_t)py * cam->w + px;
            int want[3], flat[3];
            reference_colour(&rc, &r->terrain, sun, px, py, depth[i], surf[i], surf[n + i], surf[2 * n + i], flat);
            memcpy(want, flat, sizeof want);
            hits += isfinite(depth[i]) != 0;
            int pixel_bad = rgba[4 * i + 3] != 255, best = 256, crest = 0;
            if (lk->smooth || lk->tex || lk->fog > 0) {
                /* The hit's cell; on a cell's edge (within float32's error
                 * of the hit point) either side's, the best match. */
                double o[3], d[3], t = isfinite(depth[i]) ? depth[i] : 0, eps = 1e-3;
                ref_pixel_ray(&rc, r->terrain.sx, r->terrain.sy, px, py, o, d);
                double u = fmin(fmax(o[0] + t * d[0], 0), dem->width - 1);
                double v = fmin(fmax(o[1] + t * d[1], 0), dem->height - 1);
                for (int c = (int)floor(v) - 1; c <= (int)floor(v) + 1; c++)
                    for (int a = (int)floor(u) - 1; a <= (int)floor(u) + 1; a++) {
                        if (a < 0 || c < 0 || a >= dem->width - 1 || c >= dem->height - 1) continue;
                        double s = u - a, q = v - c;
                        if (s < -eps || s > 1 + eps || q < -eps || q > 1 + eps) continue;
                        int cand[3], dmax = 0, cc;
                        look_colour(lk, grid, &rc, &r->terrain, sun, px, py, depth[i], surf[i], surf[n + i],
                                    surf[2 * n + i], a, c, fmin(fmax(s, 0), 1), fmin(fmax(q, 0), 1), cand, &cc);
                        for (int k = 0; k < 3; k++) {
                            int dv = abs((int)rgba[4 * i + k] - cand[k]);
                            if (dv > dmax) dmax = dv;
                        }
                        if (dmax < best) best = dmax, crest = cc, memcpy(want, cand, sizeof want);
                    }
                unlike_flat += memcmp(want, flat, sizeof want) != 0;
                crests += crest;
            }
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
    printf("%-30s %-6s %-6s %-10s %-5s %dx%d: %ld hits, %ld channels off by 1, %ld bad pixels (worst %ld), %ld bad "
           "surface, %ld unlike flat, %ld crests\n",
           what, tb_method_name(m), no_lod ? "exact" : "lod",
           lk->tex ? (lk->tex->cells ? "tex/cell" : "tex/sample") : lk->smooth ? "smooth" : lk->fog > 0 ? "fog" : "flat",
           r->terrain.z16 ? "int16" : "float",
           cam->w, cam->h, hits, off1, bad, worst, bad_surf, unlike_flat, crests);
    CHECK_INT_EQ(bad, 0);
    CHECK_INT_EQ(bad_surf, 0);
    /* Both branches of the formula are exercised. */
    CHECK_GE(hits, (long)n / 10);
    CHECK_GE((long)n - hits, (long)n / 10);
    /* A look other than flat changes a good part of the hits. */
    if (lk->smooth || lk->tex || lk->fog > 0) CHECK_GE(unlike_flat, hits / 10);
    free(rgba);
    free(depth);
    free(surf);
    free(grid);
    return crests;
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

/* A texture of w x h with texels no bilinear mix of neighbours can imitate
 * (a flipped row or a shifted column shows). */
static void make_texture(tb_texture *tx, int w, int h, int cells)
{
    tx->w = w;
    tx->h = h;
    tx->cells = cells;
    tx->rgb = malloc((size_t)w * h * 3);
    CHECK(tx->rgb != NULL);
    for (int r = 0; r < h; r++)
        for (int c = 0; c < w; c++) {
            uint8_t *p = tx->rgb + 3 * ((size_t)r * w + c);
            p[0] = (uint8_t)(c * 37 + r * 11);
            p[1] = (uint8_t)(r * 53 + (c / 3) * 7);
            p[2] = (uint8_t)((c ^ r) * 29);
        }
}

typedef struct view {
    double az, el, dist;
    int w, h;
    const char *what;
} view;

static const view VIEWS[] = {{20, 8, 0.7, 203, 97, "low, towards the horizon"},
                             {130, 20, 0.5, 160, 90, "oblique, from the north-east"},
                             {250, 3, 0.3, 17, 33, "grazing, a 17-pixel row"}};

/* Every view, both methods of the level map, exact and with LOD. */
static void check_look(tb_cl *cl, const tb_dem *dem, double sz, const look *lk, int nviews, int want_z16)
{
    tb_error err = {0};
    tb_shade_opts so = {.shading = lk->smooth ? TB_SHADING_SMOOTH : TB_SHADING_FLAT, .texture = lk->tex,
                        .fog = lk->fog};
    tb_renderer r;
    CHECK(tb_renderer_init_with(&r, cl, dem, 30, 30, sz, &(tb_renderer_opts){.shade = &so}, &err) == TB_OK);
    CHECK_INT_EQ(r.terrain.z16, want_z16);
    long crests = 0;
    for (int v = 0; v < nviews; v++) {
        tb_camera cam = tl_camera_orbit(dem, 30, 30, sz, VIEWS[v].az, VIEWS[v].el, VIEWS[v].dist, VIEWS[v].w, VIEWS[v].h);
        for (int exact = 0; exact < 2; exact++) {
            crests += check_view(&r, dem, lk, &cam, TB_METHOD_BOXES, exact, VIEWS[v].what);
            crests += check_view(&r, dem, lk, &cam, TB_METHOD_MAXMIP, exact, VIEWS[v].what);
        }
    }
    /* The smooth looks meet grazing hits on crests, whose side is the
     * patch's (the shade stage once took the smooth normal's: a dark pixel). */
    if (lk->smooth) CHECK_GE(crests, 1);
    tb_renderer_release(&r);
}

int main(void)
{
    test_sun_direction();
    tb_cl cl;
    tl_open_device(&cl);
    tb_error err = {0};
    tb_dem dem, dem16;
    tl_dem_hills(&dem, 401, 301, 60, 37, 11); /* with voids */
    /* The same rounded to integers: stored as int16 on the device, rendered
     * with sz 1.5 so that the decoding's scale zq matters. */
    tl_dem_hills(&dem16, 401, 301, 60, 37, 11);
    for (size_t i = 0; i < (size_t)dem16.width * dem16.height; i++) dem16.h[i] = rintf(dem16.h[i]);
    tb_dem_update_stats(&dem16);
    int nv = (int)(sizeof VIEWS / sizeof VIEWS[0]);
    /* The flat look, --shading flat: the patch's own gradient. */
    look flat = {0};
    check_look(&cl, &dem, 1, &flat, nv, 0);
    /* The default look: tb_renderer_init (no options) shades smooth. */
    look smooth = {.smooth = 1};
    {
        tb_renderer r;
        CHECK(tb_renderer_init(&r, &cl, &dem, 30, 30, 1, &err) == TB_OK);
        tb_camera cam = tl_camera_orbit(&dem, 30, 30, 1, VIEWS[1].az, VIEWS[1].el, VIEWS[1].dist, VIEWS[1].w,
                                        VIEWS[1].h);
        check_view(&r, &dem, &smooth, &cam, TB_METHOD_BOXES, 1, "default look: smooth");
        tb_renderer_release(&r);
    }
    check_look(&cl, &dem, 1, &smooth, nv, 0);
    check_look(&cl, &dem16, 1.5, &smooth, nv, 1);
    /* A texture of the DEM's size (a texel per sample) and one less each way
     * (a texel per cell), over the smooth look; over the flat look with fog
     * at a distance of about the scene's. */
    tb_texture ts, tc;
    make_texture(&ts, dem.width, dem.height, 0);
    make_texture(&tc, dem.width - 1, dem.height - 1, 1);
    look tex_s = {.smooth = 1, .tex = &ts}, tex_c = {.smooth = 1, .tex = &tc};
    check_look(&cl, &dem, 1, &tex_s, 2, 0);
    check_look(&cl, &dem16, 1.5, &tex_c, 2, 1);
    look fog = {.fog = 3000}, fog_tex = {.smooth = 1, .tex = &tc, .fog = 1500};
    check_look(&cl, &dem, 1, &fog, nv, 0);
    check_look(&cl, &dem16, 1.5, &fog_tex, 1, 1);
    tb_texture_free(&ts);
    tb_texture_free(&tc);
    tb_dem_free(&dem16);
    tb_dem_free(&dem);
    tb_cl_close(&cl);
    return 0;
}
