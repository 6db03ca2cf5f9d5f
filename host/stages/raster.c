#include "raster.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static const char *STAGE = "raster";

tb_status tb_raster_init(tb_cl *cl, tb_raster *ra, tb_error *err)
{
    memset(ra, 0, sizeof *ra);
    char opts[64];
    snprintf(opts, sizeof opts, "-DTB_TILE=%d -DTB_COUNT_ROWS=%d", TB_RASTER_TILE, TB_RASTER_COUNT_ROWS);
    tb_status s = tb_cl_build(cl, "raster", opts, &ra->prog, err);
    if (!s) s = tb_cl_kernel(ra->prog, "raster_count", STAGE, &ra->k_count, err);
    if (!s) s = tb_cl_kernel(ra->prog, "raster_scatter", STAGE, &ra->k_scatter, err);
    if (!s) s = tb_cl_kernel(ra->prog, "raster_sort", STAGE, &ra->k_sort, err);
    if (!s) s = tb_cl_kernel(ra->prog, "raster_expand", STAGE, &ra->k_expand, err);
    if (!s) s = tb_cl_kernel(ra->prog, "raster_resolve", STAGE, &ra->k_resolve, err);
    if (s) tb_raster_release(ra);
    return s;
}

/* raster_resolve's level counts: one per 16 pixels of every TB_RASTER_COUNT_ROWS-th row */
static size_t level_counts(int w, int h)
{
    return (size_t)(w + 15) / 16 * (size_t)((h + TB_RASTER_COUNT_ROWS - 1) / TB_RASTER_COUNT_ROWS);
}

/* One pass of the rasterizer with the rows' entries in ra->row_list as it
 * is; *row_total: the entries the rows needed, valid once the pass is done
 * (the pass is void where they did not fit). */
static tb_status raster_pass(tb_cl *cl, tb_raster *ra, tb_scan *sc, cl_mem boxes, unsigned nboxes, cl_mem frame,
                             int w, int h, int count_levels, double *ms, cl_uint *row_total, tb_error *err)
{
    int tx = (w + TB_RASTER_TILE - 1) / TB_RASTER_TILE, ty = (h + TB_RASTER_TILE - 1) / TB_RASTER_TILE;
    size_t ntiles = (size_t)tx * ty, npix = (size_t)w * h;
    const cl_uint zero = 0;
    tb_status s = tb_cl_reserve(cl, &ra->tile_count, &ra->tile_count_cap, (ntiles + 1) * sizeof(cl_uint), STAGE, err);
    if (!s) s = tb_cl_reserve(cl, &ra->tile_cursor, &ra->tile_cursor_cap, ntiles * sizeof(cl_uint), STAGE, err);
    if (!s) s = tb_cl_reserve(cl, &ra->tile_far, &ra->tile_far_cap, ntiles * sizeof(cl_uint), STAGE, err);
    /* per tile row its count, then its offset (ty + 1), then a cursor (raster.h) */
    if (!s) s = tb_cl_reserve(cl, &ra->row_count, &ra->row_count_cap, (2 * (size_t)ty + 1) * sizeof(cl_uint), STAGE,
                              err);
    if (!s) s = tb_cl_reserve(cl, &ra->entry_box, &ra->entry_box_cap, npix * sizeof(cl_int), STAGE, err);
    if (!s) s = tb_cl_reserve(cl, &ra->entry_t, &ra->entry_t_cap, npix * sizeof(cl_float), STAGE, err);
    if (!s) s = tb_cl_reserve(cl, &ra->box_rect, &ra->box_rect_cap, (nboxes ? nboxes : 1) * sizeof(cl_int4), STAGE,
                              err);
    if (!s) s = tb_cl_reserve(cl, &ra->box_far, &ra->box_far_cap, (nboxes ? nboxes : 1) * sizeof(cl_uint), STAGE,
                              err);
    size_t groups = level_counts(w, h);
    if (!s && count_levels)
        s = tb_cl_reserve(cl, &ra->level_count, &ra->level_count_cap, groups * sizeof(cl_ushort), STAGE, err);
    if (s) return s;
    TB_CL_TRY(clEnqueueFillBuffer(cl->queue, ra->row_count, &zero, sizeof zero, 0, (2 * (size_t)ty + 1) *
                                  sizeof(cl_uint), 0, NULL, NULL), STAGE, err);
    size_t nb = nboxes, nrows = (size_t)ty;
    /* local: a count per tile row (raster.cl) */
    size_t box_wg = 256, hist = (size_t)ty * sizeof(cl_uint);
    if (hist > cl->local_mem / 2)
        return tb_fail(err, TB_ELIMIT, "%s: %d rows of tiles need %zu bytes of local memory; the device has %llu",
                       STAGE, ty, hist, (unsigned long long)cl->local_mem);
    s = tb_cl_args(ra->k_count, STAGE, err, 10, sizeof(cl_mem), &boxes, sizeof(cl_uint), &nboxes,
                   sizeof(cl_mem), &frame, sizeof(int), &w, sizeof(int), &h, sizeof(int), &ty,
                   sizeof(cl_mem), &ra->row_count, sizeof(cl_mem), &ra->box_rect, sizeof(cl_mem), &ra->box_far,
                   hist, NULL);
    if (!s) s = tb_cl_run(cl, ra->k_count, 1, &nb, &box_wg, ms, STAGE, err);
    /* Row counts become offsets in place; row_count[ty] is then the total. */
    if (!s) s = tb_scan_run(cl, sc, ra->row_count, ra->row_count, nrows, nrows + 1, ms, err);
    if (s) return s;
    /* Not waited for: read by the time the tile total is (in order) */
    TB_CL_TRY(clEnqueueReadBuffer(cl->queue, ra->row_count, CL_FALSE, nrows * sizeof(cl_uint), sizeof *row_total,
                                  row_total, 0, NULL, NULL), STAGE, err);
    cl_uint cap = (cl_uint)(ra->row_list_cap / sizeof(cl_ulong));
    s = tb_cl_args(ra->k_scatter, STAGE, err, 9, sizeof(cl_mem), &boxes, sizeof(cl_uint), &nboxes,
                   sizeof(cl_mem), &frame, sizeof(int), &ty, sizeof(cl_mem), &ra->box_rect, sizeof(cl_mem), &ra->row_count,
                   sizeof(cl_mem), &ra->row_list, sizeof(cl_uint), &cap, hist, NULL);
    if (!s) s = tb_cl_run(cl, ra->k_scatter, 1, &nb, &box_wg, ms, STAGE, err);
    if (s) return s;
    /* A work-item per tile row: on a CPU one a group, since the horizon's
     * rows hold most of the entries and a group of them would leave a core
     * idle (and Intel's runtime runs a group's work-items in SIMD lanes,
     * each waiting for the longest row). */
    size_t row_wg = cl->cpu ? 1 : 64;
    /* The rows in the spread order (kernels/common.h, tb_spread_group): the
     * horizon's rows, most of the entries, lie in one half of the image,
     * which PoCL handed to one thread. Spread, raster_sort took 30% to 40%
     * less and raster_expand about as much (bench/RESULTS.md, nineteenth
     * block); raster_resolve's thousands of tiles gained nothing. */
    cl_uint spread = (cl_uint)cl->guided_threads;
    if (!s) s = tb_cl_args(ra->k_sort, STAGE, err, 10, sizeof(cl_mem), &ra->row_count, sizeof(int), &ty,
                           sizeof(int), &tx, sizeof(cl_mem), &ra->row_list, sizeof(cl_uint), &cap,
                           sizeof(cl_mem), &ra->box_rect,
                           sizeof(cl_mem), &ra->box_far, sizeof(cl_mem), &ra->tile_count, sizeof(cl_mem),
                           &ra->tile_far, sizeof(cl_uint), &spread);
    if (!s) s = tb_cl_run(cl, ra->k_sort, 1, &nrows, &row_wg, ms, STAGE, err);
    /* Tile counts become offsets in place; tile_count[ntiles] is then the total. */
    if (!s) s = tb_scan_run(cl, sc, ra->tile_count, ra->tile_count, ntiles, ntiles + 1, ms, err);
    if (s) return s;
    cl_uint total = 0;
    TB_CL_TRY(clEnqueueReadBuffer(cl->queue, ra->tile_count, CL_TRUE, ntiles * sizeof(cl_uint), sizeof total, &total,
                                  0, NULL, NULL), STAGE, err);
    ra->binned = total;
    if (*row_total > cap) return TB_OK; /* void: the caller grows the rows' list and runs it again */
    s = tb_cl_reserve(cl, &ra->tile_list, &ra->tile_list_cap, (size_t)(total ? total : 1) * sizeof(cl_ulong), STAGE,
                      err);
    if (!s) s = tb_cl_args(ra->k_expand, STAGE, err, 9, sizeof(cl_mem), &ra->row_count, sizeof(int), &ty,
                           sizeof(int), &tx, sizeof(cl_mem), &ra->row_list, sizeof(cl_mem), &ra->box_rect,
                           sizeof(cl_mem), &ra->tile_count, sizeof(cl_mem), &ra->tile_cursor, sizeof(cl_mem),
                           &ra->tile_list, sizeof(cl_uint), &spread);
    if (!s) s = tb_cl_run(cl, ra->k_expand, 1, &nrows, &row_wg, ms, STAGE, err);
    cl_mem counts = count_levels ? ra->level_count : ra->entry_t; /* not written without count_levels */
    if (!s) s = tb_cl_args(ra->k_resolve, STAGE, err, 12, sizeof(cl_mem), &boxes, sizeof(cl_mem), &ra->box_rect,
                           sizeof(cl_mem), &frame,
                           sizeof(int), &w, sizeof(int), &h, sizeof(int), &tx, sizeof(cl_mem), &ra->tile_count,
                           sizeof(cl_mem), &ra->tile_list, sizeof(cl_mem), &ra->entry_box,
                           sizeof(cl_mem), &ra->entry_t, sizeof(int), &count_levels, sizeof(cl_mem), &counts);
    /* raster_resolve: a work-item per 16 pixels of a row; a group per tile,
     * whose rows share its list. On a CPU a group is instead an image row's
     * work-items, in as few groups of up to 64 as hold it: Intel's runtime
     * pays each of a frame's 5,700 tile groups its set-up, 0.8 ms a frame
     * (bench/RESULTS.md, twentieth block). */
    size_t g[2] = {(size_t)(w + 15) / 16, (size_t)h}, want[2] = {TB_RASTER_TILE / 16, TB_RASTER_TILE};
    if (cl->cpu) {
        size_t n = (g[0] + 63) / 64;
        want[0] = (g[0] + n - 1) / n;
        want[1] = 1;
    }
    if (!s) s = tb_cl_run(cl, ra->k_resolve, 2, g, want, ms, STAGE, err);
    return s;
fail:
    return TB_ECL;
}

tb_status tb_raster_run(tb_cl *cl, tb_raster *ra, tb_scan *sc, cl_mem boxes, unsigned nboxes,
                        cl_mem frame, int w, int h, int count_levels, double *ms, tb_error *err)
{
    /* The rows' entries are known only on the device: the list keeps its
     * size from frame to frame (first a guess of 16 rows a box), and a frame
     * that needs more runs again with room for them, rather than every
     * frame waiting for their count (a read-back idles the device). */
    if (!ra->row_list) {
        tb_status s = tb_cl_reserve(cl, &ra->row_list, &ra->row_list_cap,
                                    ((size_t)nboxes * 16 + 4096) * sizeof(cl_ulong), STAGE, err);
        if (s) return s;
    }
    cl_uint need = 0;
    tb_status s = raster_pass(cl, ra, sc, boxes, nboxes, frame, w, h, count_levels, ms, &need, err);
    if (s || need <= ra->row_list_cap / sizeof(cl_ulong)) return s;
    s = tb_cl_reserve(cl, &ra->row_list, &ra->row_list_cap, (size_t)need * sizeof(cl_ulong), STAGE, err);
    if (!s) s = raster_pass(cl, ra, sc, boxes, nboxes, frame, w, h, count_levels, ms, &need, err);
    if (!s && need > ra->row_list_cap / sizeof(cl_ulong))
        s = tb_fail(err, TB_ECL, "%s: the rows' entries grew from one pass to the next (%u)", STAGE, need);
    return s;
}

tb_status tb_raster_coarse_share(tb_cl *cl, tb_raster *ra, int w, int h, double *share, size_t *entered,
                                 tb_error *err)
{
    size_t n = level_counts(w, h);
    cl_ushort *c = malloc(n * sizeof *c);
    if (!c) return tb_fail(err, TB_ENOMEM, "%s: cannot allocate %zu level counts", STAGE, n);
    cl_int e = clEnqueueReadBuffer(cl->queue, ra->level_count, CL_TRUE, 0, n * sizeof *c, c, 0, NULL, NULL);
    if (e != CL_SUCCESS) {
        free(c);
        return tb_fail(err, TB_ECL, "%s: reading the level counts failed: %s", STAGE, tb_cl_error_name(e));
    }
    size_t in = 0, coarse = 0;
    for (size_t i = 0; i < n; i++) {
        in += c[i] & 0xff;
        coarse += c[i] >> 8;
    }
    free(c);
    *share = in ? (double)coarse / (double)in : 0;
    *entered = in;
    return TB_OK;
}

void tb_raster_release(tb_raster *ra)
{
    cl_mem *bufs[] = {&ra->tile_count, &ra->tile_cursor, &ra->tile_far, &ra->tile_list, &ra->row_count,
                      &ra->row_list, &ra->entry_box, &ra->entry_t, &ra->box_rect, &ra->box_far, &ra->level_count};
    for (size_t i = 0; i < sizeof bufs / sizeof bufs[0]; i++)
        if (*bufs[i]) clReleaseMemObject(*bufs[i]);
    cl_kernel ks[] = {ra->k_count, ra->k_scatter, ra->k_sort, ra->k_expand, ra->k_resolve};
    for (size_t i = 0; i < sizeof ks / sizeof ks[0]; i++)
        if (ks[i]) clReleaseKernel(ks[i]);
    if (ra->prog) clReleaseProgram(ra->prog);
    memset(ra, 0, sizeof *ra);
}
