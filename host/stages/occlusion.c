#include "occlusion.h"

#include <stdio.h>

void tb_occlusion_options(const tb_cl *cl, const tb_terrain *t, const char *extra, char *buf, size_t n)
{
    snprintf(buf, n, "%s%s-DTB_LANES=%d %s%s", extra, *extra ? " " : "", cl->lanes, tb_terrain_options(t),
             tb_terrain_index32(t) ? " -DTB_INDEX32" : "");
}

tb_status tb_occlusion_args(const tb_cl *cl, cl_kernel k, const char *stage, const tb_terrain *t,
                            const tb_mipmap *mm, cl_mem frame, int w, int h, size_t g[2], tb_error *err)
{
    float zmin, zmax;
    tb_terrain_zrange(t, &zmin, &zmax);
    /* No cells, or all void: the kernel only writes NaN, but its buffers
     * must be real ones. */
    int W = t->W, H = t->H, nlev = mm->nlevels;
    if (t->zmin != t->zmin || nlev == 0) W = H = nlev = 0;
    cl_mem mip = mm->buf ? mm->buf : t->z, levels = mm->levels ? mm->levels : t->z;
    g[0] = ((size_t)w + cl->lanes - 1) / cl->lanes;
    g[1] = (size_t)h;
    return tb_cl_args(k, stage, err, TB_OCCLUSION_ARGS, sizeof(cl_mem), &t->z, sizeof(float), &t->zq, sizeof(int),
                      &W, sizeof(int), &H, sizeof(cl_mem), &frame, sizeof(int), &w, sizeof(int), &h, sizeof(cl_mem),
                      &mip, sizeof(cl_mem), &levels, sizeof(int), &nlev, sizeof(float), &zmin, sizeof(float), &zmax);
}
