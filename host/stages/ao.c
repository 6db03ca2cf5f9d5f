#include "ao.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

static const char *STAGE = "ao";

tb_status tb_ao_init(tb_cl *cl, tb_ao *ao, const tb_terrain *t, int rays, double radius, tb_error *err)
{
    memset(ao, 0, sizeof *ao);
    if (rays < 1 || rays > TB_AO_RAYS_MAX)
        return tb_fail(err, TB_EUSAGE, "%s: %d rays per hit is outside [1, %d]", STAGE, rays, TB_AO_RAYS_MAX);
    if (!(radius > 0)) radius = TB_AO_RADIUS_FRACTION * fmax((t->W - 1) * t->sx, (t->H - 1) * t->sy);
    ao->rays = rays;
    ao->radius = (float)radius;
    /* The count is compiled in: the loop over the set unrolls, and the
     * direction set is the program's. */
    char defs[256];
    snprintf(defs, sizeof defs, "-DTB_AO_N=%d -DTB_LANES=%d %s%s", rays, cl->lanes, tb_terrain_options(t),
             tb_terrain_index32(t) ? " -DTB_INDEX32" : ""); /* the shadow stage's lanes (shadow.c) */
    tb_status s = tb_cl_build(cl, "ao", defs, &ao->prog, err);
    if (!s) s = tb_cl_kernel(ao->prog, "ao", STAGE, &ao->k, err);
    if (s) tb_ao_release(ao);
    return s;
}

tb_status tb_ao_run(tb_cl *cl, tb_ao *ao, const tb_terrain *t, const tb_mipmap *mm, cl_mem frame, int w, int h,
                    cl_mem depth, cl_mem surf, double *ms, tb_error *err)
{
    tb_status s = tb_cl_reserve(cl, &ao->out, &ao->out_cap, (size_t)w * h * sizeof(cl_float), STAGE, err);
    if (s) return s;
    float zmin, zmax;
    tb_terrain_zrange(t, &zmin, &zmax);
    /* No cells, or all void: every primary ray missed (shadow.c). */
    int W = t->W, H = t->H, nlev = mm->nlevels;
    if (t->zmin != t->zmin || nlev == 0) W = H = nlev = 0;
    cl_mem mip = mm->buf ? mm->buf : t->z, levels = mm->levels ? mm->levels : t->z;
    s = tb_cl_args(ao->k, STAGE, err, 16, sizeof(cl_mem), &t->z, sizeof(float), &t->zq, sizeof(int), &W,
                   sizeof(int), &H, sizeof(cl_mem), &frame, sizeof(int), &w, sizeof(int), &h, sizeof(cl_mem), &mip,
                   sizeof(cl_mem), &levels, sizeof(int), &nlev, sizeof(float), &zmin, sizeof(float), &zmax,
                   sizeof(float), &ao->radius, sizeof(cl_mem), &depth, sizeof(cl_mem), &surf, sizeof(cl_mem),
                   &ao->out);
    size_t g[2] = {((size_t)w + cl->lanes - 1) / cl->lanes, (size_t)h};
    if (!s) s = tb_cl_run(cl, ao->k, 2, g, NULL, ms, STAGE, err);
    return s;
}

void tb_ao_release(tb_ao *ao)
{
    if (ao->k) clReleaseKernel(ao->k);
    if (ao->prog) clReleaseProgram(ao->prog);
    if (ao->out) clReleaseMemObject(ao->out);
    memset(ao, 0, sizeof *ao);
}
