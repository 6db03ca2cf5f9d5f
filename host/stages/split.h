/* The per-frame quadtree splitting loop (kernels/split.cl): from the root,
 * one pass per level, nodes are dropped (frustum), split (LOD rule) or kept
 * as leaves, compacted on the device by a prefix sum. The leaves are the
 * frame's boxes; the rasterizer's (raster_boxes) are each leaf's own or,
 * where grazing rays gain, its four children's. */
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
    int subboxes;          /* write rboxes for the rasterizer: each leaf's own box, or its
                              children's where grazing rays gain (TB_SUBBOX_GAIN); 0: it
                              takes the leaves' boxes */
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

/* A leaf's children replace its box for the rasterizer where a ray entering
 * the leaf at its top would cross more than this many cells of the leaf's
 * cast level before it could reach the lowest child's top (kernels/split.cl,
 * split_raster_boxes). Each box costs the rasterizer; fewer cells cost the
 * walk less: 4 kept what every leaf's children saved on the horizon views
 * and none of what they cost the high view's exact frame, where 2 still
 * lost (bench/RESULTS.md, "What was tried"). */
#define TB_SUBBOX_GAIN 4.0f
/* The finest level a child box may have: a pyramid's mipmap starts there
 * (TB_PYRAMID_MIP_FIRST, asserted in renderer.c), so that a frame's boxes,
 * and its image bit for bit, are the same whether the DEM is in memory or
 * paged from its pyramid (test-tiles). Boxes of 4 x 4 texels at least. */
#define TB_SUBBOX_MIN_LEVEL 2

/* The most nodes a pass runs as one work-group (split_pass, its count on
 * the device): a pass that may have more reads its count back first, and
 * one that has more runs as three kernels over many work-groups. At 16,384,
 * sierra_4096's passes at 1600x900 and tau 16 read a count back twice:
 * before the last pass (its bound is 65,536) and after it. */
#define TB_SPLIT_ONE_GROUP 16384

typedef struct tb_split {
    cl_program prog;
    cl_kernel k_classify, k_scatter, k_levelmap, k_raster_boxes, k_pass;
    cl_mem root, nodes[2], counts, flags; /* root: the node (0, 0), read by the first pass */
    cl_mem info; /* per pass of split_pass, its node count and first leaf slot (uint each, split.cl) */
    size_t nodes_cap[2], counts_cap, flags_cap, info_cap;
    cl_mem leaves, boxes;  /* int4 (k, i, j, m) and float8 (lo, m, hi, k) per box */
    size_t leaves_cap, boxes_cap;
    /* The rasterizer's boxes, float8 (lo, m, hi, k) of the leaf or child node
     * (k, lo.x >> k, lo.y >> k): 4 slots per leaf, the unused ones empty
     * (top -inf). */
    cl_mem rboxes, counter;
    size_t rboxes_cap;
    unsigned nrboxes;      /* slots of rboxes: 4 per leaf, 0 without subboxes */
    cl_uint raster_boxes;  /* boxes the rasterizer gets: the slots not empty, or nboxes;
                              read back without waiting, valid once the queue is finished */
    cl_mem levelmap;       /* int per tau x tau block: its leaf's cast level, -1 if none */
    size_t levelmap_cap;
    int map_w, map_h, ltau;/* blocks per row and column, log2(tau) */
    unsigned nboxes;       /* boxes of the last frame */
    int passes;            /* passes run in the last frame (one past the last node may run,
                              empty, where the counts were on the device) */
    size_t one_group;      /* TB_SPLIT_ONE_GROUP; a test sets it lower to run the wide passes */
} tb_split;

tb_status tb_split_init(tb_cl *cl, const tb_terrain *t, tb_split *sp, tb_error *err);

/* Runs the loop for one frame; adds device time to *ms. */
tb_status tb_split_run(tb_cl *cl, tb_split *sp, tb_scan *sc, const tb_terrain *t, const tb_mipmap *mm,
                       const tb_split_params *p, double *ms, tb_error *err);

/* The boxes the rasterizer takes after tb_split_run, and their slots. */
static inline cl_mem tb_split_raster_list(const tb_split *sp, unsigned *n)
{
    *n = sp->nrboxes ? sp->nrboxes : sp->nboxes;
    return sp->nrboxes ? sp->rboxes : sp->boxes;
}

void tb_split_release(tb_split *sp);

#endif
