#include "ao.h"

#include "occlusion.h"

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
    char count[32], defs[160];
    snprintf(count, sizeof count, "-DTB_AO_N=%d", rays);
    tb_occlusion_options(cl, t, count, defs, sizeof defs);
    tb_status s = tb_cl_build(cl, "ao", defs, &ao->prog, err);
    if (!s) s = tb_cl_kernel(ao->prog, "ao", STAGE, &ao->k, err);
    if (s) tb_ao_release(ao);
    return s;
}

tb_status tb_ao_run(tb_cl *cl, tb_ao *ao, const tb_terrain *t, const tb_mipmap *mm, cl_mem frame, int w, int h,
                    cl_mem depth, cl_mem surf, double *ms, tb_error *err)
{
    tb_status s = tb_cl_reserve(cl, &ao->out, &ao->out_cap, (size_t)w * h * sizeof(cl_float), STAGE, err);
    size_t g[2];
    if (!s) s = tb_occlusion_args(cl, ao->k, STAGE, t, mm, frame, w, h, g, err);
    if (!s)
        s = tb_cl_args_at(ao->k, STAGE, err, TB_OCCLUSION_ARGS, 4, sizeof(float), &ao->radius, sizeof(cl_mem), &depth,
                          sizeof(cl_mem), &surf, sizeof(cl_mem), &ao->out);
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
