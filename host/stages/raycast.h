/* The ray-cast stage (kernels/raycast.cl): per pixel, the hit's depth, the
 * surface there (for the shade stage, shade.h) and the steps taken. */
#ifndef TB_RAYCAST_H
#define TB_RAYCAST_H

#include "clctx.h"
#include "terrain.h"

/* The walks of kernels/raycast.cl (its TB_METHOD values). */
typedef enum { TB_WALK_BOXES = 0, TB_WALK_PLAIN = 1, TB_WALK_MAXMIP = 2, TB_WALK_MARCH = 3, TB_WALK_COUNT } tb_walk;

typedef struct tb_raycast {
    /* Per walk, and for A once more without the fly-over (slot walk +
     * TB_WALK_COUNT) and twice more for exact frames (+ 2 TB_WALK_COUNT:
     * one_level below, compiled in), so that frames alternating them build
     * none twice. */
    cl_program prog[4 * TB_WALK_COUNT];  /* built on first use, with -DTB_METHOD and the heights' format */
    cl_kernel k[4 * TB_WALK_COUNT];
    int variant[4 * TB_WALK_COUNT];      /* what each was built for: tb_terrain.z16, + 2 for a tile pool,
                                            + 4 for tb_terrain.novoid, + 8 for 16 lanes,
                                            + 16 for 32-bit sample indices,
                                            + 32 for a frame without surface */
    /* surf: three planes of w x h floats, the hit's height above zref and the
     * surface gradient per grid unit in u and in v (the shade stage's input);
     * unspecified on a miss, whose depth is inf. NULL until a frame without
     * no_surf (tb_raycast_inputs) needs it. */
    cl_mem surf, depth, steps, dummy;
    size_t surf_cap, depth_cap, steps_cap, dummy_cap;
} tb_raycast;

tb_status tb_raycast_init(tb_cl *cl, tb_raycast *rc, tb_error *err);

/* Rays per work-item of the lane walks (A and B), in float vectors of 8 or
 * 16: want (8 or 16), or where want is 0 the device's choice (cl->lanes),
 * its native float vector width: 16 where that is 16 or more, else 8. 16 lanes ran
 * about 20% faster than 8 on AVX-512, 8 up to 30% faster than 16 on AVX2,
 * where a float16 is two registers and the walk's state no longer fits in
 * the 16 there (bench/RESULTS.md). */
int tb_raycast_lanes(const tb_cl *cl, int want);

/* What the walks read besides the terrain; NULL buffers where a walk does not
 * use them: A reads the rasterizer's per-pixel first box (entry_box, entry_t)
 * and the split's level map; C the level map and the max mipmap; march the
 * step length in texels. */
typedef struct tb_raycast_inputs {
    cl_mem entry_box, entry_t;
    cl_mem tile_far; /* the rasterizer's per-tile reach (raster.h), tiles of TB_RASTER_TILE pixels */
    cl_mem levelmap;
    int map_w, ltau;
    cl_mem mip, levels;
    int nlevels;
    float march_step;
    /* A tile pool (tilepool.h) to read the heights from instead of the
     * terrain's buffer, with its page table and per-level offsets; NULL:
     * the terrain's buffer. Only the lane walks (A, B) read a pool. */
    cl_mem pool, page, plev;
    size_t pool_samples; /* the pool's (tb_tilepool_samples), for the width of its sample indices */
    int no_surf; /* nothing reads surf this frame (no shade, shadow or AO stage): not written */
    int no_flyover; /* A walks every cell, never flying over a box (the same image; for comparisons) */
    /* A's one-level frames (below) on a terrain whose lip_u and lip_v are
     * known, in core: a work-item casts TB_RAYCAST_COLUMN_ROWS rows of its
     * columns bottom up, each ray starting where the one below it proved it
     * cannot hit before (docs/DESIGN.md, "The column bound"). no_column: not
     * (the same image up to rounding; for comparisons). */
    int no_column;
    /* A: every leaf is cast at level 0 (an exact frame, --no-lod, or a LOD
     * frame cast exactly, renderer.h's lod_exact_below), so a lane crossing
     * into another block keeps its level and the walk never reads the level
     * map. Blocks no leaf covers lie outside the view frustum, which no
     * pixel ray enters, or are all void, whose cells are holes anyway. A
     * builds a program of its own for these frames, in which the level is
     * the constant 0 (-DTB_ONE_LEVEL). */
    int one_level;
    int lanes; /* rays per work-item of A and B, 8 or 16; 0: the device's choice (tb_raycast_lanes) */
    /* 64-bit sample indices even where the grid (or pool) has fewer than 2^32 samples,
     * which otherwise get 32-bit ones (-DTB_INDEX32): the same image, for
     * the tests, so that the wide indices of the largest grids run too */
    int index64;
    /* Under the column bound, the work-groups are cast in an order that
     * spreads every run of consecutive ones across the image for `spread`
     * threads (kernels/raycast.cl); 0: tb_cl's guided_threads (1: image
     * order). The same image at any spread, for the tests. */
    int spread;
} tb_raycast_inputs;

/* Rows of a work-item's columns under the column bound: the bottom one of
 * each starts unbounded. A CPU runs a core's work-items one after another,
 * so longer columns cost it no parallelism and leave 1 row in 64 unbounded
 * instead of 1 in 16 (4% to 12% fewer ray-cast instructions on
 * sierra_4096's low and north views and a ground camera, bench/RESULTS.md);
 * elsewhere a 1600x900 frame at 64 rows would be 3000 work-items, too few
 * to fill a GPU, so it keeps 16. */
int tb_raycast_column_rows(const tb_cl *cl);

/* The share of a frame's vertical pixel pairs (every 8th column and row of
 * view's w x h image) for which the column bound's condition holds, the
 * upper ray's extra climb above what t's surface can change across the
 * two rays' lateral gap (the kernel's test without its rounding margin,
 * which only matters near the eye): how much of the frame the bound can
 * reach, from the camera and the terrain alone. 0 where t's neighbour
 * differences are unknown or it has voids. */
double tb_raycast_column_reach(const double f[3], const double r[3], const double u[3], double tany, int w, int h,
                               const tb_terrain *t);

/* Whether tb_raycast_run casts this frame under the column bound. */
int tb_raycast_column(tb_walk walk, const tb_terrain *t, const tb_raycast_inputs *in);

/* Casts every pixel with the given walk; frame: the view (tb_renderer_view).
 * Depths are from the eye, inf on a miss. Adds device time to *ms. */
tb_status tb_raycast_run(tb_cl *cl, tb_raycast *rc, tb_walk walk, const tb_terrain *t, cl_mem frame, int w, int h,
                         const tb_raycast_inputs *in, double *ms, tb_error *err);

void tb_raycast_release(tb_raycast *rc);

#endif
