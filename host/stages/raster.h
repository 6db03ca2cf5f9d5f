/* The tiled box rasterizer (kernels/raster.cl): for every pixel, the first
 * box its ray enters and the entry distance; -1 where no box is entered. */
#ifndef TB_RASTER_H
#define TB_RASTER_H

#include "clctx.h"
#include "scan.h"

#define TB_RASTER_TILE 16
#define TB_RASTER_COUNT_ROWS 4 /* the level counts' rows: every 4th (raster.cl's TB_COUNT_ROWS) */

typedef struct tb_raster {
    cl_program prog;
    cl_kernel k_count, k_scatter, k_sort, k_expand, k_resolve;
    cl_mem tile_count, tile_cursor, tile_list, entry_box, entry_t;
    /* per tile, the farthest any of its boxes reaches from the eye (a float's
     * bits; raster.cl's raster_sort): no ray of the tile hits beyond */
    cl_mem tile_far;
    cl_mem box_rect; /* each box's pixel rectangle (int4), raster_count's */
    cl_mem box_far;  /* each box's far bound from the eye (a float's bits), raster_count's */
    /* per tile row: its count, then offset (tiles_y + 1), then a cursor
     * (tiles_y); and the rows' lists of entries (raster.cl) */
    cl_mem row_count, row_list;
    cl_mem level_count; /* with count_levels: per 16 pixels of every 4th row, (coarse << 8) | entered (raster.cl) */
    size_t tile_count_cap, tile_cursor_cap, tile_far_cap, tile_list_cap, entry_box_cap, entry_t_cap, box_rect_cap,
        box_far_cap, row_count_cap, row_list_cap, level_count_cap;
    unsigned binned;       /* box-tile pairs of the last frame */
} tb_raster;

tb_status tb_raster_init(tb_cl *cl, tb_raster *ra, tb_error *err);

/* Bins nboxes boxes (float8 each, split.h) and resolves every pixel of a
 * w x h image into ra->entry_box and ra->entry_t (measured from the pixel's
 * ray start, kernels/common.h). frame: the view (tb_renderer_view). Adds
 * device time to *ms. count_levels: also counts, for tb_raster_coarse_share,
 * the pixels whose first box is cast at a coarse level. */
tb_status tb_raster_run(tb_cl *cl, tb_raster *ra, tb_scan *sc, cl_mem boxes, unsigned nboxes,
                        cl_mem frame, int w, int h, int count_levels, double *ms, tb_error *err);

/* After a tb_raster_run with count_levels: the share of the pixels that
 * enter a box whose first box is cast at a coarse level (0 where none
 * enters), in *share, and the pixels that enter a box in *entered, both
 * over every fourth row. Waits for the device. */
tb_status tb_raster_coarse_share(tb_cl *cl, tb_raster *ra, int w, int h, double *share, size_t *entered,
                                 tb_error *err);

void tb_raster_release(tb_raster *ra);

#endif
