/* TIFF window reads (tb_dem_tiff_window_*), the pyramid builder's source of a
 * single TIFF: tiled and stripped files of several sample types with nodata,
 * read by random windows (edges included) and by the builder's bands, against
 * tb_dem_load of the same file; a pyramid built through the window reader
 * against one built from the loaded DEM, tile for tile; truncated and corrupt
 * files fail naming the file. */
#define _POSIX_C_SOURCE 200809L

#include "dem.h"
#include "pyramid.h"
#include "test.h"
#include "test_tmpdir.h"

#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <tiffio.h>
#include <unistd.h>

static char tmpdir[64];

static int same_sample(float a, float b)
{
    return a == b || (isnan(a) && isnan(b));
}

typedef struct spec {
    const char *name;
    int w, h;
    uint16_t bps, fmt;
    int tile;            /* 0: strips */
    int rows_per_strip;
    size_t strip_max;    /* the window reader's (0: its default) */
    uint16_t compression;
    const char *nodata;  /* GDAL_NODATA text, or NULL */
    double nodata_value;
} spec;

/* The samples the test writes: distinct along both axes (an offset window
 * or a flipped raster reads other values), nodata at scattered samples. */
static double value(const spec *s, int x, int y)
{
    if (s->nodata && (x * 31 + y * 17) % 23 == 0) return s->nodata_value;
    /* Infinities, which tb_dem_load reads as nodata. */
    if (s->fmt == SAMPLEFORMAT_IEEEFP && (x * 13 + y * 7) % 101 == 3) return INFINITY;
    double v = (double)((x * 7 + y * 131) % 3001) - 700;
    if (s->fmt == SAMPLEFORMAT_IEEEFP) v += 0.25 * ((x + y) % 4);
    if (s->fmt == SAMPLEFORMAT_UINT) v = fabs(v);
    return v;
}

static void put(unsigned char *dst, double v, const spec *s)
{
    if (s->bps == 16 && s->fmt == SAMPLEFORMAT_INT) { int16_t x = (int16_t)v; memcpy(dst, &x, 2); }
    else if (s->bps == 16) { uint16_t x = (uint16_t)v; memcpy(dst, &x, 2); }
    else if (s->bps == 32 && s->fmt == SAMPLEFORMAT_INT) { int32_t x = (int32_t)v; memcpy(dst, &x, 4); }
    else if (s->bps == 32) { float x = (float)v; memcpy(dst, &x, 4); }
    else memcpy(dst, &v, 8);
}

static void write_tiff(const char *path, const spec *s)
{
    static const TIFFFieldInfo info[] = {
        {33550, -1, -1, TIFF_DOUBLE, FIELD_CUSTOM, 1, 1, "ModelPixelScaleTag"},
        {33922, -1, -1, TIFF_DOUBLE, FIELD_CUSTOM, 1, 1, "ModelTiepointTag"},
        {42113, -1, -1, TIFF_ASCII, FIELD_CUSTOM, 1, 0, "GDALNoDataTag"},
    };
    TIFF *tif = TIFFOpen(path, "w");
    CHECK(tif);
    CHECK(TIFFMergeFieldInfo(tif, info, 3) == 0);
    CHECK(TIFFSetField(tif, TIFFTAG_IMAGEWIDTH, (uint32_t)s->w));
    CHECK(TIFFSetField(tif, TIFFTAG_IMAGELENGTH, (uint32_t)s->h));
    CHECK(TIFFSetField(tif, TIFFTAG_BITSPERSAMPLE, s->bps));
    CHECK(TIFFSetField(tif, TIFFTAG_SAMPLESPERPIXEL, 1));
    CHECK(TIFFSetField(tif, TIFFTAG_SAMPLEFORMAT, s->fmt));
    CHECK(TIFFSetField(tif, TIFFTAG_PHOTOMETRIC, PHOTOMETRIC_MINISBLACK));
    CHECK(TIFFSetField(tif, TIFFTAG_PLANARCONFIG, PLANARCONFIG_CONTIG));
    CHECK(TIFFSetField(tif, TIFFTAG_COMPRESSION, s->compression));
    double scale[3] = {30, 20, 0}, tie[6] = {0, 0, 0, 500000, 4100000, 0};
    CHECK(TIFFSetField(tif, 33550, 3, scale));
    CHECK(TIFFSetField(tif, 33922, 6, tie));
    if (s->nodata) CHECK(TIFFSetField(tif, 42113, s->nodata));
    int b = s->bps / 8;
    if (s->tile) {
        CHECK(TIFFSetField(tif, TIFFTAG_TILEWIDTH, (uint32_t)s->tile));
        CHECK(TIFFSetField(tif, TIFFTAG_TILELENGTH, (uint32_t)s->tile));
        unsigned char *buf = calloc((size_t)s->tile * s->tile, (size_t)b);
        CHECK(buf);
        for (int ty = 0; ty < s->h; ty += s->tile)
            for (int tx = 0; tx < s->w; tx += s->tile) {
                memset(buf, 0, (size_t)s->tile * s->tile * b);
                for (int r = 0; r < s->tile && ty + r < s->h; r++)
                    for (int c = 0; c < s->tile && tx + c < s->w; c++)
                        put(buf + ((size_t)r * s->tile + c) * b, value(s, tx + c, ty + r), s);
                CHECK(TIFFWriteTile(tif, buf, (uint32_t)tx, (uint32_t)ty, 0, 0) > 0);
            }
        free(buf);
    } else {
        CHECK(TIFFSetField(tif, TIFFTAG_ROWSPERSTRIP, (uint32_t)s->rows_per_strip));
        unsigned char *row = malloc((size_t)s->w * b);
        CHECK(row);
        for (int y = 0; y < s->h; y++) {
            for (int x = 0; x < s->w; x++) put(row + (size_t)x * b, value(s, x, y), s);
            CHECK(TIFFWriteScanline(tif, row, (uint32_t)y, 0) == 1);
        }
        free(row);
    }
    CHECK(TIFFWriteDirectory(tif));
    TIFFClose(tif);
}

static uint32_t lcg(uint32_t *state)
{
    *state = *state * 1664525u + 1013904223u;
    return *state >> 8;
}

/* Window (x0, y0, w, h) read through wr against d; reports the first difference. */
static void check_window(tb_dem_window *wr, const tb_dem *d, const char *name, int x0, int y0, int w, int h,
                         float *buf)
{
    tb_error err = {0};
    tb_status st = tb_dem_tiff_window_read(wr, x0, y0, w, h, buf, &err);
    if (st) fprintf(stderr, "%s: %s\n", name, err.msg);
    CHECK_INT_EQ(st, TB_OK);
    for (int y = 0; y < h; y++)
        for (int x = 0; x < w; x++) {
            float a = buf[(size_t)y * w + x], b = d->h[(size_t)(y0 + y) * d->width + x0 + x];
            if (!same_sample(a, b)) {
                fprintf(stderr, "%s: window %d x %d at (%d, %d): sample (%d, %d) is %g, tb_dem_load's %g\n", name,
                        w, h, x0, y0, x0 + x, y0 + y, a, b);
                exit(1);
            }
        }
}

static void test_windows(const spec *s)
{
    char path[128];
    snprintf(path, sizeof path, "%s/%s.tif", tmpdir, s->name);
    write_tiff(path, s);
    tb_error err = {0};
    tb_dem d;
    CHECK_INT_EQ(tb_dem_load(path, &d, &err), TB_OK);
    /* The loader itself against what was written (north row first). */
    for (int k = 0; k < 50; k++) {
        int x = (k * 37) % s->w, y = (k * 53) % s->h;
        double v = value(s, x, y);
        float want = (s->nodata && v == s->nodata_value) || isinf(v) ? NAN : (float)v;
        CHECK(same_sample(d.h[(size_t)y * s->w + x], want));
    }
    if (s->nodata) CHECK(d.nodata_count > 0);
    tb_dem_window *wr = NULL;
    CHECK_INT_EQ(tb_dem_tiff_window_open(path, s->strip_max, &wr, &err), TB_OK);
    float *buf = malloc(sizeof *buf * (size_t)s->w * s->h);
    CHECK(buf);
    uint32_t rng = 12345u + (uint32_t)s->w;
    for (int k = 0; k < 300; k++) {
        int w = 1 + (int)(lcg(&rng) % (uint32_t)s->w), h = 1 + (int)(lcg(&rng) % (uint32_t)(s->h < 80 ? s->h : 80));
        int x0 = (int)(lcg(&rng) % (uint32_t)(s->w - w + 1)), y0 = (int)(lcg(&rng) % (uint32_t)(s->h - h + 1));
        /* Every fourth window on an edge or corner. */
        switch (k % 16) {
        case 0: x0 = 0; break;
        case 4: x0 = s->w - w; break;
        case 8: y0 = s->h - h; break;
        case 12: x0 = s->w - w; y0 = s->h - h; break;
        default: break;
        }
        check_window(wr, &d, s->name, x0, y0, w, h, buf);
    }
    check_window(wr, &d, s->name, 0, 0, s->w, s->h, buf);
    check_window(wr, &d, s->name, s->w - 1, s->h - 1, 1, 1, buf);
    CHECK_INT_EQ(tb_dem_tiff_window_read(wr, 1, 0, s->w, 1, buf, &err), TB_EUSAGE);
    CHECK_INT_EQ(tb_dem_tiff_window_read(wr, 0, -1, 1, 1, buf, &err), TB_EUSAGE);
    tb_dem_tiff_window_close(wr);
    /* The builder's pattern: full-width bands, north to south and south to
     * north (pyramid format 2 reads south first), each tile or strip decoded
     * once either way (a file read by scanline: each row, going south). */
    int scanline = s->strip_max && !s->tile;
    uint64_t blocks = scanline ? (uint64_t)s->h
                    : s->tile ? (uint64_t)((s->w + s->tile - 1) / s->tile) * ((s->h + s->tile - 1) / s->tile)
                              : (uint64_t)((s->h + s->rows_per_strip - 1) / s->rows_per_strip);
    for (int south_first = 0; south_first < 2; south_first++) {
        CHECK_INT_EQ(tb_dem_tiff_window_open(path, s->strip_max, &wr, &err), TB_OK);
        for (int k = 0; k * 17 < s->h; k++) {
            int y = south_first ? s->h - 17 * (k + 1) : 17 * k, h = 17;
            if (y < 0) {
                h += y;
                y = 0;
            }
            if (y + h > s->h) h = s->h - y;
            check_window(wr, &d, s->name, 0, y, s->w, h, buf);
        }
        if (!(scanline && south_first) && tb_dem_tiff_window_decoded(wr) != blocks) {
            fprintf(stderr, "%s: a sweep %s decoded %llu blocks, not %llu\n", s->name,
                    south_first ? "north from the south" : "south from the north",
                    (unsigned long long)tb_dem_tiff_window_decoded(wr), (unsigned long long)blocks);
            exit(1);
        }
        tb_dem_tiff_window_close(wr);
    }
    free(buf);
    tb_dem_free(&d);
    printf("%s (%d x %d, %s): windows equal tb_dem_load's samples\n", s->name, s->w, s->h,
           s->tile ? "tiled" : "stripped");
}

/* A pyramid of the file through tb_pyramid_source_file (the window reader)
 * against one of tb_dem_load's DEM (tb_pyramid_source_dem), tile for tile. */
static void test_pyramid(const spec *s, int t)
{
    char path[128], a[160], b[160];
    snprintf(path, sizeof path, "%s/%s.tif", tmpdir, s->name);
    snprintf(a, sizeof a, "%s/%s-window.tbpyr", tmpdir, s->name);
    snprintf(b, sizeof b, "%s/%s-dem.tbpyr", tmpdir, s->name);
    tb_error err = {0};
    tb_dem d;
    CHECK_INT_EQ(tb_dem_load(path, &d, &err), TB_OK);
    tb_pyramid_source sa, sb;
    CHECK_INT_EQ(tb_pyramid_source_file(&sa, path, &err), TB_OK);
    CHECK(sa.window != NULL);
    CHECK_INT_EQ(tb_pyramid_source_dem(&sb, &d, "in memory", &err), TB_OK);
    tb_status st = tb_pyramid_build(&sa, a, t, NULL, NULL, &err);
    if (st) fprintf(stderr, "%s\n", err.msg);
    CHECK_INT_EQ(st, TB_OK);
    CHECK(sa.loaded->h == NULL); /* never loaded whole */
    CHECK_INT_EQ(tb_pyramid_build(&sb, b, t, NULL, NULL, &err), TB_OK);
    tb_pyramid pa, pb;
    CHECK_INT_EQ(tb_pyramid_open(a, &pa, &err), TB_OK);
    CHECK_INT_EQ(tb_pyramid_open(b, &pb, &err), TB_OK);
    CHECK(pa.nlevels == pb.nlevels && pa.ntiles == pb.ntiles && pa.nlevels >= 3);
    CHECK(pa.meta.sx == d.sx && pa.meta.sy == d.sy && pa.meta.x0 == d.x0 && pa.meta.y0 == d.y0);
    CHECK(pa.meta.min == d.min && pa.meta.max == d.max);
    CHECK_INT_EQ(pa.meta.nodata_count, d.nodata_count);
    CHECK_INT_EQ(pa.meta.has_nodata, d.has_nodata);
    size_t n = (size_t)(t + 1) * (t + 1);
    for (int m = 0; m < pa.nlevels; m++)
        for (int ty = 0; ty < pa.levels[m].tiles_y; ty++)
            for (int tx = 0; tx < pa.levels[m].tiles_x; tx++) {
                tb_pyramid_tile ta, tb;
                CHECK_INT_EQ(tb_pyramid_tile_get(&pa, m, tx, ty, &ta, &err), TB_OK);
                CHECK_INT_EQ(tb_pyramid_tile_get(&pb, m, tx, ty, &tb, &err), TB_OK);
                CHECK(ta.min == tb.min && ta.max == tb.max);
                for (size_t i = 0; i < n; i++)
                    if (!same_sample(ta.h[i], tb.h[i])) {
                        fprintf(stderr, "%s: level %d tile (%d, %d) sample %zu: %g, from the DEM %g\n", s->name, m,
                                tx, ty, i, ta.h[i], tb.h[i]);
                        exit(1);
                    }
            }
    printf("%s: pyramid through the window reader (T = %d, %d levels, %llu tiles) equals the DEM's\n", s->name, t,
           pa.nlevels, (unsigned long long)pa.ntiles);
    tb_pyramid_close(&pa);
    tb_pyramid_close(&pb);
    tb_pyramid_source_free(&sa);
    tb_pyramid_source_free(&sb);
    tb_dem_free(&d);
    unlink(a);
    unlink(b);
}

static void expect_named(tb_status st, const tb_error *err, const char *path, const char *needle)
{
    CHECK(st != TB_OK);
    if (!strstr(err->msg, path) || (needle && !strstr(err->msg, needle))) {
        fprintf(stderr, "message '%s' lacks '%s' or '%s'\n", err->msg, path, needle ? needle : "");
        exit(1);
    }
    printf("  refused: %s\n", err->msg);
}

static void test_broken(void)
{
    spec s = {"broken", 300, 200, 16, SAMPLEFORMAT_INT, 64, 0, 0, COMPRESSION_ADOBE_DEFLATE, "-32768", -32768};
    char path[128], out[160];
    snprintf(path, sizeof path, "%s/broken.tif", tmpdir);
    snprintf(out, sizeof out, "%s/broken.tbpyr", tmpdir);
    tb_error err = {0};
    /* Truncated under an open source (its directory read, its tiles gone). */
    write_tiff(path, &s);
    tb_pyramid_source src;
    CHECK_INT_EQ(tb_pyramid_source_file(&src, path, &err), TB_OK);
    long size = 0;
    {
        FILE *f = fopen(path, "rb");
        CHECK(f);
        fseek(f, 0, SEEK_END);
        size = ftell(f);
        fclose(f);
    }
    CHECK(truncate(path, size / 2) == 0);
    expect_named(tb_pyramid_build(&src, out, 16, NULL, NULL, &err), &err, path, "cannot decode tile");
    CHECK(access(out, F_OK) != 0);
    tb_pyramid_source_free(&src);
    /* Truncated before: the directory (at the end) is gone. */
    err.msg[0] = '\0';
    expect_named(tb_pyramid_source_file(&src, path, &err), &err, path, NULL);
    /* A deflate stream that does not decode: the first tile's bytes overwritten. */
    write_tiff(path, &s);
    TIFF *tif = TIFFOpen(path, "r");
    CHECK(tif);
    uint64_t *offsets = NULL;
    CHECK(TIFFGetField(tif, TIFFTAG_TILEOFFSETS, &offsets));
    uint64_t at = offsets[0];
    TIFFClose(tif);
    FILE *f = fopen(path, "r+b");
    CHECK(f);
    CHECK(fseek(f, (long)at, SEEK_SET) == 0);
    unsigned char junk[64];
    memset(junk, 0xA5, sizeof junk);
    CHECK(fwrite(junk, 1, sizeof junk, f) == sizeof junk);
    fclose(f);
    tb_dem_window *wr = NULL;
    CHECK_INT_EQ(tb_dem_tiff_window_open(path, 0, &wr, &err), TB_OK);
    float buf[4];
    expect_named(tb_dem_tiff_window_read(wr, 0, 0, 2, 2, buf, &err), &err, path, "tile 0");
    /* Tiles after it still read. */
    CHECK_INT_EQ(tb_dem_tiff_window_read(wr, 100, 100, 2, 2, buf, &err), TB_OK);
    tb_dem_tiff_window_close(wr);
    /* The same in a stripped file: the strip is named, the ones above read. */
    s.tile = 0;
    s.rows_per_strip = 8;
    write_tiff(path, &s);
    tif = TIFFOpen(path, "r");
    CHECK(tif);
    CHECK(TIFFGetField(tif, TIFFTAG_STRIPOFFSETS, &offsets));
    at = offsets[2];
    TIFFClose(tif);
    f = fopen(path, "r+b");
    CHECK(f);
    CHECK(fseek(f, (long)at, SEEK_SET) == 0);
    CHECK(fwrite(junk, 1, sizeof junk, f) == sizeof junk);
    fclose(f);
    CHECK_INT_EQ(tb_dem_tiff_window_open(path, 0, &wr, &err), TB_OK);
    float *rows = malloc(sizeof *rows * 300 * 24);
    CHECK(rows);
    CHECK_INT_EQ(tb_dem_tiff_window_read(wr, 0, 0, 300, 16, rows, &err), TB_OK);
    expect_named(tb_dem_tiff_window_read(wr, 0, 8, 300, 24, rows, &err), &err, path, "strip 2 (rows 16 to 23)");
    free(rows);
    tb_dem_tiff_window_close(wr);
    printf("broken files: refused naming the file\n");
}

int main(void)
{
    tb_test_make_tmpdir(tmpdir, sizeof tmpdir, "tiff-window");
    static const spec specs[] = {
        /* name, w, h, bps, fmt, tile, rows per strip, compression, nodata */
        {"int16-tiled", 203, 157, 16, SAMPLEFORMAT_INT, 32, 0, 0, COMPRESSION_NONE, "-32768", -32768},
        {"int16-stripped", 190, 141, 16, SAMPLEFORMAT_INT, 0, 7, 0, COMPRESSION_ADOBE_DEFLATE, "-32768", -32768},
        {"float32-tiled", 161, 129, 32, SAMPLEFORMAT_IEEEFP, 48, 0, 0, COMPRESSION_ADOBE_DEFLATE, "-9999", -9999},
        {"float32-stripped", 150, 133, 32, SAMPLEFORMAT_IEEEFP, 0, 1, 0, COMPRESSION_NONE, "-9999", -9999},
        {"uint16-stripped", 77, 64, 16, SAMPLEFORMAT_UINT, 0, 64, 0, COMPRESSION_LZW, NULL, 0},
        {"int32-tiled", 70, 90, 32, SAMPLEFORMAT_INT, 16, 0, 0, COMPRESSION_NONE, "-99999", -99999},
        {"uint16-one-tile", 70, 50, 16, SAMPLEFORMAT_UINT, 128, 0, 0, COMPRESSION_LZW, "0", 0},
        {"float64-stripped", 65, 66, 64, SAMPLEFORMAT_IEEEFP, 0, 5, 0, COMPRESSION_NONE, "-1e30", -1e30},
        /* One deflated strip over the reader's strip limit: read by scanline,
         * windows going back up restart the strip. */
        {"int16-one-strip", 120, 110, 16, SAMPLEFORMAT_INT, 0, 110, 1000, COMPRESSION_ADOBE_DEFLATE, "-32768",
         -32768},
    };
    for (size_t i = 0; i < sizeof specs / sizeof specs[0]; i++) test_windows(&specs[i]);
    test_pyramid(&specs[0], 16);
    test_pyramid(&specs[1], 16);
    test_pyramid(&specs[2], 8);
    test_pyramid(&specs[3], 32);
    test_broken();
    printf("tiff-window tests passed\n");
    return 0;
}
