#define _POSIX_C_SOURCE 200809L
/* --texture with a georeferenced texture (texture_georef.h), host only.
 * Small GeoTIFFs written here with libtiff: a DEM and an RGB texture with
 * another pixel size and offset, read through tb_dem_load and
 * tb_texture_read, the texture resampled onto the DEM's grid. Every texel
 * is checked against the bilinear formula evaluated here in double from the
 * tags as written (PixelIsArea: the tiepoint is texel (0, 0)'s north-west
 * corner, PixelIsPoint: its centre), within the half step rounding to 8 bits
 * allows. The channels vary differently along columns and rows, and dx !=
 * dy, so a swapped axis, a flipped row order or a half-texel shift fails.
 * Then the errors: a texture that misses part of the DEM, another CRS; and
 * an ungeoreferenced texture keeps the size rule. */
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <tiffio.h>

#include "dem.h"
#include "test.h"
#include "test_tmpdir.h"
#include "texture.h"
#include "texture_georef.h"

static char dir[256];

static void register_geotiff_tags(TIFF *tif)
{
    static const TIFFFieldInfo info[] = {
        {33550, -1, -1, TIFF_DOUBLE, FIELD_CUSTOM, 1, 1, "ModelPixelScaleTag"},
        {33922, -1, -1, TIFF_DOUBLE, FIELD_CUSTOM, 1, 1, "ModelTiepointTag"},
        {34735, -1, -1, TIFF_SHORT, FIELD_CUSTOM, 1, 1, "GeoKeyDirectoryTag"},
        {34264, -1, -1, TIFF_DOUBLE, FIELD_CUSTOM, 1, 1, "ModelTransformationTag"},
    };
    CHECK(TIFFMergeFieldInfo(tif, info, 4) == 0);
}

/* A raster's georeferencing as written: tiepoint raster (0, 0) at map
 * (tx, ty) with pixel px x py, or (transform) the same as a matrix. epsg 0:
 * geographic (EPSG:4326 key), else projected with that code. geo 0: none. */
typedef struct geo {
    int geo, point, transform, epsg;
    double tx, ty, px, py;
} geo;

/* Texel (c, r) of the synthetic texture. */
static void texel(int c, int r, uint8_t rgb[3])
{
    rgb[0] = (uint8_t)(25 * c + 3 * r);
    rgb[1] = (uint8_t)(30 * r + 2 * c);
    rgb[2] = (uint8_t)((13 * c + 5 * r * r) & 255);
}

static const char *write_tiff(const char *name, int w, int h, int rgb, const geo *g)
{
    static char path[512];
    snprintf(path, sizeof path, "%s/%s", dir, name);
    TIFF *tif = TIFFOpen(path, "w");
    CHECK(tif);
    register_geotiff_tags(tif);
    CHECK(TIFFSetField(tif, TIFFTAG_IMAGEWIDTH, (uint32_t)w));
    CHECK(TIFFSetField(tif, TIFFTAG_IMAGELENGTH, (uint32_t)h));
    CHECK(TIFFSetField(tif, TIFFTAG_BITSPERSAMPLE, rgb ? 8 : 32));
    CHECK(TIFFSetField(tif, TIFFTAG_SAMPLESPERPIXEL, rgb ? 3 : 1));
    CHECK(TIFFSetField(tif, TIFFTAG_SAMPLEFORMAT, rgb ? SAMPLEFORMAT_UINT : SAMPLEFORMAT_IEEEFP));
    CHECK(TIFFSetField(tif, TIFFTAG_PHOTOMETRIC, rgb ? PHOTOMETRIC_RGB : PHOTOMETRIC_MINISBLACK));
    CHECK(TIFFSetField(tif, TIFFTAG_PLANARCONFIG, PLANARCONFIG_CONTIG));
    CHECK(TIFFSetField(tif, TIFFTAG_ROWSPERSTRIP, 1));
    if (g->geo) {
        uint16_t keys[16] = {1, 1, 0, 3, 1024, 0, 1, 2, 1025, 0, 1, 1, 2048, 0, 1, 4326};
        if (g->point) keys[11] = 2;
        if (g->epsg) {
            keys[7] = 1;
            keys[12] = 3072;
            keys[15] = (uint16_t)g->epsg;
        }
        CHECK(TIFFSetField(tif, 34735, 16, keys));
        if (g->transform) {
            const double m[16] = {g->px, 0, 0, g->tx, 0, -g->py, 0, g->ty, 0, 0, 0, 0, 0, 0, 0, 1};
            CHECK(TIFFSetField(tif, 34264, 16, m));
        } else {
            const double scale[3] = {g->px, g->py, 0}, tie[6] = {0, 0, 0, g->tx, g->ty, 0};
            CHECK(TIFFSetField(tif, 33550, 3, scale));
            CHECK(TIFFSetField(tif, 33922, 6, tie));
        }
    }
    unsigned char *row = malloc((size_t)w * 4);
    CHECK(row);
    for (int r = 0; r < h; r++) {
        for (int c = 0; c < w; c++) {
            if (rgb) texel(c, r, row + 3 * c);
            else {
                float v = (float)(c + 10 * r);
                memcpy(row + 4 * c, &v, 4);
            }
        }
        CHECK(TIFFWriteScanline(tif, row, (uint32_t)r, 0) == 1);
    }
    free(row);
    CHECK(TIFFWriteDirectory(tif));
    TIFFClose(tif);
    return path;
}

/* Map point of pixel (c, r)'s centre, from the tags as written. */
static void centre(const geo *g, double c, double r, double *x, double *y)
{
    double off = g->point ? 0.0 : 0.5;
    *x = g->tx + (c + off) * g->px;
    *y = g->ty - (r + off) * g->py;
}

/* The expected texel at map (x, y): bilinear between texel centres. */
static void expect_at(const geo *tg, int tw, int th, double x, double y, double out[3])
{
    double x00, y00;
    centre(tg, 0, 0, &x00, &y00);
    double u = (x - x00) / tg->px, v = (y00 - y) / tg->py;
    u = u < 0 ? 0 : u > tw - 1 ? tw - 1 : u;
    v = v < 0 ? 0 : v > th - 1 ? th - 1 : v;
    int c0 = (int)floor(u), r0 = (int)floor(v);
    if (c0 > tw - 2) c0 = tw - 2;
    if (r0 > th - 2) r0 = th - 2;
    double a = u - c0, b = v - r0;
    uint8_t p00[3], p10[3], p01[3], p11[3];
    texel(c0, r0, p00);
    texel(c0 + 1, r0, p10);
    texel(c0, r0 + 1, p01);
    texel(c0 + 1, r0 + 1, p11);
    for (int k = 0; k < 3; k++)
        out[k] = (1 - a) * (1 - b) * p00[k] + a * (1 - b) * p10[k] + (1 - a) * b * p01[k] + a * b * p11[k];
}

/* Loads both, fits, and checks every texel of the result; returns how many
 * DEM samples fell in the texture's interior (not clamped), to show the
 * case tests interpolation and not only edges. */
static int check_resample(const char *what, int W, int H, const geo *dg, int tw, int th, const geo *tg)
{
    char dpath[512];
    snprintf(dpath, sizeof dpath, "%s", write_tiff("dem.tif", W, H, 0, dg));
    const char *tpath = write_tiff("tex.tif", tw, th, 1, tg);
    tb_dem dem;
    tb_texture tex;
    tb_error err = {0};
    int resampled = -1;
    CHECK(tb_dem_load(dpath, &dem, &err) == TB_OK);
    CHECK(dem.has_origin);
    CHECK(tb_texture_read(tpath, &tex, &err) == TB_OK);
    CHECK(tex.has_origin);
    tb_status s = tb_texture_georef_fit(&tex, tpath, &dem, "dem.tif", &resampled, &err);
    if (s) fprintf(stderr, "%s: %s\n", what, err.msg);
    CHECK(s == TB_OK);
    CHECK_INT_EQ(resampled, 1);
    CHECK_INT_EQ(tex.w, W);
    CHECK_INT_EQ(tex.h, H);
    CHECK_INT_EQ(tex.cells, 0);
    int inner = 0;
    double t00x, t00y;
    centre(tg, 0, 0, &t00x, &t00y);
    for (int j = 0; j < H; j++)
        for (int i = 0; i < W; i++) {
            double x, y, e[3];
            centre(dg, i, j, &x, &y);
            expect_at(tg, tw, th, x, y, e);
            double u = (x - t00x) / tg->px, v = (t00y - y) / tg->py;
            inner += u > 0 && u < tw - 1 && v > 0 && v < th - 1 && u != floor(u) && v != floor(v);
            for (int k = 0; k < 3; k++) {
                double got = tex.rgb[3 * ((size_t)j * W + i) + k];
                if (!(fabs(got - e[k]) <= 0.5 + 1e-9)) {
                    fprintf(stderr, "%s: sample (%d, %d) channel %d: got %g, expected %.6f\n", what, i, j, k, got,
                            e[k]);
                    exit(1);
                }
            }
        }
    tb_texture_free(&tex);
    tb_dem_free(&dem);
    printf("%s: %dx%d texels onto %dx%d samples, %d interpolated inside: ok\n", what, tw, th, W, H, inner);
    return inner;
}

/* The fit fails with status want and a message holding each of the parts. */
static void check_error(const char *what, const geo *dg, int tw, int th, const geo *tg, tb_status want,
                        const char *part1, const char *part2)
{
    char dpath[512];
    snprintf(dpath, sizeof dpath, "%s", write_tiff("dem.tif", 6, 5, 0, dg));
    const char *tpath = write_tiff("tex.tif", tw, th, 1, tg);
    tb_dem dem;
    tb_texture tex;
    tb_error err = {0};
    int resampled = -1;
    CHECK(tb_dem_load(dpath, &dem, &err) == TB_OK);
    CHECK(tb_texture_read(tpath, &tex, &err) == TB_OK);
    tb_status s = tb_texture_georef_fit(&tex, tpath, &dem, "dem.tif", &resampled, &err);
    printf("%s: %s\n", what, err.msg);
    CHECK_INT_EQ(s, want);
    CHECK(strstr(err.msg, tpath));
    CHECK(strstr(err.msg, part1));
    CHECK(!part2 || strstr(err.msg, part2));
    tb_texture_free(&tex);
    tb_dem_free(&dem);
}

int main(void)
{
    tb_test_make_tmpdir(dir, sizeof dir, "texture");
    /* A geographic PixelIsArea DEM, samples' centres from (10.05, 49.95) by
     * 0.1 degrees; a PixelIsPoint texture by 0.07 x 0.08, offset from it. */
    const geo dem_ll = {1, 0, 0, 0, 10.0, 50.0, 0.1, 0.1};
    const geo tex_ll = {1, 1, 0, 0, 10.0, 50.02, 0.07, 0.08};
    CHECK_GE(check_resample("geographic, tiepoints", 6, 5, &dem_ll, 9, 8, &tex_ll), 12);
    /* Projected, the same EPSG code in both; the texture by a
     * ModelTransformation, PixelIsArea, coarser than the DEM. */
    const geo dem_utm = {1, 1, 0, 32611, 500000, 4100000, 30, 30};
    const geo tex_utm = {1, 0, 1, 32611, 499950, 4100020, 47, 41};
    CHECK_GE(check_resample("EPSG:32611, ModelTransformation", 11, 9, &dem_utm, 9, 9, &tex_utm), 40);

    /* A texture shifted a texel east misses the DEM's west column. */
    const geo tex_east = {1, 1, 0, 0, 10.1, 50.02, 0.07, 0.08};
    check_error("not covering", &dem_ll, 9, 8, &tex_east, TB_EUSAGE, "does not cover the DEM dem.tif",
                "longitude 10.065 to");
    /* One whose footprint ends on the DEM's west and north samples: accepted. */
    const geo tex_edge = {1, 1, 0, 0, 10.085, 49.915, 0.07, 0.07};
    CHECK_GE(check_resample("to the edge", 6, 5, &dem_ll, 8, 8, &tex_edge), 1);
    check_error("projected texture, geographic DEM", &dem_ll, 9, 8, &tex_utm, TB_EUSAGE,
                "reprojection is not supported", "EPSG:32611");
    const geo tex_utm12 = {1, 0, 1, 32612, 499950, 4100020, 47, 41};
    check_error("another EPSG code", &dem_utm, 9, 9, &tex_utm12, TB_EUSAGE, "reprojection is not supported",
                "EPSG:32612");

    /* Ungeoreferenced: the size rule, the texels untouched. */
    const geo none = {0, 0, 0, 0, 0, 0, 0, 0};
    char dpath[512];
    snprintf(dpath, sizeof dpath, "%s", write_tiff("dem.tif", 6, 5, 0, &dem_ll));
    const char *tpath = write_tiff("plain.tif", 6, 5, 1, &none);
    tb_dem dem;
    tb_texture tex;
    tb_error err = {0};
    int resampled = -1;
    CHECK(tb_dem_load(dpath, &dem, &err) == TB_OK);
    CHECK(tb_texture_read(tpath, &tex, &err) == TB_OK);
    CHECK(!tex.has_origin);
    CHECK(tb_texture_georef_fit(&tex, tpath, &dem, "dem.tif", &resampled, &err) == TB_OK);
    CHECK_INT_EQ(resampled, 0);
    uint8_t t[3];
    texel(4, 3, t);
    CHECK(!memcmp(tex.rgb + 3 * (3 * 6 + 4), t, 3));
    tb_texture_free(&tex);
    tpath = write_tiff("plain.tif", 9, 8, 1, &none);
    CHECK(tb_texture_read(tpath, &tex, &err) == TB_OK);
    CHECK_INT_EQ(tb_texture_georef_fit(&tex, tpath, &dem, "dem.tif", &resampled, &err), TB_EFORMAT);
    CHECK(strstr(err.msg, "needs 6x5"));
    tb_texture_free(&tex);
    /* Georeferenced texture, ungeoreferenced DEM: the size rule, saying why. */
    tb_dem_free(&dem);
    snprintf(dpath, sizeof dpath, "%s", write_tiff("dem.tif", 6, 5, 0, &none));
    tpath = write_tiff("tex.tif", 9, 8, 1, &tex_ll);
    CHECK(tb_dem_load(dpath, &dem, &err) == TB_OK);
    CHECK(tb_texture_read(tpath, &tex, &err) == TB_OK);
    CHECK_INT_EQ(tb_texture_georef_fit(&tex, tpath, &dem, "dem.tif", &resampled, &err), TB_EFORMAT);
    CHECK(strstr(err.msg, "the DEM dem.tif is not"));
    tb_texture_free(&tex);
    tb_dem_free(&dem);
    printf("size rule without georeferencing: ok\n");
    return 0;
}
