#include "shade.h"

#include <string.h>

static const char *STAGE = "shade";

tb_status tb_shade_init(tb_cl *cl, tb_shade *sh, tb_error *err)
{
    memset(sh, 0, sizeof *sh);
    tb_status s = tb_cl_build(cl, "shade", "", &sh->prog, err);
    if (!s) s = tb_cl_kernel(sh->prog, "shade", STAGE, &sh->k, err);
    if (s) tb_shade_release(sh);
    return s;
}

tb_status tb_shade_run(tb_cl *cl, tb_shade *sh, const tb_terrain *t, cl_mem frame, int w, int h, cl_mem depth,
                       cl_mem surf, double *ms, tb_error *err)
{
    tb_status s = tb_cl_reserve(cl, &sh->colour, &sh->colour_cap, (size_t)w * h * 4, STAGE, err);
    if (s) return s;
    float zmin, zmax;
    tb_terrain_zrange(t, &zmin, &zmax);
    float sx = (float)t->sx, sy = (float)t->sy;
    s = tb_cl_args(sh->k, STAGE, err, 10, sizeof(cl_mem), &frame, sizeof(int), &w, sizeof(int), &h,
                   sizeof(float), &zmin, sizeof(float), &zmax, sizeof(float), &sx, sizeof(float), &sy,
                   sizeof(cl_mem), &depth, sizeof(cl_mem), &surf, sizeof(cl_mem), &sh->colour);
    size_t g[2] = {(size_t)(w + 15) / 16, (size_t)h}, want[2] = {8, 8}; /* 16 pixels per work-item */
    if (!s) s = tb_cl_run(cl, sh->k, 2, g, want, ms, STAGE, err);
    return s;
}

void tb_shade_release(tb_shade *sh)
{
    if (sh->k) clReleaseKernel(sh->k);
    if (sh->prog) clReleaseProgram(sh->prog);
    if (sh->colour) clReleaseMemObject(sh->colour);
    memset(sh, 0, sizeof *sh);
}
