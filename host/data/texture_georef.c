/* Resampling a GeoTIFF texture onto the DEM's grid (texture_georef.h). */
#include "texture_georef.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static void crs_name(int geographic, int epsg, char *out, size_t n)
{
    if (epsg) snprintf(out, n, "%s EPSG:%d", geographic ? "geographic" : "projected", epsg);
    else snprintf(out, n, "%s", geographic ? "geographic" : "projected, no EPSG code");
}

/* Both in degrees, or one projected CRS by code: then map points compare. */
static tb_status same_crs(const tb_texture *tex, const char *path, const tb_dem *dem, const char *dem_name,
                          tb_error *err)
{
    if (tex->geographic && dem->geographic) return TB_OK;
    if (!tex->geographic && !dem->geographic && tex->epsg && tex->epsg == dem->epsg) return TB_OK;
    char a[64], b[64];
    crs_name(tex->geographic, tex->epsg, a, sizeof a);
    crs_name(dem->geographic, dem->epsg, b, sizeof b);
    return tb_fail(err, TB_EUSAGE,
                   "%s: the texture's CRS (%s) is not the DEM %s's (%s): reprojection is not supported; give a "
                   "texture in the DEM's CRS (e.g. gdalwarp -t_srs)",
                   path, a, dem_name, b);
}

/* Where coordinate t (texels, 0 at the first texel's centre) falls among n
 * texels: the lower of the two it lies between and its weight on the upper,
 * clamped to the edge texels. */
static void axis(double t, int n, int *lo, int *hi, double *f)
{
    t = fmin(fmax(t, 0), n - 1);
    *lo = n > 1 ? (int)fmin(floor(t), n - 2) : 0;
    *hi = n > 1 ? *lo + 1 : 0;
    *f = t - *lo;
}

tb_status tb_texture_georef_fit(tb_texture *tex, const char *path, const tb_dem *dem, const char *dem_name,
                                int *resampled, tb_error *err)
{
    *resampled = 0;
    if (!tex->has_origin || !dem->has_origin) {
        tb_status s = tb_texture_fit(tex, path, dem->width, dem->height, err);
        if (s && tex->has_origin)
            snprintf(err->msg + strlen(err->msg), sizeof err->msg - strlen(err->msg),
                     " (the texture is georeferenced, the DEM %s is not: nothing to place it by)", dem_name);
        return s;
    }
    tb_status s = same_crs(tex, path, dem, dem_name, err);
    if (s) return s;
    /* The DEM's samples against the texture's footprint; a millionth of a
     * texel of slack for map coordinates printed to finite digits. */
    double west = dem->x0, east = dem->x0 + (dem->width - 1) * dem->dx;
    double north = dem->y0, south = dem->y0 - (dem->height - 1) * dem->dy;
    double tw = tex->x0 - 0.5 * tex->dx, te = tex->x0 + (tex->w - 0.5) * tex->dx;
    double tn = tex->y0 + 0.5 * tex->dy, ts = tex->y0 - (tex->h - 0.5) * tex->dy;
    double ex = 1e-6 * tex->dx, ey = 1e-6 * tex->dy;
    if (west < tw - ex || east > te + ex || north > tn + ey || south < ts - ey) {
        const char *x = dem->geographic ? "longitude" : "x", *y = dem->geographic ? "latitude" : "y";
        return tb_fail(err, TB_EUSAGE,
                       "%s: the texture covers %s %.9g to %.9g, %s %.9g to %.9g, which does not cover the DEM %s's "
                       "samples at %s %.9g to %.9g, %s %.9g to %.9g",
                       path, x, tw, te, y, ts, tn, dem_name, x, west, east, y, south, north);
    }
    size_t n = (size_t)dem->width * dem->height;
    uint8_t *rgb = malloc(n * 3);
    /* Columns' positions in the texture are the same on every row: once each. */
    int *c0 = malloc(sizeof *c0 * 2 * (size_t)dem->width);
    double *fu = malloc(sizeof *fu * (size_t)dem->width);
    if (!rgb || !c0 || !fu) {
        free(rgb);
        free(c0);
        free(fu);
        return tb_fail(err, TB_ENOMEM, "%s: cannot allocate a %dx%d texture for the DEM's grid", path, dem->width,
                       dem->height);
    }
    for (int i = 0; i < dem->width; i++)
        axis((dem->x0 + i * dem->dx - tex->x0) / tex->dx, tex->w, &c0[2 * i], &c0[2 * i + 1], &fu[i]);
    for (int j = 0; j < dem->height; j++) {
        int r0, r1;
        double fv;
        axis((tex->y0 - (dem->y0 - j * dem->dy)) / tex->dy, tex->h, &r0, &r1, &fv);
        const uint8_t *row0 = tex->rgb + 3 * (size_t)r0 * tex->w, *row1 = tex->rgb + 3 * (size_t)r1 * tex->w;
        uint8_t *o = rgb + 3 * (size_t)j * dem->width;
        for (int i = 0; i < dem->width; i++, o += 3) {
            const uint8_t *p00 = row0 + 3 * c0[2 * i], *p10 = row0 + 3 * c0[2 * i + 1];
            const uint8_t *p01 = row1 + 3 * c0[2 * i], *p11 = row1 + 3 * c0[2 * i + 1];
            double a = fu[i];
            for (int k = 0; k < 3; k++) {
                double c = (1 - fv) * ((1 - a) * p00[k] + a * p10[k]) + fv * ((1 - a) * p01[k] + a * p11[k]);
                o[k] = (uint8_t)floor(c + 0.5);
            }
        }
    }
    free(c0);
    free(fu);
    free(tex->rgb);
    tex->rgb = rgb;
    tex->w = dem->width;
    tex->h = dem->height;
    tex->cells = 0;
    *resampled = 1;
    return TB_OK;
}
