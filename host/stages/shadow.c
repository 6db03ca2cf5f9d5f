#include "shadow.h"

#include "occlusion.h"

#include <string.h>

static const char *STAGE = "shadow";

tb_status tb_shadow_init(tb_cl *cl, tb_shadow *sh, const tb_terrain *t, tb_error *err)
{
    memset(sh, 0, sizeof *sh);
    char defs[128];
    tb_occlusion_options(cl, t, "", defs, sizeof defs);
    tb_status s = tb_cl_build(cl, "shadow", defs, &sh->prog, err);
    if (!s) s = tb_cl_kernel(sh->prog, "shadow", STAGE, &sh->k, err);
    if (s) tb_shadow_release(sh);
    return s;
}

tb_status tb_shadow_run(tb_cl *cl, tb_shadow *sh, const tb_terrain *t, const tb_mipmap *mm, cl_mem frame, int w,
                        int h, cl_mem depth, cl_mem surf, double *ms, tb_error *err)
{
    tb_status s = tb_cl_reserve(cl, &sh->mask, &sh->mask_cap, (size_t)w * h * sizeof(cl_float), STAGE, err);
    size_t g[2];
    if (!s) s = tb_occlusion_args(cl, sh->k, STAGE, t, mm, frame, w, h, g, err);
    if (!s)
        s = tb_cl_args_at(sh->k, STAGE, err, TB_OCCLUSION_ARGS, 3, sizeof(cl_mem), &depth, sizeof(cl_mem), &surf,
                          sizeof(cl_mem), &sh->mask);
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
