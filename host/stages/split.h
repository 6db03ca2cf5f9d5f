/* The per-frame quadtree splitting loop (kernels/split.cl): from the root,
 * one pass per level, nodes are dropped (frustum), split (LOD rule) or kept
 * as leaves, compacted on the device by a prefix sum. The leaves are the
 * frame's boxes. */
#ifndef TB_SPLIT_H
#define TB_SPLIT_H

#include "clctx.h"
#include "mipmap.h"
#include "scan.h"
#include "terrain.h"

/* What a frame's split needs to know besides the terrain. */
typedef struct tb_split_params {
    cl_mem frame;          /* the view, tb_frame_consts (tb_renderer_view) */
    int w, h;              /* image size */
    int tau;               /* texels per box side, a power of two */
    double lod_factor;     /* split when bottom area >= lod_factor * tau^2 pixels */
    int no_lod;            /* exact: every leaf casts at level 0, and the rule's factor is
                              TB_EXACT_BOX_FACTOR instead of lod_factor */
} tb_split_params;

/* The split rule's factor in an exact frame (no_lod), where it shapes only
 * the boxes, not the surface: smaller boxes start rays nearer the surface,
 * larger ones cost the split and the rasterizer less. Boxes covering about
 * tau^2 pixels took 10% to 33% off a frame against splitting every node
 * down to tau x tau texels (bench/RESULTS.md, "What was tried"). */
#define TB_EXACT_BOX_FACTOR 1.0

/* The pixels a node's bottom face must cover to split, for p's frame. */
static inline double tb_split_area(const tb_split_params *p)
{
    return (p->no_lod ? TB_EXACT_BOX_FACTOR : p->lod_factor) * p->tau * p->tau;
}

typedef struct tb_split {
    cl_program prog;
    cl_kernel k_classify, k_scatter, k_levelmap;
    cl_mem root, nodes[2], counts, flags; /* root: the node (0, 0), read by the first pass */
    size_t nodes_cap[2], counts_cap, flags_cap;
    cl_mem leaves, boxes;  /* int4 (k, i, j, m) and float8 (lo, m, hi, k) per box */
    size_t leaves_cap, boxes_cap;
    cl_mem levelmap;       /* int per tau x tau block: its leaf's cast level, -1 if none */
    size_t levelmap_cap;
    int map_w, map_h, ltau;/* blocks per row and column, log2(tau) */
    unsigned nboxes;       /* boxes of the last frame */
    int passes;            /* levels visited in the last frame */
} tb_split;

tb_status tb_split_init(tb_cl *cl, const tb_terrain *t, tb_split *sp, tb_error *err);

/* Runs the loop for one frame; adds device time to *ms. */
tb_status tb_split_run(tb_cl *cl, tb_split *sp, tb_scan *sc, const tb_terrain *t, const tb_mipmap *mm,
                       const tb_split_params *p, double *ms, tb_error *err);

void tb_split_release(tb_split *sp);

#endif
