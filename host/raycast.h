/* The ray-cast stage (kernels/raycast.cl): colour, depth and steps per pixel. */
#ifndef TB_RAYCAST_H
#define TB_RAYCAST_H

#include "clctx.h"
#include "terrain.h"

typedef enum { TB_START_BOXES = 0, TB_START_ROOT = 1 } tb_start;

typedef struct tb_raycast {
    cl_program prog[2];              /* by tb_start: built with -DTB_START_AT_ROOT */
    cl_kernel k[2];
    cl_mem colour, depth, steps, dummy;
    size_t colour_cap, depth_cap, steps_cap, dummy_cap;
} tb_raycast;

tb_status tb_raycast_init(tb_cl *cl, tb_raycast *rc, tb_error *err);

/* Where method A's rays start and at which level each region is cast: the
 * rasterizer's per-pixel first box and the split's level map (split.h). */
typedef struct tb_raycast_start {
    cl_mem entry_box, entry_t;
    cl_mem levelmap;
    int map_w, ltau;
} tb_raycast_start;

/* Casts every pixel. With TB_START_BOXES, `from` says where rays start; with
 * TB_START_ROOT it is ignored (may be NULL). sun: unit vector towards the sun
 * (world). Adds device time to *ms. */
tb_status tb_raycast_run(tb_cl *cl, tb_raycast *rc, tb_start start, const tb_terrain *t,
                         const cl_float16 *cam, int w, int h, const tb_raycast_start *from,
                         const double sun[3], double *ms, tb_error *err);

void tb_raycast_release(tb_raycast *rc);

#endif
