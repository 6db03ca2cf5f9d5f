#include "raycast.h"

#include "raster.h"
#include "tilepool.h"

#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

static const char *STAGE = "raycast";

#define TB_STR_(x) #x
#define TB_STR(x) TB_STR_(x)

tb_status tb_raycast_init(tb_cl *cl, tb_raycast *rc, tb_error *err)
{
    memset(rc, 0, sizeof *rc);
    tb_status s = tb_cl_reserve(cl, &rc->dummy, &rc->dummy_cap, 64, STAGE, err);
    if (s) tb_raycast_release(rc);
    return s;
}

int tb_raycast_lanes(const tb_cl *cl, int want)
{
    return want == 8 || want == 16 ? want : cl->lanes;
}

/* A and B walk 8 or 16 rays per work-item (kernels/raycast.cl). */
static int tb_walk_lanes(tb_walk walk)
{
    return walk == TB_WALK_BOXES || walk == TB_WALK_PLAIN;
}

/* Each walk is its own program variant, built the first time a frame needs
 * it: a render with one method compiles one. */
static tb_status walk_kernel(tb_cl *cl, tb_raycast *rc, tb_walk walk, const tb_terrain *t, int paged,
                             size_t pool_samples, int no_flyover, int one_level, int lanes, int index64, int no_surf,
                             int column, cl_kernel *k, tb_error *err)
{
    /* 32-bit sample indices where the grid, or the pool, has fewer than 2^32 samples */
    int index32 = !index64 && (paged ? (uint64_t)pool_samples < ((uint64_t)1 << 32) : tb_terrain_index32(t));
    no_surf = no_surf && tb_walk_lanes(walk); /* only the lane walks compile it out */
    int variant = t->z16 + 2 * paged + 4 * t->novoid + 8 * (lanes == 16) + 16 * index32 + 32 * no_surf + 64 * column;
    no_flyover = no_flyover && walk == TB_WALK_BOXES; /* only A flies over boxes */
    one_level = one_level && walk == TB_WALK_BOXES;   /* and only A's walk compiles it in */
    int slot = walk + (no_flyover ? TB_WALK_COUNT : 0) + (one_level ? 2 * TB_WALK_COUNT : 0);
    if (rc->k[slot] && rc->variant[slot] != variant) { /* another terrain's format, or a pool */
        clReleaseKernel(rc->k[slot]);
        clReleaseProgram(rc->prog[slot]);
        rc->k[slot] = NULL;
        rc->prog[slot] = NULL;
    }
    if (!rc->k[slot]) {
        rc->variant[slot] = variant;
        char opts[320], lane_opt[24] = "", rows_opt[32] = "";
        if (lanes > 1) snprintf(lane_opt, sizeof lane_opt, " -DTB_LANES=%d", lanes); /* the lane walks' width */
        if (column) snprintf(rows_opt, sizeof rows_opt, " -DTB_COLUMN_ROWS=%d", tb_raycast_column_rows(cl));
        snprintf(opts, sizeof opts, "-DTB_METHOD=%d%s %s%s%s%s%s%s%s", (int)walk, lane_opt, tb_terrain_options(t),
                 paged ? " -DTB_PAGED -DTB_TILE_LOG=" TB_STR(TB_TILE_LOG) : "", no_flyover ? " -DTB_NO_FLYOVER" : "",
                 one_level ? " -DTB_ONE_LEVEL" : "", index32 ? " -DTB_INDEX32" : "", no_surf ? " -DTB_NO_SURF" : "",
                 rows_opt);
        tb_status s = tb_cl_build(cl, "raycast", opts, &rc->prog[slot], err);
        if (!s) s = tb_cl_kernel(rc->prog[slot], tb_walk_lanes(walk) ? "raycast_lanes" : "raycast", STAGE, &rc->k[slot], err);
        if (s) return s;
    }
    *k = rc->k[slot];
    return TB_OK;
}

/* A pixel's ray as the column bound sees it: climb and horizontal motion
 * (x, y) per horizontal world unit (kernels/raycast.cl divides the motion by
 * sx, sy: the grid's); 0 where it is vertical. */
static int column_ray(const double f[3], const double r[3], const double u[3], double sc, int w, int h, int px,
                      int py, double *m, double *gx, double *gy)
{
    double x = (2.0 * px + 1 - w) * sc, y = (h - 2.0 * py - 1) * sc, d[3];
    for (int i = 0; i < 3; i++) d[i] = f[i] + x * r[i] + y * u[i];
    /* d is of unit scale: hypot's guard against overflow buys nothing here */
    double hl = sqrt(d[0] * d[0] + d[1] * d[1]);
    if (!(hl > 0)) return 0;
    double a = 1 / hl;
    *m = d[2] * a;
    *gx = d[0] * a;
    *gy = d[1] * a;
    return 1;
}

double tb_raycast_column_reach(const double f[3], const double r[3], const double u[3], double tany, int w, int h,
                               const tb_terrain *t)
{
    if (!t->novoid || !isfinite(t->lip_u) || !isfinite(t->lip_v) || w < 1 || h < 2) return 0;
    double sc = tany / h, lx = t->lip_u / t->sx, ly = t->lip_v / t->sy; /* the bounds per world unit */
    long ok = 0, n = 0;
    for (int py = 0; py + 1 < h; py += 8)
        for (int px = 0; px < w; px += 8) {
            double m1, gx1, gy1, m2, gx2, gy2; /* the ray below, and this one */
            n++;
            if (column_ray(f, r, u, sc, w, h, px, py + 1, &m1, &gx1, &gy1) &&
                column_ray(f, r, u, sc, w, h, px, py, &m2, &gx2, &gy2))
                ok += m2 - m1 > lx * fabs(gx2 - gx1) + ly * fabs(gy2 - gy1);
        }
    return n ? (double)ok / n : 0;
}

int tb_raycast_column_rows(const tb_cl *cl)
{
    return cl->cpu ? 64 : 16;
}

int tb_raycast_column(tb_walk walk, const tb_terrain *t, const tb_raycast_inputs *in)
{
    /* A's one-level walk over a solid terrain whose bounds are known, in
     * core or through a pool (the same walk and the same starts: the same
     * image, test-tiles) */
    return walk == TB_WALK_BOXES && in && in->one_level && !in->no_column && t->novoid && isfinite(t->lip_u) &&
           isfinite(t->lip_v);
}

tb_status tb_raycast_run(tb_cl *cl, tb_raycast *rc, tb_walk walk, const tb_terrain *t, cl_mem frame, int w, int h,
                         const tb_raycast_inputs *in, double *ms, tb_error *err)
{
    cl_kernel k;
    int paged = in && in->pool;
    if (paged && !tb_walk_lanes(walk))
        return tb_fail(err, TB_EUSAGE, "%s: only the lane walks (A, B) read heights from a tile pool", STAGE);
    /* C and march: a ray per work-item, one program whatever the lanes */
    int lanes = tb_walk_lanes(walk) ? tb_raycast_lanes(cl, in ? in->lanes : 0) : 1;
    int column = tb_raycast_column(walk, t, in);
    tb_status s0 = walk_kernel(cl, rc, walk, t, paged, paged ? in->pool_samples : 0, in && in->no_flyover, in && in->one_level, lanes,
                               in && in->index64, in && in->no_surf, column, &k, err);
    if (s0) return s0;
    size_t npix = (size_t)w * h;
    tb_raycast_inputs a = in ? *in : (tb_raycast_inputs){0};
    int want_surf = !a.no_surf;
    /* surf (12 bytes a pixel) exists only once a frame reads it: a depth
     * frame never allocates it. */
    tb_status s = want_surf ? tb_cl_reserve(cl, &rc->surf, &rc->surf_cap, 3 * npix * sizeof(cl_float), STAGE, err)
                            : TB_OK;
    if (!s) s = tb_cl_reserve(cl, &rc->depth, &rc->depth_cap, npix * sizeof(cl_float), STAGE, err);
    if (!s) s = tb_cl_reserve(cl, &rc->steps, &rc->steps_cap, npix * sizeof(cl_uint), STAGE, err);
    if (s) return s;
    cl_mem surf = want_surf ? rc->surf : rc->dummy;
    cl_mem *bufs[] = {&a.entry_box, &a.entry_t, &a.tile_far, &a.levelmap, &a.mip, &a.levels, &a.page, &a.plev};
    for (size_t i = 0; i < sizeof bufs / sizeof bufs[0]; i++)
        if (!*bufs[i]) *bufs[i] = rc->dummy;
    if (a.map_w < 1) a.map_w = 1;
    float zmin, zmax;
    tb_terrain_zrange(t, &zmin, &zmax);
    int W = t->W, H = t->H;
    if (t->zmin != t->zmin) W = H = 0;
    cl_mem heights = paged ? a.pool : t->z;
    float lip_u = column ? t->lip_u : 0, lip_v = column ? t->lip_v : 0;
    int tiles_x = (w + TB_RASTER_TILE - 1) / TB_RASTER_TILE, rtile = in && in->tile_far ? TB_RASTER_TILE : 0;
    size_t rows = column ? (size_t)tb_raycast_column_rows(cl) : 1;
    size_t g[2] = {(size_t)(w + lanes - 1) / lanes, ((size_t)h + rows - 1) / rows};
    /* Under the column bound a work-group is a column of 16 work-items (64
     * rows each). A box frame of one row per work-item has thousands of
     * groups of short walks, and on a CPU each group costs the runtime its
     * set-up: there a group is a row of 32 work-items (512 pixels) instead
     * of a 16 x 16-pixel tile. B's long walks keep the tile, whose rays
     * share cache lines (rows: 24% slower on PoCL; bench/RESULTS.md,
     * twentieth block). */
    size_t want[2] = {1, 16};
    if (walk == TB_WALK_BOXES && !column && cl->cpu) want[0] = 32, want[1] = 1;
    /* Under the column bound the work-groups go in the spread order
     * (kernels/common.h, tb_spread_group): a 1600x900 frame has only 100 of
     * them, and in image order PoCL handed one of two threads the image's
     * left half, which on the low and north views costs more than the
     * right. Spread, their ray casts took 13% and 21% less (bench/
     * RESULTS.md, nineteenth block). Elsewhere (guided_threads 1) and for a
     * frame of one row per work-item, thousands of groups, image order,
     * which measured no worse. */
    cl_uint spread = !column ? 1 : a.spread > 0 ? (cl_uint)a.spread : (cl_uint)cl->guided_threads;
    s = tb_cl_args(k, STAGE, err, tb_walk_lanes(walk) ? 31 : 28, sizeof(cl_mem), &heights, sizeof(float), &t->zq, sizeof(cl_mem), &a.page,
                   sizeof(cl_mem), &a.plev, sizeof(int), &W, sizeof(int), &H,
                   sizeof(cl_mem), &frame, sizeof(int), &w, sizeof(int), &h, sizeof(cl_mem), &a.entry_box,
                   sizeof(cl_mem), &a.entry_t, sizeof(cl_mem), &a.tile_far, sizeof(int), &tiles_x, sizeof(int), &rtile,
                   sizeof(cl_mem), &a.levelmap, sizeof(int), &a.map_w,
                   sizeof(int), &a.ltau, sizeof(cl_mem), &a.mip, sizeof(cl_mem), &a.levels, sizeof(int), &a.nlevels,
                   sizeof(float), &a.march_step, sizeof(float), &zmin, sizeof(float), &zmax,
                   sizeof(cl_mem), &surf,
                   sizeof(cl_mem), &rc->depth, sizeof(cl_mem), &rc->steps, sizeof(int), &want_surf,
                   sizeof(int), &a.one_level, sizeof(float), &lip_u, sizeof(float), &lip_v, sizeof(cl_uint), &spread);
    if (!s) s = tb_cl_run(cl, k, 2, g, lanes > 1 ? want : NULL, ms, STAGE, err);
    return s;
}

void tb_raycast_release(tb_raycast *rc)
{
    for (int i = 0; i < 4 * TB_WALK_COUNT; i++) {
        if (rc->k[i]) clReleaseKernel(rc->k[i]);
        if (rc->prog[i]) clReleaseProgram(rc->prog[i]);
    }
    cl_mem *bufs[] = {&rc->surf, &rc->depth, &rc->steps, &rc->dummy};
    for (size_t i = 0; i < 4; i++)
        if (*bufs[i]) clReleaseMemObject(*bufs[i]);
    memset(rc, 0, sizeof *rc);
}
