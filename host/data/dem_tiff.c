/* TIFF and GeoTIFF elevation rasters through libtiff.
 *
 * libtiff's global warning/error handlers are set to NULL on every open so
 * unknown tags (GeoTIFF keys, GDAL metadata) print nothing; that write is
 * process-global and not thread-safe, which is acceptable for this program.
 * The messages themselves are captured per handle (TIFFOpenOptions, libtiff
 * >= 4.5) and end up in tb_error. */
#define _POSIX_C_SOURCE 200809L

#include "dem.h"
#include "tiff_log.h"

#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <tiffio.h>

#define TIFFTAG_MODELPIXELSCALE   33550
#define TIFFTAG_MODELTIEPOINT     33922
#define TIFFTAG_MODELTRANSFORM    34264
#define TIFFTAG_GEOKEYDIRECTORY   34735
#define TIFFTAG_GDALNODATA        42113

#define GEOKEY_MODELTYPE      1024
#define GEOKEY_RASTERTYPE     1025
#define GEOKEY_GEOGRAPHICTYPE 2048
#define GEOKEY_PROJECTEDTYPE  3072
#define MODELTYPE_GEOGRAPHIC  2
#define RASTER_PIXELISPOINT   2

#define PI 3.14159265358979323846

/* libtiff's own allocations for one handle; a corrupt header asking for more
 * fails cleanly instead of exhausting memory. */
#define TIFF_MAX_SINGLE_ALLOC ((tmsize_t)1 << 31)
/* Our tile buffer: larger tiles are taken as a corrupt header. */
#define TIFF_MAX_TILE_BYTES ((uint64_t)1 << 30)

typedef enum { S_UINT8, S_UINT16, S_INT16, S_FLOAT32, S_INT32, S_UINT32, S_FLOAT64 } sample_kind;

typedef struct tiff_layout {
    uint32_t width, height;
    sample_kind kind;
    int bytes;        /* per sample */
    int spp, band;    /* samples per pixel, and the one read (0-based) */
    int separate;     /* PLANARCONFIG_SEPARATE: one plane per band */
    float nodata;     /* valid when dem->has_nodata */
    double nodata_d;  /* the same, for the wider types (compared before rounding) */
} tiff_layout;

static TIFF *tiff_open(const char *path, tb_tiff_log *log)
{
    TIFFOpenOptions *opts = tb_tiff_log_options(log);
    if (!opts) return NULL;
    TIFFOpenOptionsSetMaxSingleMemAlloc(opts, TIFF_MAX_SINGLE_ALLOC);
    /* "m": plain reads, so a file truncated under us is an error, not SIGBUS. */
    TIFF *tif = TIFFOpenExt(path, "rm", opts);
    TIFFOpenOptionsFree(opts);
    return tif;
}

/* Opens path as a TIFF, telling "cannot open" (TB_EIO) apart from "not a
 * TIFF" (TB_EFORMAT, with libtiff's reason). */
static tb_status tiff_open_checked(const char *path, tb_tiff_log *log, TIFF **tif, tb_error *err)
{
    *tif = NULL;
    FILE *probe = fopen(path, "rb");
    if (!probe) return tb_fail(err, TB_EIO, "%s: cannot open: %s", path, strerror(errno));
    fclose(probe);
    *tif = tiff_open(path, log);
    if (!*tif) return tb_fail(err, TB_EFORMAT, "%s: truncated or corrupt TIFF: %s", path, tb_tiff_log_why(log));
    return TB_OK;
}

/* Fetches a tag of the given type whether libtiff knows it or registered it
 * on the fly as anonymous (GeoTIFF tags are unknown to plain libtiff). */
static int tiff_get_array(TIFF *tif, uint32_t tag, TIFFDataType type, uint32_t *count,
                          const void **data)
{
    const TIFFField *f = TIFFFindField(tif, tag, TIFF_ANY);
    if (!f || TIFFFieldDataType(f) != type)
        return 0;
    void *p = NULL;
    if (!TIFFFieldPassCount(f)) {
        /* Only ASCII tags come without a count (a NUL-terminated string). */
        if (type != TIFF_ASCII || !TIFFGetField(tif, tag, &p) || !p)
            return 0;
        *count = (uint32_t)strlen(p) + 1;
    } else if (TIFFFieldReadCount(f) == TIFF_VARIABLE2) {
        uint32_t n = 0;
        if (!TIFFGetField(tif, tag, &n, &p))
            return 0;
        *count = n;
    } else {
        uint16_t n = 0;
        if (!TIFFGetField(tif, tag, &n, &p))
            return 0;
        *count = n;
    }
    *data = p;
    return p != NULL && *count > 0;
}

/* band: 1-based as --band gives it, 0 when not given (a single-band file,
 * or a header read for `info`). */
static tb_status tiff_sample_kind(TIFF *tif, const char *path, tiff_layout *lay, tb_dem *dem,
                                  int band, int header_only, tb_error *err)
{
    uint16_t spp = 1, bps = 1, fmt = SAMPLEFORMAT_UINT, photo = PHOTOMETRIC_MINISBLACK;
    uint16_t planar = PLANARCONFIG_CONTIG;
    TIFFGetFieldDefaulted(tif, TIFFTAG_SAMPLESPERPIXEL, &spp);
    TIFFGetFieldDefaulted(tif, TIFFTAG_BITSPERSAMPLE, &bps);
    TIFFGetFieldDefaulted(tif, TIFFTAG_SAMPLEFORMAT, &fmt);
    TIFFGetFieldDefaulted(tif, TIFFTAG_PLANARCONFIG, &planar);
    TIFFGetField(tif, TIFFTAG_PHOTOMETRIC, &photo);
    dem->bands = spp;
    lay->spp = spp < 1 ? 1 : spp;
    lay->separate = planar == PLANARCONFIG_SEPARATE;
    if (band > (int)spp)
        return tb_fail(err, TB_EUSAGE, "--band %d: %s has %u band%s", band, path, (unsigned)spp, spp == 1 ? "" : "s");
    if (spp != 1 && band == 0 && !header_only)
        return tb_fail(err, TB_EFORMAT, "%s: %u samples per pixel: give --band N (1 to %u) to render one of them",
                       path, (unsigned)spp, (unsigned)spp);
    lay->band = band > 0 ? band - 1 : 0;
    if (photo == PHOTOMETRIC_PALETTE)
        return tb_fail(err, TB_EFORMAT, "%s: palette colour image, not elevation samples", path);
    static const struct {
        uint16_t fmt, bps;
        sample_kind kind;
        const char *name;
    } known[] = {
        {SAMPLEFORMAT_UINT, 8, S_UINT8, "uint8"},
        {SAMPLEFORMAT_UINT, 16, S_UINT16, "uint16"},
        {SAMPLEFORMAT_INT, 16, S_INT16, "int16"},
        {SAMPLEFORMAT_IEEEFP, 32, S_FLOAT32, "float32"},
        {SAMPLEFORMAT_INT, 32, S_INT32, "int32"},
        {SAMPLEFORMAT_UINT, 32, S_UINT32, "uint32"},
        {SAMPLEFORMAT_IEEEFP, 64, S_FLOAT64, "float64"},
    };
    for (size_t i = 0; i < sizeof known / sizeof known[0]; i++) {
        if (known[i].fmt == fmt && known[i].bps == bps) {
            lay->kind = known[i].kind;
            lay->bytes = bps / 8;
            snprintf(dem->sample_type, sizeof dem->sample_type, "%s", known[i].name);
            return TB_OK;
        }
    }
    const char *fname = fmt == SAMPLEFORMAT_UINT ? "unsigned integer"
                      : fmt == SAMPLEFORMAT_INT ? "signed integer"
                      : fmt == SAMPLEFORMAT_IEEEFP ? "floating-point" : "unknown-format";
    return tb_fail(err, TB_EFORMAT,
                   "%s: unsupported sample type: %u-bit %s (supported: uint8, uint16, int16, int32, uint32, float32, float64)",
                   path, (unsigned)bps, fname);
}

/* GeoKeyDirectory: header {version, revision, minor, count}, then one
 * {key, location, count, value} entry per key; location 0 = value inline. */
typedef struct geo_keys {
    int model_type, raster_type, has_geographic, has_projected;
    int geographic_code, projected_code; /* the keys' EPSG codes when inline */
} geo_keys;

static void tiff_parse_geokeys(const uint16_t *k, uint32_t n, geo_keys *g)
{
    if (n < 4)
        return;
    uint32_t keys = k[3];
    for (uint32_t i = 0; i < keys && 4 + 4 * (uint64_t)i + 3 < n; i++) {
        const uint16_t *e = k + 4 + 4 * i;
        int inline_value = e[1] == 0;
        switch (e[0]) {
        case GEOKEY_MODELTYPE: if (inline_value) g->model_type = e[3]; break;
        case GEOKEY_RASTERTYPE: if (inline_value) g->raster_type = e[3]; break;
        case GEOKEY_GEOGRAPHICTYPE: g->has_geographic = 1; if (inline_value) g->geographic_code = e[3]; break;
        case GEOKEY_PROJECTEDTYPE: g->has_projected = 1; if (inline_value) g->projected_code = e[3]; break;
        default: break;
        }
    }
}

/* Pixel size and the map Y of the raster's centre row, from ModelPixelScale
 * + ModelTiepoint or, failing that, an unrotated ModelTransformation; and the
 * map point of sample (0, 0)'s centre when the raster is north-up. */
typedef struct geo_ref {
    int has_scale, has_centre, has_origin;
    double dx, dy, centre_y;
    double x0, y0;       /* sample (0, 0)'s centre, when has_origin */
    double rotation_deg; /* a rotated ModelTransformation's angle, not applied; 0 if none */
} geo_ref;

/* centre_row and first: raster coordinates of the centre row and of sample
 * (0, 0)'s centre (they differ between PixelIsArea and PixelIsPoint). */
static void tiff_georef(TIFF *tif, double centre_row, double first, geo_ref *r)
{
    uint32_t n = 0;
    const void *p = NULL;
    if (tiff_get_array(tif, TIFFTAG_MODELPIXELSCALE, TIFF_DOUBLE, &n, &p) && n >= 2) {
        const double *s = p;
        if (isfinite(s[0]) && isfinite(s[1]) && s[0] != 0 && s[1] != 0) {
            r->has_scale = 1;
            r->dx = fabs(s[0]);
            r->dy = fabs(s[1]);
        }
        if (r->has_scale && tiff_get_array(tif, TIFFTAG_MODELTIEPOINT, TIFF_DOUBLE, &n, &p) &&
            n >= 6) {
            const double *t = p; /* raster (I, J, K) -> model (X, Y, Z) */
            r->has_centre = 1;
            r->centre_y = t[4] - (centre_row - t[1]) * r->dy;
            /* The scale's magnitudes, east and south: the usual north-up raster. */
            r->has_origin = isfinite(t[3]) && isfinite(t[4]);
            r->x0 = t[3] + (first - t[0]) * r->dx;
            r->y0 = t[4] - (first - t[1]) * r->dy;
        }
        return;
    }
    if (tiff_get_array(tif, TIFFTAG_MODELTRANSFORM, TIFF_DOUBLE, &n, &p) && n >= 16) {
        const double *m = p; /* row-major 4x4: X = m0 I + m1 J + m3, Y = m4 I + m5 J + m7 */
        if (m[1] == 0 && m[4] == 0 && m[0] != 0 && m[5] != 0 && isfinite(m[0]) &&
            isfinite(m[5])) {
            r->has_scale = r->has_centre = 1;
            r->dx = fabs(m[0]);
            r->dy = fabs(m[5]);
            r->centre_y = m[5] * centre_row + m[7];
            /* Columns east, rows south: an origin a mosaic can use. */
            r->has_origin = m[0] > 0 && m[5] < 0 && isfinite(m[3]) && isfinite(m[7]);
            r->x0 = m[0] * first + m[3];
            r->y0 = m[5] * first + m[7];
        } else {
            /* Rotated (or sheared): the raster renders in its own frame, with
             * the lengths of the matrix's column vectors as pixel sizes; the
             * rotation is reported, not applied. */
            double dx = hypot(m[0], m[4]), dy = hypot(m[1], m[5]);
            if (isfinite(dx) && isfinite(dy) && dx > 0 && dy > 0) {
                r->has_scale = r->has_centre = 1;
                r->dx = dx;
                r->dy = dy;
                r->centre_y = m[5] * centre_row + m[7];
                r->rotation_deg = atan2(m[4], m[0]) * 180.0 / PI;
            }
        }
    }
}

static void tiff_scale(TIFF *tif, const tiff_layout *lay, tb_dem *dem)
{
    geo_keys g = {0, 0, 0, 0, 0, 0};
    uint32_t n = 0;
    const void *p = NULL;
    int has_keys = tiff_get_array(tif, TIFFTAG_GEOKEYDIRECTORY, TIFF_SHORT, &n, &p) && n >= 4;
    if (has_keys)
        tiff_parse_geokeys(p, n, &g);
    int geographic = g.model_type == MODELTYPE_GEOGRAPHIC ||
                     (g.model_type == 0 && g.has_geographic && !g.has_projected);
    /* PixelIsArea puts raster coordinate 0 on the north edge of row 0,
     * PixelIsPoint on its centre. */
    int point = g.raster_type == RASTER_PIXELISPOINT;
    double centre_row = point ? (lay->height - 1) / 2.0 : lay->height / 2.0;
    geo_ref r = {0, 0, 0, 0, 0, 0, 0, 0, 0};
    tiff_georef(tif, centre_row, point ? 0.0 : 0.5, &r);
    if (r.rotation_deg != 0)
        tb_dem_note_rotation(dem, "its ModelTransformation", r.rotation_deg);

    dem->sx = dem->sy = dem->sz = 1;
    if (r.has_scale) {
        dem->scale_from_file = 1;
        if (geographic) {
            /* Degrees to metres at the centre latitude; without a tiepoint the
             * latitude is unknown and the equator (cos = 1) is assumed. */
            tb_dem_geographic_scale(r.dx, r.dy, r.has_centre ? r.centre_y : 0.0, &dem->sx, &dem->sy);
        } else {
            dem->sx = r.dx;
            dem->sy = r.dy;
        }
    }
    if (r.has_origin) {
        dem->has_origin = 1;
        dem->x0 = r.x0;
        dem->y0 = r.y0;
        dem->dx = r.dx;
        dem->dy = r.dy;
        dem->geographic = geographic;
    }
    /* 32767 is GeoTIFF's "user-defined": no code to compare. */
    int code = geographic ? g.geographic_code : g.projected_code;
    dem->epsg = code > 0 && code < 32767 ? code : 0;
    snprintf(dem->format, sizeof dem->format, "%s", has_keys || r.has_scale ? "GeoTIFF" : "TIFF");
}

/* GDAL_NODATA is an ASCII number ("-32768", "nan", "-3.4e+38"). */
static void tiff_nodata(TIFF *tif, tiff_layout *lay, tb_dem *dem)
{
    uint32_t n = 0;
    const void *p = NULL;
    if (!tiff_get_array(tif, TIFFTAG_GDALNODATA, TIFF_ASCII, &n, &p))
        return;
    char text[64];
    size_t len = n < sizeof text - 1 ? n : sizeof text - 1;
    memcpy(text, p, len);
    text[len] = '\0';
    char *end = NULL;
    double v = strtod(text, &end);
    if (end == text)
        return;
    dem->has_nodata = 1;
    dem->nodata = v;
    lay->nodata = (float)v;
    lay->nodata_d = v;
}

/* any_size: a header, or a file read window by window, may describe more
 * samples than one DEM in memory takes (TB_DEM_MAX_SAMPLES); a pyramid is
 * built from it without ever holding it. Its sides are still bounded. */
static tb_status tiff_header(TIFF *tif, const char *path, tiff_layout *lay, tb_dem *dem, int band,
                             int header_only, int any_size, tb_error *err)
{
    if (!TIFFGetField(tif, TIFFTAG_IMAGEWIDTH, &lay->width) ||
        !TIFFGetField(tif, TIFFTAG_IMAGELENGTH, &lay->height))
        return tb_fail(err, TB_EFORMAT, "%s: TIFF has no image width or length", path);
    tb_status st = tb_dem_check_size(lay->width, lay->height, path, err);
    if (st == TB_ELIMIT && any_size && lay->width <= TB_DEM_MAX_SIDE && lay->height <= TB_DEM_MAX_SIDE) st = TB_OK;
    if (st != TB_OK)
        return st;
    dem->width = (int)lay->width;
    dem->height = (int)lay->height;
    st = tiff_sample_kind(tif, path, lay, dem, band, header_only, err);
    if (st != TB_OK)
        return st;
    tiff_scale(tif, lay, dem);
    tiff_nodata(tif, lay, dem);
    return TB_OK;
}

/* Converts n samples of src (native byte order: libtiff swaps) to float,
 * mapping the nodata value to NaN. at: the index of the first sample in the
 * DEM, for rounding's report. */
static void tiff_convert(const unsigned char *row, float *dst, size_t n, const tiff_layout *lay,
                         int has_nodata, size_t at, tb_dem_rounding *rd)
{
    /* Interleaved bands: pixel i's sample of the band read is element
     * i * spp + band of the row; one plane per band holds it at i. */
    size_t stride = lay->separate ? 1 : (size_t)lay->spp;
    const unsigned char *src0 = row + (lay->separate ? 0 : (size_t)lay->band * lay->bytes);
    /* The usual DEM, one band of int16, in a loop of its own (a few times
     * faster than the general one's switch per sample). */
    if (stride == 1 && lay->kind == S_INT16) {
        float nd = has_nodata ? lay->nodata : NAN; /* NaN equals nothing */
        for (size_t i = 0; i < n; i++) {
            int16_t x;
            memcpy(&x, src0 + 2 * i, 2);
            dst[i] = (float)x == nd ? NAN : (float)x;
        }
        return;
    }
    for (size_t i = 0; i < n; i++) {
        const unsigned char *src = src0 + i * stride * lay->bytes;
        float v;
        double wide;
        switch (lay->kind) {
        case S_UINT8: v = src[0]; break;
        case S_UINT16: { uint16_t x; memcpy(&x, src, 2); v = x; break; }
        case S_INT16: { int16_t x; memcpy(&x, src, 2); v = x; break; }
        case S_FLOAT32: memcpy(&v, src, 4); break;
        default:
            if (lay->kind == S_INT32) { int32_t x; memcpy(&x, src, 4); wide = x; }
            else if (lay->kind == S_UINT32) { uint32_t x; memcpy(&x, src, 4); wide = x; }
            else memcpy(&wide, src, 8);
            /* The nodata value is compared as written, before rounding. */
            dst[i] = has_nodata && wide == lay->nodata_d ? NAN : tb_dem_round(wide, at + i, rd);
            continue;
        }
        /* Every 8- and 16-bit integer is exact in float, so comparing floats is exact. */
        dst[i] = has_nodata && v == lay->nodata ? NAN : v;
    }
}

static tb_status tiff_read_tiles(TIFF *tif, const char *path, const tiff_layout *lay, tb_dem *dem,
                                 tb_tiff_log *log, tb_dem_rounding *rd, tb_error *err)
{
    uint32_t tw = 0, th = 0;
    if (!TIFFGetField(tif, TIFFTAG_TILEWIDTH, &tw) || !TIFFGetField(tif, TIFFTAG_TILELENGTH, &th) ||
        tw == 0 || th == 0)
        return tb_fail(err, TB_EFORMAT, "%s: tiled TIFF without a valid tile size", path);
    uint64_t need, px_bytes = (uint64_t)lay->bytes * (lay->separate ? 1 : (uint64_t)lay->spp);
    if (__builtin_mul_overflow((uint64_t)tw, (uint64_t)th, &need) ||
        __builtin_mul_overflow(need, px_bytes, &need) || need > TIFF_MAX_TILE_BYTES)
        return tb_fail(err, TB_ELIMIT, "%s: tile of %u x %u samples is too large", path, tw, th);
    tmsize_t tsize = TIFFTileSize(tif);
    if (tsize <= 0 || (uint64_t)tsize < need)
        return tb_fail(err, TB_EFORMAT, "%s: inconsistent tile size: %s", path, tb_tiff_log_why(log));
    unsigned char *buf = malloc((size_t)tsize);
    if (!buf)
        return tb_fail(err, TB_ENOMEM, "%s: cannot allocate a %lld-byte tile buffer", path,
                       (long long)tsize);
    tb_status st = TB_OK;
    for (uint32_t y = 0; y < lay->height && st == TB_OK; y += th) {
        for (uint32_t x = 0; x < lay->width && st == TB_OK; x += tw) {
            uint32_t tile = TIFFComputeTile(tif, x, y, 0, lay->separate ? (uint16_t)lay->band : 0);
            tmsize_t got = TIFFReadEncodedTile(tif, tile, buf, tsize);
            /* Edge tiles are stored full size; only their top-left part is image. */
            uint32_t cols = lay->width - x < tw ? lay->width - x : tw;
            uint32_t rows = lay->height - y < th ? lay->height - y : th;
            uint64_t used = ((uint64_t)(rows - 1) * tw + cols) * px_bytes;
            if (got < 0 || (uint64_t)got < used) {
                st = tb_fail(err, TB_EFORMAT, "%s: cannot decode tile %u (at column %u, row %u): %s",
                             path, tile, x, y, tb_tiff_log_why(log));
                break;
            }
            for (uint32_t r = 0; r < rows; r++) {
                size_t at = (size_t)(y + r) * lay->width + x;
                tiff_convert(buf + (size_t)r * tw * px_bytes, dem->h + at, cols, lay, dem->has_nodata, at, rd);
            }
        }
    }
    free(buf);
    return st;
}

/* Strips go row by row: TIFFReadScanline copes with any compression and with
 * huge single-strip files without a strip-sized buffer. */
static tb_status tiff_read_strips(TIFF *tif, const char *path, const tiff_layout *lay,
                                  tb_dem *dem, tb_tiff_log *log, tb_dem_rounding *rd, tb_error *err)
{
    tmsize_t lsize = TIFFScanlineSize(tif);
    uint64_t px_bytes = (uint64_t)lay->bytes * (lay->separate ? 1 : (uint64_t)lay->spp);
    if (lsize <= 0 || (uint64_t)lsize < (uint64_t)lay->width * px_bytes)
        return tb_fail(err, TB_EFORMAT, "%s: inconsistent row size: %s", path, tb_tiff_log_why(log));
    unsigned char *buf = malloc((size_t)lsize);
    if (!buf)
        return tb_fail(err, TB_ENOMEM, "%s: cannot allocate a %lld-byte row buffer", path,
                       (long long)lsize);
    tb_status st = TB_OK;
    for (uint32_t y = 0; y < lay->height; y++) {
        if (TIFFReadScanline(tif, buf, y, lay->separate ? (uint16_t)lay->band : 0) < 0) {
            st = tb_fail(err, TB_EFORMAT, "%s: cannot decode row %u: %s", path, y, tb_tiff_log_why(log));
            break;
        }
        tiff_convert(buf, dem->h + (size_t)y * lay->width, lay->width, lay, dem->has_nodata,
                     (size_t)y * lay->width, rd);
    }
    free(buf);
    return st;
}

/* Refuses a header whose samples could not come from a file this size, before
 * anything is allocated for them: uncompressed, the samples must fit the file;
 * compressed, past 64 MiB of samples, no more than 1024 bytes of samples per
 * byte of file (deflate's ceiling is about 1032:1, LZW's lower). Found by
 * fuzzing: a 646-byte file claiming 607 million samples. */
static tb_status tiff_size_plausible(TIFF *tif, const char *path, const tiff_layout *lay, tb_error *err)
{
    struct stat st;
    if (stat(path, &st) != 0) return TB_OK; /* the read will fail and say why */
    uint64_t raw = (uint64_t)lay->width * lay->height * (uint64_t)lay->bytes * (uint64_t)lay->spp;
    uint64_t file = (uint64_t)st.st_size;
    uint16_t comp = COMPRESSION_NONE;
    TIFFGetFieldDefaulted(tif, TIFFTAG_COMPRESSION, &comp);
    if (comp == COMPRESSION_NONE ? raw > file : raw > ((uint64_t)64 << 20) && raw / 1024 > file)
        return tb_fail(err, TB_EFORMAT,
                       "%s: the header claims %ux%u samples (%llu bytes), more than a %llu-byte file can hold%s",
                       path, lay->width, lay->height, (unsigned long long)raw, (unsigned long long)file,
                       comp == COMPRESSION_NONE ? " uncompressed" : " at 1024:1 compression");
    return TB_OK;
}

tb_status tb_dem_tiff_georef(const char *path, tb_dem *dem, tb_error *err)
{
    memset(dem, 0, sizeof *dem);
    tb_tiff_log log = {path, {0}};
    TIFF *tif;
    tb_status st = tiff_open_checked(path, &log, &tif, err);
    if (st) return st;
    tiff_layout lay;
    memset(&lay, 0, sizeof lay);
    if (!TIFFGetField(tif, TIFFTAG_IMAGEWIDTH, &lay.width) || !TIFFGetField(tif, TIFFTAG_IMAGELENGTH, &lay.height))
        st = tb_fail(err, TB_EFORMAT, "%s: TIFF has no image width or length", path);
    if (!st) {
        dem->width = (int)lay.width;
        dem->height = (int)lay.height;
        tiff_scale(tif, &lay, dem);
    }
    TIFFClose(tif);
    if (st) memset(dem, 0, sizeof *dem);
    return st;
}

tb_status tb_dem_tiff_read(const char *path, tb_dem *dem, int header_only, tb_error *err)
{
    return tb_dem_tiff_read_band(path, dem, header_only, 0, err);
}

tb_status tb_dem_tiff_read_band(const char *path, tb_dem *dem, int header_only, int band, tb_error *err)
{
    memset(dem, 0, sizeof *dem);
    tb_tiff_log log = {path, {0}};
    TIFF *tif;
    tb_status st = tiff_open_checked(path, &log, &tif, err);
    if (st) return st;
    tiff_layout lay;
    memset(&lay, 0, sizeof lay);
    st = tiff_header(tif, path, &lay, dem, band, header_only, header_only, err);
    if (st == TB_OK && !header_only) st = tiff_size_plausible(tif, path, &lay, err);
    if (st == TB_OK && !header_only) {
        log.text[0] = '\0'; /* a complaint about some tag must not mask a decode error */
        st = tb_dem_alloc(dem, dem->width, dem->height, path, err);
        tb_dem_rounding rd = {0, 0, 0, 0, 0};
        if (st == TB_OK)
            st = TIFFIsTiled(tif) ? tiff_read_tiles(tif, path, &lay, dem, &log, &rd, err)
                                  : tiff_read_strips(tif, path, &lay, dem, &log, &rd, err);
        if (st == TB_OK) st = tb_dem_rounding_report(path, dem, &rd, err);
    }
    TIFFClose(tif);
    if (st != TB_OK)
        tb_dem_free(dem);
    return st;
}

/* Window reads (tb_dem_tiff_window_*): the file stays open and one row of
 * blocks (tiles, or strips) is kept decoded, as floats, full width: the
 * pyramid builder reads bands of rows top to bottom, so each block is
 * decoded once however its rows fall across the builder's bands. A tiled
 * file decodes only the tiles of that row a window touches; a strip whose
 * decoded size exceeds strip_max (a file in one huge strip) is read by
 * scanline instead, one row at a time. */
#define WINDOW_STRIP_MAX ((size_t)64 << 20)

struct tb_dem_window {
    char *path;
    TIFF *tif;
    tb_tiff_log log;     /* the handle's messages; must stay put while tif is open */
    tiff_layout lay;
    tb_dem meta;         /* the header (h NULL), for the rounding report */
    int mode;            /* W_TILES, W_STRIPS, W_SCANLINES */
    uint32_t bw, bh;     /* block size: a tile, or width x rows per strip (1 by scanline) */
    uint32_t nbx;        /* blocks across */
    int64_t band;        /* the block row in cache, -1 none */
    unsigned char *have; /* per block across: decoded into cache */
    float *cache;        /* bh x width samples of block row `band` */
    unsigned char *raw;  /* one block as libtiff decodes it */
    tmsize_t raw_size;
    uint32_t rps;        /* rows per strip */
    int64_t next_row;    /* by scanline: the row libtiff decodes next, -1 none */
    uint64_t px_bytes;   /* bytes per pixel in a decoded block */
    int64_t last_y0;     /* the previous window's first row, -1 none */
    uint64_t decoded;    /* blocks decoded so far (rows, by scanline) */
    tb_dem_rounding rd;
};
enum { W_TILES, W_STRIPS, W_SCANLINES };

void tb_dem_tiff_window_close(tb_dem_window *w)
{
    if (!w) return;
    if (w->tif) TIFFClose(w->tif);
    free(w->path);
    free(w->have);
    free(w->cache);
    free(w->raw);
    free(w);
}

static tb_status window_layout(tb_dem_window *w, size_t strip_max, tb_error *err)
{
    TIFF *tif = w->tif;
    const char *path = w->path;
    w->px_bytes = (uint64_t)w->lay.bytes * (w->lay.separate ? 1 : (uint64_t)w->lay.spp);
    uint64_t need;
    if (TIFFIsTiled(tif)) {
        w->mode = W_TILES;
        if (!TIFFGetField(tif, TIFFTAG_TILEWIDTH, &w->bw) || !TIFFGetField(tif, TIFFTAG_TILELENGTH, &w->bh) ||
            w->bw == 0 || w->bh == 0)
            return tb_fail(err, TB_EFORMAT, "%s: tiled TIFF without a valid tile size", path);
        if (__builtin_mul_overflow((uint64_t)w->bw, (uint64_t)w->bh, &need) ||
            __builtin_mul_overflow(need, w->px_bytes, &need) || need > TIFF_MAX_TILE_BYTES)
            return tb_fail(err, TB_ELIMIT, "%s: tile of %u x %u samples is too large", path, w->bw, w->bh);
        w->raw_size = TIFFTileSize(tif);
    } else {
        uint32_t rps = w->lay.height;
        TIFFGetFieldDefaulted(tif, TIFFTAG_ROWSPERSTRIP, &rps);
        if (rps == 0 || rps > w->lay.height) rps = w->lay.height;
        tmsize_t lsize = TIFFScanlineSize(tif);
        if (lsize <= 0 || (uint64_t)lsize < (uint64_t)w->lay.width * w->px_bytes)
            return tb_fail(err, TB_EFORMAT, "%s: inconsistent row size: %s", path, tb_tiff_log_why(&w->log));
        w->bw = w->lay.width;
        w->rps = rps;
        need = (uint64_t)lsize * rps;
        w->mode = need <= (uint64_t)strip_max ? W_STRIPS : W_SCANLINES;
        w->bh = w->mode == W_STRIPS ? rps : 1;
        w->raw_size = w->mode == W_STRIPS ? TIFFStripSize(tif) : lsize;
        need = (uint64_t)lsize * w->bh;
    }
    if (w->raw_size <= 0 || (uint64_t)w->raw_size < need)
        return tb_fail(err, TB_EFORMAT, "%s: inconsistent %s size: %s", path, w->mode == W_TILES ? "tile" : "strip",
                       tb_tiff_log_why(&w->log));
    w->nbx = (w->lay.width + w->bw - 1) / w->bw;
    /* A tile may be taller than the image: only its rows inside are kept. */
    size_t cache_n = (size_t)(w->bh < w->lay.height ? w->bh : w->lay.height) * w->lay.width;
    w->raw = malloc((size_t)w->raw_size);
    w->cache = malloc(cache_n * sizeof *w->cache);
    w->have = calloc(w->nbx, 1);
    if (!w->raw || !w->cache || !w->have)
        return tb_fail(err, TB_ENOMEM, "%s: cannot allocate a window cache of %zu samples", path, cache_n);
    w->band = w->next_row = w->last_y0 = -1;
    return TB_OK;
}

tb_status tb_dem_tiff_window_open(const char *path, size_t strip_max, tb_dem_window **out, tb_error *err)
{
    *out = NULL;
    if (strip_max == 0) strip_max = WINDOW_STRIP_MAX;
    tb_dem_window *w = calloc(1, sizeof *w);
    if (!w || !(w->path = strdup(path))) {
        free(w);
        return tb_fail(err, TB_ENOMEM, "%s: cannot allocate a window reader", path);
    }
    w->log.name = w->path;
    tb_status st = tiff_open_checked(path, &w->log, &w->tif, err);
    if (st == TB_OK) st = tiff_header(w->tif, path, &w->lay, &w->meta, 0, 0, 1, err);
    if (st == TB_OK) st = tiff_size_plausible(w->tif, path, &w->lay, err);
    if (st == TB_OK) st = window_layout(w, strip_max, err);
    if (st != TB_OK) {
        tb_dem_tiff_window_close(w);
        return st;
    }
    *out = w;
    return TB_OK;
}

/* Decodes block (bx, by) into the cache, converted as tb_dem_load converts
 * (nodata and infinities to NaN, wide types rounded). */
static tb_status window_decode(tb_dem_window *w, uint32_t bx, uint32_t by, tb_error *err)
{
    const tiff_layout *lay = &w->lay;
    uint16_t plane = lay->separate ? (uint16_t)lay->band : 0;
    uint32_t x = bx * w->bw, y = by * w->bh;
    uint32_t cols = lay->width - x < w->bw ? lay->width - x : w->bw;
    uint32_t rows = lay->height - y < w->bh ? lay->height - y : w->bh;
    size_t stride; /* bytes from one decoded row to the next */
    w->log.text[0] = '\0';
    if (w->mode == W_TILES) {
        uint32_t tile = TIFFComputeTile(w->tif, x, y, 0, plane);
        tmsize_t got = TIFFReadEncodedTile(w->tif, tile, w->raw, w->raw_size);
        /* Edge tiles are stored full size; only their top-left part is image. */
        uint64_t used = ((uint64_t)(rows - 1) * w->bw + cols) * w->px_bytes;
        if (got < 0 || (uint64_t)got < used)
            return tb_fail(err, TB_EFORMAT, "%s: cannot decode tile %u (at column %u, row %u): %s", w->path, tile,
                           x, y, tb_tiff_log_why(&w->log));
        stride = (size_t)w->bw * w->px_bytes;
    } else if (w->mode == W_STRIPS) {
        uint32_t strip = TIFFComputeStrip(w->tif, y, plane);
        tmsize_t got = TIFFReadEncodedStrip(w->tif, strip, w->raw, w->raw_size);
        stride = (size_t)TIFFScanlineSize(w->tif);
        if (got < 0 || (uint64_t)got < (uint64_t)rows * stride)
            return tb_fail(err, TB_EFORMAT, "%s: cannot decode strip %u (rows %u to %u): %s", w->path, strip, y,
                           y + rows - 1, tb_tiff_log_why(&w->log));
    } else {
        /* Compressed strips decode forward only: rows are skipped by decoding
         * them, and a row above the last one restarts its strip. */
        int64_t from = w->next_row, strip0 = y - y % w->rps;
        if (from < strip0 || from > (int64_t)y) from = strip0;
        for (int64_t r = from; r <= (int64_t)y; r++) {
            w->next_row = -1;
            if (TIFFReadScanline(w->tif, w->raw, (uint32_t)r, plane) < 0)
                return tb_fail(err, TB_EFORMAT, "%s: cannot decode row %lld: %s", w->path, (long long)r,
                               tb_tiff_log_why(&w->log));
            w->next_row = r + 1;
        }
        stride = 0;
    }
    for (uint32_t r = 0; r < rows; r++) {
        float *dst = w->cache + (size_t)r * lay->width + x;
        tiff_convert(w->raw + r * stride, dst, cols, lay, w->meta.has_nodata, (size_t)(y + r) * lay->width + x,
                     &w->rd);
        if (lay->kind == S_FLOAT32 || lay->kind == S_FLOAT64) /* only these hold infinities */
            for (uint32_t i = 0; i < cols; i++)
                if (isinf(dst[i])) dst[i] = NAN;
    }
    w->decoded++;
    if (w->rd.too_large) return tb_dem_rounding_report(w->path, &w->meta, &w->rd, err);
    return TB_OK;
}

uint64_t tb_dem_tiff_window_decoded(const tb_dem_window *w)
{
    return w->decoded;
}

tb_status tb_dem_tiff_window_read(tb_dem_window *w, int x0, int y0, int cols, int rows, float *out, tb_error *err)
{
    const tiff_layout *lay = &w->lay;
    if (x0 < 0 || y0 < 0 || cols < 1 || rows < 1 || (uint32_t)x0 + (uint32_t)cols > lay->width ||
        (uint32_t)y0 + (uint32_t)rows > lay->height)
        return tb_fail(err, TB_EUSAGE, "%s: window %d x %d at (%d, %d) outside the %u x %u raster", w->path, cols,
                       rows, x0, y0, lay->width, lay->height);
    uint32_t bx0 = (uint32_t)x0 / w->bw, bx1 = (uint32_t)(x0 + cols - 1) / w->bw;
    int64_t by0 = y0 / w->bh, by1 = (y0 + rows - 1) / w->bh;
    /* Windows moving north (the builder reads south first) take their block
     * rows south first too, so that the one left in cache is the next
     * window's; a first window on the south edge is taken to start such a
     * sweep. By scanline, rows only go forward. */
    int up = w->mode != W_SCANLINES &&
             (w->last_y0 < 0 ? y0 > 0 && (uint32_t)y0 + (uint32_t)rows == lay->height : y0 < w->last_y0);
    w->last_y0 = y0;
    for (int64_t i = 0; i <= by1 - by0; i++) {
        int64_t by = up ? by1 - i : by0 + i;
        if (w->band != by) {
            memset(w->have, 0, w->nbx);
            w->band = by;
        }
        for (uint32_t bx = bx0; bx <= bx1; bx++) {
            if (w->have[bx]) continue;
            tb_status st = window_decode(w, bx, (uint32_t)by, err);
            if (st != TB_OK) {
                w->band = -1; /* a half-decoded row of blocks is not kept */
                return st;
            }
            w->have[bx] = 1;
        }
        int64_t from = by * w->bh > y0 ? by * w->bh : y0;
        int64_t to = (by + 1) * w->bh < (int64_t)y0 + rows ? (by + 1) * w->bh : (int64_t)y0 + rows;
        for (int64_t y = from; y < to; y++)
            memcpy(out + (size_t)(y - y0) * cols, w->cache + (size_t)(y - by * w->bh) * lay->width + x0,
                   sizeof *out * (size_t)cols);
    }
    return TB_OK;
}
