/* Geographic positions (longitude, latitude, altitude) in terrabox's world
 * coordinates (SCENE.md) and back, for DEMs whose georeferencing is in
 * degrees. The mapping is the loader's own: a column is dx degrees of
 * longitude from the origin x0 and sx world units wide, a row dy degrees of
 * latitude south of y0 and sy units tall, and world Y counts rows from the
 * south edge (the grid's row 0 is the north one). sx and sy are the scales
 * the render uses: the loader's degrees-to-metres conversion at the centre
 * latitude (tb_dem_geographic_scale), or --sx/--sy where given. */
#ifndef TB_GEOREF_H
#define TB_GEOREF_H

#include <stddef.h>

#include "dem.h"

typedef struct tb_georef {
    double x0, y0;   /* degrees: sample (0, 0)'s centre (west, north) */
    double dx, dy;   /* degrees per column (east) and per row (south) */
    int width, height;
    double sx, sy;   /* world units per column and per row */
    double zscale;   /* world units per metre of altitude */
} tb_georef;

/* From a loaded DEM (or its header) and the scales the render uses;
 * zscale is what an altitude in metres is multiplied by (the exaggeration
 * -z: ALT scales as the heights do). TB_EUSAGE naming `name` and `what`
 * (the option that needs it) when the DEM has no geographic georeferencing. */
tb_status tb_georef_from_dem(const tb_dem *dem, const char *name, const char *what, double sx, double sy,
                             double zscale, tb_georef *g, tb_error *err);

/* lon, lat (degrees), alt (metres) to world x, y, z. */
void tb_georef_to_world(const tb_georef *g, double lon, double lat, double alt, double xyz[3]);
/* World x, y to longitude and latitude (degrees). */
void tb_georef_to_lonlat(const tb_georef *g, double x, double y, double *lon, double *lat);

/* A point fit for a camera: finite, |lat| <= 90 and |lon| <= 360, else
 * TB_EUSAGE with `what` (an option, or FILE:LINE) in the message. A point
 * outside the DEM's footprint is legal; one farther outside than the DEM is
 * wide or tall gets a one-line warning in warn (else warn[0] = 0). */
tb_status tb_georef_check(const tb_georef *g, double lon, double lat, const char *what, char *warn, size_t nwarn,
                          tb_error *err);

#endif
