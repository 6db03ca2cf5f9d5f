/* The shade stage (kernels/shade.cl): every pixel's colour from the ray
 * cast's depth and surface buffers. */
#ifndef TB_SHADE_H
#define TB_SHADE_H

#include "clctx.h"
#include "terrain.h"

typedef struct tb_shade {
    cl_program prog;
    cl_kernel k;
    cl_mem colour; /* RGBA8 per pixel */
    size_t colour_cap;
} tb_shade;

tb_status tb_shade_init(tb_cl *cl, tb_shade *sh, tb_error *err);

/* Colours a w x h frame from depth (float, inf on a miss) and surf (three
 * planes of floats: the hit's height above zref and the gradient per grid
 * unit, raycast.h);
 * frame: the view and the sun. Adds device time to *ms. */
tb_status tb_shade_run(tb_cl *cl, tb_shade *sh, const tb_terrain *t, cl_mem frame, int w, int h, cl_mem depth,
                       cl_mem surf, double *ms, tb_error *err);

void tb_shade_release(tb_shade *sh);

#endif
