/* The ambient-occlusion stage (kernels/ao.cl): for every hit of the ray
 * cast, the fraction of a fixed cosine-weighted set of rays over the
 * hemisphere around the exact surface's normal that nothing blocks within a
 * radius. Built and run only for --ao N; the shade stage then scales the
 * ambient light by it. */
#ifndef TB_AO_H
#define TB_AO_H

#include "clctx.h"
#include "mipmap.h"
#include "terrain.h"

#define TB_AO_RAYS_MAX 256
/* The default radius: this fraction of the larger horizontal extent. */
#define TB_AO_RADIUS_FRACTION (1.0 / 32)

typedef struct tb_ao {
    cl_program prog;
    cl_kernel k;
    cl_mem out;    /* float per pixel: unblocked fraction in [0, 1], NaN where the ray missed */
    size_t out_cap;
    int rays;      /* per hit */
    float radius;  /* world units */
} tb_ao;

/* Builds the stage for terrain t's height format with rays rays per hit
 * (1 to TB_AO_RAYS_MAX) reaching radius world units (<= 0: the default,
 * TB_AO_RADIUS_FRACTION of t's larger horizontal extent). */
tb_status tb_ao_init(tb_cl *cl, tb_ao *ao, const tb_terrain *t, int rays, double radius, tb_error *err);

/* The AO of a w x h frame from the ray cast's depth and surf (raycast.h),
 * the rays walking mm's stored levels; frame: the view. Adds device time
 * to *ms. */
tb_status tb_ao_run(tb_cl *cl, tb_ao *ao, const tb_terrain *t, const tb_mipmap *mm, cl_mem frame, int w, int h,
                    cl_mem depth, cl_mem surf, double *ms, tb_error *err);

void tb_ao_release(tb_ao *ao);

#endif
