/* Longitude/latitude to world coordinates through the DEM's origin and the
 * render's scales (georef.h). */
#include "georef.h"

#include <math.h>
#include <stdio.h>

tb_status tb_georef_from_dem(const tb_dem *dem, const char *name, const char *what, double sx, double sy,
                             double zscale, tb_georef *g, tb_error *err)
{
    if (!dem->has_origin || !dem->geographic)
        return tb_fail(err, TB_EUSAGE, "%s: %s has no geographic (longitude/latitude) georeferencing%s", what, name,
                       dem->has_origin ? ": its map units are projected, not degrees; give --eye/--at in world units"
                                       : "; give --eye/--at in world units");
    *g = (tb_georef){dem->x0, dem->y0, dem->dx, dem->dy, dem->width, dem->height, sx, sy, zscale};
    return TB_OK;
}

void tb_georef_to_world(const tb_georef *g, double lon, double lat, double alt, double xyz[3])
{
    double col = (lon - g->x0) / g->dx, row = (g->y0 - lat) / g->dy;
    xyz[0] = col * g->sx;
    xyz[1] = ((g->height - 1) - row) * g->sy; /* world Y grows north, rows south */
    xyz[2] = alt * g->zscale;
}

void tb_georef_to_lonlat(const tb_georef *g, double x, double y, double *lon, double *lat)
{
    double col = x / g->sx, row = (g->height - 1) - y / g->sy;
    *lon = g->x0 + col * g->dx;
    *lat = g->y0 - row * g->dy;
}

tb_status tb_georef_check(const tb_georef *g, double lon, double lat, const char *what, char *warn, size_t nwarn,
                          tb_error *err)
{
    if (nwarn) warn[0] = '\0';
    if (!isfinite(lon) || !isfinite(lat) || fabs(lat) > 90 || fabs(lon) > 360)
        return tb_fail(err, TB_EUSAGE,
                       "%s: longitude %g, latitude %g is not a place on Earth (|lat| <= 90, |lon| <= 360; "
                       "the order is LON,LAT)", what, lon, lat);
    double w = (g->width - 1) * g->dx, h = (g->height - 1) * g->dy;
    double west = g->x0, east = g->x0 + w, north = g->y0, south = g->y0 - h;
    double out_x = lon < west ? west - lon : lon > east ? lon - east : 0;
    double out_y = lat < south ? south - lat : lat > north ? lat - north : 0;
    if (nwarn && (out_x > fmax(w, g->dx) || out_y > fmax(h, g->dy)))
        snprintf(warn, nwarn,
                 "%s: longitude %.6f, latitude %.6f is %.3g degrees east-west and %.3g north-south outside the DEM "
                 "(longitude %.6f to %.6f, latitude %.6f to %.6f)", what, lon, lat, out_x, out_y, west, east, south,
                 north);
    return TB_OK;
}
