/* The tiled box rasterizer (kernels/raster.cl): for every pixel, the first
 * box its ray enters and the entry distance; -1 where no box is entered. */
#ifndef TB_RASTER_H
#define TB_RASTER_H

#include "clctx.h"
#include "scan.h"

#define TB_RASTER_TILE 16

typedef struct tb_raster {
    cl_program prog;
    cl_kernel k_count, k_scatter, k_sort, k_resolve;
    cl_mem tile_count, tile_cursor, tile_list, entry_box, entry_t;
    cl_mem box_rect; /* each box's pixel rectangle (int4), raster_count's */
    size_t tile_count_cap, tile_cursor_cap, tile_list_cap, entry_box_cap, entry_t_cap, box_rect_cap;
    unsigned binned;       /* box-tile pairs of the last frame */
} tb_raster;

tb_status tb_raster_init(tb_cl *cl, tb_raster *ra, tb_error *err);

/* Bins nboxes boxes (float8 each, split.h) and resolves every pixel of a
 * w x h image into ra->entry_box and ra->entry_t (measured from the pixel's
 * ray start, kernels/common.h). frame: the view (tb_renderer_view). Adds
 * device time to *ms. */
tb_status tb_raster_run(tb_cl *cl, tb_raster *ra, tb_scan *sc, cl_mem boxes, unsigned nboxes,
                        cl_mem frame, int w, int h, double *ms, tb_error *err);

void tb_raster_release(tb_raster *ra);

#endif
