/* The device max mipmap equals the reference level by level, exactly, for
 * odd and even sizes, with and without voids; and the heights are stored
 * from the middle of their range. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "test.h"
#include "testlib.h"

static int cmp_f(const void *a, const void *b)
{
    float x = *(const float *)a, y = *(const float *)b;
    return (x > y) - (x < y);
}

/* The heights' storage (terrain.h), judged from the samples alone: 16-bit
 * exactly when asked for (auto) and every non-nodata sample is an integer
 * within a span of 65534. zref is then the median moved just enough for
 * every h - zref / sz to lie in [-32767, 32767], and the bounds are the
 * products (float)(h - base) * (float)sz; for float heights it is the median
 * (the lower middle of an even count; above 2^20 samples, where the terrain
 * takes the median of a strided subset, within 5% of the middle rank), and
 * the bounds are the world ones less zref, rounded once. */
static void check_zref(const tb_dem *dem, double sz, tb_heights heights, const tb_terrain *t, const char *what)
{
    size_t n = (size_t)dem->width * dem->height, m = 0;
    float *v = malloc(n * sizeof *v);
    CHECK(v != NULL);
    int integral = 1;
    for (size_t i = 0; i < n; i++)
        if (!isnan(dem->h[i])) {
            v[m++] = dem->h[i];
            integral &= dem->h[i] == (float)(long)dem->h[i];
        }
    if (m == 0) {
        CHECK(!t->z16 && t->zref == 0 && isnan(t->zmin) && isnan(t->zmax));
        free(v);
        return;
    }
    qsort(v, m, sizeof *v, cmp_f);
    double lo = v[0], hi = v[m - 1], med = v[(m - 1) / 2];
    int want16 = heights == TB_HEIGHTS_AUTO && integral && hi - lo <= 65534;
    CHECK_INT_EQ(t->z16, want16);
    int exact = n <= (1u << 20);
    if (want16) {
        double base = med < hi - 32767 ? hi - 32767 : med > lo + 32767 ? lo + 32767 : med;
        CHECK(!exact || t->zref == base * sz);
        CHECK(t->zq == (float)sz);
        double tb = t->zref / sz; /* the base the terrain chose */
        CHECK(tb == rint(tb) && hi - tb <= 32767 && tb - lo <= 32767);
        CHECK(t->zmin == (float)(lo - tb) * (float)sz && t->zmax == (float)(hi - tb) * (float)sz);
    } else {
        size_t below = 0;
        while (below < m && v[below] * sz < t->zref) below++;
        if (exact ? t->zref != med * sz : fabs((double)below / m - 0.5) > 0.05) {
            fprintf(stderr, "%s: zref %.9g, median %.9g\n", what, t->zref, med * sz);
            exit(1);
        }
        CHECK(t->zmin == (float)(lo * sz - t->zref) && t->zmax == (float)(hi * sz - t->zref));
    }
    free(v);
}

/* Every stored level against the reference, built with level 0 and
 * without it (then level 1 comes straight from the heights, and level 0 is
 * refused); the reference's level k is the max over each node's cells. */
static void check_build(tb_cl *cl, const tb_dem *dem, double sz, tb_heights heights, int level0, const char *what)
{
    tb_error err = {0};
    tb_terrain t;
    tb_mipmap mm;
    double ms = 0;
    if (tb_terrain_upload(cl, dem, 1, 1, sz, heights, &t, &err) || tb_mipmap_build(cl, &t, level0, &mm, &ms, &err)) {
        fprintf(stderr, "%s: %s\n", what, err.msg);
        exit(1);
    }
    /* The device's heights as stored; max commutes with their decoding. */
    check_zref(dem, sz, heights, &t, what);
    float *grid = tl_device_grid(dem, &t);
    ref_terrain rt = {dem->width, dem->height, grid, 1, 1};
    ref_mipmap rm;
    int have = ref_mipmap_build(&rt, &rm) == 0;
    CHECK_INT_EQ(mm.nlevels, have ? rm.nlevels : 0);
    CHECK_INT_EQ(mm.first, level0 || mm.nlevels <= 1 ? 0 : 1);
    for (int k = 0; k < mm.nlevels; k++) {
        CHECK_INT_EQ(mm.cw[k], rm.cw[k]);
        CHECK_INT_EQ(mm.ch[k], rm.ch[k]);
        size_t n = (size_t)mm.cw[k] * mm.ch[k];
        float *lv = malloc(n * sizeof *lv);
        CHECK(lv != NULL);
        if (k < mm.first) {
            CHECK_INT_EQ(tb_mipmap_read(cl, &mm, k, lv, &err), TB_EUSAGE);
            free(lv);
            continue;
        }
        CHECK(tb_mipmap_read(cl, &mm, k, lv, &err) == TB_OK);
        for (size_t i = 0; i < n; i++) {
            float want = rm.data[rm.offset[k] + i];
            if (!(lv[i] == want)) {
                fprintf(stderr, "%s: level %d cell %zu: device %.9g, reference %.9g\n", what, k, i, lv[i], want);
                exit(1);
            }
        }
        free(lv);
    }
    if (have) {
        CHECK(mm.top == rm.data[rm.offset[rm.nlevels - 1]]);
        ref_mipmap_free(&rm);
    }
    printf("%-34s %5dx%-5d %-7s levels %2d from %d ok\n", what, dem->width, dem->height, tb_terrain_format(&t),
           mm.nlevels, mm.first);
    free(grid);
    tb_mipmap_release(&mm);
    tb_terrain_release(&t);
}

static void check_dem(tb_cl *cl, const tb_dem *dem, double sz, const char *what)
{
    for (int h = 0; h < 2; h++) {
        tb_heights heights = h ? TB_HEIGHTS_FLOAT : TB_HEIGHTS_AUTO;
        check_build(cl, dem, sz, heights, 1, what);
        check_build(cl, dem, sz, heights, 0, what);
    }
}

int main(void)
{
    tb_cl cl;
    tl_open_device(&cl);
    static const int sizes[][2] = {{1, 1}, {2, 2}, {3, 5}, {5, 3}, {7, 5}, {17, 17}, {33, 2}, {367, 359},
                                   {1025, 1025}, {1201, 1201}, {4097, 31}};
    for (size_t i = 0; i < sizeof sizes / sizeof sizes[0]; i++) {
        for (int voids = 0; voids < 2; voids++) {
            tb_dem dem;
            char what[64];
            snprintf(what, sizeof what, "hills%s", voids ? " with voids" : "");
            tl_dem_hills(&dem, sizes[i][0], sizes[i][1], 100, voids ? 7 : 0, (unsigned)i);
            check_dem(&cl, &dem, voids ? 0.5 : 1.0, what);
            tb_dem_free(&dem);
        }
    }
    tb_dem dem;
    /* Integer heights, stored in 16 bits: scales that are and are not powers
     * of two; spans of 65534 (the most that fits, with the median at either
     * end, so that the base must move) and 65535 (float). */
    static const double scales[] = {1, 0.5, 0.1, 30.48};
    for (size_t i = 0; i < sizeof scales / sizeof scales[0]; i++) {
        tl_dem_hills(&dem, 367, 359, 3000, i & 1 ? 7 : 0, (unsigned)(40 + i));
        for (size_t k = 0; k < (size_t)dem.width * dem.height; k++) dem.h[k] = rintf(dem.h[k]);
        char what[64];
        snprintf(what, sizeof what, "integer hills%s, sz %g", i & 1 ? " with voids" : "", scales[i]);
        check_dem(&cl, &dem, scales[i], what);
        tb_dem_free(&dem);
    }
    for (int span = 65534; span <= 65535; span++)
        for (int low = 0; low < 2; low++) {
            tl_dem_hills(&dem, 33, 17, 10, 0, 5);
            for (size_t k = 0; k < (size_t)dem.width * dem.height; k++) dem.h[k] = low ? -1000 : 20000;
            dem.h[3] = low ? -1000 + (float)span : 20000 - (float)span; /* one extreme, the median at the other end */
            char what[64];
            snprintf(what, sizeof what, "span %d, median at the %s", span, low ? "bottom" : "top");
            check_dem(&cl, &dem, 1, what);
            tb_dem_free(&dem);
        }
    /* All void: every level is -inf. */
    tl_dem_hills(&dem, 9, 6, 10, 1, 3);
    check_dem(&cl, &dem, 1, "all void");
    tb_dem_free(&dem);
    /* Real data, where present. */
    if (tl_dem_shared(&dem, "osgearth/mt_everest_90m.tif")) {
        check_dem(&cl, &dem, 1, "mt_everest_90m.tif (voids)");
        tb_dem_free(&dem);
    }
    tb_cl_close(&cl);
    return 0;
}
