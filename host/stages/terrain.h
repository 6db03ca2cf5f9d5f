/* A DEM on the device: heights in world units measured from zref, their
 * median, rows flipped so that row v = 0 is the south edge (grid space,
 * docs/DESIGN.md). Heights near zref keep float32's digits for the relief,
 * not for an offset (2e4 m of it costs 0.002 per ulp). This is the only
 * module that knows the heights sit in one buffer; a tiled terrain would
 * replace it behind the same fields the stages read. */
#ifndef TB_TERRAIN_H
#define TB_TERRAIN_H

#include "clctx.h"
#include "dem.h"

typedef struct tb_terrain {
    cl_mem z;            /* W*H floats, z = h * sz - zref (in double, then rounded), NaN = nodata */
    int W, H;
    double sx, sy, sz;   /* world units per texel and per raw unit */
    double zref;         /* world height of the device's z = 0 (0 if every sample is nodata) */
    float zmin, zmax;    /* over non-nodata samples, device frame: world - zref (NaN if none) */
} tb_terrain;

/* Uploads dem with the given scales. Fails with TB_ELIMIT, stating the sizes,
 * when the heights do not fit the device's max allocation or memory. */
tb_status tb_terrain_upload(tb_cl *cl, const tb_dem *dem, double sx, double sy, double sz,
                            tb_terrain *t, tb_error *err);
/* zmin and zmax as the kernels take them: 0 for an all-void terrain (NaN
 * bounds), where no ray can hit anything anyway. */
void tb_terrain_zrange(const tb_terrain *t, float *zmin, float *zmax);

void tb_terrain_release(tb_terrain *t);

#endif
