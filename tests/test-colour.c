#define _POSIX_C_SOURCE 200809L
/* Colour ramps and water (--color-ramp, --water-level). The parser against
 * entries written out by hand (percentages, commas, comments, nv, alpha, the
 * order a file gives), its errors naming the file and line, and the built-in
 * ramps' entries. Then the shade stage, built with a ramp file, nv and water,
 * against a double-precision reference written here: the ramp's heights from
 * the DEM's own samples (world heights, after --sz), linear interpolation
 * between the entries sorted here, the end colours beyond them, a step where
 * two entries share a height, lit as the default ramp is; nv's colour where a
 * missing ray crosses the DEM's lowest height inside the footprint; water
 * where the ray meets the plane z = Z inside the footprint before the
 * terrain, or hits at or below it, lit with a flat normal. Channels may
 * differ by one step of 255 (float32 against double, as in test-shade);
 * pixels within a hair of a class boundary (a footprint edge, the plane
 * against the hit, a step) may take either side, and there must be few. The
 * built-in terrain ramp must give test-shade's formula of the default look,
 * and depth maps must stay the terrain's. The colour checks run with
 * --shading flat (surf's gradient); test-shade checks the smooth look.
 * Fog over every class: the colour mixed into the sky's gradient by
 * 1 - 2^(-d / fog), d the distance of what the pixel shows. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "ramp.h"
#include "test.h"
#include "test_tmpdir.h"
#include "testlib.h"

static char dir[256];

static const char *write_ramp(const char *name, const char *text)
{
    static char path[512];
    snprintf(path, sizeof path, "%s/%s", dir, name);
    tb_test_write_bytes(path, text, strlen(text));
    return path;
}

/* Percentages, commas and tabs, comments, nv, alpha, unsorted, a step at 60. */
static const char *RAMP_TEXT = "# a test ramp\n"
                               "\n"
                               "90% 250,250,250   # snow, given first\n"
                               "10%\t20 60 20 255\n"
                               "nv 255 0 255\n"
                               "40, 200, 180, 40\n"
                               "  60 120 80 40 128\n"
                               "60 90 90 90\n"
                               "50% 160 120 60\n";

static void test_parse(void)
{
    tb_error err = {0};
    tb_ramp r;
    const char *path = write_ramp("test.ramp", RAMP_TEXT);
    CHECK(tb_ramp_load(path, &r, &err) == TB_OK);
    CHECK_INT_EQ(r.n, 6);
    const struct { double z; int pct; double rgb[3]; } want[6] = {
        {90, 1, {250, 250, 250}}, {10, 1, {20, 60, 20}}, {40, 0, {200, 180, 40}},
        {60, 0, {120, 80, 40}},   {60, 0, {90, 90, 90}}, {50, 1, {160, 120, 60}}};
    for (int i = 0; i < 6; i++) {
        CHECK_NEAR(r.e[i].z, want[i].z, 0);
        CHECK_INT_EQ(r.e[i].percent, want[i].pct);
        for (int k = 0; k < 3; k++) CHECK_NEAR(r.e[i].rgb[k], want[i].rgb[k], 0);
    }
    CHECK_INT_EQ(r.has_nv, 1);
    CHECK_NEAR(r.nv[0], 255, 0);
    CHECK_NEAR(r.nv[1], 0, 0);
    CHECK_NEAR(r.nv[2], 255, 0);
    /* Over [100, 300]: 10% = 120, 50% = 200, 90% = 280; sorted, the two at
     * 60 in the file's order. */
    double z[TB_RAMP_MAX], rgb[TB_RAMP_MAX][3];
    tb_ramp_resolve(&r, 100, 300, z, rgb);
    const double wz[6] = {40, 60, 60, 120, 200, 280};
    const double wr[6] = {200, 120, 90, 20, 160, 250};
    for (int i = 0; i < 6; i++) {
        CHECK_NEAR(z[i], wz[i], 1e-12);
        CHECK_NEAR(rgb[i][0], wr[i] / 255, 1e-15);
    }
    CHECK_NEAR(rgb[1][2], 40 / 255.0, 1e-15);
    CHECK_NEAR(rgb[2][2], 90 / 255.0, 1e-15);
    printf("ramp file: 6 entries and nv, percentages resolved and sorted\n");
}

static void expect_error(const char *name, const char *text, tb_status want, const char *needle)
{
    tb_error err = {0};
    tb_ramp r;
    const char *path = text ? write_ramp(name, text) : name;
    tb_status s = tb_ramp_load(path, &r, &err);
    if (s != want || !strstr(err.msg, needle)) {
        fprintf(stderr, "%s: status %d (want %d), message '%s' (want '%s' in it)\n", name, (int)s, (int)want,
                err.msg, needle);
        exit(1);
    }
    printf("  %s\n", err.msg);
}

static void test_errors(void)
{
    char needle[600];
    printf("ramp errors:\n");
    snprintf(needle, sizeof needle, "%s/few.ramp:2: fewer than 4 fields", dir);
    expect_error("few.ramp", "0 0 0 0\n10 20 30\n", TB_EFORMAT, needle);
    snprintf(needle, sizeof needle, "%s/word.ramp:3: a colour component", dir);
    expect_error("word.ramp", "# c\n0 0 0 0\n10 abc 30 40\n", TB_EFORMAT, needle);
    snprintf(needle, sizeof needle, "%s/big.ramp:1: a colour component", dir);
    expect_error("big.ramp", "10% 300 0 0\n", TB_EFORMAT, needle);
    snprintf(needle, sizeof needle, "%s/elev.ramp:1: the elevation", dir);
    expect_error("elev.ramp", "high 1 2 3\n", TB_EFORMAT, needle);
    snprintf(needle, sizeof needle, "%s/pct.ramp:1: the elevation", dir);
    expect_error("pct.ramp", "10%% 1 2 3\n", TB_EFORMAT, needle);
    snprintf(needle, sizeof needle, "%s/far.ramp:2: the elevation is outside", dir);
    expect_error("far.ramp", "0 1 2 3\n-2e12 1 2 3\n", TB_EFORMAT, needle);
    snprintf(needle, sizeof needle, "%s/many.ramp:1: more than 5", dir);
    expect_error("many.ramp", "10 1 2 3 4 5\n", TB_EFORMAT, needle);
    snprintf(needle, sizeof needle, "%s/nul.ramp:2: a NUL byte", dir);
    {
        char path[512];
        snprintf(path, sizeof path, "%s/nul.ramp", dir);
        tb_test_write_bytes(path, "0 1 2 3\n\0\xff 1 2 3\n", 17);
        expect_error(path, NULL, TB_EFORMAT, needle);
    }
    snprintf(needle, sizeof needle, "%s/name.ramp:3: unknown colour name 'rainbow' (known: white, black", dir);
    expect_error("name.ramp", "0 red\n# x\n10 rainbow\n", TB_EFORMAT, needle);
    snprintf(needle, sizeof needle, "%s/alpha.ramp:2: a colour component", dir);
    expect_error("alpha.ramp", "0 red\n10 blue 300\n", TB_EFORMAT, needle);
    snprintf(needle, sizeof needle, "%s/few2.ramp:1: fewer than 4 fields", dir);
    expect_error("few2.ramp", "10 20\n", TB_EFORMAT, needle);
    snprintf(needle, sizeof needle, "%s/empty.ramp: no colour entries", dir);
    expect_error("empty.ramp", "# nothing\nnv 0 0 0\n", TB_EFORMAT, needle);
    char missing[512];
    snprintf(missing, sizeof missing, "%s/missing.ramp", dir);
    snprintf(needle, sizeof needle, "%s: cannot open colour ramp", missing);
    expect_error(missing, NULL, TB_EIO, needle);
    expect_error("rainbow", NULL, TB_EUSAGE, "'rainbow' is neither a file nor a built-in ramp (terrain, gray");
}

/* The built-in ramps, entry by entry as written here; terrain is
 * kernels/shade.cl's fixed ramp (tb_ramp's arguments) times 255. */
/* Colour names in place of R G B, as gdaldem reads them (GDAL's table:
 * fractions 1, 0.75, 0.5, 0.25 of 255, truncated), any case, with an
 * optional alpha; GRASS's R:G:B. */
static void test_names(void)
{
    tb_error err = {0};
    tb_ramp r;
    const char *path = write_ramp("names.ramp", "0 white\n10 Red 128\n20 aqua\n30 GREY\n40 gray\n50 orange\n"
                                                "60 brown\n70 purple\n80 violet\n90 indigo\n100 black\n"
                                                "110 green\n120 blue\n130 yellow\n140 magenta\n150 cyan\n"
                                                "160 fuchsia\n170 255:127:0\nnv Blue\n");
    CHECK(tb_ramp_load(path, &r, &err) == TB_OK);
    const int want[18][3] = {{255, 255, 255}, {255, 0, 0},     {0, 191, 191},   {191, 191, 191}, {191, 191, 191},
                             {255, 127, 0},   {191, 127, 63},  {127, 0, 255},   {127, 0, 255},   {0, 127, 255},
                             {0, 0, 0},       {0, 255, 0},     {0, 0, 255},     {255, 255, 0},   {255, 0, 255},
                             {0, 255, 255},   {255, 0, 255},   {255, 127, 0}};
    CHECK_INT_EQ(r.n, 18);
    for (int i = 0; i < 18; i++) {
        CHECK_NEAR(r.e[i].z, 10 * i, 0);
        for (int k = 0; k < 3; k++) CHECK_NEAR(r.e[i].rgb[k], want[i][k], 0);
    }
    CHECK(r.has_nv && r.nv[0] == 0 && r.nv[1] == 0 && r.nv[2] == 255);
    printf("colour names: 18 entries as GDAL's table gives them\n");
}

static void test_builtins(void)
{
    tb_error err = {0};
    tb_ramp r;
    CHECK(tb_ramp_load("terrain", &r, &err) == TB_OK);
    const double pct[4] = {0, 40, 75, 100};
    const double c[3][4] = {{0.23, 0.48, 0.55, 0.95}, {0.38, 0.42, 0.53, 0.95}, {0.17, 0.28, 0.50, 0.97}};
    CHECK_INT_EQ(r.n, 4);
    for (int i = 0; i < 4; i++) {
        CHECK_INT_EQ(r.e[i].percent, 1);
        CHECK_NEAR(r.e[i].z, pct[i], 0);
        for (int k = 0; k < 3; k++) CHECK_NEAR(r.e[i].rgb[k], 255 * c[k][i], 1e-9);
    }
    CHECK(tb_ramp_load("gray", &r, &err) == TB_OK);
    CHECK_INT_EQ(r.n, 2);
    CHECK(r.e[0].percent && r.e[0].z == 0 && r.e[0].rgb[0] == 0 && r.e[1].z == 100 && r.e[1].rgb[2] == 255);
    CHECK(tb_ramp_load("elevation", &r, &err) == TB_OK);
    CHECK_INT_EQ(r.n, 7);
    CHECK(r.e[0].percent && r.e[0].z == 0 && r.e[6].z == 100 && r.e[6].rgb[0] == 255);
    CHECK(tb_ramp_load("bathy", &r, &err) == TB_OK);
    CHECK_INT_EQ(r.n, 8);
    /* Metres, not percentages; the shore is a step at 0 from pale blue to green. */
    CHECK(!r.e[0].percent && r.e[0].z == -6000 && r.e[3].z == 0 && r.e[4].z == 0);
    CHECK(r.e[3].rgb[2] == 230 && r.e[4].rgb[1] == 130);
    printf("built-in ramps: terrain, gray, elevation, bathy\n");
}

/* ---- the shade stage against the reference ---- */

typedef struct ref_entry {
    double z, rgb[3];
    int order;
} ref_entry;

static int by_height(const void *a, const void *b)
{
    const ref_entry *x = a, *y = b;
    return x->z < y->z ? -1 : x->z > y->z ? 1 : x->order - y->order;
}

static double mixd(double a, double b, double t)
{
    return a + (b - a) * t;
}

static double clamp01(double x)
{
    return x < 0 ? 0 : x > 1 ? 1 : x;
}

static int to_byte(double x)
{
    double v = floor(x * 255 + 0.5);
    return v < 0 ? 0 : v > 255 ? 255 : (int)v;
}

/* The last entry at or below z and the segment to the next; the ends beyond. */
static void ref_ramp(const ref_entry *e, int n, double z, double out[3])
{
    int i = -1;
    while (i + 1 < n && e[i + 1].z <= z) i++;
    for (int k = 0; k < 3; k++)
        out[k] = i < 0 ? e[0].rgb[k] : i == n - 1 ? e[n - 1].rgb[k]
                                               : mixd(e[i].rgb[k], e[i + 1].rgb[k], (z - e[i].z) / (e[i + 1].z - e[i].z));
}

/* --color-mode exact: the last entry within tol of z (gdaldem compares a
 * sample's value; here the hit's height to half a raw unit), else black;
 * nearest: of the last entry at or below z and the next one, the nearer,
 * the upper on a tie (gdaldem's test), the ends beyond. *edge: z within a
 * hair of where the answer changes. */
static int ref_mode(const ref_entry *e, int n, int mode, double tol, double z, double out[3], int *edge)
{
    if (mode == TB_RAMP_EXACT) {
        int j = -1;
        for (int i = 0; i < n; i++) {
            if (fabs(z - e[i].z) <= tol) j = i;
            *edge |= fabs(fabs(z - e[i].z) - tol) < 1e-3;
        }
        for (int k = 0; k < 3; k++) out[k] = j < 0 ? 0 : e[j].rgb[k];
        return j >= 0;
    }
    int i = -1;
    while (i + 1 < n && e[i + 1].z <= z) i++;
    int j = i < 0 ? 0 : i == n - 1 ? n - 1 : z - e[i].z < e[i + 1].z - z ? i : i + 1;
    for (int m = 0; m + 1 < n; m++) *edge |= fabs(z - 0.5 * (e[m].z + e[m + 1].z)) < 1e-3;
    for (int k = 0; k < 3; k++) out[k] = e[j].rgb[k];
    return 1;
}

/* The reference ray meets the world plane z = zp in front of the eye inside
 * the footprint; *t its distance, *edge whether that is within a hair. */
static int plane_hit(const double o[3], const double d[3], double zp, int W, int H, double *t, int *edge)
{
    *t = (zp - o[2]) / d[2];
    double u = o[0] + *t * d[0], v = o[1] + *t * d[1], eps = 1e-3;
    *edge |= fabs(u) < eps || fabs(u - (W - 1)) < eps || fabs(v) < eps || fabs(v - (H - 1)) < eps;
    return *t > 0 && u >= 0 && u <= W - 1 && v >= 0 && v <= H - 1;
}

enum { C_SKY, C_RAMP, C_LOW, C_HIGH, C_NV, C_PLANE, C_SUNK, C_N };

typedef struct scene_ref {
    ref_entry e[8];
    int n;
    double nv[3], water, zmin; /* zmin: the DEM's lowest world height, nv's plane */
    int has_water;
    double fog;                /* > 0: --fog's distance */
    int mode;                  /* --color-mode (tb_ramp_mode) */
    double tol;                /* exact: half a raw height unit, sz / 2 */
} scene_ref;

static void check_frame(tb_renderer *r, const tb_dem *dem, const scene_ref *sr, const tb_camera *cam, tb_method m,
                        int no_lod, long *classes, const char *what)
{
    tb_error err = {0};
    tb_render_params p = {.method = m, .tau = 16, .lod_factor = 4, .no_lod = no_lod, .march_step = 1};
    tb_sun_direction(135, 40, p.sun);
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
    const tb_terrain *t = &r->terrain;
    long bad = 0, edgy = 0, cls[C_N] = {0};
    for (int py = 0; py < cam->h; py++)
        for (int px = 0; px < cam->w; px++) {
            size_t i = (size_t)py * cam->w + px;
            double o[3], d[3], c[3];
            ref_pixel_ray(&rc, t->sx, t->sy, px, py, o, d);
            double dw[3] = {d[0] * t->sx, d[1] * t->sy, d[2]};
            int hit = isfinite(depth[i]), edge = 0, cl;
            double dist = depth[i], sky[3]; /* the distance fog sees, inf on a miss */
            double ks = clamp01(dw[2]);
            sky[0] = mixd(0.78, 0.36, ks);
            sky[1] = mixd(0.86, 0.55, ks);
            sky[2] = mixd(0.94, 0.84, ks);
            double zw = surf[i] + t->zref; /* world height of the hit */
            if (hit) {
                double nrm[3] = {-surf[n + i] / t->sx, -surf[2 * n + i] / t->sy, 1};
                double nl = sqrt(nrm[0] * nrm[0] + nrm[1] * nrm[1] + 1);
                for (int k = 0; k < 3; k++) nrm[k] /= nl;
                if (nrm[0] * dw[0] + nrm[1] * dw[1] + nrm[2] * dw[2] > 0)
                    for (int k = 0; k < 3; k++) nrm[k] = -nrm[k];
                double lit = 0.25 + 0.75 * fmax(nrm[0] * sun[0] + nrm[1] * sun[1] + nrm[2] * sun[2], 0);
                if (sr->mode == TB_RAMP_INTERPOLATE) {
                    ref_ramp(sr->e, sr->n, zw, c);
                    cl = zw < sr->e[0].z ? C_LOW : zw > sr->e[sr->n - 1].z ? C_HIGH : C_RAMP;
                } else {
                    int matched = ref_mode(sr->e, sr->n, sr->mode, sr->tol, zw, c, &edge);
                    /* exact: an entry's colour or black; nearest: below, between, above */
                    cl = !matched ? C_LOW : sr->mode == TB_RAMP_EXACT ? C_RAMP
                         : zw < sr->e[0].z ? C_LOW : zw > sr->e[sr->n - 1].z ? C_HIGH : C_RAMP;
                }
                for (int k = 0; k < 3; k++) c[k] *= lit;
                for (int j = 0; j < sr->n; j++) edge |= fabs(zw - sr->e[j].z) < 1e-3; /* a step may be either side */
            } else {
                double tv;
                double k = clamp01(dw[2]);
                c[0] = mixd(0.78, 0.36, k);
                c[1] = mixd(0.86, 0.55, k);
                c[2] = mixd(0.94, 0.84, k);
                cl = C_SKY;
                if (sr->nv[0] >= 0 && plane_hit(o, d, sr->zmin, dem->width, dem->height, &tv, &edge)) {
                    memcpy(c, sr->nv, sizeof c);
                    cl = C_NV;
                    dist = tv;
                }
            }
            if (sr->has_water) {
                double tw;
                int front = plane_hit(o, d, sr->water, dem->width, dem->height, &tw, &edge) && tw < depth[i];
                edge |= fabs(tw - depth[i]) < 1e-4 * depth[i] || (hit && fabs(zw - sr->water) < 1e-3);
                if (front || (hit && zw <= sr->water)) {
                    double lit = 0.25 + 0.75 * fmax(dw[2] > 0 ? -sun[2] : sun[2], 0);
                    c[0] = 0.20 * lit;
                    c[1] = 0.42 * lit;
                    c[2] = 0.68 * lit;
                    cl = front ? C_PLANE : C_SUNK;
                }
                if (front) dist = tw;
            }
            if (sr->fog > 0) {
                /* Aerial perspective: half into the sky's colour at fog. */
                double f = 1 - pow(2, -dist / sr->fog);
                for (int k = 0; k < 3; k++) c[k] = mixd(c[k], sky[k], f);
            }
            int off = rgba[4 * i + 3] != 255;
            for (int k = 0; k < 3; k++) off |= abs((int)rgba[4 * i + k] - to_byte(c[k])) > 1;
            if (off && edge) {
                edgy++;
                continue;
            }
            cls[cl]++;
            if (off && bad++ < 5)
                printf("  %s: pixel (%d, %d) class %d is %d,%d,%d,%d, expected %d,%d,%d,255 (height %g)\n", what, px,
                       py, cl, rgba[4 * i], rgba[4 * i + 1], rgba[4 * i + 2], rgba[4 * i + 3], to_byte(c[0]),
                       to_byte(c[1]), to_byte(c[2]), hit ? zw : NAN);
        }
    printf("%-28s %-6s %-5s %dx%d: sky %ld, ramp %ld, below %ld, above %ld, nv %ld, water plane %ld, "
           "sunk %ld; %ld at an edge, %ld bad\n",
           what, tb_method_name(m), no_lod ? "exact" : "lod", cam->w, cam->h, cls[C_SKY], cls[C_RAMP], cls[C_LOW],
           cls[C_HIGH], cls[C_NV], cls[C_PLANE], cls[C_SUNK], edgy, bad);
    CHECK_INT_EQ(bad, 0);
    CHECK_LE(edgy, (long)n / 200 + 2);
    for (int k = 0; k < C_N; k++) classes[k] += cls[k];
    free(rgba);
    free(depth);
    free(surf);
}

/* test-shade's formula of the default look (kernels/shade.cl tb_ramp). */
static double default_ramp(double e, double lo, double mid, double rock, double snow)
{
    if (e < 0.4) return mixd(lo, mid, e / 0.4);
    if (e < 0.75) return mixd(mid, rock, (e - 0.4) / 0.35);
    return mixd(rock, snow, (e - 0.75) / 0.25);
}

/* With colour set, rt's colours are --color-ramp terrain's: the default
 * look within a step. Always: rt's depth is plain's, bit for bit (a ramp and
 * water leave the depth map the terrain's). */
static void check_against_plain(tb_renderer *rt, tb_renderer *plain, const tb_camera *cam, int colour)
{
    tb_error err = {0};
    tb_render_params p = {.method = TB_METHOD_BOXES, .tau = 16, .lod_factor = 4, .march_step = 1};
    tb_sun_direction(135, 40, p.sun);
    tb_frame_stats st;
    size_t n = (size_t)cam->w * cam->h;
    uint8_t *a = malloc(n * 4), *b = malloc(n * 4);
    float *da = malloc(n * 4), *db = malloc(n * 4);
    CHECK(a && b && da && db);
    CHECK(tb_renderer_frame(rt, cam, &p, &st, &err) == TB_OK);
    CHECK(tb_renderer_read(rt, a, da, NULL, &err) == TB_OK);
    float *surf = tl_read_surf(rt);
    CHECK(tb_renderer_frame(plain, cam, &p, &st, &err) == TB_OK);
    CHECK(tb_renderer_read(plain, b, db, NULL, &err) == TB_OK);
    tb_frame_consts fc = tl_read_view(rt);
    ref_camera rc = tl_to_ref_camera(cam);
    const tb_terrain *t = &rt->terrain;
    long bad = 0, hits = 0;
    for (size_t i = 0; i < n; i++) {
        CHECK(memcmp(&da[i], &db[i], 4) == 0);
        if (!colour || !isfinite(da[i])) continue;
        hits++;
        double o[3], d[3];
        ref_pixel_ray(&rc, t->sx, t->sy, (int)(i % cam->w), (int)(i / cam->w), o, d);
        double dw[3] = {d[0] * t->sx, d[1] * t->sy, d[2]};
        double nrm[3] = {-surf[n + i] / t->sx, -surf[2 * n + i] / t->sy, 1};
        double nl = sqrt(nrm[0] * nrm[0] + nrm[1] * nrm[1] + 1);
        for (int k = 0; k < 3; k++) nrm[k] /= nl;
        if (nrm[0] * dw[0] + nrm[1] * dw[1] + nrm[2] * dw[2] > 0)
            for (int k = 0; k < 3; k++) nrm[k] = -nrm[k];
        double lit = 0.25 + 0.75 * fmax(nrm[0] * fc.sun.s[0] + nrm[1] * fc.sun.s[1] + nrm[2] * fc.sun.s[2], 0);
        double e = clamp01((surf[i] - t->zmin) / (t->zmax - t->zmin));
        int want[3] = {to_byte(default_ramp(e, 0.23, 0.48, 0.55, 0.95) * lit),
                       to_byte(default_ramp(e, 0.38, 0.42, 0.53, 0.95) * lit),
                       to_byte(default_ramp(e, 0.17, 0.28, 0.50, 0.97) * lit)};
        int off = 0;
        for (int k = 0; k < 3; k++) off |= abs((int)a[4 * i + k] - want[k]) > 1;
        if (off && bad++ < 3)
            printf("  terrain ramp: pixel %zu is %d,%d,%d, expected %d,%d,%d\n", i, a[4 * i], a[4 * i + 1],
                   a[4 * i + 2], want[0], want[1], want[2]);
    }
    if (colour) {
        printf("built-in terrain ramp: %ld hits, %ld off the default look\n", hits, bad);
        CHECK_INT_EQ(bad, 0);
        CHECK_GE(hits, (long)n / 10);
    }
    free(a);
    free(b);
    free(da);
    free(db);
    free(surf);
}

int main(void)
{
    tb_test_make_tmpdir(dir, sizeof dir, "colour");
    test_parse();
    test_errors();
    test_names();
    test_builtins();

    tb_cl cl;
    tl_open_device(&cl);
    tb_error err = {0};
    tb_dem dem;
    tl_dem_hills(&dem, 201, 151, 60, 23, 5); /* with voids */
    const double sx = 30, sy = 30, sz = 2;   /* the ramp works on world heights: after sz */
    double lo = INFINITY, hi = -INFINITY;
    for (size_t i = 0; i < (size_t)dem.width * dem.height; i++)
        if (!isnan(dem.h[i])) lo = fmin(lo, dem.h[i] * sz), hi = fmax(hi, dem.h[i] * sz);
    printf("DEM: world heights %g to %g\n", lo, hi);

    /* The same ramp as RAMP_TEXT, by hand, sorted by height here. */
    scene_ref sr = {.n = 6, .nv = {1, 0, 1}, .has_water = 1};
    const double span = hi - lo;
    const ref_entry raw[6] = {{lo + 0.9 * span, {250, 250, 250}, 0}, {lo + 0.1 * span, {20, 60, 20}, 1},
                              {40, {200, 180, 40}, 2},                {60, {120, 80, 40}, 3},
                              {60, {90, 90, 90}, 4},                  {lo + 0.5 * span, {160, 120, 60}, 5}};
    memcpy(sr.e, raw, sizeof raw);
    qsort(sr.e, 6, sizeof sr.e[0], by_height);
    for (int i = 0; i < 6; i++)
        for (int k = 0; k < 3; k++) sr.e[i].rgb[k] /= 255;
    sr.water = lo + 0.06 * span; /* below the lowest entry (40), so both clamps show */
    sr.zmin = lo;

    tb_ramp ramp, terrain;
    CHECK(tb_ramp_load(write_ramp("scene.ramp", RAMP_TEXT), &ramp, &err) == TB_OK);
    CHECK(tb_ramp_load("terrain", &terrain, &err) == TB_OK);
    tb_shade_opts so = {.ramp = &ramp, .water = 1, .water_level = sr.water, .shading = TB_SHADING_FLAT};
    tb_renderer r;
    CHECK(tb_renderer_init_with(&r, &cl, &dem, sx, sy, sz, &(tb_renderer_opts){.shade = &so}, &err) == TB_OK);
    struct { double az, el, dist; int w, h; const char *what; } views[] = {
        {200, 55, 0.6, 150, 110, "steep, into the voids"},
        {20, 10, 0.7, 203, 97, "low, water in front"},
        {120, 3, 0.4, 33, 45, "grazing, a 33-pixel row"}};
    long classes[C_N] = {0};
    for (size_t v = 0; v < sizeof views / sizeof views[0]; v++) {
        tb_camera cam = tl_camera_orbit(&dem, sx, sy, sz, views[v].az, views[v].el, views[v].dist, views[v].w,
                                        views[v].h);
        check_frame(&r, &dem, &sr, &cam, TB_METHOD_BOXES, 1, classes, views[v].what);
        check_frame(&r, &dem, &sr, &cam, TB_METHOD_BOXES, 0, classes, views[v].what);
        check_frame(&r, &dem, &sr, &cam, TB_METHOD_MAXMIP, 0, classes, views[v].what);
    }
    /* An eye under the water, above the lowest sample: the terrain below
     * (sunk, tinted as water) and the plane's underside, lit from below. */
    size_t low = 0;
    for (size_t i = 0; i < (size_t)dem.width * dem.height; i++)
        if (!isnan(dem.h[i]) && dem.h[i] * sz == lo) low = i;
    double lx = (double)(low % dem.width) * sx, ly = (double)(dem.height - 1 - (long)(low / dem.width)) * sy;
    tb_camera under = {.eye = {lx + 90, ly + 60, sr.water - 3}, .at = {lx, ly, lo}, .up = {0, 0, 1}, .fov = 100,
                       .w = 64, .h = 48};
    check_frame(&r, &dem, &sr, &under, TB_METHOD_MAXMIP, 0, classes, "under water, looking down");
    /* Every case of the formula was seen. */
    for (int k = 0; k < C_N; k++) CHECK_GE(classes[k], 20);
    /* The same with fog at about the scene's distance: every class mixed
     * into the sky by its own distance (the plane's for water in front and
     * for nv, the terrain's otherwise). */
    {
        scene_ref sf = sr;
        sf.fog = 0.5 * (dem.width - 1) * sx;
        tb_shade_opts fo = so;
        fo.fog = sf.fog;
        tb_renderer rf;
        CHECK(tb_renderer_init_with(&rf, &cl, &dem, sx, sy, sz, &(tb_renderer_opts){.shade = &fo}, &err) == TB_OK);
        long fc[C_N] = {0};
        for (size_t v = 0; v < sizeof views / sizeof views[0]; v++) {
            tb_camera cam = tl_camera_orbit(&dem, sx, sy, sz, views[v].az, views[v].el, views[v].dist, views[v].w,
                                            views[v].h);
            check_frame(&rf, &dem, &sf, &cam, TB_METHOD_BOXES, 0, fc, views[v].what);
        }
        check_frame(&rf, &dem, &sf, &under, TB_METHOD_MAXMIP, 0, fc, "under water, fog");
        for (int k = 0; k < C_N; k++) CHECK_GE(fc[k], 20);
        tb_renderer_release(&rf);
    }

    /* --color-mode exact and nearest, the same ramp and nv, no water. */
    for (int mode = TB_RAMP_EXACT; mode <= TB_RAMP_NEAREST; mode++) {
        scene_ref sm = sr;
        sm.has_water = 0;
        sm.mode = mode;
        sm.tol = 0.5 * sz;
        tb_shade_opts mo = {.ramp = &ramp, .ramp_mode = (tb_ramp_mode)mode, .shading = TB_SHADING_FLAT};
        tb_renderer rm;
        CHECK(tb_renderer_init_with(&rm, &cl, &dem, sx, sy, sz, &(tb_renderer_opts){.shade = &mo}, &err) == TB_OK);
        long mc[C_N] = {0};
        const char *what = mode == TB_RAMP_EXACT ? "--color-mode exact" : "--color-mode nearest";
        for (size_t v = 0; v < sizeof views / sizeof views[0]; v++) {
            tb_camera cam = tl_camera_orbit(&dem, sx, sy, sz, views[v].az, views[v].el, views[v].dist, views[v].w,
                                            views[v].h);
            check_frame(&rm, &dem, &sm, &cam, TB_METHOD_BOXES, 0, mc, what);
            check_frame(&rm, &dem, &sm, &cam, TB_METHOD_MAXMIP, 1, mc, what);
        }
        /* Matches and black (exact); below, between and above (nearest). */
        CHECK_GE(mc[C_RAMP], 20);
        CHECK_GE(mc[C_LOW], 20);
        if (mode == TB_RAMP_NEAREST) CHECK_GE(mc[C_HIGH], 20);
        CHECK_GE(mc[C_NV], 20);
        tb_renderer_release(&rm);
    }

    tb_renderer rt, plain;
    tb_shade_opts to = {.ramp = &terrain, .shading = TB_SHADING_FLAT};
    CHECK(tb_renderer_init_with(&rt, &cl, &dem, sx, sy, sz, &(tb_renderer_opts){.shade = &to}, &err) == TB_OK);
    CHECK(tb_renderer_init(&plain, &cl, &dem, sx, sy, sz, &err) == TB_OK);
    tb_camera cam = tl_camera_orbit(&dem, sx, sy, sz, 30, 25, 0.6, 121, 67);
    check_against_plain(&rt, &plain, &cam, 1);
    check_against_plain(&r, &plain, &cam, 0);
    printf("depth maps with a ramp and water: the terrain's\n");
    tb_renderer_release(&plain);
    tb_renderer_release(&rt);
    tb_renderer_release(&r);
    tb_dem_free(&dem);
    tb_cl_close(&cl);
    return 0;
}
