/* What the shadow and AO stages (kernels/shadow.cl and kernels/ao.cl, which
 * share kernels/occlusion.h) give their kernels alike: build options and the
 * first arguments. */
#ifndef TB_OCCLUSION_H
#define TB_OCCLUSION_H

#include "clctx.h"
#include "mipmap.h"
#include "terrain.h"

/* The options: `extra` (a stage's own, may be ""), the lanes (cl->lanes
 * pixels a work-item, kernels/lanes.h), terrain t's format, and 32-bit
 * sample indices where its grid allows. */
void tb_occlusion_options(const tb_cl *cl, const tb_terrain *t, const char *extra, char *buf, size_t n);

/* Arguments 0 to TB_OCCLUSION_ARGS - 1 of k: the heights, the view (frame),
 * the frame's size w x h, mm's levels and t's z range; and the global size
 * of a w x h frame in g. A terrain without cells or all void gets none, and
 * the kernel writes NaN (every primary ray missed). */
#define TB_OCCLUSION_ARGS 12
tb_status tb_occlusion_args(const tb_cl *cl, cl_kernel k, const char *stage, const tb_terrain *t,
                            const tb_mipmap *mm, cl_mem frame, int w, int h, size_t g[2], tb_error *err);

#endif
