/* The scales a DEM renders at when its file gives none. */
#ifndef TB_DEM_SCALE_H
#define TB_DEM_SCALE_H

#include "dem.h"

/* Relief over the larger horizontal extent that a DEM without georeferencing
 * is given: a quarter keeps the relief readable from the default low oblique
 * camera without the needle that one unit per raw height step makes. */
#define TB_SCALE_RELIEF_FRACTION 0.25

/* The sz (world units per raw height unit) that makes dem's relief, max - min,
 * TB_SCALE_RELIEF_FRACTION of max((width - 1) sx, (height - 1) sy); 1 where
 * there is no relief to scale (a flat or all-void DEM, a single sample). */
double tb_dem_scale_relief_sz(const tb_dem *dem, double sx, double sy);

#endif
