#include "raycast.h"

#include <string.h>

static const char *STAGE = "raycast";

tb_status tb_raycast_init(tb_cl *cl, tb_raycast *rc, tb_error *err)
{
    memset(rc, 0, sizeof *rc);
    tb_status s = TB_OK;
    for (int i = 0; i < 2 && !s; i++) {
        s = tb_cl_build(cl, "raycast", i ? "-DTB_START_AT_ROOT=1" : "-DTB_START_AT_ROOT=0", &rc->prog[i], err);
        if (!s) s = tb_cl_kernel(rc->prog[i], "raycast", STAGE, &rc->k[i], err);
    }
    if (!s) s = tb_cl_reserve(cl, &rc->dummy, &rc->dummy_cap, 64, STAGE, err);
    if (s) tb_raycast_release(rc);
    return s;
}

tb_status tb_raycast_run(tb_cl *cl, tb_raycast *rc, tb_start start, const tb_terrain *t,
                         const cl_float16 *cam, int w, int h, const tb_raycast_start *from,
                         const double sun[3], double *ms, tb_error *err)
{
    size_t npix = (size_t)w * h;
    tb_status s = tb_cl_reserve(cl, &rc->colour, &rc->colour_cap, npix * 4, STAGE, err);
    if (!s) s = tb_cl_reserve(cl, &rc->depth, &rc->depth_cap, npix * sizeof(cl_float), STAGE, err);
    if (!s) s = tb_cl_reserve(cl, &rc->steps, &rc->steps_cap, npix * sizeof(cl_uint), STAGE, err);
    if (s) return s;
    tb_raycast_start none = {rc->dummy, rc->dummy, rc->dummy, 1, 0};
    if (start == TB_START_ROOT || !from) from = &none;
    cl_float4 sun4 = {{(cl_float)sun[0], (cl_float)sun[1], (cl_float)sun[2], 0}};
    /* An all-void terrain has NaN bounds; no ray can hit it anyway. */
    float zmin = t->zmin == t->zmin ? t->zmin : 0, zmax = t->zmax == t->zmax ? t->zmax : 0;
    float sx = (float)t->sx, sy = (float)t->sy;
    int W = t->W, H = t->H;
    if (t->zmin != t->zmin) W = H = 0;
    cl_kernel k = rc->k[start];
    s = tb_cl_args(k, STAGE, err, 19, sizeof(cl_mem), &t->z, sizeof(int), &W, sizeof(int), &H,
                   sizeof(cl_float16), cam, sizeof(int), &w, sizeof(int), &h, sizeof(cl_mem), &from->entry_box,
                   sizeof(cl_mem), &from->entry_t, sizeof(cl_mem), &from->levelmap, sizeof(int), &from->map_w,
                   sizeof(int), &from->ltau, sizeof(float), &zmin, sizeof(float), &zmax,
                   sizeof(cl_float4), &sun4, sizeof(float), &sx, sizeof(float), &sy, sizeof(cl_mem), &rc->colour,
                   sizeof(cl_mem), &rc->depth, sizeof(cl_mem), &rc->steps);
    size_t g[2] = {(size_t)w, (size_t)h};
    if (!s) s = tb_cl_run(cl, k, 2, g, NULL, ms, STAGE, err);
    return s;
}

void tb_raycast_release(tb_raycast *rc)
{
    for (int i = 0; i < 2; i++) {
        if (rc->k[i]) clReleaseKernel(rc->k[i]);
        if (rc->prog[i]) clReleaseProgram(rc->prog[i]);
    }
    cl_mem *bufs[] = {&rc->colour, &rc->depth, &rc->steps, &rc->dummy};
    for (size_t i = 0; i < 4; i++)
        if (*bufs[i]) clReleaseMemObject(*bufs[i]);
    memset(rc, 0, sizeof *rc);
}
