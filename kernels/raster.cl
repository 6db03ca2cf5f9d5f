/* The tiled box rasterizer: the paper's occlusion-culling pass. Boxes are
 * binned to TB_TILE x TB_TILE pixel tiles (count, host-driven device scan,
 * scatter); then every pixel finds, among its tile's boxes, the first one its
 * ray enters (a depth test on the slab entry). The view as in common.h. */
#include "common.h"

#ifndef TB_TILE
#define TB_TILE 16
#endif

/* The tiles a box can cover: the bounds of its eight projected corners plus
 * a pixel of margin; every tile when a corner is at or behind the eye plane.
 * Returns 0 when no pixel ray can enter the box. */
int tb_box_tiles(float8 box, constant tb_frame *frame, int w, int h, int tiles_x, int tiles_y, int4 *rect)
{
    float16 cam = frame->cam, proj = frame->proj;
    float xmin = INFINITY, xmax = -INFINITY, ymin = INFINITY, ymax = -INFINITY;
    int near = 0, ahead = 0;
    for (int c = 0; c < 8; c++) {
        float3 P = (float3)((c & 1) ? box.s4 : box.s0, (c & 2) ? box.s5 : box.s1,
                            (c & 4) ? box.s6 : box.s2);
        float3 D = P - cam.s012;
        float depth = dot(D, proj.s012);
        float len = length((float3)(D.x * proj.sb, D.y * proj.sf, D.z));
        ahead |= depth > 0.0f;
        if (depth <= 1e-6f * len) {
            near = 1;
            continue;
        }
        float xn = dot(D, proj.s456) / (depth * proj.s3);
        float yn = dot(D, proj.s89a) / (depth * proj.s7);
        float px = (xn + 1.0f) * 0.5f * (float)w, py = (1.0f - yn) * 0.5f * (float)h;
        xmin = fmin(xmin, px); xmax = fmax(xmax, px);
        ymin = fmin(ymin, py); ymax = fmax(ymax, py);
    }
    /* Pixel rays all have a positive forward component: a box wholly behind
     * the eye plane is never entered. */
    if (!ahead) return 0;
    if (near) {
        *rect = (int4)(0, 0, tiles_x - 1, tiles_y - 1);
        return 1;
    }
    if (xmax < -1.0f || ymax < -1.0f || xmin > (float)w + 1.0f || ymin > (float)h + 1.0f) return 0;
    int x0 = clamp((int)floor(xmin - 1.0f), 0, w - 1), x1 = clamp((int)floor(xmax + 1.0f), 0, w - 1);
    int y0 = clamp((int)floor(ymin - 1.0f), 0, h - 1), y1 = clamp((int)floor(ymax + 1.0f), 0, h - 1);
    *rect = (int4)(x0 / TB_TILE, y0 / TB_TILE, x1 / TB_TILE, y1 / TB_TILE);
    return 1;
}

kernel void raster_count(global const float8 *boxes, uint nb, constant tb_frame *frame,
                         int w, int h, int tiles_x, int tiles_y, global uint *tile_count)
{
    uint b = get_global_id(0);
    if (b >= nb) return;
    int4 r;
    if (!tb_box_tiles(boxes[b], frame, w, h, tiles_x, tiles_y, &r)) return;
    for (int ty = r.y; ty <= r.w; ty++)
        for (int tx = r.x; tx <= r.z; tx++)
            atomic_inc(&tile_count[ty * tiles_x + tx]);
}

kernel void raster_scatter(global const float8 *boxes, uint nb, constant tb_frame *frame,
                           int w, int h, int tiles_x, int tiles_y,
                           global const uint *tile_offset, global uint *tile_cursor,
                           global uint *tile_list)
{
    uint b = get_global_id(0);
    if (b >= nb) return;
    int4 r;
    if (!tb_box_tiles(boxes[b], frame, w, h, tiles_x, tiles_y, &r)) return;
    for (int ty = r.y; ty <= r.w; ty++)
        for (int tx = r.x; tx <= r.z; tx++) {
            int t = ty * tiles_x + tx;
            tile_list[tile_offset[t] + atomic_inc(&tile_cursor[t])] = b;
        }
}

/* Per pixel: the first box entered (smallest entry t, ties to the smaller
 * index so the result does not depend on the scatter's atomic order), or -1.
 * entry_t is measured from the pixel's ray start (tb_pixel_ray), not the eye.
 * A work-item takes sixteen neighbouring pixels of one row as float16 lanes:
 * they share the tile's box list, so every lane tests every box and no lane
 * ever diverges. PoCL does not vectorize a loop over the list across
 * work-items (its trip count is not known to be uniform); lanes make the
 * SIMD explicit, 16 slab tests per instruction on AVX-512. */
#if TB_TILE % 16
#error "TB_TILE must be a multiple of the sixteen lanes of raster_resolve"
#endif
kernel void raster_resolve(global const float8 *boxes, constant tb_frame *frame, int w, int h, int tiles_x,
                           global const uint *tile_offset, global const uint *tile_list,
                           global int *entry_box, global float *entry_t)
{
    int px0 = 16 * (int)get_global_id(0), py = get_global_id(1);
    if (px0 >= w || py >= h) return;
    tb_rays16 r = tb_pixel_rays16(frame, px0, py, w, h);
    float16 ix = tb_inv_dir16(r.dx), iy = tb_inv_dir16(r.dy), iz = tb_inv_dir16(r.dz);
    int t = (py / TB_TILE) * tiles_x + px0 / TB_TILE;
    uint begin = tile_offset[t], end = tile_offset[t + 1];
    float16 best_t = (float16)(INFINITY);
    int16 best = (int16)(-1);
    for (uint e = begin; e < end; e++) {
        int b = (int)tile_list[e];
        float8 bx = boxes[b];
        float16 tn, tf;
        int16 take = tb_ray_box16(r, ix, iy, iz, bx.s012, bx.s456, &tn, &tf) &&
                     (tn < best_t || (tn == best_t && b < best));
        best_t = select(best_t, tn, take);
        best = select(best, (int16)(b), take);
    }
    size_t at = (size_t)py * w + px0;
    if (px0 + 16 <= w) {
        vstore16(best, 0, entry_box + at);
        vstore16(best_t, 0, entry_t + at);
    } else {
        int bb[16];
        float bt[16];
        vstore16(best, 0, bb);
        vstore16(best_t, 0, bt);
        for (int i = 0; i < w - px0; i++) {
            entry_box[at + i] = bb[i];
            entry_t[at + i] = bt[i];
        }
    }
}
