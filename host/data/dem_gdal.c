/* Rasters through GDAL: every format GDAL reads (VRT mosaics, USGS DEM, ESRI
 * ASCII grid, NetCDF, GeoTIFFs the built-in reader cannot decode), with the
 * built-in loaders' rules for georeferencing, nodata and float32 rounding.
 * Built only where CMake finds GDAL (TERRABOX_HAVE_GDAL). */
#define _POSIX_C_SOURCE 200809L

#include "dem.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include <cpl_error.h>
#include <cpl_string.h>
#include <gdal.h>
#include <ogr_srs_api.h>

/* Samples per RasterIO call: whole block rows where they fit, so reads
 * follow the file's blocks; bounded so a one-strip raster streams too. */
#define GDAL_CHUNK_SAMPLES ((size_t)1 << 22)

const char *tb_dem_gdal_version(void) { return GDALVersionInfo("RELEASE_NAME"); }

/* GDAL's last error message, or a stand-in when it gave none. */
static const char *gdal_why(void)
{
    const char *m = CPLGetLastErrorMsg();
    return m && *m ? m : "no reason given";
}

/* GDAL's type name as the built-in loaders spell sample types; NULL for
 * what the kernels cannot take (complex samples). */
static const char *gdal_sample_type(GDALDataType t, int *exact_in_float)
{
    *exact_in_float = 0;
    switch (t) {
    case GDT_Byte: *exact_in_float = 1; return "uint8";
    case GDT_UInt16: *exact_in_float = 1; return "uint16";
    case GDT_Int16: *exact_in_float = 1; return "int16";
    case GDT_UInt32: return "uint32";
    case GDT_Int32: return "int32";
    case GDT_UInt64: return "uint64";
    case GDT_Int64: return "int64";
    case GDT_Float32: *exact_in_float = 1; return "float32";
    case GDT_Float64: return "float64";
    default: return NULL;
    }
}

/* The geotransform maps (column, row) of pixel corners to map (X, Y):
 * X = g0 + col g1 + row g2, Y = g3 + col g4 + row g5. */
static void gdal_scale(GDALDatasetH ds, tb_dem *dem)
{
    double g[6];
    dem->sx = dem->sy = dem->sz = 1;
    if (GDALGetGeoTransform(ds, g) != CE_None)
        return;
    double dx = hypot(g[1], g[4]), dy = hypot(g[2], g[5]);
    if (!(isfinite(dx) && isfinite(dy) && dx > 0 && dy > 0))
        return;
    if (g[2] != 0 || g[4] != 0)
        tb_dem_note_rotation(dem, "its geotransform", atan2(g[4], g[1]) * 180.0 / 3.14159265358979323846);
    dem->scale_from_file = 1;
    OGRSpatialReferenceH srs = GDALGetSpatialRef(ds);
    int geographic = srs && OSRIsGeographic(srs);
    if (g[2] == 0 && g[4] == 0 && g[1] > 0 && g[5] < 0) { /* north up: sample centres on a grid */
        dem->has_origin = 1;
        dem->x0 = g[0] + 0.5 * g[1];
        dem->y0 = g[3] + 0.5 * g[5];
        dem->dx = g[1];
        dem->dy = -g[5];
        dem->geographic = geographic;
    }
    const char *auth = srs ? OSRGetAuthorityName(srs, NULL) : NULL, *code = srs ? OSRGetAuthorityCode(srs, NULL) : NULL;
    if (auth && code && !strcmp(auth, "EPSG")) dem->epsg = atoi(code);
    if (geographic) {
        double centre_y = g[3] + g[4] * dem->width / 2.0 + g[5] * dem->height / 2.0;
        tb_dem_geographic_scale(dx, dy, centre_y, &dem->sx, &dem->sy);
    } else {
        dem->sx = dx;
        dem->sy = dy;
    }
}

/* Reads band b row block by row block into dem->h as float32: nodata to NaN
 * (compared as the built-in readers do: in float32 for the types it holds
 * exactly, before rounding for the wider ones), then the band's scale and
 * offset, where it has them. */
static tb_status gdal_samples(const char *path, GDALRasterBandH b, int exact_in_float, double *buf, size_t rows,
                              tb_dem *dem, tb_error *err)
{
    int has_scale = 0, has_offset = 0;
    double scale = GDALGetRasterScale(b, &has_scale), offset = GDALGetRasterOffset(b, &has_offset);
    int rescale = (has_scale && scale != 1) || (has_offset && offset != 0);
    if (!has_scale) scale = 1;
    if (!has_offset) offset = 0;
    float nodata_f = (float)dem->nodata;
    tb_dem_rounding rd = {0, 0, 0, 0, 0};
    size_t w = (size_t)dem->width;
    for (size_t y = 0; y < (size_t)dem->height; y += rows) {
        size_t n = y + rows <= (size_t)dem->height ? rows : (size_t)dem->height - y;
        CPLErrorReset();
        if (GDALRasterIO(b, GF_Read, 0, (int)y, dem->width, (int)n, buf, dem->width, (int)n, GDT_Float64, 0, 0) !=
            CE_None)
            return tb_fail(err, TB_EFORMAT, "%s: GDAL cannot read rows %zu to %zu: %s", path, y, y + n - 1,
                           gdal_why());
        float *dst = dem->h + y * w;
        for (size_t i = 0; i < n * w; i++) {
            double v = buf[i];
            int is_nodata = dem->has_nodata && (exact_in_float ? (float)v == nodata_f : v == dem->nodata);
            dst[i] = is_nodata ? NAN : tb_dem_round(rescale ? v * scale + offset : v, y * w + i, &rd);
        }
    }
    if (rescale)
        tb_dem_note(dem, "heights are GDAL's scale %g and offset %g applied to the samples", scale, offset);
    return tb_dem_rounding_report(path, dem, &rd, err);
}

/* A small corrupt file can claim a raster of billions of samples. Before
 * the samples are allocated, the claim is held against the bytes of the
 * files GDAL names for the dataset: more than 100000 float32 bytes per file
 * byte (beyond any codec's ratio on real terrain) and over 64 MiB is
 * refused. A VRT's samples live in its sources, so it is not checked. */
static tb_status gdal_size_plausible(GDALDatasetH ds, const char *path, const tb_dem *dem, tb_error *err)
{
    if (!strcmp(GDALGetDriverShortName(GDALGetDatasetDriver(ds)), "VRT")) return TB_OK;
    char **files = GDALGetFileList(ds);
    double bytes = 0;
    int nfiles = 0;
    for (char **f = files; f && *f; f++) {
        struct stat sb; /* /vsi paths do not stat: they are not counted */
        if (stat(*f, &sb) == 0 && S_ISREG(sb.st_mode)) bytes += (double)sb.st_size, nfiles++;
    }
    CSLDestroy(files);
    double claim = 4.0 * dem->width * dem->height;
    if (bytes > 0 && claim > 64.0 * 1048576 && claim > 1e5 * bytes)
        return tb_fail(err, TB_EFORMAT, "%s: claims %d x %d samples, but its %d %s only %.0f bytes (corrupt?)",
                       path, dem->width, dem->height, nfiles, nfiles == 1 ? "file holds" : "files hold", bytes);
    return TB_OK;
}

static tb_status gdal_read(GDALDatasetH ds, const char *path, tb_dem *dem, int header_only, int band,
                           tb_error *err)
{
    int bands = GDALGetRasterCount(ds);
    if (bands < 1)
        return tb_fail(err, TB_EFORMAT, "%s: GDAL finds no raster band in it", path);
    if (band == 0 && bands > 1 && !header_only)
        return tb_fail(err, TB_EFORMAT, "%s: %d bands; choose one with --band N (1 to %d)", path, bands, bands);
    if (band > bands)
        return tb_fail(err, TB_EUSAGE, "--band %d: %s has %d band%s", band, path, bands, bands == 1 ? "" : "s");
    tb_status st = tb_dem_check_size((uint64_t)GDALGetRasterXSize(ds), (uint64_t)GDALGetRasterYSize(ds), path, err);
    if (st != TB_OK)
        return st;
    dem->width = GDALGetRasterXSize(ds);
    dem->height = GDALGetRasterYSize(ds);
    dem->bands = bands;
    GDALRasterBandH b = GDALGetRasterBand(ds, band ? band : 1);
    GDALDataType t = GDALGetRasterDataType(b);
    int exact_in_float;
    const char *type = gdal_sample_type(t, &exact_in_float);
    if (!type)
        return tb_fail(err, TB_EFORMAT, "%s: unsupported sample type %s (heights are real numbers)", path,
                       GDALGetDataTypeName(t));
    snprintf(dem->sample_type, sizeof dem->sample_type, "%s", type);
    snprintf(dem->format, sizeof dem->format, "GDAL %s", GDALGetDriverShortName(GDALGetDatasetDriver(ds)));
    dem->nodata = GDALGetRasterNoDataValue(b, &dem->has_nodata);
    if (!dem->has_nodata) dem->nodata = 0;
    gdal_scale(ds, dem);
    if (header_only)
        return TB_OK;
    if ((st = gdal_size_plausible(ds, path, dem, err)) != TB_OK)
        return st;
    if ((st = tb_dem_alloc(dem, dem->width, dem->height, path, err)) != TB_OK)
        return st;
    int bx = 0, by = 0;
    GDALGetBlockSize(b, &bx, &by);
    size_t cap = GDAL_CHUNK_SAMPLES / (size_t)dem->width;
    size_t rows = by > 0 && (size_t)by <= cap ? (size_t)by * (cap / (size_t)by) : cap;
    if (rows < 1) rows = 1;
    if (rows > (size_t)dem->height) rows = (size_t)dem->height;
    double *buf = malloc(rows * (size_t)dem->width * sizeof *buf);
    if (!buf)
        return tb_fail(err, TB_ENOMEM, "%s: cannot allocate GDAL's read buffer", path);
    st = gdal_samples(path, b, exact_in_float, buf, rows, dem, err);
    free(buf);
    return st;
}

tb_status tb_dem_gdal_read(const char *path, tb_dem *dem, int header_only, int band, tb_error *err)
{
    memset(dem, 0, sizeof *dem);
    GDALAllRegister();
    /* GDAL's messages come back in err, not on stderr. */
    CPLPushErrorHandler(CPLQuietErrorHandler);
    CPLErrorReset();
    GDALDatasetH ds = GDALOpenEx(path, GDAL_OF_RASTER | GDAL_OF_READONLY, NULL, NULL, NULL);
    tb_status st;
    if (!ds) {
        st = tb_fail(err, TB_EFORMAT, "%s: not a TIFF, PNG or .hgt file, nor a raster GDAL reads: %s", path, gdal_why());
    } else {
        st = gdal_read(ds, path, dem, header_only, band, err);
        GDALClose(ds);
    }
    CPLPopErrorHandler();
    if (st != TB_OK)
        tb_dem_free(dem);
    return st;
}
