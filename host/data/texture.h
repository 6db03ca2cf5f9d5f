/* RGB images draped over a DEM (--texture): read from PNG or TIFF and
 * checked against the DEM's size. Host only (no OpenCL). */
#ifndef TB_TEXTURE_H
#define TB_TEXTURE_H

#include <stdint.h>

#include "status.h"

/* 8-bit RGB, row 0 the northern (top) row like a DEM's rows, w*h*3 bytes. */
typedef struct tb_texture {
    int w, h;
    uint8_t *rgb;
    int cells; /* set by tb_texture_fit: one texel per cell (w = W - 1), else one per sample */
    /* A GeoTIFF texture's north-up georeferencing, in dem.h's meaning (x0, y0
     * the centre of texel (0, 0), dx, dy per column east and row south):
     * read by tb_texture_read, used by tb_texture_georef_fit. */
    int has_origin, geographic, epsg;
    double x0, y0, dx, dy;
} tb_texture;

/* Reads an RGB(A) image: PNG (any colour type and depth, reduced to 8-bit
 * RGB, alpha dropped) or TIFF (what libtiff's RGBA interface reads, with a
 * GeoTIFF's georeferencing as the DEM loader reads it). The format is told
 * by the file's first bytes. Errors name the file. */
tb_status tb_texture_read(const char *path, tb_texture *tex, tb_error *err);

/* Whether tex covers a W x H DEM: one texel per sample (W x H, texel
 * centres on the samples) or one per cell ((W-1) x (H-1), texel centres on
 * the cells' centres, as a "pixel is area" image of the same extent). Any
 * other size is TB_EFORMAT naming path and both sizes. Sets tex->cells. */
tb_status tb_texture_fit(tb_texture *tex, const char *path, int W, int H, tb_error *err);

void tb_texture_free(tb_texture *tex);

#endif
