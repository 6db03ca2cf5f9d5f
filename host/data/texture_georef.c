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

/* One channel's bilinear value at (u, v), clamped to the edge texels. */
static void bilinear(const tb_texture *tex, double u, double v, double out[3])
{
    u = fmin(fmax(u, 0), tex->w - 1);
    v = fmin(fmax(v, 0), tex->h - 1);
    int i0 = tex->w > 1 ? (int)fmin(floor(u), tex->w - 2) : 0;
    int j0 = tex->h > 1 ? (int)fmin(floor(v), tex->h - 2) : 0;
    int i1 = tex->w > 1 ? i0 + 1 : 0, j1 = tex->h > 1 ? j0 + 1 : 0;
    double fu = u - i0, fv = v - j0;
    const uint8_t *p00 = tex->rgb + 3 * ((size_t)j0 * tex->w + i0), *p10 = tex->rgb + 3 * ((size_t)j0 * tex->w + i1);
    const uint8_t *p01 = tex->rgb + 3 * ((size_t)j1 * tex->w + i0), *p11 = tex->rgb + 3 * ((size_t)j1 * tex->w + i1);
    for (int c = 0; c < 3; c++)
        out[c] = (1 - fv) * ((1 - fu) * p00[c] + fu * p10[c]) + fv * ((1 - fu) * p01[c] + fu * p11[c]);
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
    if (!rgb)
        return tb_fail(err, TB_ENOMEM, "%s: cannot allocate a %dx%d texture for the DEM's grid", path, dem->width,
                       dem->height);
    for (int j = 0; j < dem->height; j++) {
        double v = (tex->y0 - (dem->y0 - j * dem->dy)) / tex->dy;
        for (int i = 0; i < dem->width; i++) {
            double u = (dem->x0 + i * dem->dx - tex->x0) / tex->dx, c[3];
            bilinear(tex, u, v, c);
            uint8_t *o = rgb + 3 * ((size_t)j * dem->width + i);
            for (int k = 0; k < 3; k++) o[k] = (uint8_t)floor(c[k] + 0.5);
        }
    }
    free(tex->rgb);
    tex->rgb = rgb;
    tex->w = dem->width;
    tex->h = dem->height;
    tex->cells = 0;
    *resampled = 1;
    return TB_OK;
}
