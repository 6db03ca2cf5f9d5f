/* A georeferenced texture (--texture with a GeoTIFF) resampled onto a
 * georeferenced DEM's grid through the two georeferencings. Host only. */
#ifndef TB_TEXTURE_GEOREF_H
#define TB_TEXTURE_GEOREF_H

#include "dem.h"
#include "texture.h"

/* Fits tex (tb_texture_read) to dem. Where both carry a north-up
 * georeferencing (tex->has_origin, dem->has_origin) the texture is replaced
 * by one texel per DEM sample: texel (i, j) is the texture bilinearly
 * interpolated, in double, at sample (i, j)'s map point, between texel
 * centres (u = (x - x0) / dx, v = (y0 - y) / dy, texel (0, 0)'s centre at
 * u = v = 0), clamped to the edge texels in the outer half texel, rounded to
 * the nearest 8-bit value; *resampled is set to 1. Both must be in one CRS
 * (both geographic, or the same EPSG code), else TB_EUSAGE naming path and
 * both CRSs: reprojection is not supported. Every DEM sample must lie within
 * the texture's footprint (its texels' squares), else TB_EUSAGE naming path
 * and both extents. Otherwise this is tb_texture_fit's size rule
 * (*resampled 0). dem_name names the DEM in messages. */
tb_status tb_texture_georef_fit(tb_texture *tex, const char *path, const tb_dem *dem, const char *dem_name,
                                int *resampled, tb_error *err);

#endif
