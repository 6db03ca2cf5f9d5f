#include "dem_scale.h"

#include <math.h>

double tb_dem_scale_relief_sz(const tb_dem *dem, double sx, double sy)
{
    double relief = (double)dem->max - (double)dem->min; /* NaN when all void */
    double ex = (dem->width - 1) * sx, ey = (dem->height - 1) * sy;
    double extent = ex > ey ? ex : ey;
    if (!(relief > 0) || !(extent > 0)) return 1;
    return TB_SCALE_RELIEF_FRACTION * extent / relief;
}
