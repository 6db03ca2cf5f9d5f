/* The shadow stage (kernels/shadow.cl): for every hit of the ray cast,
 * whether the sun sees it, cast by the exact surface. Built and run only
 * for --shadows; the shade stage then lights shadowed pixels with the
 * ambient term alone. */
#ifndef TB_SHADOW_H
#define TB_SHADOW_H

#include "clctx.h"
#include "mipmap.h"
#include "terrain.h"

typedef struct tb_shadow {
    cl_program prog;
    cl_kernel k;
    cl_mem mask; /* float per pixel: 1 lit, 0 in shadow, NaN where the ray missed */
    size_t mask_cap;
} tb_shadow;

/* Builds the stage for terrain t's height format. */
tb_status tb_shadow_init(tb_cl *cl, tb_shadow *sh, const tb_terrain *t, tb_error *err);

/* The mask of a w x h frame from the ray cast's depth and surf (raycast.h),
 * the secondary rays walking mm's stored levels; frame: the view and the
 * sun. Adds device time to *ms. */
tb_status tb_shadow_run(tb_cl *cl, tb_shadow *sh, const tb_terrain *t, const tb_mipmap *mm, cl_mem frame, int w,
                        int h, cl_mem depth, cl_mem surf, double *ms, tb_error *err);

void tb_shadow_release(tb_shadow *sh);

#endif
