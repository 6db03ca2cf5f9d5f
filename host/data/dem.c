/* DEM allocation, statistics, and the loader that picks a format reader. */
#define _POSIX_C_SOURCE 200809L

#include "dem.h"
#include "pyramid.h"

#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/stat.h>

typedef tb_status (*dem_reader)(const char *path, tb_dem *dem, int header_only, tb_error *err);

tb_status tb_dem_check_size(uint64_t width, uint64_t height, const char *what, tb_error *err)
{
    if (width < 1 || height < 1)
        return tb_fail(err, TB_EFORMAT, "%s: invalid size %llu x %llu samples", what,
                       (unsigned long long)width, (unsigned long long)height);
    if (width > TB_DEM_MAX_SIDE || height > TB_DEM_MAX_SIDE)
        return tb_fail(err, TB_ELIMIT, "%s: %llu x %llu samples: a side exceeds the limit of %d",
                       what, (unsigned long long)width, (unsigned long long)height,
                       TB_DEM_MAX_SIDE);
    /* Both sides are <= 2^20 here, so the product fits in 64 bits. */
    uint64_t n = width * height;
    if (n > (uint64_t)TB_DEM_MAX_SAMPLES)
        return tb_fail(err, TB_ELIMIT, "%s: %llu x %llu = %llu samples exceeds the limit of %llu",
                       what, (unsigned long long)width, (unsigned long long)height,
                       (unsigned long long)n, (unsigned long long)TB_DEM_MAX_SAMPLES);
    return TB_OK;
}

tb_status tb_dem_alloc(tb_dem *dem, int width, int height, const char *what, tb_error *err)
{
    if (width < 1 || height < 1)
        return tb_fail(err, TB_EFORMAT, "%s: invalid size %d x %d samples", what, width, height);
    tb_status st = tb_dem_check_size((uint64_t)width, (uint64_t)height, what, err);
    if (st != TB_OK)
        return st;
    uint64_t n = (uint64_t)width * (uint64_t)height;
    /* size_t may be 32 bits: check the byte count, not just the sample count. */
    if (n > SIZE_MAX / sizeof(float))
        return tb_fail(err, TB_ELIMIT, "%s: %d x %d samples do not fit in this address space",
                       what, width, height);
    size_t bytes = (size_t)n * sizeof(float);
    float *h = malloc(bytes);
    if (!h)
        return tb_fail(err, TB_ENOMEM, "%s: cannot allocate %zu bytes for %d x %d samples",
                       what, bytes, width, height);
    dem->h = h; /* any previous h is the caller's: dem may be uninitialised */
    dem->width = width;
    dem->height = height;
    return TB_OK;
}

void tb_dem_update_stats(tb_dem *dem)
{
    size_t n = (size_t)dem->width * (size_t)dem->height;
    size_t voids = 0;
    float lo = INFINITY, hi = -INFINITY;
    for (size_t i = 0; i < n; i++) {
        float v = dem->h[i];
        if (isnan(v)) {
            voids++;
            continue;
        }
        if (v < lo) lo = v;
        if (v > hi) hi = v;
    }
    dem->nodata_count = voids;
    dem->min = voids == n ? NAN : lo;
    dem->max = voids == n ? NAN : hi;
}

void tb_dem_free(tb_dem *dem)
{
    if (!dem)
        return;
    free(dem->h);
    memset(dem, 0, sizeof *dem);
}

static int has_hgt_extension(const char *path)
{
    size_t n = strlen(path);
    return n >= 4 && strcasecmp(path + n - 4, ".hgt") == 0;
}

/* Reads up to 8 leading bytes; also turns a missing, unreadable or directory
 * path into TB_EIO before any format reader sees it. */
static tb_status read_magic(const char *path, unsigned char magic[8], size_t *got, tb_error *err)
{
    FILE *f = fopen(path, "rb");
    if (!f)
        return tb_fail(err, TB_EIO, "%s: cannot open: %s", path, strerror(errno));
    struct stat sb;
    if (fstat(fileno(f), &sb) == 0 && S_ISDIR(sb.st_mode)) {
        fclose(f);
        return tb_fail(err, TB_EIO, "%s: is a directory, not a DEM file", path);
    }
    *got = fread(magic, 1, 8, f);
    int failed = ferror(f);
    int saved = errno;
    fclose(f);
    if (failed)
        return tb_fail(err, TB_EIO, "%s: cannot read: %s", path, strerror(saved));
    return TB_OK;
}

static dem_reader pick_reader(const unsigned char *m, size_t n, const char *path)
{
    static const unsigned char png_sig[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
    /* Classic TIFF (42) and BigTIFF (43), both byte orders. */
    if (n >= 4 && ((m[0] == 'I' && m[1] == 'I' && (m[2] == 42 || m[2] == 43) && m[3] == 0) ||
                   (m[0] == 'M' && m[1] == 'M' && m[2] == 0 && (m[3] == 42 || m[3] == 43))))
        return tb_dem_tiff_read;
    if (n >= 8 && memcmp(m, png_sig, 8) == 0)
        return tb_dem_png_read;
    if (n >= 8 && memcmp(m, tb_pyramid_magic, 8) == 0)
        return tb_dem_pyramid_read;
    /* Raw SRTM has no magic: only the name says what it is. */
    if (has_hgt_extension(path))
        return tb_dem_hgt_read;
    return NULL;
}

/* A height of +-inf is no height: a void, as the GeoTIFFs that write one
 * mean it (and a default camera or a box cannot be built on it). */
static void infinite_to_nodata(tb_dem *dem)
{
    size_t n = (size_t)dem->width * dem->height, inf = 0, first = 0;
    for (size_t i = 0; i < n; i++)
        if (isinf(dem->h[i])) {
            if (!inf++) first = i;
            dem->h[i] = NAN;
        }
    if (inf)
        tb_dem_note(dem, "%zu infinite sample%s (the first at column %zu, row %zu) read as nodata", inf,
                    inf == 1 ? "" : "s", first % (size_t)dem->width, first / (size_t)dem->width);
}

void tb_dem_note(tb_dem *dem, const char *fmt, ...)
{
    size_t len = strlen(dem->note);
    if (len && len + 2 < sizeof dem->note) {
        memcpy(dem->note + len, "; ", 3);
        len += 2;
    }
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(dem->note + len, sizeof dem->note - len, fmt, ap);
    va_end(ap);
}

/* Degrees to metres on a sphere of the WGS 84 equatorial radius, the x
 * spacing at the raster's centre latitude (clamped to the poles). */
void tb_dem_geographic_scale(double dx_deg, double dy_deg, double centre_lat, double *sx, double *sy)
{
    const double earth_radius = 6378137.0, rad = 3.14159265358979323846 / 180.0;
    double phi = fmax(-90.0, fmin(90.0, centre_lat)) * rad;
    *sy = dy_deg * rad * earth_radius;
    *sx = dx_deg * rad * earth_radius * cos(phi);
}

void tb_dem_note_rotation(tb_dem *dem, const char *source, double degrees)
{
    tb_dem_note(dem, "%s rotates the raster by %.6g degrees; rendered in the raster's own frame (pixel sizes "
                "from the matrix), the rotation not applied", source, degrees);
}

float tb_dem_round(double wide, size_t at, tb_dem_rounding *rd)
{
    float v = (float)wide;
    if (isfinite(wide) && !isfinite(v)) {
        if (!rd->too_large++) {
            rd->first_too_large = at;
            rd->too_large_value = wide;
        }
    } else if (isfinite(wide) && (double)v != wide) {
        rd->changed++;
        rd->worst = fmax(rd->worst, fabs((double)v - wide));
    }
    return v;
}

/* The kernels hold heights in float32: a sample beyond its range is an
 * error naming it; samples rounding changed are said in dem->note. */
tb_status tb_dem_rounding_report(const char *path, tb_dem *dem, const tb_dem_rounding *rd, tb_error *err)
{
    if (rd->too_large)
        return tb_fail(err, TB_EFORMAT,
                       "%s: %zu %s sample%s beyond float32's range (+-3.4e38), the first %g at column %zu, row %zu",
                       path, rd->too_large, dem->sample_type, rd->too_large == 1 ? "" : "s", rd->too_large_value,
                       rd->first_too_large % (size_t)dem->width, rd->first_too_large / (size_t)dem->width);
    if (rd->changed)
        tb_dem_note(dem, "%zu %s sample%s rounded to float32 (by at most %g raw units)", rd->changed,
                    dem->sample_type, rd->changed == 1 ? "" : "s", rd->worst);
    return TB_OK;
}

#ifndef TERRABOX_HAVE_GDAL
const char *tb_dem_gdal_version(void) { return NULL; }

tb_status tb_dem_gdal_read(const char *path, tb_dem *dem, int header_only, int band, tb_error *err)
{
    memset(dem, 0, sizeof *dem);
    return tb_fail(err, TB_EUSAGE, "%s: this build of terrabox has no GDAL (install libgdal-dev and rebuild)", path);
}
#endif

static tb_status dem_read(const char *path, tb_dem *dem, int header_only, int band, tb_dem_loader loader,
                          tb_error *err)
{
    memset(dem, 0, sizeof *dem);
    unsigned char magic[8];
    size_t got = 0;
    tb_status st = read_magic(path, magic, &got, err);
    if (st != TB_OK)
        return st;
    dem_reader reader = loader == TB_LOADER_GDAL ? NULL : pick_reader(magic, got, path);
    if (!reader && got == 0)
        return tb_fail(err, TB_EFORMAT, "%s: file is empty", path);
    if (!reader && loader == TB_LOADER_GDAL && !tb_dem_gdal_version())
        return tb_fail(err, TB_EUSAGE, "--loader gdal: this build of terrabox has no GDAL (install libgdal-dev and rebuild)");
    if (!reader && loader == TB_LOADER_AUTO && !tb_dem_gdal_version())
        return tb_fail(err, TB_EFORMAT,
                       "%s: not a TIFF, PNG or SRTM .hgt file (unrecognised first bytes); this build of terrabox has no "
                       "GDAL, which reads the other raster formats (install libgdal-dev and rebuild)", path);
    if (!reader && loader == TB_LOADER_BUILTIN)
        return tb_fail(err, TB_EFORMAT,
                       "%s: not a TIFF, PNG or SRTM .hgt file (unrecognised first bytes)%s", path,
                       tb_dem_gdal_version() ? "; --loader gdal reads other raster formats" : "");
    if (!reader)
        st = tb_dem_gdal_read(path, dem, header_only, band, err);
    else if (reader == tb_dem_tiff_read)
        st = tb_dem_tiff_read_band(path, dem, header_only, band, err);
    else if (band > 1)
        st = tb_fail(err, TB_EUSAGE, "--band %d: %s has one band (--band is for multi-band rasters)", band, path);
    else
        st = reader(path, dem, header_only, err);
    if (st != TB_OK) {
        tb_dem_free(dem);
        return st;
    }
    if (dem->bands == 0) dem->bands = 1;
    if (header_only) {
        dem->min = dem->max = NAN;
        dem->nodata_count = 0;
    } else {
        infinite_to_nodata(dem);
        tb_dem_update_stats(dem);
    }
    return TB_OK;
}

tb_status tb_dem_load(const char *path, tb_dem *dem, tb_error *err)
{
    return dem_read(path, dem, 0, 0, TB_LOADER_AUTO, err);
}

tb_status tb_dem_load_with(const char *path, int band, tb_dem_loader loader, tb_dem *dem, tb_error *err)
{
    return dem_read(path, dem, 0, band, loader, err);
}

tb_status tb_dem_info_read(const char *path, tb_dem_info *info, tb_error *err)
{
    return dem_read(path, info, 1, 0, TB_LOADER_AUTO, err);
}

tb_status tb_dem_info_with(const char *path, tb_dem_loader loader, tb_dem_info *info, tb_error *err)
{
    return dem_read(path, info, 1, 0, loader, err);
}

tb_status tb_dem_loader_parse(const char *name, tb_dem_loader *loader, tb_error *err)
{
    static const char *const names[] = {"auto", "builtin", "gdal"};
    for (int i = 0; i < 3; i++)
        if (!strcmp(name, names[i])) {
            *loader = (tb_dem_loader)i;
            return TB_OK;
        }
    return tb_fail(err, TB_EUSAGE, "--loader: '%s' is not auto, builtin or gdal", name);
}

size_t tb_dem_median_stride(size_t n)
{
    return n > (1u << 20) ? n / (1u << 20) : 1;
}

/* Hoare's selection. */
float tb_dem_select_kth(float *v, size_t n, size_t k)
{
    size_t lo = 0, hi = n - 1;
    while (lo < hi) {
        float pivot = v[lo + (hi - lo) / 2];
        size_t i = lo, j = hi;
        while (i <= j) {
            while (v[i] < pivot) i++;
            while (v[j] > pivot) j--;
            if (i <= j) {
                float t = v[i];
                v[i] = v[j];
                v[j] = t;
                i++;
                if (j == 0) break;
                j--;
            }
        }
        if (k <= j) hi = j;
        else if (k >= i) lo = i;
        else break;
    }
    return v[k];
}

double tb_dem_surface(const tb_dem *dem, double sx, double sy, double sz, double x, double y)
{
    double c = fmin(fmax(x / sx, 0), dem->width - 1), r = fmin(fmax((dem->height - 1) - y / sy, 0), dem->height - 1);
    int c0 = (int)c, r0 = (int)r;
    int c1 = c0 + 1 < dem->width ? c0 + 1 : c0, r1 = r0 + 1 < dem->height ? r0 + 1 : r0;
    double u = c - c0, v = r - r0, sum = 0, wsum = 0;
    const int cc[4] = {c0, c1, c0, c1}, rr[4] = {r0, r0, r1, r1};
    const double w[4] = {(1 - u) * (1 - v), u * (1 - v), (1 - u) * v, u * v};
    for (int i = 0; i < 4; i++) {
        float h = dem->h[(size_t)rr[i] * dem->width + cc[i]];
        if (isnan(h) || w[i] == 0) continue;
        sum += w[i] * h;
        wsum += w[i];
    }
    if (wsum > 0) return sum / wsum * sz;
    for (int i = 0; i < 4; i++) { /* on a corner exactly, or beside voids only */
        float h = dem->h[(size_t)rr[i] * dem->width + cc[i]];
        if (!isnan(h)) return (double)h * sz;
    }
    return isnan(dem->max) ? 0 : (double)dem->max * sz;
}
