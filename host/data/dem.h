/* Digital elevation models in host memory, and the loaders that fill them. */
#ifndef TB_DEM_H
#define TB_DEM_H

#include <stddef.h>
#include <stdint.h>

#include "status.h"

/* Largest accepted side and sample count: beyond them a header is taken as
 * corrupt or the DEM as too large for this renderer (tiled loading is future work). */
#define TB_DEM_MAX_SIDE    (1 << 20)
#define TB_DEM_MAX_SAMPLES ((size_t)1 << 31)

typedef struct tb_dem {
    int width, height;   /* samples per row, rows */
    float *h;            /* width*height raw sample values, row 0 first in the
                            file (north); NaN marks nodata. Owned; tb_dem_free. */
    double sx, sy, sz;   /* world units per column, per row, per raw unit */
    int scale_from_file; /* 1 when sx, sy came from the file's georeferencing */
    char format[32];     /* "GeoTIFF", "TIFF", "SRTM hgt", "PNG", "procedural" */
    char sample_type[16];/* "uint8", "uint16", "int16", "int32", "uint32", "float32", "float64" */
    int bands;           /* samples per pixel in the file (1 but for multi-band TIFFs) */
    int has_nodata;      /* the file declares a nodata value */
    double nodata;       /* that value (raw units) */
    size_t nodata_count; /* samples that are NaN in h */
    float min, max;      /* over samples that are not nodata; NaN if all are */
    char note[192];      /* what the loader changed that the user should know
                            (precision lost to float32, infinite samples read as
                            nodata); empty if nothing */
    int has_origin;      /* x0, y0, dx, dy known: a GeoTIFF's unrotated, north-up
                            georeferencing (what a mosaic places its tiles by) */
    double x0, y0;       /* map coordinates of sample (0, 0)'s centre */
    double dx, dy;       /* map units per column (east) and per row (south), > 0 */
    int geographic;      /* map units are degrees of longitude and latitude */
    int epsg;            /* the CRS's EPSG code (a GeoTIFF's GeographicType or
                            ProjectedCSType key, GDAL's EPSG authority code);
                            0 unknown or user-defined */
} tb_dem;

/* What `terrabox info` prints: every field of tb_dem but the samples, read
 * from the header alone (min, max and nodata_count are NaN / 0 here). */
typedef tb_dem tb_dem_info;

/* Loads path, choosing the reader from the file's magic bytes (TIFF, PNG) or,
 * for raw SRTM, its .hgt extension and length. Infinite samples become nodata
 * (NaN), counted in dem->note. On failure dem is left empty,
 * err names the file and the problem, and the status is TB_EIO or TB_EFORMAT
 * (TB_ELIMIT for absurd sizes, TB_ENOMEM when allocation fails). */
tb_status tb_dem_load(const char *path, tb_dem *dem, tb_error *err);

/* Which reader a file goes to. AUTO: the built-in reader of a TIFF, PNG or
 * .hgt file, GDAL (where built) for anything else; BUILTIN: never GDAL;
 * GDAL: GDAL for every file (TB_EUSAGE in a build without it). */
typedef enum tb_dem_loader { TB_LOADER_AUTO, TB_LOADER_BUILTIN, TB_LOADER_GDAL } tb_dem_loader;

/* tb_dem_load for band `band` (1 = the first) of a multi-band raster, read
 * by the chosen reader; band 0 takes a single-band file only, as tb_dem_load
 * does. A band beyond the file's, or a band other than 1 of a single-band
 * format, is TB_EUSAGE. */
tb_status tb_dem_load_with(const char *path, int band, tb_dem_loader loader, tb_dem *dem, tb_error *err);
/* tb_dem_info_read through the chosen reader. */
tb_status tb_dem_info_with(const char *path, tb_dem_loader loader, tb_dem_info *info, tb_error *err);
/* "auto", "builtin" or "gdal" (the --loader option's values). */
tb_status tb_dem_loader_parse(const char *name, tb_dem_loader *loader, tb_error *err);
/* GDAL's release ("3.6.2") where this build reads rasters through GDAL
 * (CMake found it), NULL where it does not. */
const char *tb_dem_gdal_version(void);

/* Reads only the header of path into info (h stays NULL). */
tb_status tb_dem_info_read(const char *path, tb_dem_info *info, tb_error *err);

/* The built-in default terrain: deterministic ridged fractal noise, width x
 * height samples, heights in metres (about 0..1500), 30 m spacing. */
tb_status tb_dem_procedural(int width, int height, uint32_t seed, tb_dem *dem, tb_error *err);

/* Allocates dem->h for width x height samples after overflow and limit
 * checks (err names `what`, usually the path); fields other than size untouched.
 * A previous dem->h is overwritten, not freed. */
tb_status tb_dem_alloc(tb_dem *dem, int width, int height, const char *what, tb_error *err);

/* Recomputes min, max and nodata_count from h. */
void tb_dem_update_stats(tb_dem *dem);

void tb_dem_free(tb_dem *dem);

/* The surface (world z, SCENE.md's bilinear cells times sz) under world
 * x, y, clamped to the footprint; a void corner is left out of its cell's
 * mean, and where all four are void the nearest valid corner, or the DEM's
 * highest sample, stands in (a GPX point without ele, bench/tb-height). */
double tb_dem_surface(const tb_dem *dem, double sx, double sy, double sz, double x, double y);

/* The median of a raster's heights as the terrain takes it (terrain.c):
 * of its samples at flat indices 0, stride, 2 stride, ... (row-major, row 0
 * north) that are not nodata, stride tb_dem_median_stride(width * height),
 * so at most 2^20 of them; a pyramid's builder takes the same ones while it
 * streams (pyramid.c), so both give the same median. */
size_t tb_dem_median_stride(size_t n);
/* The k-th smallest of v[0..n) (v is reordered); n >= 1, k < n. */
float tb_dem_select_kth(float *v, size_t n, size_t k);

/* Checks width x height against TB_DEM_MAX_SIDE and TB_DEM_MAX_SAMPLES
 * (TB_ELIMIT, or TB_EFORMAT for a side < 1) without allocating, so header-only
 * readers reject the same sizes tb_dem_alloc does. */
tb_status tb_dem_check_size(uint64_t width, uint64_t height, const char *what, tb_error *err);

/* Appends a remark to dem->note ("; " between remarks; cut at its size). */
void tb_dem_note(tb_dem *dem, const char *fmt, ...) __attribute__((format(printf, 2, 3)));

/* Helpers the format readers share. */
/* *sx, *sy in metres for a raster of dx_deg x dy_deg degree pixels centred
 * at latitude centre_lat (degrees). */
void tb_dem_geographic_scale(double dx_deg, double dy_deg, double centre_lat, double *sx, double *sy);
/* Says once that `source` (a matrix, a geotransform) rotates the raster. */
void tb_dem_note_rotation(tb_dem *dem, const char *source, double degrees);
/* What converting wider sample types to float32 did: samples rounding
 * changed (integers beyond 2^24 in magnitude, float64 with more digits), the
 * largest change, and samples beyond float32's range (an error). */
typedef struct tb_dem_rounding {
    size_t changed, too_large;
    size_t first_too_large; /* sample index */
    double worst, too_large_value;
} tb_dem_rounding;
/* wide as float32, counted in rd; at is the sample's index, for the report. */
float tb_dem_round(double wide, size_t at, tb_dem_rounding *rd);
/* A sample beyond float32's range is an error naming it; rounding is noted. */
tb_status tb_dem_rounding_report(const char *path, tb_dem *dem, const tb_dem_rounding *rd, tb_error *err);

/* The format readers tb_dem_load and tb_dem_info_read dispatch to (and
 * tb_read_tiff_float reuses). Each fills every field; with header_only set,
 * h stays NULL. On failure dem is left zeroed. Not for callers outside host/. */
tb_status tb_dem_tiff_read(const char *path, tb_dem *dem, int header_only, tb_error *err);
tb_status tb_dem_tiff_read_band(const char *path, tb_dem *dem, int header_only, int band, tb_error *err);
tb_status tb_dem_hgt_read(const char *path, tb_dem *dem, int header_only, tb_error *err);
/* Only the georeferencing of a TIFF (width, height, has_origin, x0, y0, dx,
 * dy, geographic, epsg, read as tb_dem_tiff_read reads them) whatever its
 * samples are: what --texture needs of an RGB or palette image. */
tb_status tb_dem_tiff_georef(const char *path, tb_dem *dem, tb_error *err);
/* A single-band TIFF opened for window reads (the pyramid builder's source
 * of a TIFF): the file stays open and only the tiles or strips a window
 * touches are decoded; one row of them is kept, decoded, for the next
 * window. Samples come out as tb_dem_load gives them (row 0 first in the
 * file, north; nodata and infinities NaN; wide types rounded to float32,
 * one beyond float32's range an error). Memory: one row of blocks as floats
 * (tile or strip height x width); strips that decode to more than strip_max
 * bytes (0: 64 MiB; a file in one huge strip) are read a row at a time.
 * Errors name the file. */
typedef struct tb_dem_window tb_dem_window;
tb_status tb_dem_tiff_window_open(const char *path, size_t strip_max, tb_dem_window **w, tb_error *err);
/* Fills out (cols x rows floats) with columns x0.., rows y0.. (inside the
 * raster, else TB_EUSAGE); a tile or strip that does not decode is TB_EFORMAT. */
tb_status tb_dem_tiff_window_read(tb_dem_window *w, int x0, int y0, int cols, int rows, float *out, tb_error *err);
/* Tiles or strips decoded so far (rows, for a file read by scanline): what
 * the cache saves, for tests. */
uint64_t tb_dem_tiff_window_decoded(const tb_dem_window *w);
void tb_dem_tiff_window_close(tb_dem_window *w);
tb_status tb_dem_png_read(const char *path, tb_dem *dem, int header_only, tb_error *err);
/* Band `band` (0: a single-band raster only) through GDAL; in a build
 * without GDAL, TB_EUSAGE saying so. */
tb_status tb_dem_gdal_read(const char *path, tb_dem *dem, int header_only, int band, tb_error *err);

/* An SRTM tile's square from its file name ("N36W117...", any case, then '.'
 * or the end; directories before it ignored): the south-west corner in whole
 * degrees, south and west negative. Returns 0 when the name gives none. */
int tb_hgt_parse_name(const char *path, int *lat, int *lon);

#endif
