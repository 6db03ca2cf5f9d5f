/* Filling a DEM's interior voids (nodata samples) on the host before the
 * terrain upload, the way gdal_fillnodata does (render --fill-voids). */
#ifndef TB_DEM_FILL_H
#define TB_DEM_FILL_H

#include <stddef.h>

#include "dem.h"

/* gdal_fillnodata's defaults: -md 100 samples, -si 0 passes. */
#define TB_FILL_RADIUS_DEFAULT 100
#define TB_FILL_RADIUS_MAX     (1 << 20)
#define TB_FILL_SMOOTH_MAX     1000

/* What a fill did. voids = filled + edge + far. */
typedef struct tb_fill_report {
    size_t voids;  /* nodata samples before the fill */
    size_t filled; /* interior voids given a height */
    size_t edge;   /* left void: connected (4-neighbours) to the outer border */
    size_t far;    /* left void: interior, but no valid sample within radius */
    double ms;     /* host time of the fill, milliseconds */
} tb_fill_report;

/* Fills every nodata sample of dem that is not 4-connected through voids to
 * the raster's outer border: in each of the four quadrants around it (GDAL's:
 * up-left and down-left include its own column, up-left and up-right its own
 * row) the nearest original valid sample within `radius` samples (Euclidean;
 * ties go to the smaller column offset), weighted by 1/d^2; then `smooth`
 * passes of a 3x3 mean over valid and filled samples, applied to filled
 * samples only (each pass reads the previous one's values). Filled values are
 * never sources of the IDW step. A DEM without voids is left untouched; min,
 * max and nodata_count are updated. radius in [1, TB_FILL_RADIUS_MAX], smooth
 * in [0, TB_FILL_SMOOTH_MAX] (else TB_EUSAGE); TB_ENOMEM on allocation
 * failure, with dem unchanged. */
tb_status tb_dem_fill_voids(tb_dem *dem, int radius, int smooth, tb_fill_report *report, tb_error *err);

#endif
