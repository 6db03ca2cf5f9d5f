/* Tile pyramids on disk: synthetic DEMs of awkward sizes and a synthetic
 * SRTM mosaic against subsampling done here; the builder's memory bound;
 * corrupt, truncated and stale files; and the real 36-tile California block
 * against its mosaic. */
#define _XOPEN_SOURCE 700

#include "dem.h"
#include "dem_mosaic.h"
#include "pyramid.h"
#include "test.h"
#include "test_tmpdir.h"

#include <fcntl.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

static char tmpdir[64];

static int same_sample(float a, float b)
{
    return a == b || (isnan(a) && isnan(b));
}


static uint32_t le32(const unsigned char *b)
{
    return (uint32_t)b[0] | (uint32_t)b[1] << 8 | (uint32_t)b[2] << 16 | (uint32_t)b[3] << 24;
}

static uint64_t le64(const unsigned char *b)
{
    return (uint64_t)le32(b) | (uint64_t)le32(b + 4) << 32;
}

static void set_le32(unsigned char *b, uint32_t v)
{
    for (int i = 0; i < 4; i++) b[i] = (unsigned char)(v >> (8 * i));
}

static void set_le64(unsigned char *b, uint64_t v)
{
    for (int i = 0; i < 8; i++) b[i] = (unsigned char)(v >> (8 * i));
}

/* docs/PYRAMID.md's header checksum: FNV-1a 32 over bytes 0 .. data offset,
 * the checksum field (bytes 100..103) read as zero; written back. */
static void fix_checksum(unsigned char *f)
{
    uint64_t data = le64(f + 48);
    uint32_t h = 2166136261u;
    for (uint64_t i = 0; i < data; i++) h = (h ^ (i >= 100 && i < 104 ? 0 : f[i])) * 16777619u;
    set_le32(f + 100, h);
}

/* Level m's side, counted as the test reads the rule: the samples x * 2^m
 * below n - 1, then the edge sample n - 1. */
static int ref_side(int n, int m)
{
    if (n == 1) return 1;
    int k = 0;
    while ((int64_t)k << m < n - 1) k++;
    return k + 1;
}

/* Sample (x, y) of level m in grid order: column x, row y counted from the
 * DEM's south row (d holds row 0 north). */
static float ref_sample(const tb_dem *d, int m, int x, int y)
{
    int64_t sx = (int64_t)x << m, sy = (int64_t)y << m;
    if (sx > d->width - 1) sx = d->width - 1;
    if (sy > d->height - 1) sy = d->height - 1;
    return d->h[(size_t)(d->height - 1 - sy) * d->width + sx];
}

static int cmp_float(const void *a, const void *b)
{
    float x = *(const float *)a, y = *(const float *)b;
    return (x > y) - (x < y);
}

/* The max mipmap p stores against brute force over d's samples (node (k, i, j)
 * covers grid columns i 2^k .. min((i+1) 2^k, W-1), rows likewise), and the
 * median and integer flag against the rule terrain.c states. */
static void check_mip_and_median(tb_pyramid *p, const tb_dem *d)
{
    tb_error err = {0};
    int W = d->width, H = d->height;
    int levels = 0, cw = W - 1, ch = H - 1;
    if (W >= 2 && H >= 2)
        for (;;) {
            CHECK_INT_EQ(p->mip_cw[levels], cw);
            CHECK_INT_EQ(p->mip_ch[levels], ch);
            levels++;
            if (cw == 1 && ch == 1) break;
            cw = (cw + 1) / 2;
            ch = (ch + 1) / 2;
        }
    CHECK_INT_EQ(p->mip_levels, levels);
    CHECK_INT_EQ(p->mip_first, levels ? (levels - 1 < 2 ? levels - 1 : 2) : 0);
    for (int k = p->mip_first; k < p->mip_levels; k++) {
        const float *v;
        CHECK_INT_EQ(tb_pyramid_mip_get(p, k, &v, &err), TB_OK);
        for (int j = 0; j < p->mip_ch[k]; j++)
            for (int i = 0; i < p->mip_cw[k]; i++) {
                float want = -INFINITY;
                for (int64_t y = (int64_t)j << k; y <= ((int64_t)(j + 1) << k) && y <= H - 1; y++)
                    for (int64_t x = (int64_t)i << k; x <= ((int64_t)(i + 1) << k) && x <= W - 1; x++) {
                        float s = d->h[(size_t)(H - 1 - y) * W + x];
                        if (!isnan(s) && s > want) want = s;
                    }
                if (v[(size_t)j * p->mip_cw[k] + i] != want) {
                    fprintf(stderr, "mipmap level %d node (%d, %d): %g, want %g\n", k, i, j,
                            v[(size_t)j * p->mip_cw[k] + i], want);
                    exit(1);
                }
            }
    }
    if (p->mip_levels) CHECK_INT_EQ(tb_pyramid_mip_get(p, p->mip_first - 1, &(const float *){0}, &err), TB_EUSAGE);
    size_t n = (size_t)W * H, stride = n > (1u << 20) ? n / (1u << 20) : 1, m = 0;
    float *pick = malloc(sizeof *pick * (n / stride + 1));
    CHECK(pick);
    int integral = 1;
    float first = NAN;
    for (size_t i = 0; i < n; i++) {
        if (isnan(d->h[i])) continue;
        if (isnan(first)) first = d->h[i];
        if (d->h[i] != floorf(d->h[i])) integral = 0;
        if (i % stride == 0) pick[m++] = d->h[i];
    }
    qsort(pick, m, sizeof *pick, cmp_float);
    double want = m ? pick[(m - 1) / 2] : isnan(first) ? 0 : first;
    free(pick);
    CHECK(p->median == want);
    CHECK_INT_EQ(p->integral, integral);
    /* The largest neighbour differences along rows and columns (the DEM's
     * rows are north first; the pyramid's grid order does not change a
     * difference), NaN once any sample is. */
    double du = 0, dv = 0;
    int voids = 0;
    for (int y = 0; y < d->height; y++)
        for (int x = 0; x < d->width; x++) {
            double v = d->h[(size_t)y * d->width + x];
            voids |= isnan(v);
            if (x > 0) du = fmax(du, fabs(v - d->h[(size_t)y * d->width + x - 1]));
            if (y > 0) dv = fmax(dv, fabs(v - d->h[(size_t)(y - 1) * d->width + x]));
        }
    if (voids) CHECK(isnan(p->lip_u) && isnan(p->lip_v));
    else CHECK(p->lip_u == (float)du && p->lip_v == (float)dv);
}

/* Every level of p against the subsampled DEM d: sides, windows, tiles (their
 * samples, padding, max, min) and shared edges. */
static void check_against(tb_pyramid *p, const tb_dem *d, int t)
{
    tb_error err = {0};
    CHECK_INT_EQ(p->width, d->width);
    CHECK_INT_EQ(p->height, d->height);
    CHECK_INT_EQ(p->tile_size, t);
    int want_levels = 1;
    while (ref_side(d->width, want_levels - 1) > t + 1 || ref_side(d->height, want_levels - 1) > t + 1) want_levels++;
    CHECK_INT_EQ(p->nlevels, want_levels);
    for (int m = 0; m < p->nlevels; m++) {
        int w = ref_side(d->width, m), h = ref_side(d->height, m);
        CHECK_INT_EQ(p->levels[m].width, w);
        CHECK_INT_EQ(p->levels[m].height, h);
        float *win = malloc(sizeof *win * (size_t)w * h);
        CHECK(win);
        tb_status st = tb_pyramid_read_window(p, m, 0, 0, w, h, win, &err);
        if (st) fprintf(stderr, "%s\n", err.msg);
        CHECK_INT_EQ(st, TB_OK);
        for (int y = 0; y < h; y++)
            for (int x = 0; x < w; x++)
                if (!same_sample(win[(size_t)y * w + x], ref_sample(d, m, x, y))) {
                    fprintf(stderr, "level %d sample (%d, %d): %g, want %g\n", m, x, y, win[(size_t)y * w + x],
                            ref_sample(d, m, x, y));
                    exit(1);
                }
        /* An inner window, off the tile grid. */
        if (w > 3 && h > 3) {
            CHECK_INT_EQ(tb_pyramid_read_window(p, m, 1, 2, w - 2, h - 3, win, &err), TB_OK);
            for (int y = 0; y < h - 3; y++)
                for (int x = 0; x < w - 2; x++)
                    CHECK(same_sample(win[(size_t)y * (w - 2) + x], ref_sample(d, m, x + 1, y + 2)));
        }
        free(win);
        CHECK_INT_EQ(tb_pyramid_read_window(p, m, 0, 0, w + 1, h, NULL, &err), TB_EUSAGE);
        int ntx = w == 1 ? 1 : (w - 2) / t + 1, nty = h == 1 ? 1 : (h - 2) / t + 1;
        CHECK_INT_EQ(p->levels[m].tiles_x, ntx);
        CHECK_INT_EQ(p->levels[m].tiles_y, nty);
        for (int ty = 0; ty < nty; ty++)
            for (int tx = 0; tx < ntx; tx++) {
                tb_pyramid_tile tile;
                CHECK_INT_EQ(tb_pyramid_tile_get(p, m, tx, ty, &tile, &err), TB_OK);
                float hi = -INFINITY, lo = INFINITY;
                for (int r = 0; r <= t; r++)
                    for (int c = 0; c <= t; c++) {
                        int x = tx * t + c, y = ty * t + r;
                        float v = tile.h[(size_t)r * (t + 1) + c];
                        float want = x < w && y < h ? ref_sample(d, m, x, y) : NAN;
                        if (!same_sample(v, want)) {
                            fprintf(stderr, "level %d tile (%d, %d) sample (%d, %d): %g, want %g\n", m, tx, ty, c, r,
                                    v, want);
                            exit(1);
                        }
                        if (!isnan(want)) {
                            hi = fmaxf(hi, want);
                            lo = fminf(lo, want);
                        }
                    }
                CHECK(tile.max == hi);
                CHECK(tile.min == lo);
                CHECK_INT_EQ(tile.width, w - tx * t < t + 1 ? w - tx * t : t + 1);
                CHECK_INT_EQ(tile.height, h - ty * t < t + 1 ? h - ty * t : t + 1);
                /* Shared edges: this tile's last column and row are the first
                 * of its east and south neighbours. */
                tb_pyramid_tile e;
                if (tx + 1 < ntx) {
                    CHECK_INT_EQ(tb_pyramid_tile_get(p, m, tx + 1, ty, &e, &err), TB_OK);
                    for (int r = 0; r <= t; r++)
                        CHECK(same_sample(tile.h[(size_t)r * (t + 1) + t], e.h[(size_t)r * (t + 1)]));
                }
                if (ty + 1 < nty) {
                    CHECK_INT_EQ(tb_pyramid_tile_get(p, m, tx, ty + 1, &e, &err), TB_OK);
                    for (int c = 0; c <= t; c++) CHECK(same_sample(tile.h[(size_t)t * (t + 1) + c], e.h[c]));
                }
            }
        tb_pyramid_tile tile;
        CHECK_INT_EQ(tb_pyramid_tile_get(p, m, ntx, 0, &tile, &err), TB_EUSAGE);
    }
    tb_dem l0;
    tb_status st = tb_pyramid_load_level0(p, &l0, &err);
    if (st) fprintf(stderr, "%s\n", err.msg);
    CHECK_INT_EQ(st, TB_OK);
    CHECK_INT_EQ(l0.width, d->width);
    CHECK_INT_EQ(l0.height, d->height);
    for (size_t i = 0; i < (size_t)d->width * d->height; i++) CHECK(same_sample(l0.h[i], d->h[i]));
    CHECK(l0.sx == d->sx && l0.sy == d->sy && l0.sz == d->sz);
    CHECK_INT_EQ(l0.nodata_count, d->nodata_count);
    CHECK(same_sample(l0.min, d->min) && same_sample(l0.max, d->max));
    CHECK(same_sample(p->meta.min, d->min) && same_sample(p->meta.max, d->max));
    CHECK_INT_EQ(p->meta.nodata_count, d->nodata_count);
    tb_dem_free(&l0);
    check_mip_and_median(p, d);
}

/* A w x h DEM of scattered values (a few exactly equal), voids where
 * void_every divides the index (0: none). */
static void synth_dem_as(tb_dem *d, int w, int h, int void_every, int integral)
{
    tb_error err = {0};
    memset(d, 0, sizeof *d);
    CHECK_INT_EQ(tb_dem_alloc(d, w, h, "synthetic", &err), TB_OK);
    uint32_t s = 12345u + (uint32_t)w * 31u + (uint32_t)h;
    for (size_t i = 0; i < (size_t)w * h; i++) {
        s = s * 1664525u + 1013904223u;
        d->h[i] = (float)((int)(s >> 20) - 2048) * (integral ? 1.0f : 0.25f);
        if (void_every && i % (size_t)void_every == 0) d->h[i] = NAN;
    }
    d->sx = 30.5;
    d->sy = 29.25;
    d->sz = 0.1;
    snprintf(d->format, sizeof d->format, "synthetic");
    tb_dem_update_stats(d);
}

static void synth_dem(tb_dem *d, int w, int h, int void_every)
{
    synth_dem_as(d, w, h, void_every, 0);
}

static void build_dem(const tb_dem *d, const char *path, int t, tb_pyramid_build_stats *stats)
{
    tb_error err = {0};
    tb_pyramid_source src;
    CHECK_INT_EQ(tb_pyramid_source_dem(&src, d, "synthetic", &err), TB_OK);
    tb_status st = tb_pyramid_build(&src, path, t, NULL, stats, &err);
    if (st) fprintf(stderr, "%s\n", err.msg);
    CHECK_INT_EQ(st, TB_OK);
    tb_pyramid_source_free(&src);
}

static void test_synthetic(void)
{
    /* Odd and even sides, one tile and many, voids, a DEM of voids only (4 x
     * 4, every sample), integer heights, and over 2^20 samples (the median's
     * stride > 1). */
    static const struct { int w, h, t, void_every, integral; } cases[] = {
        {1, 1, 256, 0, 0}, {2, 2, 256, 0, 0}, {257, 257, 256, 0, 1}, {258, 257, 256, 5, 0}, {300, 77, 256, 7, 1},
        {100, 50, 16, 3, 0}, {100, 50, 16, 0, 0}, {33, 17, 16, 0, 0}, {5, 3, 1, 2, 0}, {4, 4, 2, 1, 0},
        {1, 70, 4, 0, 0}, {1100, 1001, 256, 11, 1},
    };
    char path[128];
    snprintf(path, sizeof path, "%s/synth.tbpyr", tmpdir);
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        tb_dem d;
        synth_dem_as(&d, cases[i].w, cases[i].h, cases[i].void_every, cases[i].integral);
        tb_pyramid_build_stats bs;
        build_dem(&d, path, cases[i].t, &bs);
        tb_pyramid p;
        tb_error err = {0};
        tb_status st = tb_pyramid_open(path, &p, &err);
        if (st) fprintf(stderr, "%s\n", err.msg);
        CHECK_INT_EQ(st, TB_OK);
        check_against(&p, &d, cases[i].t);
        CHECK_INT_EQ(bs.levels, p.nlevels);
        CHECK_INT_EQ(bs.tiles, p.ntiles);
        CHECK_INT_EQ(bs.file_bytes, p.map_bytes);
        CHECK_INT_EQ(p.nfiles, 0);
        CHECK_INT_EQ(tb_pyramid_stale(&p, NULL), 0);
        printf("%d x %d, T %d: %d levels, %llu tiles, %zu bytes\n", d.width, d.height, cases[i].t, p.nlevels,
               (unsigned long long)p.ntiles, p.map_bytes);
        tb_pyramid_close(&p);
        tb_dem_free(&d);
    }
    /* 100 x 50 with T 16: levels 100x50, 51x26, 26x14, 14x8 (the last row and
     * column the DEM's edge where 99 or 49 is no multiple of 2^m). */
    tb_dem d;
    synth_dem(&d, 100, 50, 0);
    build_dem(&d, path, 16, NULL);
    tb_pyramid p;
    tb_error err = {0};
    CHECK_INT_EQ(tb_pyramid_open(path, &p, &err), TB_OK);
    CHECK_INT_EQ(p.nlevels, 4);
    CHECK(p.levels[1].width == 51 && p.levels[1].height == 26 && p.levels[2].width == 26 && p.levels[2].height == 14);
    CHECK(p.levels[3].width == 14 && p.levels[3].height == 8);
    float v;
    CHECK_INT_EQ(tb_pyramid_read_window(&p, 2, 25, 13, 1, 1, &v, &err), TB_OK);
    CHECK(v == d.h[0 * 100 + 99]); /* grid row 49, the DEM's north row */
    CHECK_INT_EQ(tb_pyramid_read_window(&p, 2, 24, 12, 1, 1, &v, &err), TB_OK);
    CHECK(v == d.h[1 * 100 + 96]); /* grid row 48 */
    tb_pyramid_close(&p);
    tb_dem_free(&d);
    printf("synthetic DEMs: every level, tile, max and min as subsampled here\n");
}

/* An n x n .hgt of big-endian int16 values v[r * n + c]. */
static void write_hgt(const char *path, int n, const int16_t *v)
{
    size_t len = 2 * (size_t)n * n;
    unsigned char *b = malloc(len);
    CHECK(b);
    for (size_t i = 0; i < (size_t)n * n; i++) {
        b[2 * i] = (unsigned char)((uint16_t)v[i] >> 8);
        b[2 * i + 1] = (unsigned char)(uint16_t)v[i];
    }
    tb_test_write_bytes(path, b, len);
    free(b);
}

/* Tiles of n = 65 in a 3 x 2 block, one missing (voids), a void sample in one. */
static void write_mosaic(const char *dir)
{
    mkdir(dir, 0700);
    static const char *const names[] = {"N10E000", "N10E001", "N10E002", "N11E000", "N11E002"};
    int n = 65;
    int16_t *v = malloc(sizeof *v * (size_t)n * n);
    CHECK(v);
    for (int k = 0; k < 5; k++) {
        for (int i = 0; i < n * n; i++) v[i] = (int16_t)((i * 37 + k * 1000) % 3001 - 500);
        if (k == 1) v[5 * n + 7] = -32768;
        char path[256];
        snprintf(path, sizeof path, "%s/%s.hgt", dir, names[k]);
        write_hgt(path, n, v);
    }
    free(v);
}

static void test_mosaic_source(void)
{
    char dir[128], path[160];
    snprintf(dir, sizeof dir, "%s/tiles", tmpdir);
    snprintf(path, sizeof path, "%s/mosaic.tbpyr", tmpdir);
    write_mosaic(dir);
    tb_mosaic m;
    tb_error err = {0};
    CHECK_INT_EQ(tb_mosaic_open_dir(dir, &m, &err), TB_OK);
    CHECK(m.width == 193 && m.height == 129);
    tb_dem whole;
    CHECK_INT_EQ(tb_mosaic_load(&m, &whole, &err), TB_OK);
    CHECK_INT_EQ(whole.nodata_count, 64 * 63 + 1); /* N11E001 but its edges, and one void */
    tb_pyramid_source src;
    CHECK_INT_EQ(tb_pyramid_source_mosaic(&src, &m, &err), TB_OK);
    CHECK_INT_EQ(src.nfiles, 5);
    int t = 8;
    tb_pyramid_build_stats bs;
    tb_status st = tb_pyramid_build(&src, path, t, NULL, &bs, &err);
    if (st) fprintf(stderr, "%s\n", err.msg);
    CHECK_INT_EQ(st, TB_OK);
    /* Bands of T + 1 rows, one per level (their widths halving), a buffer of
     * (levels - 2) T source rows, and one tile record: (T+1) W levels floats
     * and a record at most, far below the whole raster; then a row per max
     * mipmap level (at most 2 W / 4 floats in all, from level 2) and a
     * little-endian copy of the first, the row below (for the neighbour
     * differences), and the median's samples, which are
     * every sample of a raster under 2^20 samples, 2^20 + 1 floats (4 MiB)
     * at most of any larger one. */
    CHECK_INT_EQ(bs.levels, 6); /* 193 x 129 .. 7 x 5 */
    size_t n = (size_t)m.width * m.height, med = sizeof(float) * (n / (n > (1u << 20) ? n / (1u << 20) : 1) + 1);
    size_t mip = sizeof(float) * (size_t)(m.width - 1) / 4 * 2 + 8 * (size_t)((m.width - 1 + 3) / 4) + 64;
    size_t bound = (size_t)(t + 1) * m.width * sizeof(float) * bs.levels + 16 + sizeof(float) * (t + 1) * (t + 1) + 64 +
                   sizeof(float) * m.width;
    printf("mosaic %d x %d, T %d: builder buffers %zu bytes (bound %zu + mipmap rows %zu + median %zu, raster %zu)\n",
           m.width, m.height, t, bs.buffer_bytes, bound, mip, med, n * sizeof(float));
    CHECK(bs.buffer_bytes > med);
    CHECK_LE(bs.buffer_bytes, bound + mip + med);
    CHECK_LE(bs.buffer_bytes - med, n * sizeof(float) / 2);

    tb_pyramid p;
    CHECK_INT_EQ(tb_pyramid_open(path, &p, &err), TB_OK);
    check_against(&p, &whole, t);
    CHECK(p.meta.sx == m.sx && p.meta.sy == m.sy && p.meta.x0 == m.west && p.meta.y0 == m.north);
    CHECK(p.meta.geographic && p.meta.has_origin);
    CHECK_INT_EQ(p.nfiles, 5);
    CHECK(strstr(p.files[0].path, "N11E000.hgt") && p.files[0].path[0] == '/');
    CHECK_INT_EQ(tb_pyramid_stale(&p, NULL), 0);
    CHECK(tb_pyramid_matches(&p, &src, t));
    CHECK(!tb_pyramid_matches(&p, &src, 0));

    /* A tile gone. */
    char gone[256];
    snprintf(gone, sizeof gone, "%s", p.files[4].path);
    char moved[300];
    snprintf(moved, sizeof moved, "%s.away", gone);
    CHECK(rename(gone, moved) == 0);
    CHECK_INT_EQ(tb_pyramid_stale(&p, &err), 1);
    CHECK(strstr(err.msg, gone) && strstr(err.msg, "gone"));
    CHECK(!tb_pyramid_matches(&p, &src, t));
    CHECK(rename(moved, gone) == 0);

    /* Stale: a tile's mtime moves (its bytes the same). */
    struct timespec ts[2] = {{.tv_sec = 1000000000, .tv_nsec = 0}, {.tv_sec = 1000000000, .tv_nsec = 0}};
    CHECK(utimensat(AT_FDCWD, src.files[2].path, ts, 0) == 0);
    CHECK_INT_EQ(tb_pyramid_stale(&p, &err), 1);
    CHECK(strstr(err.msg, src.files[2].path) && strstr(err.msg, "changed"));
    CHECK(!tb_pyramid_matches(&p, &src, t));
    /* Through tb_dem_load: samples as before, and a note saying stale. */
    tb_dem viaload;
    CHECK_INT_EQ(tb_dem_load(path, &viaload, &err), TB_OK);
    CHECK(strstr(viaload.note, "stale"));
    for (size_t i = 0; i < (size_t)m.width * m.height; i++) CHECK(same_sample(viaload.h[i], whole.h[i]));
    CHECK(!strcmp(viaload.format, "terrabox pyramid"));
    tb_dem_free(&viaload);
    /* The cache path: under $XDG_CACHE_HOME/terrabox, one name per source
     * list and tile size. */
    char cache[128], c1[512], c2[512];
    snprintf(cache, sizeof cache, "%s/cache", tmpdir);
    setenv("XDG_CACHE_HOME", cache, 1);
    CHECK_INT_EQ(tb_pyramid_cache_path(&src, 0, c1, sizeof c1, &err), TB_OK);
    CHECK(!strncmp(c1, cache, strlen(cache)) && strstr(c1, "/terrabox/") && strstr(c1, ".tbpyr"));
    CHECK_INT_EQ(tb_pyramid_cache_path(&src, 16, c2, sizeof c2, &err), TB_OK);
    CHECK(strcmp(c1, c2));
    struct stat sb;
    snprintf(c2, sizeof c2, "%s/terrabox", cache);
    CHECK(stat(c2, &sb) == 0 && S_ISDIR(sb.st_mode));
    tb_pyramid_close(&p);
    tb_pyramid_source_free(&src);

    /* A file source: one tile; stale when touched. */
    char one[200];
    snprintf(one, sizeof one, "%s/N10E000.hgt", dir);
    CHECK_INT_EQ(tb_pyramid_source_file(&src, one, &err), TB_OK);
    CHECK_INT_EQ(tb_pyramid_build(&src, path, 16, NULL, NULL, &err), TB_OK);
    CHECK_INT_EQ(tb_pyramid_open(path, &p, &err), TB_OK);
    tb_dem tile;
    CHECK_INT_EQ(tb_dem_load(one, &tile, &err), TB_OK);
    check_against(&p, &tile, 16);
    CHECK(tb_pyramid_matches(&p, &src, 16));
    ts[1].tv_nsec = 1; /* one nanosecond later */
    CHECK_INT_EQ(utimensat(AT_FDCWD, one, ts, 0), 0);
    CHECK_INT_EQ(tb_pyramid_stale(&p, NULL), 1);
    tb_dem_free(&tile);
    tb_pyramid_close(&p);
    tb_pyramid_source_free(&src);
    tb_dem_free(&whole);
    tb_mosaic_close(&m);
    printf("mosaic source: every level as subsampled from tb_mosaic_load; stale sources reported\n");
}

/* tb_pyramid_open (and tb_dem_load) on `path` must fail with TB_EFORMAT
 * naming the file and `needle`. */
static void expect_bad(const char *path, const char *needle)
{
    tb_pyramid p;
    tb_error err = {0};
    tb_status st = tb_pyramid_open(path, &p, &err);
    if (st != TB_EFORMAT || !strstr(err.msg, path) || (needle && !strstr(err.msg, needle))) {
        fprintf(stderr, "%s: status %s, message '%s' (want TB_EFORMAT and '%s')\n", path, tb_status_name(st),
                err.msg, needle ? needle : "");
        exit(1);
    }
    static const unsigned char zero[sizeof p] = {0};
    CHECK(!memcmp(&p, zero, sizeof p));
    tb_dem d;
    st = tb_dem_load(path, &d, &err);
    CHECK(st != TB_OK && strstr(err.msg, path));
}

static void test_corruption(void)
{
    char good[128], bad[128];
    snprintf(good, sizeof good, "%s/good.tbpyr", tmpdir);
    snprintf(bad, sizeof bad, "%s/bad.tbpyr", tmpdir);
    tb_dem d;
    synth_dem(&d, 100, 50, 3);
    build_dem(&d, good, 16, NULL);
    size_t n;
    unsigned char *f = tb_test_read_bytes(good, &n);
    uint64_t dir = le64(f + 40), data = le64(f + 48);
    CHECK(data < n && dir < data);

    tb_test_write_bytes(bad, f, 0);
    expect_bad(bad, "empty");
    const size_t cuts[] = {1, 7, 8, 100, 255, 256, (size_t)dir + 4, (size_t)data - 1, (size_t)data, n / 2, n - 1};
    for (size_t i = 0; i < sizeof cuts / sizeof cuts[0]; i++) {
        tb_test_write_bytes(bad, f, cuts[i]);
        expect_bad(bad, NULL);
    }
    /* Every single byte of the header, source list and directory flipped. */
    for (uint64_t i = 0; i < data; i++) {
        f[i] ^= 0x40;
        tb_test_write_bytes(bad, f, n);
        expect_bad(bad, NULL);
        f[i] ^= 0x40;
    }
    /* A wrong version, with a checksum that matches. */
    set_le32(f + 8, 4);
    fix_checksum(f);
    tb_test_write_bytes(bad, f, n);
    expect_bad(bad, "format version 4");
    set_le32(f + 8, 2); /* the format before the neighbour differences */
    fix_checksum(f);
    tb_test_write_bytes(bad, f, n);
    expect_bad(bad, "format version 2");
    set_le32(f + 8, 1); /* the first format, before grid order and the mipmap */
    fix_checksum(f);
    tb_test_write_bytes(bad, f, n);
    expect_bad(bad, "format version 1");
    set_le32(f + 8, 3);
    /* The max mipmap's place or levels moved, with a checksum that matches. */
    uint64_t mip_at = le64(f + 224);
    set_le64(f + 224, mip_at + 64);
    fix_checksum(f);
    tb_test_write_bytes(bad, f, n);
    expect_bad(bad, "max mipmap");
    set_le64(f + 224, mip_at);
    set_le32(f + 216, 1);
    fix_checksum(f);
    tb_test_write_bytes(bad, f, n);
    expect_bad(bad, "max mipmap");
    set_le32(f + 216, 2);
    /* A tile offset beyond the file. */
    uint64_t off = le64(f + dir + 8);
    set_le64(f + dir + 8, n + 4096);
    fix_checksum(f);
    tb_test_write_bytes(bad, f, n);
    expect_bad(bad, "outside");
    set_le64(f + dir + 8, off);
    /* Two tiles at one offset. */
    set_le64(f + dir + 8, le64(f + dir));
    fix_checksum(f);
    tb_test_write_bytes(bad, f, n);
    expect_bad(bad, "overlaps");
    set_le64(f + dir + 8, off);
    /* A raster size its tiles do not fit, with a matching checksum (one that
     * keeps every count, like 101, only a checksum catches). */
    set_le32(f + 16, 130);
    fix_checksum(f);
    tb_test_write_bytes(bad, f, n);
    expect_bad(bad, "inconsistent");
    set_le32(f + 16, 100);
    fix_checksum(f);
    tb_test_write_bytes(bad, f, n);
    tb_pyramid p;
    tb_error err = {0};
    CHECK_INT_EQ(tb_pyramid_open(bad, &p, &err), TB_OK); /* the fix-ups restore it */
    tb_pyramid_close(&p);
    /* A max mipmap level: a flipped byte (checked at first use), and a NaN
     * whose checksum matches (the split's bounds would break on it). */
    {
        CHECK_INT_EQ(tb_pyramid_open(good, &p, &err), TB_OK);
        uint64_t lvl = mip_at + p.mip_off[3];
        tb_pyramid_close(&p);
        f[lvl + 8 + 5] ^= 0x10;
        tb_test_write_bytes(bad, f, n);
        f[lvl + 8 + 5] ^= 0x10;
        const float *v;
        CHECK_INT_EQ(tb_pyramid_open(bad, &p, &err), TB_OK);
        CHECK_INT_EQ(tb_pyramid_mip_get(&p, 2, &v, &err), TB_OK);
        CHECK_INT_EQ(tb_pyramid_mip_get(&p, 3, &v, &err), TB_EFORMAT);
        CHECK(strstr(err.msg, bad) && strstr(err.msg, "corrupt"));
        tb_pyramid_close(&p);
        unsigned char keep[4];
        memcpy(keep, f + lvl + 8, 4);
        uint32_t old_sum = le32(f + lvl);
        set_le32(f + lvl + 8, 0x7fc00000u); /* NaN */
        uint32_t sum = 2166136261u;
        CHECK_INT_EQ(tb_pyramid_open(good, &p, &err), TB_OK);
        size_t nodes = (size_t)p.mip_cw[3] * p.mip_ch[3];
        tb_pyramid_close(&p);
        for (size_t i = 0; i < nodes; i++) sum = (sum ^ le32(f + lvl + 8 + 4 * i)) * 16777619u;
        set_le32(f + lvl, sum);
        tb_test_write_bytes(bad, f, n);
        CHECK_INT_EQ(tb_pyramid_open(bad, &p, &err), TB_OK);
        CHECK_INT_EQ(tb_pyramid_mip_get(&p, 3, &v, &err), TB_EFORMAT);
        CHECK(strstr(err.msg, bad) && strstr(err.msg, "nan"));
        tb_pyramid_close(&p);
        memcpy(f + lvl + 8, keep, 4);
        set_le32(f + lvl, old_sum);
    }
    /* Tile data: opening succeeds (tiles are checked when first used), the
     * flipped tile is TB_EFORMAT naming the file, its neighbours are fine. */
    uint64_t t1 = le64(f + dir + 8); /* level 0, tile (1, 0) */
    const uint64_t where[] = {0, 8, 12, 16, 16 + 4 * 17 * 17 - 1, 16 + 4 * 17 * 17 + 3};
    for (size_t i = 0; i < sizeof where / sizeof where[0]; i++) {
        f[t1 + where[i]] ^= 0x01;
        tb_test_write_bytes(bad, f, n);
        f[t1 + where[i]] ^= 0x01;
        CHECK_INT_EQ(tb_pyramid_open(bad, &p, &err), TB_OK);
        tb_pyramid_tile tile;
        CHECK_INT_EQ(tb_pyramid_tile_get(&p, 0, 0, 0, &tile, &err), TB_OK);
        CHECK_INT_EQ(tb_pyramid_tile_get(&p, 0, 1, 0, &tile, &err), TB_EFORMAT);
        CHECK(strstr(err.msg, bad) && strstr(err.msg, "corrupt"));
        float v;
        CHECK_INT_EQ(tb_pyramid_read_window(&p, 0, 20, 3, 1, 1, &v, &err), TB_EFORMAT);
        tb_dem l0;
        CHECK_INT_EQ(tb_pyramid_load_level0(&p, &l0, &err), TB_EFORMAT);
        CHECK(l0.h == NULL);
        tb_pyramid_close(&p);
        tb_dem viaload;
        CHECK_INT_EQ(tb_dem_load(bad, &viaload, &err), TB_EFORMAT);
        CHECK(strstr(err.msg, bad));
    }
    /* Not a pyramid at all; a directory. */
    tb_test_write_bytes(bad, "II*\0 garbage garbage garbage", 28);
    CHECK_INT_EQ(tb_pyramid_open(bad, &p, &err), TB_EFORMAT);
    CHECK(strstr(err.msg, bad) && strstr(err.msg, "magic"));
    CHECK_INT_EQ(tb_pyramid_open(tmpdir, &p, &err), TB_EIO);
    free(f);
    tb_dem_free(&d);
    printf("corruption: truncations, every header and directory byte, wrong version and offset: TB_EFORMAT; "
           "a corrupt tile fails its checksum\n");
}

/* tests/fuzz/seeds/make-seeds.py writes pyramid files from docs/PYRAMID.md
 * alone: the builder must write the same bytes for the same DEMs. */
static void test_independent_writer(void)
{
    static const struct { const char *name; int w, h, t; double sx, sy, sz; } seeds[] = {
        {"ramp-9x6-t4.tbpyr", 9, 6, 4, 10.0, 12.5, 0.5}, {"voids-5x3-t2.tbpyr", 5, 3, 2, 30, 30, 1},
        {"one-1x1.tbpyr", 1, 1, 1, 30, 30, 1},
    };
    for (int k = 0; k < 3; k++) {
        tb_dem d = {0};
        tb_error err = {0};
        CHECK_INT_EQ(tb_dem_alloc(&d, seeds[k].w, seeds[k].h, "seed", &err), TB_OK);
        for (int y = 0; y < d.height; y++)
            for (int x = 0; x < d.width; x++) {
                int i = y * d.width + x;
                d.h[i] = k == 0 ? (float)(x * 10 - y) : k == 1 ? (i == 1 || i == 8 ? NAN : (float)(i + 1)) : 42;
            }
        if (k == 1) d.h[14] = 15.5f;
        d.sx = seeds[k].sx;
        d.sy = seeds[k].sy;
        d.sz = seeds[k].sz;
        d.dx = d.dy = 1;
        snprintf(d.format, sizeof d.format, "synthetic");
        snprintf(d.sample_type, sizeof d.sample_type, "float32");
        char path[128], seed[512];
        snprintf(path, sizeof path, "%s/seed.tbpyr", tmpdir);
        snprintf(seed, sizeof seed, "%s/tests/fuzz/seeds/pyramid/%s", TB_SOURCE_DIR, seeds[k].name);
        build_dem(&d, path, seeds[k].t, NULL);
        size_t na, nb;
        unsigned char *a = tb_test_read_bytes(path, &na), *b = tb_test_read_bytes(seed, &nb);
        CHECK_INT_EQ(na, nb);
        for (size_t i = 0; i < na; i++)
            if (a[i] != b[i]) {
                fprintf(stderr, "%s: byte %zu is %u, the independent writer's %u\n", seeds[k].name, i, a[i], b[i]);
                exit(1);
            }
        free(a);
        free(b);
        tb_dem_free(&d);
    }
    printf("independent writer (make-seeds.py): the same bytes\n");
}

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

static int test_real_california(void)
{
    char dir[512], probe[600];
    snprintf(dir, sizeof dir, "%s/srtm3_california", tb_test_data_dir());
    if (!tb_test_data_file(probe, sizeof probe, "srtm3_california/N36W115.hgt")) return 0;
    tb_mosaic m;
    tb_error err = {0};
    CHECK_INT_EQ(tb_mosaic_open_dir(dir, &m, &err), TB_OK);
    CHECK(m.count == 36 && m.width == 10801 && m.height == 4801);
    tb_pyramid_source src;
    CHECK_INT_EQ(tb_pyramid_source_mosaic(&src, &m, &err), TB_OK);
    char path[128];
    snprintf(path, sizeof path, "%s/california.tbpyr", tmpdir);
    tb_pyramid_build_stats bs;
    tb_status st = tb_pyramid_build(&src, path, 0, stdout, &bs, &err);
    if (st) fprintf(stderr, "%s\n", err.msg);
    CHECK_INT_EQ(st, TB_OK);
    printf("california: built in %.2f s, %.1f M samples/s, %llu bytes (%.1f MiB), %d levels, %llu tiles, "
           "buffers %.1f MiB\n", bs.seconds, bs.samples / bs.seconds / 1e6, (unsigned long long)bs.file_bytes,
           bs.file_bytes / 1048576.0, bs.levels, (unsigned long long)bs.tiles, bs.buffer_bytes / 1048576.0);
    CHECK_LE(bs.buffer_bytes, (size_t)257 * 10801 * 4 * 7 + 300000 + 4 * ((1u << 20) + 2)); /* and the median's samples */
    double t0 = now_s();
    tb_pyramid p;
    CHECK_INT_EQ(tb_pyramid_open(path, &p, &err), TB_OK);
    CHECK_INT_EQ(p.nlevels, 7); /* 10801 x 4801 .. 170 x 76 */
    CHECK(p.levels[6].width == 170 && p.levels[6].height == 76);
    tb_dem l0, ref;
    CHECK_INT_EQ(tb_pyramid_load_level0(&p, &l0, &err), TB_OK);
    printf("california: level 0 loaded (checksums checked) in %.2f s\n", now_s() - t0);
    CHECK_INT_EQ(tb_mosaic_load(&m, &ref, &err), TB_OK);
    size_t unequal = 0;
    for (size_t i = 0; i < (size_t)ref.width * ref.height; i++) unequal += !same_sample(l0.h[i], ref.h[i]);
    CHECK_INT_EQ(unequal, 0);
    CHECK(l0.min == ref.min && l0.max == ref.max && l0.sx == ref.sx && l0.sy == ref.sy);
    /* The coarsest level against the mosaic subsampled by 64 (edge kept). */
    const tb_pyramid_level *top = &p.levels[6];
    float *win = malloc(sizeof *win * (size_t)top->width * top->height);
    CHECK(win);
    CHECK_INT_EQ(tb_pyramid_read_window(&p, 6, 0, 0, top->width, top->height, win, &err), TB_OK);
    for (int y = 0; y < top->height; y++)
        for (int x = 0; x < top->width; x++) CHECK(same_sample(win[(size_t)y * top->width + x], ref_sample(&ref, 6, x, y)));
    free(win);
    tb_dem_free(&l0);
    tb_dem_free(&ref);
    tb_pyramid_close(&p);
    tb_pyramid_source_free(&src);
    tb_mosaic_close(&m);
    unlink(path);
    return 1;
}

int main(void)
{
    tb_test_make_tmpdir(tmpdir, sizeof tmpdir, "pyramid");

    test_synthetic();
    test_mosaic_source();
    test_corruption();
    test_independent_writer();
    printf("synthetic tests passed\n");
    if (!test_real_california()) {
        printf("SKIP: no srtm3_california in %s\n", tb_test_data_dir());
        return TB_SKIP_CODE;
    }
    printf("real-data tests passed\n");
    return 0;
}
