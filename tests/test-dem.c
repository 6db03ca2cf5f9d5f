/* DEM loaders: real files from the shared data folder (skipped one by one
 * when absent), files the test writes itself (always run), broken files,
 * size limits and the procedural terrain. */
#define _POSIX_C_SOURCE 200809L

#include "dem.h"
#include "image_io.h"
#include "test.h"
#include "test_tmpdir.h"

#include <dirent.h>
#include <math.h>
#include <png.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <tiffio.h>
#include <unistd.h>

#define PI 3.14159265358979323846
#define R_EARTH 6378137.0
/* One 3" pixel (1/1200 degree) north-south, in metres. */
#define ARC3_M (1.0 / 1200 * PI / 180 * R_EARTH)

/* ---- helpers ---- */

static char tmpdir[64];

static const char *tmp_path(char *buf, size_t n, const char *name)
{
    snprintf(buf, n, "%s/%s", tmpdir, name);
    return buf;
}


/* Writes the first `keep` bytes of src to dst. */
static void write_prefix(const char *src, const char *dst, size_t keep)
{
    size_t n = 0;
    unsigned char *b = tb_test_read_bytes(src, &n);
    CHECK(keep <= n);
    tb_test_write_bytes(dst, b, keep);
    free(b);
}


static int same_samples(const tb_dem *a, const tb_dem *b)
{
    if (a->width != b->width || a->height != b->height)
        return 0;
    size_t n = (size_t)a->width * a->height;
    for (size_t i = 0; i < n; i++) {
        float x = a->h[i], y = b->h[i];
        if (!(x == y || (isnan(x) && isnan(y))))
            return 0;
    }
    return 1;
}

static int is_zeroed(const tb_dem *d)
{
    static const tb_dem zero;
    return memcmp(d, &zero, sizeof zero) == 0;
}

/* Loads a real data file; 0 (after the SKIP line) when it is absent. */
static int load_data(const char *rel, char *path, size_t n, tb_dem *dem)
{
    if (!tb_test_data_file(path, n, rel))
        return 0;
    tb_error err = {0};
    tb_status st = tb_dem_load(path, dem, &err);
    if (st != TB_OK)
        fprintf(stderr, "loading %s: %s (%s)\n", path, err.msg, tb_status_name(st));
    CHECK_INT_EQ(st, TB_OK);
    CHECK(dem->h != NULL);
    return 1;
}

/* Both entry points must fail on path with `want`, name the file in the
 * message and leave the output zeroed. info_too = 0 where only the samples
 * are broken (the header alone reads fine). */
static void expect_failure(const char *path, tb_status want, const char *needle, int info_too)
{
    tb_dem dem;
    memset(&dem, 0x5a, sizeof dem); /* garbage: the loader must clear it */
    tb_error err = {0};
    tb_status st = tb_dem_load(path, &dem, &err);
    if (st != want || !strstr(err.msg, path) || (needle && !strstr(err.msg, needle)))
        fprintf(stderr, "%s: got %s \"%s\", want %s containing \"%s\"\n", path,
                tb_status_name(st), err.msg, tb_status_name(want), needle ? needle : "");
    CHECK_INT_EQ(st, want);
    CHECK_INT_EQ(err.status, want);
    CHECK(strstr(err.msg, path) != NULL);
    CHECK(!needle || strstr(err.msg, needle) != NULL);
    CHECK(strchr(err.msg, '\n') == NULL);
    CHECK(is_zeroed(&dem));
    if (getenv("TB_TEST_VERBOSE"))
        printf("  %-10s %s\n", tb_status_name(st), err.msg);
    if (!info_too)
        return;
    tb_error err2 = {0};
    memset(&dem, 0x5a, sizeof dem);
    st = tb_dem_info_read(path, &dem, &err2);
    CHECK_INT_EQ(st, want);
    CHECK(strstr(err2.msg, path) != NULL);
    CHECK(is_zeroed(&dem));
}

/* ---- synthetic files written with libtiff / libpng ---- */

typedef struct tiff_spec {
    int w, h;
    uint16_t bps, fmt, spp;
    int tile;            /* tile side, 0 = strips */
    uint32_t rows_per_strip;
    uint16_t compression, predictor;
    const char *nodata;  /* GDAL_NODATA text or NULL */
    const double *scale, *tie;  /* ModelPixelScale (3), ModelTiepoint (6) or NULL */
    const uint16_t *keys;       /* GeoKeyDirectory or NULL */
    int nkeys_shorts;
    const double *transform;    /* ModelTransformation (16) or NULL */
} tiff_spec;

/* The value every synthetic TIFF holds at (c, r), in range for all types. */
static double synth_value(int c, int r, uint16_t fmt, uint16_t bps)
{
    int v = (c * 7 + r * 13) % 250;
    if (fmt == SAMPLEFORMAT_INT)
        return v - 120;
    if (fmt == SAMPLEFORMAT_IEEEFP)
        return (v - 120) * 0.25;
    return bps == 16 ? v * 200 : v;
}

static void put_sample(unsigned char *dst, double v, const tiff_spec *s)
{
    if (s->bps == 8) {
        uint8_t x = (uint8_t)v;
        memcpy(dst, &x, 1);
    } else if (s->bps == 16 && s->fmt == SAMPLEFORMAT_INT) {
        int16_t x = (int16_t)v;
        memcpy(dst, &x, 2);
    } else if (s->bps == 16) {
        uint16_t x = (uint16_t)v;
        memcpy(dst, &x, 2);
    } else if (s->fmt == SAMPLEFORMAT_IEEEFP && s->bps == 64) {
        memcpy(dst, &v, 8);
    } else if (s->fmt == SAMPLEFORMAT_IEEEFP) {
        float x = (float)v;
        memcpy(dst, &x, 4);
    } else if (s->fmt == SAMPLEFORMAT_UINT) {
        uint32_t x = (uint32_t)v;
        memcpy(dst, &x, 4);
    } else {
        int32_t x = (int32_t)v;
        memcpy(dst, &x, 4);
    }
}

static void register_geotiff_tags(TIFF *tif)
{
    static const TIFFFieldInfo info[] = {
        {33550, -1, -1, TIFF_DOUBLE, FIELD_CUSTOM, 1, 1, "ModelPixelScaleTag"},
        {33922, -1, -1, TIFF_DOUBLE, FIELD_CUSTOM, 1, 1, "ModelTiepointTag"},
        {34735, -1, -1, TIFF_SHORT, FIELD_CUSTOM, 1, 1, "GeoKeyDirectoryTag"},
        {42113, -1, -1, TIFF_ASCII, FIELD_CUSTOM, 1, 0, "GDALNoDataValue"},
        {34264, -1, -1, TIFF_DOUBLE, FIELD_CUSTOM, 1, 1, "ModelTransformationTag"},
    };
    CHECK(TIFFMergeFieldInfo(tif, info, 5) == 0);
}

static void write_tiff(const char *path, const tiff_spec *s)
{
    TIFF *tif = TIFFOpen(path, "w");
    CHECK(tif);
    register_geotiff_tags(tif);
    CHECK(TIFFSetField(tif, TIFFTAG_IMAGEWIDTH, (uint32_t)s->w));
    CHECK(TIFFSetField(tif, TIFFTAG_IMAGELENGTH, (uint32_t)s->h));
    CHECK(TIFFSetField(tif, TIFFTAG_BITSPERSAMPLE, s->bps));
    CHECK(TIFFSetField(tif, TIFFTAG_SAMPLESPERPIXEL, s->spp));
    CHECK(TIFFSetField(tif, TIFFTAG_SAMPLEFORMAT, s->fmt));
    CHECK(TIFFSetField(tif, TIFFTAG_PHOTOMETRIC,
                       s->spp == 3 ? PHOTOMETRIC_RGB : PHOTOMETRIC_MINISBLACK));
    CHECK(TIFFSetField(tif, TIFFTAG_PLANARCONFIG, PLANARCONFIG_CONTIG));
    CHECK(TIFFSetField(tif, TIFFTAG_COMPRESSION, s->compression));
    if (s->predictor)
        CHECK(TIFFSetField(tif, TIFFTAG_PREDICTOR, s->predictor));
    if (s->nodata)
        CHECK(TIFFSetField(tif, 42113, s->nodata));
    if (s->scale)
        CHECK(TIFFSetField(tif, 33550, 3, s->scale));
    if (s->tie)
        CHECK(TIFFSetField(tif, 33922, 6, s->tie));
    if (s->keys)
        CHECK(TIFFSetField(tif, 34735, s->nkeys_shorts, s->keys));
    if (s->transform)
        CHECK(TIFFSetField(tif, 34264, 16, s->transform));
    int bytes = s->bps / 8 * s->spp;
    if (s->tile) {
        CHECK(TIFFSetField(tif, TIFFTAG_TILEWIDTH, (uint32_t)s->tile));
        CHECK(TIFFSetField(tif, TIFFTAG_TILELENGTH, (uint32_t)s->tile));
        size_t tsize = (size_t)s->tile * s->tile * bytes;
        unsigned char *buf = calloc(1, tsize);
        CHECK(buf);
        for (int ty = 0; ty < s->h; ty += s->tile)
            for (int tx = 0; tx < s->w; tx += s->tile) {
                memset(buf, 0, tsize);
                for (int r = 0; r < s->tile && ty + r < s->h; r++)
                    for (int c = 0; c < s->tile && tx + c < s->w; c++)
                        for (int k = 0; k < s->spp; k++)
                            put_sample(buf + ((size_t)r * s->tile + c) * bytes + k * (s->bps / 8),
                                       synth_value(tx + c, ty + r, s->fmt, s->bps), s);
                CHECK(TIFFWriteTile(tif, buf, (uint32_t)tx, (uint32_t)ty, 0, 0) > 0);
            }
        free(buf);
    } else {
        CHECK(TIFFSetField(tif, TIFFTAG_ROWSPERSTRIP, s->rows_per_strip ? s->rows_per_strip : 1));
        unsigned char *row = malloc((size_t)s->w * bytes);
        CHECK(row);
        for (int r = 0; r < s->h; r++) {
            for (int c = 0; c < s->w; c++)
                for (int k = 0; k < s->spp; k++)
                    put_sample(row + (size_t)c * bytes + k * (s->bps / 8),
                               synth_value(c, r, s->fmt, s->bps), s);
            CHECK(TIFFWriteScanline(tif, row, (uint32_t)r, 0) == 1);
        }
        free(row);
    }
    CHECK(TIFFWriteDirectory(tif));
    TIFFClose(tif);
}

static void write_png_gray(const char *path, int w, int h, int depth, int interlace,
                           int trns_gray, int color_type)
{
    FILE *f = fopen(path, "wb");
    CHECK(f);
    png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, NULL, NULL, NULL);
    png_infop info = png_create_info_struct(png);
    CHECK(png && info);
    CHECK(setjmp(png_jmpbuf(png)) == 0);
    png_init_io(png, f);
    png_set_IHDR(png, info, (png_uint_32)w, (png_uint_32)h, depth, color_type,
                 interlace ? PNG_INTERLACE_ADAM7 : PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT,
                 PNG_FILTER_TYPE_DEFAULT);
    if (trns_gray >= 0) {
        png_color_16 t;
        memset(&t, 0, sizeof t);
        t.gray = (png_uint_16)trns_gray;
        png_set_tRNS(png, info, NULL, 0, &t);
    }
    png_write_info(png, info);
    int channels = color_type == PNG_COLOR_TYPE_RGB ? 3 : 1;
    size_t rowbytes = (size_t)w * channels * (depth / 8);
    unsigned char *rows = malloc(rowbytes * h);
    png_bytep *rp = malloc(sizeof *rp * h);
    CHECK(rows && rp);
    for (int r = 0; r < h; r++) {
        rp[r] = rows + r * rowbytes;
        for (int c = 0; c < w * channels; c++) {
            unsigned v = (unsigned)(c * 31 + r * 1009) % (depth == 16 ? 65536 : 256);
            if (depth == 16) {
                rp[r][2 * c] = (unsigned char)(v >> 8);
                rp[r][2 * c + 1] = (unsigned char)v;
            } else {
                rp[r][c] = (unsigned char)v;
            }
        }
    }
    png_write_image(png, rp);
    png_write_end(png, NULL);
    png_destroy_write_struct(&png, &info);
    fclose(f);
    free(rows);
    free(rp);
}

/* A hand-made little-endian TIFF header declaring w x h int16 samples with
 * two bytes of data: enough for libtiff to open, absurd to load. */
static void write_absurd_tiff(const char *path, uint32_t w, uint32_t h)
{
    unsigned char b[256];
    memset(b, 0, sizeof b);
    b[0] = 'I'; b[1] = 'I'; b[2] = 42; b[4] = 8;
    struct { uint16_t tag, type; uint32_t count, value; } e[] = {
        {256, 4, 1, w}, {257, 4, 1, h}, {258, 3, 1, 16}, {259, 3, 1, 1},
        {262, 3, 1, 1}, {273, 4, 1, 200}, {277, 3, 1, 1}, {278, 4, 1, h},
        {279, 4, 1, 2}, {339, 3, 1, 2},
    };
    uint16_t n = sizeof e / sizeof e[0];
    size_t p = 8;
    b[p++] = (unsigned char)n; b[p++] = 0;
    for (uint16_t i = 0; i < n; i++) {
        unsigned char *q = b + p + 12 * i;
        q[0] = (unsigned char)e[i].tag; q[1] = (unsigned char)(e[i].tag >> 8);
        q[2] = (unsigned char)e[i].type;
        q[4] = (unsigned char)e[i].count;
        for (int k = 0; k < 4; k++)
            q[8 + k] = (unsigned char)(e[i].value >> (8 * k)); /* SHORTs sit in the low bytes */
    }
    tb_test_write_bytes(path, b, 202);
}

/* PNG chunks carry a CRC-32 (zlib's polynomial); computed here so the
 * test needs no zlib of its own. */
static uint32_t crc32_png(const unsigned char *p, size_t n)
{
    uint32_t c = 0xffffffffU;
    for (size_t i = 0; i < n; i++) {
        c ^= p[i];
        for (int k = 0; k < 8; k++)
            c = c & 1 ? 0xedb88320U ^ (c >> 1) : c >> 1;
    }
    return c ^ 0xffffffffU;
}

static void put_be32(unsigned char *p, uint32_t v)
{
    p[0] = (unsigned char)(v >> 24); p[1] = (unsigned char)(v >> 16);
    p[2] = (unsigned char)(v >> 8); p[3] = (unsigned char)v;
}

/* Signature, a valid IHDR for a w x h 16-bit grey image, then an empty
 * IDAT (where libpng stops reading the header) and IEND. */
static void write_absurd_png(const char *path, uint32_t w, uint32_t h)
{
    unsigned char b[57] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n', 0, 0, 0, 13,
                           'I', 'H', 'D', 'R'};
    put_be32(b + 16, w);
    put_be32(b + 20, h);
    b[24] = 16; /* bit depth; colour type 0, compression 0, filter 0, interlace 0 */
    put_be32(b + 29, crc32_png(b + 12, 17));
    memcpy(b + 33, "\0\0\0\0IDAT", 8);
    put_be32(b + 41, crc32_png(b + 37, 4));
    memcpy(b + 45, "\0\0\0\0IEND", 8);
    put_be32(b + 53, crc32_png(b + 49, 4));
    tb_test_write_bytes(path, b, sizeof b);
}

/* ---- real data ---- */

static int test_real_png(void)
{
    int tested = 0;
    char p[512];
    tb_dem d;
    if (load_data("puget_sound/ps_height_1k.png", p, sizeof p, &d)) {
        CHECK_INT_EQ(d.width, 1025);
        CHECK_INT_EQ(d.height, 1025);
        CHECK_NEAR(d.min, 0, 0);
        CHECK_NEAR(d.max, 43798, 0);
        CHECK_INT_EQ(d.nodata_count, 0);
        CHECK(strcmp(d.format, "PNG") == 0);
        CHECK(strcmp(d.sample_type, "uint16") == 0);
        CHECK_INT_EQ(d.scale_from_file, 0);
        CHECK(d.sx == 1 && d.sy == 1 && d.sz == 1);
        tb_dem_free(&d);
        CHECK(d.h == NULL);
        tested = 1;
    }
    if (load_data("hoppe_gcanyon/gcanyon_elev_crop.bw.png", p, sizeof p, &d)) {
        CHECK_INT_EQ(d.width, 1200);
        CHECK_INT_EQ(d.height, 1200);
        CHECK_NEAR(d.min, 35, 0);
        CHECK_NEAR(d.max, 187, 0);
        CHECK(strcmp(d.sample_type, "uint8") == 0);
        CHECK_INT_EQ(d.has_nodata, 0);
        tb_dem_free(&d);
        tested = 1;
    }
    if (tb_test_data_file(p, sizeof p, "puget_sound/ps_texture_1k.png")) {
        expect_failure(p, TB_EFORMAT, "not greyscale", 1);
        tested = 1;
    }
    return tested;
}

/* The same tile as raw SRTM and as GeoTIFF: identical samples and, from
 * the name and from the geokeys, the same scale (3" at 43.5 N). */
static int test_real_hgt_vs_tiff(void)
{
    char p1[512], p2[512];
    tb_dem a, b;
    int tested = 0;
    int have_a = load_data("pyhgtmap/N43E006.hgt", p1, sizeof p1, &a);
    int have_b = load_data("pyhgtmap/N43E006.tiff", p2, sizeof p2, &b);
    double sx = ARC3_M * cos(43.5 * PI / 180);
    if (have_a) {
        CHECK_INT_EQ(a.width, 1201);
        CHECK_INT_EQ(a.height, 1201);
        CHECK_NEAR(a.min, -12, 0);
        CHECK_NEAR(a.max, 1923, 0);
        CHECK_INT_EQ(a.nodata_count, 0);
        CHECK(strcmp(a.format, "SRTM hgt") == 0 && strcmp(a.sample_type, "int16") == 0);
        CHECK_INT_EQ(a.has_nodata, 1);
        CHECK_NEAR(a.nodata, -32768, 0);
        CHECK_INT_EQ(a.scale_from_file, 1);
        CHECK_NEAR(a.sx, sx, 1e-6);
        CHECK_NEAR(a.sx, 67.29, 0.01);
        CHECK_NEAR(a.sy, ARC3_M, 1e-6);
        CHECK_NEAR(a.sy, 92.6, 0.5);
        tested = 1;
    }
    if (have_b) {
        CHECK_INT_EQ(b.width, 1201);
        CHECK_INT_EQ(b.height, 1201);
        CHECK_NEAR(b.min, -12, 0);
        CHECK_NEAR(b.max, 1923, 0);
        CHECK(strcmp(b.format, "GeoTIFF") == 0 && strcmp(b.sample_type, "int16") == 0);
        CHECK_INT_EQ(b.has_nodata, 1);
        CHECK_NEAR(b.nodata, -32768, 0);
        CHECK_INT_EQ(b.scale_from_file, 1);
        /* Tiepoint 44.000416667 N at the top edge, 1201 rows: centre 43.5 N. */
        CHECK_NEAR(b.sx, sx, 1e-3);
        CHECK_NEAR(b.sy, ARC3_M, 1e-6);
        CHECK(b.sz == 1);
        tested = 1;
    }
    if (have_a && have_b)
        CHECK(same_samples(&a, &b));
    if (have_a)
        tb_dem_free(&a);
    if (have_b)
        tb_dem_free(&b);

    if (load_data("pyhgtmap/N43E007.hgt", p1, sizeof p1, &a)) {
        CHECK_INT_EQ(a.nodata_count, 4);
        CHECK_NEAR(a.min, -16, 0);
        CHECK_NEAR(a.max, 2060, 0);
        tb_dem_free(&a);
        tested = 1;
    }
    return tested;
}

static int test_real_geotiffs(void)
{
    char p[512];
    tb_dem d;
    int tested = 0;
    if (load_data("derived/sierra_4096.tif", p, sizeof p, &d)) {
        /* tiled, deflate + horizontal predictor */
        CHECK_INT_EQ(d.width, 4096);
        CHECK_INT_EQ(d.height, 4096);
        CHECK_NEAR(d.min, 13, 0);
        CHECK_NEAR(d.max, 4404, 0);
        CHECK_INT_EQ(d.nodata_count, 0);
        CHECK_NEAR(d.sx, 73.4, 0.5);
        CHECK_NEAR(d.sy, 92.6, 0.5);
        CHECK(strcmp(d.format, "GeoTIFF") == 0);
        /* SOURCES.md: columns 2400.., rows 705.. of the block from 123 W, 40 N */
        CHECK(d.has_origin && d.geographic);
        CHECK_NEAR(d.x0, -123 + 2400 / 1200.0, 1e-9);
        CHECK_NEAR(d.y0, 40 - 705 / 1200.0, 1e-9);
        CHECK_NEAR(d.dx, 1 / 1200.0, 1e-15);
        tb_dem_free(&d);
        tested = 1;
    }
    if (load_data("osgearth/mt_everest_90m.tif", p, sizeof p, &d)) {
        /* 256 x 256 tiles over 1201 x 1201: partial edge tiles */
        CHECK_INT_EQ(d.width, 1201);
        CHECK_INT_EQ(d.height, 1201);
        CHECK(d.nodata_count > 0);
        CHECK_INT_EQ(d.nodata_count, 130953); /* SOURCES.md */
        CHECK_NEAR(d.min, 192, 0);
        CHECK_NEAR(d.max, 8642, 0);
        CHECK_INT_EQ(d.has_nodata, 1);
        CHECK_NEAR(d.sx, ARC3_M * cos(27.5 * PI / 180), 1e-3);
        CHECK(d.has_origin && d.geographic); /* sample centres on whole degrees */
        CHECK_NEAR(d.x0, 86, 1e-9);
        CHECK_NEAR(d.y0, 28, 1e-9);
        tb_dem_free(&d);
        tested = 1;
    }
    if (load_data("debian/r-cran-stars/olinda_dem_utm25s.tif", p, sizeof p, &d)) {
        CHECK_INT_EQ(d.width, 111);
        CHECK_INT_EQ(d.height, 111);
        CHECK(strcmp(d.sample_type, "float32") == 0);
        CHECK(strcmp(d.format, "GeoTIFF") == 0);
        CHECK_NEAR(d.sx, 89.994, 1e-3); /* projected: metres as stored */
        CHECK_NEAR(d.sy, 89.994, 1e-3);
        CHECK_INT_EQ(d.has_nodata, 0);
        CHECK_INT_EQ(d.nodata_count, 0);
        CHECK_NEAR(d.min, -1, 0.5);
        CHECK_NEAR(d.max, 88, 0.5);
        tb_dem_free(&d);
        tested = 1;
    }
    if (load_data("debian/r-cran-terra/elev.tif", p, sizeof p, &d)) {
        /* LZW strips, 30" geographic */
        CHECK_INT_EQ(d.width, 95);
        CHECK_INT_EQ(d.height, 90);
        CHECK_INT_EQ(d.nodata_count, 3942);
        CHECK_NEAR(d.min, 141, 0);
        CHECK_NEAR(d.max, 547, 0);
        CHECK_NEAR(d.sy, 10 * ARC3_M, 1e-3);
        tb_dem_free(&d);
        tested = 1;
    }
    if (load_data("topotoolbox/bigtujunga.tif", p, sizeof p, &d)) {
        /* UTM, 128 x 128 tiles, nodata declared but unused */
        CHECK_INT_EQ(d.width, 1197);
        CHECK_INT_EQ(d.height, 643);
        CHECK_NEAR(d.sx, 30, 1e-6);
        CHECK_NEAR(d.sy, 30, 1e-6);
        CHECK(d.has_origin && !d.geographic); /* the corner, half a pixel out */
        CHECK_NEAR(d.x0, 376313.655 + 15, 1e-3);
        CHECK_NEAR(d.y0, 3807917.828 - 15, 1e-3);
        CHECK_INT_EQ(d.has_nodata, 1);
        CHECK_NEAR(d.nodata, 32767, 0);
        CHECK_INT_EQ(d.nodata_count, 0);
        CHECK_NEAR(d.min, 315, 0);
        CHECK_NEAR(d.max, 2295, 0);
        tb_dem_free(&d);
        tested = 1;
    }
    if (load_data("pysheds/dem.tif", p, sizeof p, &d)) {
        /* 16 x 16 tiles */
        CHECK_INT_EQ(d.width, 367);
        CHECK_INT_EQ(d.height, 359);
        tb_dem_free(&d);
        tested = 1;
    }
    return tested;
}

/* info reads the header only: sizes and scale, no samples, no statistics. */
static int test_real_info(void)
{
    char p[512];
    int tested = 0;
    const struct { const char *rel; int w, h; const char *format; } files[] = {
        {"derived/sierra_4096.tif", 4096, 4096, "GeoTIFF"},
        {"pyhgtmap/N43E007.hgt", 1201, 1201, "SRTM hgt"},
        {"puget_sound/ps_height_1k.png", 1025, 1025, "PNG"},
    };
    for (size_t i = 0; i < sizeof files / sizeof files[0]; i++) {
        if (!tb_test_data_file(p, sizeof p, files[i].rel))
            continue;
        tb_dem_info info;
        tb_error err = {0};
        CHECK_INT_EQ(tb_dem_info_read(p, &info, &err), TB_OK);
        CHECK_INT_EQ(info.width, files[i].w);
        CHECK_INT_EQ(info.height, files[i].h);
        CHECK(info.h == NULL);
        CHECK(strcmp(info.format, files[i].format) == 0);
        CHECK(isnan(info.min) && isnan(info.max));
        CHECK_INT_EQ(info.nodata_count, 0);
        tested = 1;
    }
    if (tb_test_data_file(p, sizeof p, "derived/sierra_4096.tif")) {
        tb_dem_info info;
        tb_error err = {0};
        CHECK_INT_EQ(tb_dem_info_read(p, &info, &err), TB_OK);
        CHECK_NEAR(info.sx, 73.4, 0.5);
        CHECK_INT_EQ(info.has_nodata, 1);
        CHECK_INT_EQ(info.scale_from_file, 1);
    }
    return tested;
}

/* Real files cut short: the header survives, the samples do not. */
static int test_real_truncated(void)
{
    char src[512], dst[512];
    int tested = 0;
    const char *rels[] = {"pyhgtmap/N43E006.tiff", "osgearth/mt_everest_90m.tif",
                          "debian/r-cran-terra/elev.tif", "hoppe_gcanyon/gcanyon_elev_crop.bw.png"};
    for (size_t i = 0; i < sizeof rels / sizeof rels[0]; i++) {
        if (!tb_test_data_file(src, sizeof src, rels[i]))
            continue;
        struct stat sb;
        CHECK(stat(src, &sb) == 0);
        int png = strstr(rels[i], ".png") != NULL;
        tmp_path(dst, sizeof dst, png ? "real_half.png" : "real_half.tif");
        write_prefix(src, dst, (size_t)sb.st_size / 2);
        expect_failure(dst, TB_EFORMAT, NULL, 0);
        if (!png) {
            tmp_path(dst, sizeof dst, "real_1000.tif");
            write_prefix(src, dst, 1000);
            expect_failure(dst, TB_EFORMAT, NULL, 0);
        }
        tested = 1;
    }
    return tested;
}

/* ---- synthetic files: always run ---- */

static void check_synth_tiff(const char *path, const tiff_spec *s)
{
    tb_dem d;
    tb_error err = {0};
    tb_status st = tb_dem_load(path, &d, &err);
    if (st != TB_OK)
        fprintf(stderr, "%s\n", err.msg);
    CHECK_INT_EQ(st, TB_OK);
    CHECK_INT_EQ(d.width, s->w);
    CHECK_INT_EQ(d.height, s->h);
    double nd = s->nodata ? strtod(s->nodata, NULL) : NAN;
    size_t voids = 0;
    for (int r = 0; r < s->h; r++)
        for (int c = 0; c < s->w; c++) {
            double want = synth_value(c, r, s->fmt, s->bps);
            float got = d.h[(size_t)r * s->w + c];
            if (want == nd) {
                CHECK(isnan(got));
                voids++;
            } else if ((double)got != want) {
                fprintf(stderr, "%s: (%d, %d) = %g, want %g\n", path, c, r, got, want);
                CHECK(0);
            }
        }
    CHECK_INT_EQ(d.nodata_count, voids);
    CHECK_INT_EQ(d.has_nodata, s->nodata != NULL);
    tb_dem_free(&d);
}

/* Every sample type, strips and tiles (partial edge tiles: 37 x 23 in
 * 16 x 16), and the codecs GDAL writes. */
static void test_synth_tiff_layouts(void)
{
    const struct { uint16_t bps, fmt; const char *name, *nodata; } types[] = {
        {8, SAMPLEFORMAT_UINT, "uint8", "14"},
        {16, SAMPLEFORMAT_UINT, "uint16", NULL},
        {16, SAMPLEFORMAT_INT, "int16", "-120"},
        {32, SAMPLEFORMAT_IEEEFP, "float32", "-29.75"},
        {32, SAMPLEFORMAT_INT, "int32", "-120"},
        {32, SAMPLEFORMAT_UINT, "uint32", "14"},
        {64, SAMPLEFORMAT_IEEEFP, "float64", "-29.75"},
    };
    const struct { int tile; uint32_t rps; uint16_t comp, pred; } layouts[] = {
        {0, 1, COMPRESSION_NONE, 0},
        {0, 7, COMPRESSION_ADOBE_DEFLATE, 2},
        {16, 0, COMPRESSION_NONE, 0},
        {16, 0, COMPRESSION_ADOBE_DEFLATE, 2},
        {16, 0, COMPRESSION_LZW, 0},
        {0, 5, COMPRESSION_LZW, 1},
    };
    char p[512];
    for (size_t t = 0; t < sizeof types / sizeof types[0]; t++)
        for (size_t l = 0; l < sizeof layouts / sizeof layouts[0]; l++) {
            tiff_spec s = {37, 23, types[t].bps, types[t].fmt, 1, layouts[l].tile,
                           layouts[l].rps, layouts[l].comp, layouts[l].pred,
                           types[t].nodata, NULL, NULL, NULL, 0, NULL};
            if (s.fmt == SAMPLEFORMAT_IEEEFP && s.predictor == 2)
                s.predictor = 3; /* floating-point predictor */
            tmp_path(p, sizeof p, "synth.tif");
            write_tiff(p, &s);
            check_synth_tiff(p, &s);
            tb_dem_info info;
            tb_error err = {0};
            CHECK_INT_EQ(tb_dem_info_read(p, &info, &err), TB_OK);
            CHECK(strcmp(info.sample_type, types[t].name) == 0);
            CHECK(strcmp(info.format, "TIFF") == 0); /* no georeferencing */
            CHECK_INT_EQ(info.scale_from_file, 0);
            CHECK(info.sx == 1 && info.sy == 1);
        }
}

/* A one-row TIFF of n samples of the given type, raw (native byte order). */
static void write_row_tiff(const char *path, const void *samples, int n, uint16_t bps, uint16_t fmt)
{
    TIFF *tif = TIFFOpen(path, "w");
    CHECK(tif);
    TIFFSetField(tif, TIFFTAG_IMAGEWIDTH, (uint32_t)n);
    TIFFSetField(tif, TIFFTAG_IMAGELENGTH, 1);
    TIFFSetField(tif, TIFFTAG_BITSPERSAMPLE, bps);
    TIFFSetField(tif, TIFFTAG_SAMPLEFORMAT, fmt);
    TIFFSetField(tif, TIFFTAG_SAMPLESPERPIXEL, 1);
    TIFFSetField(tif, TIFFTAG_PHOTOMETRIC, PHOTOMETRIC_MINISBLACK);
    TIFFSetField(tif, TIFFTAG_ROWSPERSTRIP, 1);
    CHECK(TIFFWriteScanline(tif, (void *)samples, 0, 0) == 1);
    TIFFClose(tif);
}

/* The wider types in float32: exact values stay exact and say nothing;
 * rounded ones are counted in the note with the largest change; a float64
 * beyond float32's range is an error naming the sample. */
static void test_synth_tiff_rounding(void)
{
    char p[512];
    tb_dem d;
    tb_error err = {0};
    tmp_path(p, sizeof p, "round.tif");
    int32_t i32[4] = {-16777216, 16777216, 16777217, -2147483647};
    write_row_tiff(p, i32, 4, 32, SAMPLEFORMAT_INT);
    CHECK_INT_EQ(tb_dem_load(p, &d, &err), TB_OK);
    CHECK(d.h[0] == -16777216.0f && d.h[1] == 16777216.0f && d.h[2] == 16777216.0f && d.h[3] == -2147483648.0f);
    printf("  int32 note: %s\n", d.note);
    CHECK(strstr(d.note, "2 int32 samples rounded to float32 (by at most 1 raw units)") != NULL);
    tb_dem_free(&d);
    uint32_t u32[3] = {7, 4294967295u, 0};
    write_row_tiff(p, u32, 3, 32, SAMPLEFORMAT_UINT);
    CHECK_INT_EQ(tb_dem_load(p, &d, &err), TB_OK);
    CHECK(d.h[0] == 7 && d.h[1] == 4294967296.0f && d.h[2] == 0);
    CHECK(strstr(d.note, "1 uint32 sample rounded to float32 (by at most 1 raw units)") != NULL);
    tb_dem_free(&d);
    double f64[3] = {0.5, 1234.25, -7};
    write_row_tiff(p, f64, 3, 64, SAMPLEFORMAT_IEEEFP);
    CHECK_INT_EQ(tb_dem_load(p, &d, &err), TB_OK);
    CHECK(d.h[0] == 0.5f && d.h[1] == 1234.25f && d.h[2] == -7.0f);
    CHECK_INT_EQ((long)strlen(d.note), 0);
    CHECK(strcmp(d.sample_type, "float64") == 0);
    tb_dem_free(&d);
    double f64b[2] = {0.1, 3.0};
    write_row_tiff(p, f64b, 2, 64, SAMPLEFORMAT_IEEEFP);
    CHECK_INT_EQ(tb_dem_load(p, &d, &err), TB_OK);
    CHECK(d.h[0] == 0.1f);
    CHECK(strstr(d.note, "1 float64 sample rounded to float32") != NULL);
    tb_dem_free(&d);
    double huge[3] = {1, 2, 1e39};
    write_row_tiff(p, huge, 3, 64, SAMPLEFORMAT_IEEEFP);
    expect_failure(p, TB_EFORMAT, "1 float64 sample beyond float32's range (+-3.4e38), the first 1e+39 at column 2, row 0", 0);
}

/* An infinite height is nodata, and the note says how many and where. */
static void test_synth_tiff_infinite(void)
{
    char p[512];
    tmp_path(p, sizeof p, "inf.tif");
    float v[5] = {3, INFINITY, 4, -INFINITY, 5};
    write_row_tiff(p, v, 5, 32, SAMPLEFORMAT_IEEEFP);
    tb_dem d;
    tb_error err = {0};
    CHECK_INT_EQ(tb_dem_load(p, &d, &err), TB_OK);
    CHECK(isnan(d.h[1]) && isnan(d.h[3]) && d.h[0] == 3 && d.h[4] == 5);
    CHECK_INT_EQ(d.nodata_count, 2);
    CHECK_NEAR(d.min, 3, 0);
    CHECK_NEAR(d.max, 5, 0);
    printf("  infinite note: %s\n", d.note);
    CHECK(strcmp(d.note, "2 infinite samples (the first at column 1, row 0) read as nodata") == 0);
    tb_dem_free(&d);
    /* The depth-map reader keeps inf: there it means a miss. */
    float *depth = NULL;
    int w = 0, h = 0;
    CHECK_INT_EQ(tb_read_tiff_float(p, &w, &h, &depth, &err), TB_OK);
    CHECK(isinf(depth[1]) && depth[1] > 0 && isinf(depth[3]) && depth[3] < 0);
    free(depth);
}

/* A 4x3 uint8 TIFF georeferenced by a ModelTransformation matrix alone. */
static void write_transform_tiff(const char *path, const double m[16])
{
    tiff_spec s = {.w = 4, .h = 3, .bps = 8, .fmt = SAMPLEFORMAT_UINT, .spp = 1, .rows_per_strip = 3,
                   .compression = COMPRESSION_NONE, .transform = m};
    write_tiff(path, &s);
}

/* ModelTransformation: an axis-aligned matrix gives the scales as they are;
 * a rotated one the lengths of its column vectors, and a note that the
 * rotation is not applied (rasterio's rotated.tif rendered at scale 1). */
static void test_synth_model_transform(void)
{
    char p[512];
    tmp_path(p, sizeof p, "transform.tif");
    tb_dem d;
    tb_error err = {0};
    const double axis[16] = {30, 0, 0, 1000, 0, -40, 0, 2000, 0, 0, 0, 0, 0, 0, 0, 1};
    write_transform_tiff(p, axis);
    CHECK_INT_EQ(tb_dem_load(p, &d, &err), TB_OK);
    CHECK_INT_EQ(d.scale_from_file, 1);
    CHECK_NEAR(d.sx, 30, 0);
    CHECK_NEAR(d.sy, 40, 0);
    CHECK_INT_EQ((long)strlen(d.note), 0);
    /* PixelIsArea (no keys): sample (0, 0)'s centre is raster (0.5, 0.5). */
    CHECK(d.has_origin && d.x0 == 1015 && d.y0 == 1980);
    tb_dem_free(&d);
    double th = 30 * PI / 180, dx = 20, dy = 25;
    const double rot[16] = {dx * cos(th), dy * sin(th), 0, 1000, dx * sin(th), -dy * cos(th), 0, 2000,
                            0, 0, 0, 0, 0, 0, 0, 1};
    write_transform_tiff(p, rot);
    CHECK_INT_EQ(tb_dem_load(p, &d, &err), TB_OK);
    CHECK_INT_EQ(d.scale_from_file, 1);
    CHECK_NEAR(d.sx, 20, 1e-9);
    CHECK_NEAR(d.sy, 25, 1e-9);
    printf("  rotated note: %s\n", d.note);
    CHECK(strstr(d.note, "rotates the raster by 30 degrees") != NULL);
    CHECK_INT_EQ(d.has_origin, 0); /* no north-up origin for a mosaic to use */
    tb_dem_free(&d);
    const double south_up[16] = {30, 0, 0, 1000, 0, 40, 0, 2000, 0, 0, 0, 0, 0, 0, 0, 1};
    write_transform_tiff(p, south_up);
    CHECK_INT_EQ(tb_dem_load(p, &d, &err), TB_OK);
    CHECK_INT_EQ(d.has_origin, 0);
    tb_dem_free(&d);
}

/* A 5x4 int16 TIFF of 3 bands, band k holding 1000 k + 10 r + c, interleaved
 * (contig) or one plane per band, in strips or 4x4 tiles. */
static void write_bands_tiff(const char *path, int separate, int tiled)
{
    const int w = 5, h = 4, nb = 3;
    TIFF *tif = TIFFOpen(path, "w");
    CHECK(tif);
    TIFFSetField(tif, TIFFTAG_IMAGEWIDTH, (uint32_t)w);
    TIFFSetField(tif, TIFFTAG_IMAGELENGTH, (uint32_t)h);
    TIFFSetField(tif, TIFFTAG_BITSPERSAMPLE, 16);
    TIFFSetField(tif, TIFFTAG_SAMPLEFORMAT, SAMPLEFORMAT_INT);
    TIFFSetField(tif, TIFFTAG_SAMPLESPERPIXEL, nb);
    TIFFSetField(tif, TIFFTAG_PHOTOMETRIC, PHOTOMETRIC_MINISBLACK);
    TIFFSetField(tif, TIFFTAG_PLANARCONFIG, separate ? PLANARCONFIG_SEPARATE : PLANARCONFIG_CONTIG);
    int16_t px[16 * 16 * 3];
    if (tiled) {
        TIFFSetField(tif, TIFFTAG_TILEWIDTH, 16);
        TIFFSetField(tif, TIFFTAG_TILELENGTH, 16);
        for (int k = 0; k < (separate ? nb : 1); k++) {
            memset(px, 0, sizeof px);
            for (int r = 0; r < h; r++)
                for (int c = 0; c < w; c++)
                    for (int b = 0; b < nb; b++) {
                        if (separate && b != k) continue;
                        size_t i = separate ? (size_t)r * 16 + c : ((size_t)r * 16 + c) * nb + b;
                        px[i] = (int16_t)(1000 * (b + 1) + 10 * r + c);
                    }
            CHECK(TIFFWriteTile(tif, px, 0, 0, 0, (uint16_t)k) > 0);
        }
    } else {
        TIFFSetField(tif, TIFFTAG_ROWSPERSTRIP, 1);
        for (int k = 0; k < (separate ? nb : 1); k++)
            for (int r = 0; r < h; r++) {
                for (int c = 0; c < w; c++)
                    for (int b = 0; b < nb; b++) {
                        if (separate && b != k) continue;
                        px[separate ? c : c * nb + b] = (int16_t)(1000 * (b + 1) + 10 * r + c);
                    }
                CHECK(TIFFWriteScanline(tif, px, (uint32_t)r, (uint16_t)k) == 1);
            }
    }
    TIFFClose(tif);
}

/* --band N reads that band of every layout; no band, or one beyond the
 * file's, is a clear error; info tells the count. */
static void test_synth_bands(void)
{
    char p[512];
    tmp_path(p, sizeof p, "bands.tif");
    for (int layout = 0; layout < 4; layout++) {
        write_bands_tiff(p, layout & 1, layout >> 1);
        for (int band = 1; band <= 3; band++) {
            tb_dem d;
            tb_error err = {0};
            tb_status st = tb_dem_load_with(p, band, TB_LOADER_AUTO, &d, &err);
            if (st) fprintf(stderr, "%s\n", err.msg);
            CHECK_INT_EQ(st, TB_OK);
            CHECK_INT_EQ(d.bands, 3);
            for (int r = 0; r < 4; r++)
                for (int c = 0; c < 5; c++)
                    if (d.h[r * 5 + c] != 1000 * band + 10 * r + c) {
                        fprintf(stderr, "layout %d band %d (%d, %d) = %g\n", layout, band, c, r, d.h[r * 5 + c]);
                        CHECK(0);
                    }
            tb_dem_free(&d);
        }
        tb_dem d;
        tb_error err = {0};
        CHECK_INT_EQ(tb_dem_load_with(p, 4, TB_LOADER_AUTO, &d, &err), TB_EUSAGE);
        CHECK(strstr(err.msg, "--band 4: ") && strstr(err.msg, "has 3 bands"));
        CHECK_INT_EQ(tb_dem_load(p, &d, &err), TB_EFORMAT);
        CHECK(strstr(err.msg, "give --band N (1 to 3)") != NULL);
        tb_dem_info info;
        CHECK_INT_EQ(tb_dem_info_read(p, &info, &err), TB_OK);
        CHECK_INT_EQ(info.bands, 3);
        tb_dem_free(&info);
    }
    /* A single-band format takes --band 1 and nothing else. */
    tmp_path(p, sizeof p, "one.tif");
    int16_t v[2] = {3, 4};
    write_row_tiff(p, v, 2, 16, SAMPLEFORMAT_INT);
    tb_dem d;
    tb_error err = {0};
    CHECK_INT_EQ(tb_dem_load_with(p, 1, TB_LOADER_AUTO, &d, &err), TB_OK);
    CHECK(d.h[0] == 3 && d.h[1] == 4 && d.bands == 1);
    tb_dem_free(&d);
    CHECK_INT_EQ(tb_dem_load_with(p, 2, TB_LOADER_AUTO, &d, &err), TB_EUSAGE);
}

/* NaN floats stay NaN (no nodata tag needed). */
static void test_synth_tiff_nan(void)
{
    char p[512];
    tmp_path(p, sizeof p, "nan.tif");
    TIFF *tif = TIFFOpen(p, "w");
    CHECK(tif);
    TIFFSetField(tif, TIFFTAG_IMAGEWIDTH, 3);
    TIFFSetField(tif, TIFFTAG_IMAGELENGTH, 2);
    TIFFSetField(tif, TIFFTAG_BITSPERSAMPLE, 32);
    TIFFSetField(tif, TIFFTAG_SAMPLEFORMAT, SAMPLEFORMAT_IEEEFP);
    TIFFSetField(tif, TIFFTAG_SAMPLESPERPIXEL, 1);
    TIFFSetField(tif, TIFFTAG_PHOTOMETRIC, PHOTOMETRIC_MINISBLACK);
    TIFFSetField(tif, TIFFTAG_ROWSPERSTRIP, 2);
    float v[6] = {1.5f, NAN, -2.0f, 1e30f, NAN, 0.0f};
    CHECK(TIFFWriteScanline(tif, v, 0, 0) == 1);
    CHECK(TIFFWriteScanline(tif, v + 3, 1, 0) == 1);
    TIFFClose(tif);
    tb_dem d;
    tb_error err = {0};
    CHECK_INT_EQ(tb_dem_load(p, &d, &err), TB_OK);
    CHECK_INT_EQ(d.nodata_count, 2);
    CHECK(isnan(d.h[1]) && isnan(d.h[4]));
    CHECK_NEAR(d.min, -2, 0);
    CHECK_NEAR(d.max, 1e30f, 0);
    CHECK_INT_EQ(d.has_nodata, 0);
    tb_dem_free(&d);
}

/* Geographic scale at the centre latitude, projected scale as stored,
 * PixelIsPoint shifting the centre by half a pixel. */
static void test_synth_georef(void)
{
    char p[512];
    tmp_path(p, sizeof p, "geo.tif");
    const double scale[3] = {0.001, 0.002, 0};
    const double tie[6] = {0, 0, 0, 10.0, 50.0, 0};
    /* GTModelType = geographic, GTRasterType = PixelIsArea, GeographicType = 4326 */
    const uint16_t geo_keys[] = {1, 1, 0, 3, 1024, 0, 1, 2, 1025, 0, 1, 1, 2048, 0, 1, 4326};
    tiff_spec s = {20, 100, 16, SAMPLEFORMAT_INT, 1, 0, 10, COMPRESSION_NONE, 0, NULL,
                   scale, tie, geo_keys, 16, NULL};
    write_tiff(p, &s);
    tb_dem d;
    tb_error err = {0};
    CHECK_INT_EQ(tb_dem_load(p, &d, &err), TB_OK);
    double phi = (50.0 - 50 * 0.002) * PI / 180; /* centre row 50 of 100 */
    CHECK(strcmp(d.format, "GeoTIFF") == 0);
    CHECK_INT_EQ(d.scale_from_file, 1);
    CHECK_NEAR(d.sy, 0.002 * PI / 180 * R_EARTH, 1e-9);
    CHECK_NEAR(d.sx, 0.001 * PI / 180 * R_EARTH * cos(phi), 1e-9);
    CHECK(d.sz == 1);
    /* PixelIsArea: the tiepoint is sample (0, 0)'s north-west corner. */
    CHECK_INT_EQ(d.has_origin, 1);
    CHECK_INT_EQ(d.geographic, 1);
    CHECK_NEAR(d.x0, 10.0005, 1e-12);
    CHECK_NEAR(d.y0, 49.999, 1e-12);
    CHECK(d.dx == 0.001 && d.dy == 0.002);
    tb_dem_free(&d);

    /* No model type, but a geographic CRS key and no projected one. */
    const uint16_t geo_only[] = {1, 1, 0, 1, 2048, 0, 1, 4326};
    s.keys = geo_only;
    s.nkeys_shorts = 8;
    write_tiff(p, &s);
    CHECK_INT_EQ(tb_dem_load(p, &d, &err), TB_OK);
    CHECK_NEAR(d.sx, 0.001 * PI / 180 * R_EARTH * cos(phi), 1e-9);
    tb_dem_free(&d);

    /* PixelIsPoint: raster coordinates are sample centres, centre row 49.5. */
    const uint16_t point_keys[] = {1, 1, 0, 3, 1024, 0, 1, 2, 1025, 0, 1, 2, 2048, 0, 1, 4326};
    s.keys = point_keys;
    s.nkeys_shorts = 16;
    write_tiff(p, &s);
    CHECK_INT_EQ(tb_dem_load(p, &d, &err), TB_OK);
    CHECK_NEAR(d.sx, 0.001 * PI / 180 * R_EARTH * cos((50.0 - 49.5 * 0.002) * PI / 180), 1e-9);
    CHECK(d.has_origin && d.x0 == 10.0 && d.y0 == 50.0); /* the tiepoint is the centre */
    tb_dem_free(&d);

    /* Projected: the scale is metres already. */
    const double utm[3] = {25.0, 30.0, 0};
    const uint16_t proj_keys[] = {1, 1, 0, 2, 1024, 0, 1, 1, 3072, 0, 1, 32611};
    s.scale = utm;
    s.keys = proj_keys;
    s.nkeys_shorts = 12;
    write_tiff(p, &s);
    CHECK_INT_EQ(tb_dem_load(p, &d, &err), TB_OK);
    CHECK_NEAR(d.sx, 25, 0);
    CHECK_NEAR(d.sy, 30, 0);
    CHECK(d.has_origin && !d.geographic);
    CHECK_NEAR(d.x0, 22.5, 1e-12);
    CHECK_NEAR(d.y0, 35.0, 1e-12);
    tb_dem_free(&d);

    /* Keys but no pixel scale: GeoTIFF, default scale. */
    s.scale = NULL;
    s.tie = NULL;
    write_tiff(p, &s);
    CHECK_INT_EQ(tb_dem_load(p, &d, &err), TB_OK);
    CHECK(strcmp(d.format, "GeoTIFF") == 0);
    CHECK_INT_EQ(d.scale_from_file, 0);
    CHECK(d.sx == 1 && d.sy == 1);
    CHECK_INT_EQ(d.has_origin, 0);
    tb_dem_free(&d);
}

static void test_synth_png(void)
{
    char p[512];
    const struct { int depth, interlace, trns; } cases[] = {
        {8, 0, -1}, {8, 1, -1}, {16, 0, -1}, {16, 1, -1}, {16, 0, 1009 % 65536}, {8, 0, 31},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        tmp_path(p, sizeof p, "synth.png");
        int w = 41, h = 27;
        write_png_gray(p, w, h, cases[i].depth, cases[i].interlace, cases[i].trns,
                       PNG_COLOR_TYPE_GRAY);
        tb_dem d;
        tb_error err = {0};
        CHECK_INT_EQ(tb_dem_load(p, &d, &err), TB_OK);
        CHECK_INT_EQ(d.width, w);
        CHECK_INT_EQ(d.height, h);
        CHECK(strcmp(d.sample_type, cases[i].depth == 16 ? "uint16" : "uint8") == 0);
        CHECK_INT_EQ(d.has_nodata, cases[i].trns >= 0);
        size_t voids = 0;
        for (int r = 0; r < h; r++)
            for (int c = 0; c < w; c++) {
                unsigned v = (unsigned)(c * 31 + r * 1009) % (cases[i].depth == 16 ? 65536 : 256);
                float got = d.h[(size_t)r * w + c];
                if (cases[i].trns >= 0 && v == (unsigned)cases[i].trns) {
                    CHECK(isnan(got));
                    voids++;
                } else {
                    CHECK_NEAR(got, v, 0);
                }
            }
        CHECK_INT_EQ(d.nodata_count, voids);
        if (cases[i].trns >= 0)
            CHECK(voids > 0);
        tb_dem_free(&d);
    }
}

/* Raw SRTM: big-endian, voids, name parsing (S/W negative, any case). */
static void test_synth_hgt(void)
{
    char p[512];
    const int16_t v[9] = {100, -5, 3000, -32768, 0, 32767, 7, -32767, 1};
    unsigned char b[18];
    for (int i = 0; i < 9; i++) {
        b[2 * i] = (unsigned char)((uint16_t)v[i] >> 8);
        b[2 * i + 1] = (unsigned char)(uint16_t)v[i];
    }
    const struct { const char *name; int parsed; double lat; } names[] = {
        {"S12W045.hgt", 1, -12}, {"n07e123.HGT", 1, 7}, {"N07E123.SRTMGL3.hgt", 1, 7},
        {"terrain.hgt", 0, 0}, {"N7E123.hgt", 0, 0},
    };
    for (size_t k = 0; k < sizeof names / sizeof names[0]; k++) {
        tmp_path(p, sizeof p, names[k].name);
        tb_test_write_bytes(p, b, sizeof b);
        tb_dem d;
        tb_error err = {0};
        CHECK_INT_EQ(tb_dem_load(p, &d, &err), TB_OK);
        CHECK_INT_EQ(d.width, 3);
        CHECK_INT_EQ(d.height, 3);
        for (int i = 0; i < 9; i++) {
            if (v[i] == -32768)
                CHECK(isnan(d.h[i]));
            else
                CHECK_NEAR(d.h[i], v[i], 0);
        }
        CHECK_INT_EQ(d.nodata_count, 1);
        CHECK_NEAR(d.min, -32767, 0);
        CHECK_NEAR(d.max, 32767, 0);
        CHECK_INT_EQ(d.scale_from_file, names[k].parsed);
        if (names[k].parsed) {
            double step = 0.5 * PI / 180 * R_EARTH; /* 3 samples = 2 steps per degree */
            CHECK_NEAR(d.sy, step, 1e-6);
            CHECK_NEAR(d.sx, step * cos((names[k].lat + 0.5) * PI / 180), 1e-6);
        } else {
            CHECK(d.sx == 1 && d.sy == 1);
        }
        tb_dem_free(&d);
        unlink(p);
    }
}

/* ---- broken files ---- */

static void test_broken_files(void)
{
    char p[512], src[512];

    tmp_path(p, sizeof p, "missing.tif");
    expect_failure(p, TB_EIO, "cannot open", 1);
    expect_failure(tmpdir, TB_EIO, "directory", 1);

    tmp_path(p, sizeof p, "empty.tif");
    tb_test_write_bytes(p, "", 0);
    expect_failure(p, TB_EFORMAT, "empty", 1);
    tmp_path(p, sizeof p, "empty.hgt");
    tb_test_write_bytes(p, "", 0);
    expect_failure(p, TB_EFORMAT, "file length 0", 1);

    unsigned char junk[1000];
    for (size_t i = 0; i < sizeof junk; i++)
        junk[i] = (unsigned char)(i * 131 + 7);
    tmp_path(p, sizeof p, "wrong_length.hgt");
    tb_test_write_bytes(p, junk, 1000);
    expect_failure(p, TB_EFORMAT, "file length 1000 is not 2*n*n", 1);
    tmp_path(p, sizeof p, "odd_length.hgt");
    tb_test_write_bytes(p, junk, 999);
    expect_failure(p, TB_EFORMAT, "999", 1);
    tmp_path(p, sizeof p, "one_sample.hgt"); /* n = 1 < 2 */
    tb_test_write_bytes(p, junk, 2);
    expect_failure(p, TB_EFORMAT, "2*n*n", 1);

    tmp_path(p, sizeof p, "garbage.tif");
    tb_test_write_bytes(p, junk, sizeof junk);
    expect_failure(p, TB_EFORMAT, NULL, 1);
    tmp_path(p, sizeof p, "garbage.png");
    tb_test_write_bytes(p, junk, sizeof junk);
    expect_failure(p, TB_EFORMAT, NULL, 1);

    /* Right magic, garbage after it. */
    memcpy(junk, "II*\0", 4);
    tmp_path(p, sizeof p, "magic_garbage.tif");
    tb_test_write_bytes(p, junk, sizeof junk);
    expect_failure(p, TB_EFORMAT, NULL, 1);
    memcpy(junk, "MM\0*", 4);
    tb_test_write_bytes(p, junk, sizeof junk);
    expect_failure(p, TB_EFORMAT, NULL, 1);
    memcpy(junk, "\x89PNG\r\n\x1a\n", 8);
    tmp_path(p, sizeof p, "magic_garbage.png");
    tb_test_write_bytes(p, junk, sizeof junk);
    expect_failure(p, TB_EFORMAT, NULL, 1);
    tmp_path(p, sizeof p, "short.tif");
    tb_test_write_bytes(p, "II*", 3);
    expect_failure(p, TB_EFORMAT, NULL, 1);

    /* A TIFF written by libtiff keeps its directory at the end: cutting it
     * loses the header; a GDAL-style one (tested with real data) keeps it. */
    tiff_spec s = {200, 150, 16, SAMPLEFORMAT_INT, 1, 0, 16, COMPRESSION_NONE, 0, NULL,
                   NULL, NULL, NULL, 0, NULL};
    tmp_path(src, sizeof src, "whole.tif");
    write_tiff(src, &s);
    struct stat sb;
    CHECK(stat(src, &sb) == 0);
    tmp_path(p, sizeof p, "cut_1000.tif");
    write_prefix(src, p, 1000);
    expect_failure(p, TB_EFORMAT, NULL, 1);
    tmp_path(p, sizeof p, "cut_half.tif");
    write_prefix(src, p, (size_t)sb.st_size / 2);
    expect_failure(p, TB_EFORMAT, NULL, 1);

    /* Corrupt compressed tile data: a broken zlib header in the first tile. */
    tiff_spec t = {64, 64, 16, SAMPLEFORMAT_INT, 1, 32, 0, COMPRESSION_ADOBE_DEFLATE, 2, NULL,
                   NULL, NULL, NULL, 0, NULL};
    tmp_path(src, sizeof src, "deflate.tif");
    write_tiff(src, &t);
    size_t n = 0;
    unsigned char *bytes = tb_test_read_bytes(src, &n);
    bytes[8] ^= 0xff; /* libtiff writes the first tile right after the header */
    bytes[9] ^= 0xff;
    tmp_path(p, sizeof p, "bad_deflate.tif");
    tb_test_write_bytes(p, bytes, n);
    free(bytes);
    expect_failure(p, TB_EFORMAT, "tile", 0);

    /* A 3-sample (RGB) TIFF and an unsupported sample type. */
    tiff_spec rgb = {8, 8, 8, SAMPLEFORMAT_UINT, 3, 0, 8, COMPRESSION_NONE, 0, NULL,
                     NULL, NULL, NULL, 0, NULL};
    tmp_path(p, sizeof p, "rgb.tif");
    write_tiff(p, &rgb);
    expect_failure(p, TB_EFORMAT, "3 samples per pixel: give --band N (1 to 3)", 0);
    tiff_spec i8 = {8, 8, 8, SAMPLEFORMAT_INT, 1, 0, 8, COMPRESSION_NONE, 0, NULL,
                    NULL, NULL, NULL, 0, NULL};
    tmp_path(p, sizeof p, "int8.tif");
    write_tiff(p, &i8);
    expect_failure(p, TB_EFORMAT, "8-bit signed integer", 1);

    /* Absurd header sizes. */
    tmp_path(p, sizeof p, "absurd_side.tif");
    write_absurd_tiff(p, 2147483647u, 1);
    expect_failure(p, TB_ELIMIT, "2147483647", 1);
    tmp_path(p, sizeof p, "absurd_count.tif");
    write_absurd_tiff(p, 1u << 20, 1u << 12); /* sides fine, 2^32 samples */
    expect_failure(p, TB_ELIMIT, "4294967296", 0);
    {   /* ... which a TIFF's header may describe: a pyramid is built from its
         * windows without holding it (test-tiff-window). */
        tb_dem_info hd;
        tb_error e = {0};
        CHECK_INT_EQ(tb_dem_info_read(p, &hd, &e), TB_OK);
        CHECK(hd.width == 1 << 20 && hd.height == 1 << 12);
    }

    tmp_path(p, sizeof p, "absurd.png");
    write_absurd_png(p, 2147483647u, 3);
    expect_failure(p, TB_ELIMIT, "2147483647", 1);
    write_absurd_png(p, 65536, 65536);
    expect_failure(p, TB_ELIMIT, "4294967296", 1);
    write_absurd_png(p, 0, 3); /* zero width is invalid PNG */
    expect_failure(p, TB_EFORMAT, NULL, 1);

    /* An .hgt whose length implies 46341^2 > 2^31 samples: a sparse file. */
    tmp_path(p, sizeof p, "N00E000.hgt");
    FILE *sparse = fopen(p, "wb");
    CHECK(sparse);
    int sized = ftruncate(fileno(sparse), (off_t)46341 * 46341 * 2) == 0;
    fclose(sparse);
    if (sized)
        expect_failure(p, TB_ELIMIT, "46341 x 46341", 1);
    else
        printf("SKIP: cannot make a 4 GB sparse file for the .hgt limit check\n");
    unlink(p);

    /* PNG: colour, truncated, corrupt. */
    tmp_path(p, sizeof p, "rgb.png");
    write_png_gray(p, 16, 16, 8, 0, -1, PNG_COLOR_TYPE_RGB);
    expect_failure(p, TB_EFORMAT, "not greyscale", 1);
    tmp_path(src, sizeof src, "whole.png");
    write_png_gray(src, 300, 200, 16, 0, -1, PNG_COLOR_TYPE_GRAY);
    CHECK(stat(src, &sb) == 0);
    tmp_path(p, sizeof p, "cut_half.png");
    write_prefix(src, p, (size_t)sb.st_size / 2);
    expect_failure(p, TB_EFORMAT, "truncated", 0);
    tmp_path(p, sizeof p, "cut_20.png"); /* inside the IHDR chunk */
    write_prefix(src, p, 20);
    expect_failure(p, TB_EFORMAT, NULL, 1);
    /* Flipped byte inside the image data: a CRC or zlib error. */
    bytes = tb_test_read_bytes(src, &n);
    bytes[n / 2] ^= 0x55;
    tmp_path(p, sizeof p, "bad_crc.png");
    tb_test_write_bytes(p, bytes, n);
    free(bytes);
    expect_failure(p, TB_EFORMAT, NULL, 0);
}

/* ---- allocation limits and statistics ---- */

static void test_alloc_limits(void)
{
    tb_dem d;
    memset(&d, 0, sizeof d);
    tb_error err = {0};
    CHECK_INT_EQ(tb_dem_alloc(&d, TB_DEM_MAX_SIDE + 1, 1, "big.tif", &err), TB_ELIMIT);
    CHECK(strstr(err.msg, "big.tif") && strstr(err.msg, "1048577") && strstr(err.msg, "1048576"));
    CHECK(d.h == NULL);
    CHECK_INT_EQ(tb_dem_alloc(&d, TB_DEM_MAX_SIDE, 4096, "wide.tif", &err), TB_ELIMIT);
    CHECK(strstr(err.msg, "4294967296") && strstr(err.msg, "2147483648"));
    CHECK_INT_EQ(tb_dem_alloc(&d, 0, 5, "zero.tif", &err), TB_EFORMAT);
    CHECK_INT_EQ(tb_dem_alloc(&d, -3, 5, "neg.tif", &err), TB_EFORMAT);
    CHECK_INT_EQ(tb_dem_check_size(UINT64_MAX, UINT64_MAX, "x", &err), TB_ELIMIT);
    CHECK(d.h == NULL && d.width == 0);

    CHECK_INT_EQ(tb_dem_alloc(&d, 3, 2, "ok", &err), TB_OK);
    CHECK(d.h && d.width == 3 && d.height == 2);
    const float v[6] = {NAN, 4, -2, NAN, 9, 0};
    memcpy(d.h, v, sizeof v);
    tb_dem_update_stats(&d);
    CHECK_INT_EQ(d.nodata_count, 2);
    CHECK_NEAR(d.min, -2, 0);
    CHECK_NEAR(d.max, 9, 0);
    for (int i = 0; i < 6; i++)
        d.h[i] = NAN;
    tb_dem_update_stats(&d);
    CHECK_INT_EQ(d.nodata_count, 6);
    CHECK(isnan(d.min) && isnan(d.max));
    tb_dem_free(&d);
    CHECK(is_zeroed(&d));
    tb_dem_free(&d); /* twice is harmless */
    tb_dem_free(NULL);
}

/* ---- procedural terrain ---- */

static void test_procedural(void)
{
    tb_dem a, b, c, other;
    tb_error err = {0};
    const int W = 300, H = 211;
    CHECK_INT_EQ(tb_dem_procedural(W, H, 1, &a, &err), TB_OK);
    CHECK_INT_EQ(tb_dem_procedural(W, H, 1, &b, &err), TB_OK);
    CHECK(memcmp(a.h, b.h, sizeof(float) * W * H) == 0);
    /* Every sample depends only on its position: a smaller DEM generated
     * on its own is the corner of the larger one. */
    CHECK_INT_EQ(tb_dem_procedural(64, 50, 1, &c, &err), TB_OK);
    for (int r = 0; r < 50; r++)
        CHECK(memcmp(c.h + r * 64, a.h + r * W, 64 * sizeof(float)) == 0);
    CHECK_INT_EQ(tb_dem_procedural(W, H, 2, &other, &err), TB_OK);
    CHECK(memcmp(a.h, other.h, sizeof(float) * W * H) != 0);

    CHECK(strcmp(a.format, "procedural") == 0 && strcmp(a.sample_type, "float32") == 0);
    CHECK(a.sx == 30 && a.sy == 30 && a.sz == 1);
    CHECK_INT_EQ(a.has_nodata, 0);
    CHECK_INT_EQ(a.nodata_count, 0);
    CHECK_GE(a.min, 0);
    CHECK_LE(a.max, 1500);
    CHECK_GE(a.max - a.min, 300); /* mountains, not a plain */
    /* Terrain, not noise: neighbours differ much less than the relief, and
     * no slope is a cliff steeper than 80 degrees. */
    double sum_d = 0, max_d = 0;
    for (int r = 0; r < H; r++)
        for (int x = 0; x + 1 < W; x++) {
            double dd = fabs(a.h[r * W + x + 1] - a.h[r * W + x]);
            sum_d += dd;
            if (dd > max_d)
                max_d = dd;
        }
    CHECK_LE(sum_d / (H * (W - 1)), (a.max - a.min) / 20);
    CHECK_LE(max_d, 30 * tan(80 * PI / 180));
    for (int i = 0; i < W * H; i++)
        CHECK(isfinite(a.h[i]));

    tb_dem big;
    CHECK_INT_EQ(tb_dem_procedural(512, 512, 7, &big, &err), TB_OK);
    CHECK_GE(big.min, 0);
    CHECK_LE(big.max, 1500);
    CHECK_GE(big.max - big.min, 600);
    tb_dem_free(&big);

    tb_dem bad;
    CHECK_INT_EQ(tb_dem_procedural(0, 10, 1, &bad, &err), TB_EFORMAT);
    CHECK(is_zeroed(&bad));
    CHECK_INT_EQ(tb_dem_procedural(TB_DEM_MAX_SIDE, TB_DEM_MAX_SIDE, 1, &bad, &err), TB_ELIMIT);
    CHECK(is_zeroed(&bad));
    tb_dem_free(&a);
    tb_dem_free(&b);
    tb_dem_free(&c);
    tb_dem_free(&other);
}

int main(void)
{
    tb_test_make_tmpdir(tmpdir, sizeof tmpdir, "dem");

    test_alloc_limits();
    test_synth_tiff_layouts();
    test_synth_tiff_nan();
    test_synth_tiff_rounding();
    test_synth_tiff_infinite();
    test_synth_model_transform();
    test_synth_bands();
    test_synth_georef();
    test_synth_png();
    test_synth_hgt();
    test_broken_files();
    test_procedural();
    printf("synthetic, broken-file, limit and procedural tests passed\n");

    int real = 0;
    real += test_real_png();
    real += test_real_hgt_vs_tiff();
    real += test_real_geotiffs();
    real += test_real_info();
    real += test_real_truncated();
    if (real == 0) {
        printf("SKIP: no real DEM found in %s\n", tb_test_data_dir());
        return TB_SKIP_CODE;
    }
    printf("real-data tests passed (%d groups)\n", real);
    return 0;
}
