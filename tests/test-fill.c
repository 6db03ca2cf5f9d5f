/* Void filling (host/data/dem_fill.c) against a brute force written here from
 * the rule alone: for each void not connected to the border (found by
 * relaxation sweeps, not a flood fill), every original valid sample within
 * the radius is examined, the nearest per quadrant kept, and the 1/d^2 mean
 * taken in double; smoothing is redone in double. Cases: a hand-computed
 * 5x5, synthetic grids with edge-connected voids, voids beyond the radius and
 * smoothing passes, an all-void and a void-free DEM, bad arguments, a
 * 4096 x 4096 DEM with a few voids, and the Everest GeoTIFF (sampled voids).
 * Host only: no OpenCL device needed. */
#define _POSIX_C_SOURCE 200809L

#include "dem.h"
#include "dem_fill.h"
#include "test.h"

#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

static void make_dem(tb_dem *d, int w, int h)
{
    memset(d, 0, sizeof *d);
    tb_error err = {0};
    CHECK(tb_dem_alloc(d, w, h, "test", &err) == TB_OK);
    d->sx = d->sy = d->sz = 1;
}

/* 1 where a void is 4-connected through voids to the border: border voids,
 * then sweeps forwards and backwards until nothing changes. */
static unsigned char *ref_edge(const float *h, int w, int ht)
{
    unsigned char *e = calloc((size_t)w * ht, 1);
    CHECK(e);
    for (int y = 0; y < ht; y++)
        for (int x = 0; x < w; x++)
            if (isnan(h[(size_t)y * w + x]) && (x == 0 || y == 0 || x == w - 1 || y == ht - 1)) e[(size_t)y * w + x] = 1;
    for (int changed = 1; changed;) {
        changed = 0;
        for (int pass = 0; pass < 2; pass++)
            for (int k = 0; k < w * ht; k++) {
                int i = pass ? w * ht - 1 - k : k, x = i % w, y = i / w;
                if (e[i] || !isnan(h[i])) continue;
                if ((x > 0 && e[i - 1]) || (x < w - 1 && e[i + 1]) || (y > 0 && e[i - w]) || (y < ht - 1 && e[i + w]))
                    e[i] = 1, changed = 1;
            }
    }
    return e;
}

/* The IDW value of void (x, y) from the original samples in h, looking at
 * every sample within radius; NAN when none. Quadrants as GDAL: left
 * includes the void's column, up includes its row; ties to the smaller
 * |column offset|. */
static double ref_idw(const float *h, int w, int ht, int x, int y, int radius)
{
    double best[4], val[4];
    int bdx[4];
    for (int q = 0; q < 4; q++) best[q] = INFINITY, bdx[q] = 0, val[q] = 0;
    for (int yy = y - radius; yy <= y + radius; yy++)
        for (int xx = x - radius; xx <= x + radius; xx++) {
            if (xx < 0 || yy < 0 || xx >= w || yy >= ht) continue;
            double v = h[(size_t)yy * w + xx];
            if (isnan(v)) continue;
            int dx = xx - x, dy = yy - y;
            double d2 = (double)dx * dx + (double)dy * dy;
            if (d2 > (double)radius * radius) continue;
            int q = (dx <= 0 ? 0 : 2) + (dy <= 0 ? 0 : 1);
            if (d2 < best[q] || (d2 == best[q] && abs(dx) < bdx[q])) best[q] = d2, bdx[q] = abs(dx), val[q] = v;
        }
    double ws = 0, vs = 0;
    for (int q = 0; q < 4; q++)
        if (isfinite(best[q])) ws += 1 / best[q], vs += val[q] / best[q];
    return ws > 0 ? vs / ws : NAN;
}

/* The whole fill in double: the expected samples (NAN = still void). */
static double *ref_fill(const float *h, int w, int ht, int radius, int smooth, size_t *filled, size_t *edge, size_t *far)
{
    size_t n = (size_t)w * ht;
    unsigned char *e = ref_edge(h, w, ht);
    double *out = malloc(n * sizeof *out), *next = malloc(n * sizeof *next);
    CHECK(out && next);
    *filled = *edge = *far = 0;
    for (size_t i = 0; i < n; i++) {
        out[i] = h[i];
        if (!isnan(h[i])) continue;
        if (e[i]) { (*edge)++; continue; }
        out[i] = ref_idw(h, w, ht, (int)(i % w), (int)(i / w), radius);
        if (isnan(out[i])) (*far)++; else (*filled)++;
    }
    for (int p = 0; p < smooth; p++) {
        for (size_t i = 0; i < n; i++) {
            next[i] = out[i];
            if (!isnan(h[i]) || isnan(out[i])) continue; /* only filled samples move */
            int x = (int)(i % w), y = (int)(i / w), k = 0;
            double s = 0;
            for (int dy = -1; dy <= 1; dy++)
                for (int dx = -1; dx <= 1; dx++) {
                    int xx = x + dx, yy = y + dy;
                    if (xx < 0 || yy < 0 || xx >= w || yy >= ht) continue;
                    double v = out[(size_t)yy * w + xx];
                    if (!isnan(v)) s += v, k++;
                }
            next[i] = s / k;
        }
        memcpy(out, next, n * sizeof *out);
    }
    free(next);
    free(e);
    return out;
}

/* Fills a copy of d with the module and compares every sample with the
 * reference: originals bit for bit, filled within float rounding, voids
 * left where the reference leaves them; and the report's counts. */
static void check_against_ref(const tb_dem *src, int radius, int smooth, const char *what)
{
    size_t n = (size_t)src->width * src->height, filled, edge, far;
    double *want = ref_fill(src->h, src->width, src->height, radius, smooth, &filled, &edge, &far);
    tb_dem d;
    make_dem(&d, src->width, src->height);
    memcpy(d.h, src->h, n * sizeof *d.h);
    tb_dem_update_stats(&d);
    tb_fill_report rep;
    tb_error err = {0};
    CHECK(tb_dem_fill_voids(&d, radius, smooth, &rep, &err) == TB_OK);
    for (size_t i = 0; i < n; i++) {
        if (!isnan(src->h[i])) {
            if (memcmp(&d.h[i], &src->h[i], sizeof(float)) != 0) {
                fprintf(stderr, "%s: valid sample %zu changed: %.9g -> %.9g\n", what, i, src->h[i], d.h[i]);
                exit(1);
            }
        } else if (isnan(want[i]) != isnan(d.h[i]) ||
                   (!isnan(want[i]) && !(fabs(d.h[i] - want[i]) <= 2e-6 * fmax(1, fabs(want[i]))))) {
            fprintf(stderr, "%s (radius %d, %d passes): sample (%zu, %zu) is %.9g, the brute force says %.9g\n",
                    what, radius, smooth, i % (size_t)src->width, i / (size_t)src->width, d.h[i], want[i]);
            exit(1);
        }
    }
    CHECK_INT_EQ(rep.voids, src->nodata_count);
    CHECK_INT_EQ(rep.filled, filled);
    CHECK_INT_EQ(rep.edge, edge);
    CHECK_INT_EQ(rep.far, far);
    CHECK_INT_EQ(d.nodata_count, edge + far);
    double lo = INFINITY, hi = -INFINITY; /* the header's range is the samples' */
    for (size_t i = 0; i < n; i++)
        if (!isnan(d.h[i])) lo = fmin(lo, d.h[i]), hi = fmax(hi, d.h[i]);
    if (isfinite(lo)) CHECK(d.min == lo && d.max == hi);
    printf("%s, radius %d, %d passes: %zu filled, %zu at the edge, %zu beyond the radius: ok\n", what, radius, smooth,
           filled, edge, far);
    free(want);
    tb_dem_free(&d);
}

/* h[r][c] = 10 r + c, the centre void. Its quadrants' nearest samples (by
 * hand): up-left (2, 1) = 12 at d 1 (the tie with (1, 2) goes to the smaller
 * column offset), down-left (2, 3) = 32 at 1, up-right (3, 2) = 23 at 1,
 * down-right (3, 3) = 33 at sqrt 2: (12 + 32 + 23 + 33/2) / (1 + 1 + 1 + 1/2). */
static void test_hand_5x5(void)
{
    tb_dem d;
    make_dem(&d, 5, 5);
    for (int r = 0; r < 5; r++)
        for (int c = 0; c < 5; c++) d.h[r * 5 + c] = (float)(10 * r + c);
    d.h[12] = NAN;
    tb_dem_update_stats(&d);
    tb_fill_report rep;
    tb_error err = {0};
    CHECK(tb_dem_fill_voids(&d, 100, 0, &rep, &err) == TB_OK);
    CHECK_NEAR(d.h[12], 83.5 / 3.5, 1e-5);
    CHECK_INT_EQ(rep.filled, 1);
    CHECK_INT_EQ(d.nodata_count, 0);
    /* Radius 1 drops the diagonal: (12 + 32 + 23) / 3. */
    d.h[12] = NAN;
    tb_dem_update_stats(&d);
    CHECK(tb_dem_fill_voids(&d, 1, 0, &rep, &err) == TB_OK);
    CHECK_NEAR(d.h[12], 67.0 / 3.0, 1e-5);
    /* One smoothing pass, radius 1: the mean of the window, itself included. */
    d.h[12] = NAN;
    tb_dem_update_stats(&d);
    CHECK(tb_dem_fill_voids(&d, 1, 1, &rep, &err) == TB_OK);
    CHECK_NEAR(d.h[12], (11 + 12 + 13 + 21 + 67.0 / 3.0 + 23 + 31 + 32 + 33) / 9.0, 1e-5);
    printf("hand-computed 5x5: ok\n");
    tb_dem_free(&d);
}

static uint32_t rng = 12345;
static double frand(void)
{
    rng = rng * 1664525u + 1013904223u;
    return (rng >> 8) / 16777216.0;
}

static void set_void(tb_dem *d, int x0, int y0, int x1, int y1)
{
    for (int y = y0; y <= y1; y++)
        for (int x = x0; x <= x1; x++) d->h[(size_t)y * d->width + x] = NAN;
}

static void test_synthetic(void)
{
    tb_dem d;
    make_dem(&d, 61, 47);
    for (int y = 0; y < 47; y++)
        for (int x = 0; x < 61; x++) d.h[y * 61 + x] = (float)(100 * sin(x * 0.21) * cos(y * 0.17) + 40 * frand());
    for (int k = 0; k < 40; k++) { /* small interior voids */
        int x = 2 + (int)(frand() * 56), y = 2 + (int)(frand() * 42);
        set_void(&d, x, y, x + (int)(frand() * 3), y + (int)(frand() * 2));
    }
    set_void(&d, 0, 10, 0, 14); /* edge-connected: a notch in the west edge ... */
    set_void(&d, 1, 12, 6, 12); /* ... reaching in along row 12 */
    set_void(&d, 20, 46, 24, 46); /* on the south edge */
    set_void(&d, 30, 15, 45, 30); /* a 16 x 16 hole: its middle is beyond small radii */
    tb_dem_update_stats(&d);
    check_against_ref(&d, 100, 0, "synthetic 61x47");
    check_against_ref(&d, 3, 0, "synthetic 61x47");
    check_against_ref(&d, 5, 2, "synthetic 61x47");
    check_against_ref(&d, 100, 4, "synthetic 61x47");
    /* The edge notch stays void with any radius; the hole's centre stays
     * void at radius 3 (8 samples from the nearest valid one). */
    tb_fill_report rep;
    tb_error err = {0};
    tb_dem c;
    make_dem(&c, 61, 47);
    memcpy(c.h, d.h, 61 * 47 * sizeof *c.h);
    CHECK(tb_dem_fill_voids(&c, 3, 0, &rep, &err) == TB_OK);
    CHECK(isnan(c.h[12 * 61 + 3]) && isnan(c.h[11 * 61 + 0]) && isnan(c.h[46 * 61 + 22]));
    CHECK(isnan(c.h[22 * 61 + 37]) && !isnan(c.h[15 * 61 + 30]));
    CHECK_GE(rep.far, 1);
    tb_dem_free(&c);
    /* One-row and one-column DEMs: every void touches the border. */
    tb_dem row;
    make_dem(&row, 9, 1);
    for (int x = 0; x < 9; x++) row.h[x] = x == 4 ? NAN : (float)x;
    tb_dem_update_stats(&row);
    check_against_ref(&row, 10, 1, "9x1");
    tb_dem_free(&row);
    tb_dem_free(&d);
}

static void test_all_void_and_none(void)
{
    tb_dem d;
    make_dem(&d, 7, 5);
    for (int i = 0; i < 35; i++) d.h[i] = NAN;
    tb_dem_update_stats(&d);
    tb_fill_report rep;
    tb_error err = {0};
    CHECK(tb_dem_fill_voids(&d, 100, 3, &rep, &err) == TB_OK);
    CHECK_INT_EQ(rep.voids, 35);
    CHECK_INT_EQ(rep.filled, 0);
    CHECK_INT_EQ(rep.edge, 35);
    for (int i = 0; i < 35; i++) CHECK(isnan(d.h[i]));
    CHECK(isnan(d.min) && isnan(d.max));
    tb_dem_free(&d);

    make_dem(&d, 33, 17);
    for (int i = 0; i < 33 * 17; i++) d.h[i] = (float)(frand() * 1e4 - 5e3);
    d.h[5] = -0.0f;
    tb_dem_update_stats(&d);
    float *copy = malloc(33 * 17 * sizeof *copy);
    CHECK(copy);
    memcpy(copy, d.h, 33 * 17 * sizeof *copy);
    tb_dem before = d;
    CHECK(tb_dem_fill_voids(&d, 100, 5, &rep, &err) == TB_OK);
    CHECK(memcmp(copy, d.h, 33 * 17 * sizeof *copy) == 0);
    CHECK(memcmp(&before.min, &d.min, sizeof d.min) == 0 && memcmp(&before.max, &d.max, sizeof d.max) == 0);
    CHECK_INT_EQ(rep.voids, 0);
    CHECK_INT_EQ(rep.filled, 0);
    free(copy);

    CHECK(tb_dem_fill_voids(&d, 0, 0, &rep, &err) == TB_EUSAGE);
    CHECK(strstr(err.msg, "--fill-voids: radius 0"));
    CHECK(tb_dem_fill_voids(&d, 10, -1, &rep, &err) == TB_EUSAGE);
    CHECK(strstr(err.msg, "--fill-smooth: -1"));
    tb_dem_free(&d);
    printf("all-void, void-free and bad arguments: ok\n");
}

/* 4096 x 4096 with a few voids: each against the brute force, and the time. */
static void test_large(void)
{
    const int w = 4096, h = 4096;
    tb_dem d;
    make_dem(&d, w, h);
    for (int y = 0; y < h; y++)
        for (int x = 0; x < w; x++) d.h[(size_t)y * w + x] = (float)(500 * sin(x * 0.003) * cos(y * 0.004) + x * 0.01);
    const int voids[5][4] = {{100, 200, 103, 201}, {2000, 2000, 2040, 2030}, {4000, 10, 4001, 14}, {7, 4080, 9, 4088},
                             {3000, 1000, 3000, 1000}};
    for (int k = 0; k < 5; k++) set_void(&d, voids[k][0], voids[k][1], voids[k][2], voids[k][3]);
    tb_dem_update_stats(&d);
    float *orig = malloc((size_t)w * h * sizeof *orig);
    CHECK(orig);
    memcpy(orig, d.h, (size_t)w * h * sizeof *orig);
    tb_fill_report rep;
    tb_error err = {0};
    CHECK(tb_dem_fill_voids(&d, 100, 0, &rep, &err) == TB_OK);
    CHECK_INT_EQ(rep.filled, rep.voids);
    for (int k = 0; k < 5; k++)
        for (int y = voids[k][1]; y <= voids[k][3]; y++)
            for (int x = voids[k][0]; x <= voids[k][2]; x++)
                CHECK_NEAR(d.h[(size_t)y * w + x], ref_idw(orig, w, h, x, y, 100), 1e-3);
    printf("4096x4096, %zu voids: filled in %.1f ms (host, one thread)\n", rep.voids, rep.ms);
    free(orig);
    tb_dem_free(&d);
}

/* The Everest GeoTIFF: its void count, the edge-connected voids against the
 * reference's, every interior void filled (none is 100 samples from a valid
 * one), originals untouched, and every 37th interior void's value. */
static void test_everest(const char *path)
{
    tb_dem d;
    tb_error err = {0};
    CHECK(tb_dem_load(path, &d, &err) == TB_OK);
    size_t n = (size_t)d.width * d.height;
    float *orig = malloc(n * sizeof *orig);
    CHECK(orig);
    memcpy(orig, d.h, n * sizeof *orig);
    unsigned char *e = ref_edge(orig, d.width, d.height);
    size_t edge = 0, interior = 0, checked = 0;
    tb_fill_report rep;
    CHECK(tb_dem_fill_voids(&d, 100, 0, &rep, &err) == TB_OK);
    for (size_t i = 0; i < n; i++) {
        if (!isnan(orig[i])) {
            CHECK(memcmp(&d.h[i], &orig[i], sizeof(float)) == 0);
        } else if (e[i]) {
            edge++;
            CHECK(isnan(d.h[i]));
        } else if (interior++ % 37 == 0) {
            double want = ref_idw(orig, d.width, d.height, (int)(i % d.width), (int)(i / d.width), 100);
            CHECK(!isnan(want));
            CHECK_NEAR(d.h[i], want, 2e-6 * fabs(want) + 1e-6);
            checked++;
        } else {
            CHECK(!isnan(d.h[i]));
        }
    }
    CHECK_INT_EQ(rep.voids, 130953); /* SOURCES.md's count */
    CHECK_INT_EQ(rep.edge, edge);
    CHECK_INT_EQ(rep.filled, interior);
    CHECK_INT_EQ(rep.far, 0);
    CHECK_GE(interior, 1000);
    printf("%s: %zu voids, %zu filled in %.1f ms, %zu at the edge; %zu checked against the brute force: ok\n", path,
           rep.voids, rep.filled, rep.ms, rep.edge, checked);
    free(e);
    free(orig);
    tb_dem_free(&d);
}

int main(void)
{
    test_hand_5x5();
    test_synthetic();
    test_all_void_and_none();
    test_large();
    char p[4096];
    if (!tb_test_data_file(p, sizeof p, "osgearth/mt_everest_90m.tif")) return TB_SKIP_CODE;
    test_everest(p);
    printf("fill: all passed\n");
    return 0;
}
