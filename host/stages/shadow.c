#include "shadow.h"

#include <stdio.h>
#include <string.h>

static const char *STAGE = "shadow";

tb_status tb_shadow_init(tb_cl *cl, tb_shadow *sh, const tb_terrain *t, tb_error *err)
{
    memset(sh, 0, sizeof *sh);
    /* The sun rays of cl->lanes neighbouring pixels walked in lanes, with
     * 32-bit sample indices where the grid allows (kernels/lanes.h). */
    char defs[128];
    snprintf(defs, sizeof defs, "-DTB_LANES=%d %s%s", cl->lanes, tb_terrain_options(t),
             tb_terrain_index32(t) ? " -DTB_INDEX32" : "");
    tb_status s = tb_cl_build(cl, "shadow", defs, &sh->prog, err);
    if (!s) s = tb_cl_kernel(sh->prog, "shadow", STAGE, &sh->k, err);
    if (s) tb_shadow_release(sh);
    return s;
}

tb_status tb_shadow_run(tb_cl *cl, tb_shadow *sh, const tb_terrain *t, const tb_mipmap *mm, cl_mem frame, int w,
                        int h, cl_mem depth, cl_mem surf, double *ms, tb_error *err)
{
    tb_status s = tb_cl_reserve(cl, &sh->mask, &sh->mask_cap, (size_t)w * h * sizeof(cl_float), STAGE, err);
    if (s) return s;
    float zmin, zmax;
    tb_terrain_zrange(t, &zmin, &zmax);
    /* No cells, or all void: every primary ray missed; the kernel only
     * writes NaN, but its buffers must be real ones. */
    int W = t->W, H = t->H, nlev = mm->nlevels;
    if (t->zmin != t->zmin || nlev == 0) W = H = nlev = 0;
    cl_mem mip = mm->buf ? mm->buf : t->z, levels = mm->levels ? mm->levels : t->z;
    s = tb_cl_args(sh->k, STAGE, err, 15, sizeof(cl_mem), &t->z, sizeof(float), &t->zq, sizeof(int), &W,
                   sizeof(int), &H, sizeof(cl_mem), &frame, sizeof(int), &w, sizeof(int), &h, sizeof(cl_mem), &mip,
                   sizeof(cl_mem), &levels, sizeof(int), &nlev, sizeof(float), &zmin, sizeof(float), &zmax,
                   sizeof(cl_mem), &depth, sizeof(cl_mem), &surf, sizeof(cl_mem), &sh->mask);
    size_t g[2] = {((size_t)w + cl->lanes - 1) / cl->lanes, (size_t)h};
    if (!s) s = tb_cl_run(cl, sh->k, 2, g, NULL, ms, STAGE, err);
    return s;
}

void tb_shadow_release(tb_shadow *sh)
{
    if (sh->k) clReleaseKernel(sh->k);
    if (sh->prog) clReleaseProgram(sh->prog);
    if (sh->mask) clReleaseMemObject(sh->mask);
    memset(sh, 0, sizeof *sh);
}
