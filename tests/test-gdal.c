/* The GDAL loader (host/data/dem_gdal.c), built where CMake finds GDAL:
 * - on every file of the shared data that the built-in loaders read, GDAL's
 *   samples, scales and nodata agree with theirs, sample for sample;
 * - a USGS DEM (a GDAL-only format) against the file's own profiles, parsed
 *   here from its fixed-width records;
 * - hand-written ESRI ASCII grids and VRTs with known samples: nodata, cell
 *   size, int32 rounding, the VRT rule that later sources win, --band;
 * - nothing is written beside the files read (no .aux.xml). */
#define _POSIX_C_SOURCE 200809L

#include "dem.h"
#include "dem_mosaic.h"
#include "test.h"
#include "test_tmpdir.h"

#include <dirent.h>
#include <gdal.h>
#include <gdal_utils.h>
#include <string.h>
#include <sys/stat.h>

static char tmpdir[64];

static const char *tmp_path(char *buf, size_t n, const char *name)
{
    snprintf(buf, n, "%s/%s", tmpdir, name);
    return buf;
}

static void write_text(const char *path, const char *text)
{
    FILE *f = fopen(path, "w");
    CHECK(f != NULL);
    CHECK(fputs(text, f) >= 0);
    CHECK(fclose(f) == 0);
}

/* Same bits, or both NaN. */
static int same_sample(float a, float b)
{
    return (isnan(a) && isnan(b)) || memcmp(&a, &b, sizeof a) == 0;
}

static void check_rel(double a, double b, const char *what, const char *path)
{
    if (!(fabs(a - b) <= 1e-12 * fabs(b))) {
        fprintf(stderr, "%s: %s: built-in %.17g, GDAL %.17g\n", path, what, b, a);
        exit(1);
    }
}

/* Every sample and header field the two readers share. */
static void check_agree(const char *path, size_t *samples)
{
    tb_error err = {0};
    tb_dem ref = {0}, g = {0};
    if (tb_dem_load_with(path, 0, TB_LOADER_BUILTIN, &ref, &err) != TB_OK)
        return; /* not a file the built-in loaders read */
    if (tb_dem_load_with(path, 0, TB_LOADER_GDAL, &g, &err) != TB_OK) {
        fprintf(stderr, "%s: the built-in loader reads it, GDAL does not: %s\n", path, err.msg);
        exit(1);
    }
    CHECK_INT_EQ(g.width, ref.width);
    CHECK_INT_EQ(g.height, ref.height);
    CHECK_INT_EQ(g.bands, ref.bands);
    CHECK(strcmp(g.sample_type, ref.sample_type) == 0);
    CHECK_INT_EQ(g.scale_from_file, ref.scale_from_file);
    check_rel(g.sx, ref.sx, "sx", path);
    check_rel(g.sy, ref.sy, "sy", path);
    check_rel(g.sz, ref.sz, "sz", path);
    /* Where the built-in reader knows a north-up origin (GeoTIFFs), GDAL's
     * geotransform gives the same one, half a pixel in. */
    if (ref.has_origin) {
        CHECK_INT_EQ(g.has_origin, 1);
        CHECK_INT_EQ(g.geographic, ref.geographic);
        check_rel(g.dx, ref.dx, "dx", path);
        check_rel(g.dy, ref.dy, "dy", path);
        CHECK_NEAR(g.x0, ref.x0, 1e-9 * ref.dx);
        CHECK_NEAR(g.y0, ref.y0, 1e-9 * ref.dy);
    }
    CHECK_INT_EQ(g.has_nodata, ref.has_nodata);
    if (ref.has_nodata) CHECK(g.nodata == ref.nodata);
    CHECK_INT_EQ(g.nodata_count, ref.nodata_count);
    size_t n = (size_t)ref.width * ref.height;
    for (size_t i = 0; i < n; i++)
        if (!same_sample(g.h[i], ref.h[i])) {
            fprintf(stderr, "%s: sample (%zu, %zu): built-in %.9g, GDAL %.9g\n", path, i % (size_t)ref.width,
                    i / (size_t)ref.width, ref.h[i], g.h[i]);
            exit(1);
        }
    printf("  agree: %s (%dx%d %s, sx %.6g sy %.6g, %zu nodata)\n", path, ref.width, ref.height, ref.sample_type,
           ref.sx, ref.sy, ref.nodata_count);
    *samples += n;
    tb_dem_free(&ref);
    tb_dem_free(&g);
}

/* Walks dir: counts its entries (all depths) and, with samples set,
 * compares every regular file the built-in loaders read. */
static int walk(const char *dir, size_t *samples, int *entries, int *agreed)
{
    DIR *d = opendir(dir);
    if (!d) return 0;
    struct dirent *e;
    char p[4096];
    while ((e = readdir(d)) != NULL) {
        if (strcmp(e->d_name, ".") == 0 || strcmp(e->d_name, "..") == 0) continue;
        snprintf(p, sizeof p, "%s/%s", dir, e->d_name);
        struct stat sb;
        if (stat(p, &sb) != 0) continue;
        ++*entries;
        if (S_ISDIR(sb.st_mode)) {
            walk(p, samples, entries, agreed);
        } else if (S_ISREG(sb.st_mode) && samples) {
            size_t before = *samples;
            check_agree(p, samples);
            *agreed += *samples != before;
        }
    }
    closedir(d);
    return 1;
}

static int test_real_agreement(void)
{
    size_t samples = 0;
    int before = 0, during = 0, after = 0, agreed = 0;
    if (!walk(tb_test_data_dir(), NULL, &before, NULL)) {
        printf("SKIP: %s not found (set TERRABOX_DATA to the shared data folder)\n", tb_test_data_dir());
        return 0;
    }
    walk(tb_test_data_dir(), &samples, &during, &agreed);
    walk(tb_test_data_dir(), NULL, &after, NULL);
    CHECK_INT_EQ(after, before); /* GDAL wrote nothing (an .aux.xml) beside the files */
    /* The shared data holds dozens of TIFF, PNG and .hgt files: an empty
     * comparison would pass vacuously. */
    CHECK_GE(agreed, 20);
    printf("GDAL agrees with the built-in loaders on %d files (%zu samples)\n", agreed, samples);
    return 1;
}

/* USGS DEM records are 1024-byte blocks of fixed-width fields. A profile
 * (B record) starts a block: row, column, m, n (4 I6), x, y, datum,
 * min, max (5 D24.15), then m elevations in I6, 146 in its first block and
 * 170 in each further one. */
static long usgs_int(const char *rec, size_t at)
{
    char f[7];
    memcpy(f, rec + at, 6);
    f[6] = '\0';
    return strtol(f, NULL, 10);
}

static double usgs_real(const char *rec, size_t at)
{
    char f[25];
    memcpy(f, rec + at, 24);
    f[24] = '\0';
    for (char *c = f; *c; c++)
        if (*c == 'D') *c = 'E';
    return strtod(f, NULL);
}

static int test_usgs_dem(void)
{
    char path[4096];
    if (!tb_test_data_file(path, sizeof path, "usgs_dem/SainteHelens.dem")) return 0;
    FILE *f = fopen(path, "rb");
    CHECK(f != NULL);
    CHECK(fseek(f, 0, SEEK_END) == 0);
    long len = ftell(f);
    rewind(f);
    char *file = malloc((size_t)len);
    CHECK(file && fread(file, 1, (size_t)len, f) == (size_t)len);
    fclose(f);

    /* Profiles in file order, each placed on the 30 m grid by its first
     * point; the grid's origin is the profiles' west-most x, north-most y. */
    enum { MAXP = 512 };
    static double px[MAXP], py[MAXP];
    static long pm[MAXP];
    static size_t at[MAXP];
    int np = 0;
    size_t off = 1024;
    double xmin = INFINITY, xmax = -INFINITY, ymin = INFINITY, ymax = -INFINITY;
    while (off + 1024 <= (size_t)len && np < MAXP) {
        const char *rec = file + off;
        if (usgs_int(rec, 0) != 1 || usgs_int(rec, 6) != np + 1) break; /* the C record, or the end */
        pm[np] = usgs_int(rec, 12);
        px[np] = usgs_real(rec, 24);
        py[np] = usgs_real(rec, 48);
        at[np] = off;
        CHECK(pm[np] > 0 && pm[np] < 100000);
        xmin = fmin(xmin, px[np]);
        xmax = fmax(xmax, px[np]);
        ymin = fmin(ymin, py[np]);
        ymax = fmax(ymax, py[np] + 30.0 * (pm[np] - 1));
        size_t blocks = pm[np] <= 146 ? 1 : 1 + (size_t)(pm[np] - 146 + 169) / 170;
        off += 1024 * blocks;
        np++;
    }
    /* The profiles span w x hp grid points; GDAL's grid covers the quad's
     * corners (A record), a few rows more, at an offset found below. */
    int w = (int)lround((xmax - xmin) / 30.0) + 1, hp = (int)lround((ymax - ymin) / 30.0) + 1;
    CHECK_INT_EQ(np, 327);
    CHECK_INT_EQ(w, 327);

    tb_error err = {0};
    tb_dem d = {0};
    CHECK_INT_EQ(tb_dem_load(path, &d, &err), TB_OK); /* GDAL by default: no built-in reader */
    CHECK(strcmp(d.format, "GDAL USGSDEM") == 0);
    CHECK_INT_EQ(d.width, w);
    CHECK_INT_EQ(d.height, 468); /* SOURCES.md */
    int h = d.height;
    CHECK(hp <= h && hp >= h - 4);
    CHECK(strcmp(d.sample_type, "int16") == 0);
    CHECK_INT_EQ(d.scale_from_file, 1);
    CHECK_NEAR(d.sx, 30.0, 0);
    CHECK_NEAR(d.sy, 30.0, 0);
    CHECK_NEAR(d.sz, 1.0, 0);
    size_t valid = 0;
    float lo = INFINITY, hi = -INFINITY;
    /* The row offset at which the profiles' first points match. */
    int shift = -1;
    for (int o = 0; o <= h - hp && shift < 0; o++) {
        int col = (int)lround((px[0] - xmin) / 30.0), row = (int)lround((ymax - py[0]) / 30.0) + o;
        if (d.h[(size_t)row * w + col] == (float)usgs_int(file + at[0], 144)) shift = o;
    }
    CHECK(shift >= 0);
    for (int p = 0; p < np; p++) {
        int col = (int)lround((px[p] - xmin) / 30.0);
        int row0 = (int)lround((ymax - py[p]) / 30.0) + shift; /* the profile's first (south-most) point */
        const char *rec = file + at[p];
        for (long k = 0; k < pm[p]; k++) {
            size_t pos = k < 146 ? 144 + 6 * (size_t)k
                                 : 1024 * (1 + (size_t)(k - 146) / 170) + 6 * (size_t)((k - 146) % 170);
            float e = (float)usgs_int(rec, pos);
            int row = row0 - (int)k;
            CHECK(row >= 0 && row < h);
            float got = d.h[(size_t)row * w + col];
            if (got != e) {
                fprintf(stderr, "profile %d point %ld (column %d, row %d): file %g, loaded %g\n", p + 1, k, col, row,
                        e, got);
                exit(1);
            }
            lo = fminf(lo, e);
            hi = fmaxf(hi, e);
            valid++;
        }
    }
    /* Every sample outside the profiles is nodata. */
    CHECK_INT_EQ(d.nodata_count, (size_t)w * h - valid);
    CHECK_INT_EQ(d.nodata_count, 4151); /* SOURCES.md */
    CHECK(d.min == lo && d.max == hi);
    CHECK_NEAR(d.min, 682, 0);
    CHECK_NEAR(d.max, 2543, 0);
    printf("USGS DEM: %d profiles, %zu samples as in the file, %zu nodata\n", np, valid, d.nodata_count);
    tb_dem_free(&d);
    free(file);
    return 1;
}

/* An ESRI ASCII grid: rows north first, NODATA_value to NaN, cellsize the
 * scale; integers are int32 to GDAL, so 2^24 + 1 rounds (said in the note). */
static void test_ascii_grid(void)
{
    char p[128];
    tmp_path(p, sizeof p, "grid.asc");
    write_text(p, "ncols 3\nnrows 2\nxllcorner 1000\nyllcorner 2000\ncellsize 25\nNODATA_value -9999\n"
                  "1 2 -9999\n16777217 5 6\n");
    tb_error err = {0};
    tb_dem d = {0};
    CHECK_INT_EQ(tb_dem_load(p, &d, &err), TB_OK);
    CHECK(strcmp(d.format, "GDAL AAIGrid") == 0);
    CHECK(strcmp(d.sample_type, "int32") == 0);
    CHECK_INT_EQ(d.width, 3);
    CHECK_INT_EQ(d.height, 2);
    CHECK_NEAR(d.sx, 25, 0);
    CHECK_NEAR(d.sy, 25, 0);
    const float want[6] = {1, 2, NAN, 16777216.0f, 5, 6};
    for (int i = 0; i < 6; i++) CHECK(same_sample(d.h[i], want[i]));
    CHECK_INT_EQ(d.nodata_count, 1);
    CHECK(strstr(d.note, "1 int32 sample rounded to float32 (by at most 1 raw units)") != NULL);
    tb_dem_free(&d);

    /* Through the built-in readers only, it is refused, naming GDAL. */
    CHECK_INT_EQ(tb_dem_load_with(p, 0, TB_LOADER_BUILTIN, &d, &err), TB_EFORMAT);
    CHECK(strstr(err.msg, "--loader gdal") != NULL);

    /* A float64 raster (raw doubles behind a VRT) with a sample beyond
     * float32's range is an error naming the sample. */
    char raw[128];
    tmp_path(raw, sizeof raw, "huge.raw");
    const double v[2] = {1.5, 1e300};
    unsigned char bytes[16];
    for (int i = 0; i < 2; i++) {
        uint64_t u;
        memcpy(&u, &v[i], 8);
        for (int k = 0; k < 8; k++) bytes[8 * i + k] = (unsigned char)(u >> (8 * k)); /* little-endian */
    }
    FILE *f = fopen(raw, "wb");
    CHECK(f && fwrite(bytes, 1, 16, f) == 16 && fclose(f) == 0);
    tmp_path(p, sizeof p, "huge.vrt");
    write_text(p, "<VRTDataset rasterXSize=\"2\" rasterYSize=\"1\"><VRTRasterBand dataType=\"Float64\" band=\"1\" "
                  "subClass=\"VRTRawRasterBand\"><SourceFilename relativeToVRT=\"1\">huge.raw</SourceFilename>"
                  "<ImageOffset>0</ImageOffset><PixelOffset>8</PixelOffset><LineOffset>16</LineOffset>"
                  "<ByteOrder>LSB</ByteOrder></VRTRasterBand></VRTDataset>\n");
    CHECK_INT_EQ(tb_dem_load(p, &d, &err), TB_EFORMAT);
    CHECK(strstr(err.msg, "1 float64 sample beyond float32's range") != NULL &&
          strstr(err.msg, "column 1, row 0") != NULL);

    /* A 64-byte file claiming 40000 x 40000 samples (6.4 GB of float32) is
     * refused before anything is allocated. */
    tmp_path(p, sizeof p, "claims.asc");
    write_text(p, "ncols 40000\nnrows 40000\nxllcorner 0\nyllcorner 0\ncellsize 1\n1 2 3\n");
    CHECK_INT_EQ(tb_dem_load(p, &d, &err), TB_EFORMAT);
    CHECK(strstr(err.msg, "claims 40000 x 40000 samples, but its 1 file holds only") != NULL);
    CHECK_INT_EQ(tb_dem_info_read(p, &d, &err), TB_OK); /* the header alone is fine */
    tb_dem_free(&d);

    /* Not a raster at all. */
    tmp_path(p, sizeof p, "notes.txt");
    write_text(p, "just some words\n");
    CHECK_INT_EQ(tb_dem_load(p, &d, &err), TB_EFORMAT);
    CHECK(strstr(err.msg, "nor a raster GDAL reads") != NULL && strstr(err.msg, p) != NULL);
    printf("ESRI ASCII grid: samples, nodata, scale, int32 rounding, errors\n");
}

/* Two 3x3 ASCII grids overlapping on one column, mosaicked by a VRT whose
 * second source is the east grid: the shared column is the east grid's
 * (GDAL: later sources win). A second band makes --band matter. */
static void test_vrt(void)
{
    char west[128], east[128], vrt[128];
    tmp_path(west, sizeof west, "west.asc");
    tmp_path(east, sizeof east, "east.asc");
    tmp_path(vrt, sizeof vrt, "mosaic.vrt");
    write_text(west, "ncols 3\nnrows 3\nxllcorner 0\nyllcorner 0\ncellsize 10\n1 2 3\n4 5 6\n7 8 9\n");
    write_text(east, "ncols 3\nnrows 3\nxllcorner 20\nyllcorner 0\ncellsize 10\n31 32 33\n34 35 36\n37 38 39\n");
    char text[4096];
    const char *src = "<SimpleSource><SourceFilename relativeToVRT=\"1\">%s</SourceFilename><SourceBand>1</SourceBand>"
                      "<SrcRect xOff=\"0\" yOff=\"0\" xSize=\"3\" ySize=\"3\"/>"
                      "<DstRect xOff=\"%d\" yOff=\"0\" xSize=\"3\" ySize=\"3\"/></SimpleSource>";
    char s1[512], s2[512], s3[512];
    snprintf(s1, sizeof s1, src, "west.asc", 0);
    snprintf(s2, sizeof s2, src, "east.asc", 2);
    snprintf(s3, sizeof s3, src, "west.asc", 0);
    snprintf(text, sizeof text,
             "<VRTDataset rasterXSize=\"5\" rasterYSize=\"3\"><GeoTransform>0, 10, 0, 30, 0, -10</GeoTransform>"
             "<VRTRasterBand dataType=\"Float32\" band=\"1\"><NoDataValue>-1</NoDataValue>%s%s</VRTRasterBand>"
             "<VRTRasterBand dataType=\"Float32\" band=\"2\">%s</VRTRasterBand></VRTDataset>\n",
             s1, s2, s3);
    write_text(vrt, text);
    tb_error err = {0};
    tb_dem d = {0};
    CHECK_INT_EQ(tb_dem_load(vrt, &d, &err), TB_EFORMAT); /* two bands: which one? */
    CHECK(strstr(err.msg, "2 bands; choose one with --band N") != NULL);
    CHECK_INT_EQ(tb_dem_load_with(vrt, 1, TB_LOADER_AUTO, &d, &err), TB_OK);
    CHECK(strcmp(d.format, "GDAL VRT") == 0);
    CHECK_INT_EQ(d.bands, 2);
    const float want1[15] = {1, 2, 31, 32, 33, 4, 5, 34, 35, 36, 7, 8, 37, 38, 39};
    for (int i = 0; i < 15; i++) CHECK(same_sample(d.h[i], want1[i]));
    CHECK_NEAR(d.sx, 10, 0);
    tb_dem_free(&d);
    CHECK_INT_EQ(tb_dem_load_with(vrt, 2, TB_LOADER_AUTO, &d, &err), TB_OK);
    const float want2[15] = {1, 2, 3, 0, 0, 4, 5, 6, 0, 0, 7, 8, 9, 0, 0}; /* no nodata: GDAL fills 0 */
    for (int i = 0; i < 15; i++) CHECK(same_sample(d.h[i], want2[i]));
    tb_dem_free(&d);
    CHECK_INT_EQ(tb_dem_load_with(vrt, 3, TB_LOADER_AUTO, &d, &err), TB_EUSAGE);
    CHECK(strstr(err.msg, "--band 3") != NULL && strstr(err.msg, "has 2 bands") != NULL);
    printf("VRT: later sources win, --band, band count errors\n");
}

/* dst = src converted by gdal_translate with these options (NULL-ended). */
static void translate(const char *src, const char *dst, char **opts)
{
    GDALAllRegister();
    GDALDatasetH in = GDALOpen(src, GA_ReadOnly);
    CHECK(in != NULL);
    GDALTranslateOptions *o = GDALTranslateOptionsNew(opts, NULL);
    CHECK(o != NULL);
    int bad = 0;
    GDALDatasetH out = GDALTranslate(dst, in, o, &bad);
    CHECK(out != NULL && !bad);
    GDALClose(out);
    GDALTranslateOptionsFree(o);
    GDALClose(in);
}

static void check_same_samples(const tb_dem *a, const tb_dem *b)
{
    CHECK_INT_EQ(a->width, b->width);
    CHECK_INT_EQ(a->height, b->height);
    for (size_t i = 0; i < (size_t)a->width * a->height; i++) CHECK(same_sample(a->h[i], b->h[i]));
    check_rel(a->sx, b->sx, "sx", "converted");
    check_rel(a->sy, b->sy, "sy", "converted");
}

/* One real GeoTIFF converted by GDAL to formats users bring: a Cloud
 * Optimized GeoTIFF (which the built-in reader reads too), a LERC-compressed
 * GeoTIFF (lossless) and NetCDF, read through GDAL. */
static int test_converted(void)
{
    char src[4096];
    if (!tb_test_data_file(src, sizeof src, "pysheds/dem.tif")) return 0;
    tb_error err = {0};
    tb_dem ref = {0}, d = {0};
    CHECK_INT_EQ(tb_dem_load_with(src, 0, TB_LOADER_BUILTIN, &ref, &err), TB_OK);
    char p[128];
    char *cog[] = {"-of", "COG", "-co", "BLOCKSIZE=128", "-co", "COMPRESS=DEFLATE", "-co", "PREDICTOR=2", NULL};
    translate(src, tmp_path(p, sizeof p, "cog.tif"), cog);
    CHECK_INT_EQ(tb_dem_load_with(p, 0, TB_LOADER_BUILTIN, &d, &err), TB_OK);
    check_same_samples(&d, &ref);
    tb_dem_free(&d);
    CHECK_INT_EQ(tb_dem_load_with(p, 0, TB_LOADER_GDAL, &d, &err), TB_OK);
    check_same_samples(&d, &ref);
    tb_dem_free(&d);

    char *lerc[] = {"-of", "GTiff", "-co", "COMPRESS=LERC", "-co", "MAX_Z_ERROR=0", NULL};
    translate(src, tmp_path(p, sizeof p, "lerc.tif"), lerc);
    CHECK_INT_EQ(tb_dem_load_with(p, 0, TB_LOADER_GDAL, &d, &err), TB_OK);
    check_same_samples(&d, &ref);
    tb_dem_free(&d);

    char *nc[] = {"-of", "netCDF", NULL};
    translate(src, tmp_path(p, sizeof p, "elev.nc"), nc);
    CHECK_INT_EQ(tb_dem_load(p, &d, &err), TB_OK);
    CHECK(strcmp(d.format, "GDAL netCDF") == 0);
    check_same_samples(&d, &ref);
    tb_dem_free(&d);
    tb_dem_free(&ref);
    printf("converted by GDAL: COG (both readers), LERC, NetCDF: the source's samples and scales\n");
    return 1;
}

static int cmp_str(const void *a, const void *b) { return strcmp(*(char *const *)a, *(char *const *)b); }

/* gdalbuildvrt of the 36 California tiles in name order (GDAL: later
 * sources win, so the north, then the west tile gives a shared sample) is
 * the mosaic terrabox makes of the directory, sample for sample and scale
 * for scale. */
static int test_vrt_mosaic(void)
{
    char dir[4096];
    snprintf(dir, sizeof dir, "%s/srtm3_california", tb_test_data_dir());
    DIR *d = opendir(dir);
    if (!d) {
        printf("SKIP: %s not found (set TERRABOX_DATA to the shared data folder)\n", dir);
        return 0;
    }
    char *names[64];
    int n = 0;
    struct dirent *e;
    while ((e = readdir(d)) != NULL && n < 64) {
        size_t len = strlen(e->d_name);
        if (len > 4 && !strcmp(e->d_name + len - 4, ".hgt")) {
            names[n] = malloc(strlen(dir) + len + 2);
            sprintf(names[n++], "%s/%s", dir, e->d_name);
        }
    }
    closedir(d);
    CHECK_INT_EQ(n, 36);
    qsort(names, (size_t)n, sizeof *names, cmp_str);
    char vrt[128];
    tmp_path(vrt, sizeof vrt, "california.vrt");
    GDALAllRegister();
    GDALBuildVRTOptions *o = GDALBuildVRTOptionsNew(NULL, NULL);
    int bad = 0;
    GDALDatasetH ds = GDALBuildVRT(vrt, n, NULL, (const char *const *)names, o, &bad);
    CHECK(ds != NULL && !bad);
    GDALClose(ds);
    GDALBuildVRTOptionsFree(o);
    for (int i = 0; i < n; i++) free(names[i]);

    tb_error err = {0};
    tb_dem g = {0}, m = {0};
    CHECK_INT_EQ(tb_dem_load(vrt, &g, &err), TB_OK);
    tb_mosaic mo;
    CHECK_INT_EQ(tb_mosaic_open_dir(dir, &mo, &err), TB_OK);
    CHECK_INT_EQ(tb_mosaic_load(&mo, &m, &err), TB_OK);
    tb_mosaic_close(&mo);
    CHECK_INT_EQ(g.width, 10801);
    CHECK_INT_EQ(g.height, 4801);
    check_same_samples(&g, &m);
    check_rel(g.sz, m.sz, "sz", vrt);
    CHECK_INT_EQ(g.nodata_count, m.nodata_count);
    printf("gdalbuildvrt of the California tiles = terrabox's mosaic of them: %dx%d samples, sx %.6g, sy %.6g\n",
           g.width, g.height, g.sx, g.sy);
    tb_dem_free(&g);
    tb_dem_free(&m);
    return 1;
}

/* --synthetic: the hand-made files alone (test-valgrind.sh runs that). */
int main(int argc, char **argv)
{
    tb_test_make_tmpdir(tmpdir, sizeof tmpdir, "gdal");
    CHECK(tb_dem_gdal_version() != NULL);
    test_ascii_grid();
    test_vrt();
    if (argc > 1 && !strcmp(argv[1], "--synthetic")) return 0;
    int real = test_real_agreement() + test_usgs_dem() + test_converted() + test_vrt_mosaic();
    if (real < 4) {
        printf("SKIP: the real-data checks need %s\n", tb_test_data_dir());
        return TB_SKIP_CODE;
    }
    return 0;
}
