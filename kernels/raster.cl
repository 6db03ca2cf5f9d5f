/* The tiled box rasterizer: the paper's occlusion-culling pass. Boxes are
 * binned to TB_TILE x TB_TILE pixel tiles (count, host-driven device scan,
 * scatter); then every pixel finds, among its tile's boxes, the first one its
 * ray enters (a depth test on the slab entry). The view as in common.h. */
#include "common.h"

#ifndef TB_TILE
#define TB_TILE 16
#endif

/* The pixels a box can cover, as an inclusive rectangle (x0, y0, x1, y1): the
 * bounds of its eight projected corners plus a pixel of margin; where a
 * corner is at or behind the eye plane, the bounds its corners in front give
 * on the sides the whole box lies on, the screen's edges on the others.
 * Returns 0 when no pixel ray can enter the box. */
int tb_box_pixels(float8 box, constant tb_frame *frame, int w, int h, int4 *rect)
{
    float16 cam = frame->cam, proj = frame->proj;
    if (!(box.s6 >= box.s2)) return 0; /* an empty slot of split_raster_boxes (top -inf) */
    /* The eight corners as the lanes of float8 vectors (corner c takes hi on
     * x, y, z where bits 0, 1, 2 of c are set): one vector division instead
     * of eight scalar ones for each projected coordinate. */
    int8 c = vload8(0, tb_lane_ids);
    float8 Dx = select((float8)(box.s0), (float8)(box.s4), (c & 1) != 0) - cam.s0;
    float8 Dy = select((float8)(box.s1), (float8)(box.s5), (c & 2) != 0) - cam.s1;
    float8 Dz = select((float8)(box.s2), (float8)(box.s6), (c & 4) != 0) - cam.s2;
    float8 depth = Dx * proj.s0 + Dy * proj.s1 + Dz * proj.s2;
    float8 lx = Dx * proj.sb, ly = Dy * proj.sf;
    float8 len = sqrt(lx * lx + ly * ly + Dz * Dz);
    /* Pixel rays all have a positive forward component: a box wholly behind
     * the eye plane is never entered. */
    if (!tb_any8(depth > 0.0f)) return 0;
    float8 cx = Dx * proj.s4 + Dy * proj.s5 + Dz * proj.s6, cy = Dx * proj.s8 + Dy * proj.s9 + Dz * proj.sa;
    float8 px = (cx / (depth * proj.s3) + 1.0f) * 0.5f * (float)w, py = (1.0f - cy / (depth * proj.s7)) * 0.5f * (float)h;
    float8 px_lo = px, px_hi = px, py_lo = py, py_hi = py;
    if (tb_any8(depth <= 1e-6f * len)) {
        /* A corner at or behind the eye plane, where the projection has no
         * bound. On a side of the eye's plane through a screen axis that
         * holds every corner (all of them left of the eye, say), it has
         * one: along an edge through the eye plane a corner's screen x is
         * monotonic in its depth and runs off the far side of the screen
         * as the depth goes to 0, so the corners in front bound the box's
         * pixels there. The margin m: a corner within rounding of that
         * plane counts as on neither side. Elsewhere, the screen's edge:
         * a box under the eye of a low view covers the rows below its
         * corners in front, not the whole image (most of the ground view's
         * slab tests were of two such boxes, on no pixel at all). */
        int8 front = depth > 0.0f;
        float8 m = 1e-5f * len;
        px_lo = select((float8)(INFINITY), px, front);
        px_hi = select((float8)(-INFINITY), px, front);
        py_lo = select((float8)(INFINITY), py, front);
        py_hi = select((float8)(-INFINITY), py, front);
        if (!tb_all8(cx > m)) px_lo = (float8)(-INFINITY);  /* left bounded where every corner is right of the eye */
        if (!tb_all8(cx < -m)) px_hi = (float8)(INFINITY);  /* right bounded where every corner is left */
        if (!tb_all8(cy < -m)) py_lo = (float8)(-INFINITY); /* top bounded where every corner is below */
        if (!tb_all8(cy > m)) py_hi = (float8)(INFINITY);   /* bottom bounded where every corner is above */
    }
    float4 x4 = fmin(px_lo.lo, px_lo.hi), X4 = fmax(px_hi.lo, px_hi.hi);
    float4 y4 = fmin(py_lo.lo, py_lo.hi), Y4 = fmax(py_hi.lo, py_hi.hi);
    float2 x2 = fmin(x4.lo, x4.hi), X2 = fmax(X4.lo, X4.hi), y2 = fmin(y4.lo, y4.hi), Y2 = fmax(Y4.lo, Y4.hi);
    float xmin = fmin(x2.x, x2.y), xmax = fmax(X2.x, X2.y), ymin = fmin(y2.x, y2.y), ymax = fmax(Y2.x, Y2.y);
    if (!(xmax >= -1.0f && ymax >= -1.0f && xmin <= (float)w + 1.0f && ymin <= (float)h + 1.0f)) return 0;
    /* clamped in float first: an unbounded side is infinite */
    float fw = (float)w, fh = (float)h;
    int x0 = clamp((int)floor(fmax(xmin, -2.0f) - 1.0f), 0, w - 1), x1 = clamp((int)floor(fmin(xmax, fw + 2.0f) + 1.0f), 0, w - 1);
    int y0 = clamp((int)floor(fmax(ymin, -2.0f) - 1.0f), 0, h - 1), y1 = clamp((int)floor(fmin(ymax, fh + 2.0f) + 1.0f), 0, h - 1);
    *rect = (int4)(x0, y0, x1, y1);
    return 1;
}

/* Bounds on the world distance from the eye of the box's points. Near (far
 * 0): a lower bound on where any ray can enter the box, the distance to its
 * nearest point less a margin; a pixel ray's computed entry t (from its
 * start, t0 from the eye) is then never below near - t0. Far (far 1): an
 * upper bound on any of its points, the distance to its farthest corner
 * plus the margin. The margin, 1e-5 of the distance plus the world size of
 * the coordinates involved, is some 50x the float error of the ray start,
 * the direction's unit length and the slab test's t (a few ulp of those
 * magnitudes each), so the bounds hold for the float rays too. far is a
 * constant at each call. */
float tb_box_dist(float8 box, constant tb_frame *frame, int far)
{
    float3 e = frame->cam.s012, s = (float3)(1.0f / frame->cam.sb, 1.0f / frame->cam.sf, 1.0f);
    float3 q = (far ? fmax(fabs(box.s012 - e), fabs(box.s456 - e)) : clamp(e, box.s012, box.s456) - e) * s;
    float d = sqrt(q.x * q.x + q.y * q.y + q.z * q.z);
    float3 m = (fabs(e) + fabs(box.s012) + fabs(box.s456)) * s;
    float margin = 1e-5f * (d + m.x + m.y + m.z);
    return far ? d + margin : d - margin;
}

/* Binning in two steps, so that no tile's list needs a sort of its own:
 * boxes to tile rows (raster_count, raster_scatter: a box once per row of
 * tiles it covers, with atomics), then each row's list sorted once and
 * expanded into its tiles' lists in that order (raster_sort, raster_expand:
 * a work-item per row, which owns its tiles, so no atomics). A tile's list
 * is then in the row's order, front to back. Sorting every tile's list
 * instead, and binning each box-tile pair with an atomic_inc twice, took
 * 2.5 of the ground view's 4.4 ms of rasterizer (bench/RESULTS.md). */

/* Keeps each box's pixel rectangle, empty (x1 < x0) for a box no ray
 * enters: the binning reads it, and raster_resolve skips a box for the rows
 * and row segments it cannot cover (on the horizon views a box covers a few
 * of a tile's rows: most of a tile list's slab tests). And its far
 * tb_box_dist, as uint (the order of non-negative floats), for its tiles'
 * reach (raster_sort). Counts the box in each tile row it covers: in the
 * group's local counts first, then one global atomic per row and group,
 * since every box of a horizon view covers the same few rows, whose shared
 * counters, contended by every core, cost more than the rest of the kernel. */
kernel void raster_count(global const float8 *boxes, uint nb, constant tb_frame *frame,
                         int w, int h, int tiles_y, global uint *row_count, global int4 *box_rect,
                         global uint *box_far, local uint *hist)
{
    uint b = get_global_id(0), lid = get_local_id(0), ls = get_local_size(0);
    for (int ty = lid; ty < tiles_y; ty += ls) hist[ty] = 0;
    barrier(CLK_LOCAL_MEM_FENCE);
    int4 r;
    if (b < nb) {
        float8 box = boxes[b];
        if (tb_box_pixels(box, frame, w, h, &r)) {
            box_rect[b] = r;
            box_far[b] = as_uint(tb_box_dist(box, frame, 1));
            for (int ty = r.y / TB_TILE; ty <= r.w / TB_TILE; ty++) atomic_inc(&hist[ty]);
        } else {
            box_rect[b] = (int4)(1, 1, 0, 0);
        }
    }
    barrier(CLK_LOCAL_MEM_FENCE);
    for (int ty = lid; ty < tiles_y; ty += ls)
        if (hist[ty]) atomic_add(&row_count[ty], hist[ty]);
}

/* A list entry: the box's near bound in the high 32 bits, as an unsigned
 * integer in the floats' order (tb_near_key), its index in the low 32; one
 * 64-bit compare sorts by the bound with ties to the smaller index. */
ulong tb_near_key(float near, uint b)
{
    uint u = as_uint(near);
    u ^= (u >> 31) ? 0xffffffffu : 0x80000000u;
    return ((ulong)u << 32) | b;
}

float tb_key_near(ulong key)
{
    uint u = (uint)(key >> 32);
    return as_float(u ^ ((u >> 31) ? 0x80000000u : 0xffffffffu));
}

/* Each box's entry into the lists of the tile rows it covers (raster_count's
 * rows), in no particular order. rows: the tiles_y + 1 row offsets, then a
 * cursor per row (zero before). Like raster_count, a group takes its slots
 * in each row with one global atomic (hist: its count, then its first slot,
 * per row). */
kernel void raster_scatter(global const float8 *boxes, uint nb, constant tb_frame *frame,
                           int tiles_y, global const int4 *box_rect, global uint *rows, global ulong *row_list,
                           uint cap, local uint *hist)
{
    uint b = get_global_id(0), lid = get_local_id(0), ls = get_local_size(0);
    for (int ty = lid; ty < tiles_y; ty += ls) hist[ty] = 0;
    barrier(CLK_LOCAL_MEM_FENCE);
    int4 r = b < nb ? box_rect[b] : (int4)(1, 1, 0, 0);
    int y0 = r.y / TB_TILE, y1 = r.z < r.x ? y0 - 1 : r.w / TB_TILE;
    for (int ty = y0; ty <= y1; ty++) atomic_inc(&hist[ty]);
    barrier(CLK_LOCAL_MEM_FENCE);
    for (int ty = lid; ty < tiles_y; ty += ls)
        if (hist[ty]) hist[ty] = rows[ty] + atomic_add(&rows[tiles_y + 1 + ty], hist[ty]);
    barrier(CLK_LOCAL_MEM_FENCE);
    if (y1 < y0) return;
    ulong key = tb_near_key(tb_box_dist(boxes[b], frame, 0), b);
    for (int ty = y0; ty <= y1; ty++) {
        uint at = atomic_inc(&hist[ty]);
        if (at < cap) row_list[at] = key; /* beyond: the host runs the pass again (raster.c) */
    }
}

/* Each row's list in front-to-back order of the near tb_box_dist (ties by
 * box index, so the order does not depend on the scatter's atomics), so
 * that raster_resolve can stop at the first box no lane can still prefer: a
 * Shell sort in place (Ciura's gaps), of one 64-bit key per entry
 * (tb_near_key: 16% fewer instructions than a float and an index compared
 * and moved apart, bench/RESULTS.md). Then the row's tiles' counts and, per
 * tile, tile_far: the largest far bound of its boxes (0 for none), beyond
 * which no ray of the tile is inside any box, so above the terrain (the ray
 * cast's end). A work-item per tile row. */
constant uint tb_sort_gaps[10] = {3937, 1750, 701, 301, 132, 57, 23, 10, 4, 1};

kernel void raster_sort(global const uint *row_offset, int tiles_y, int tiles_x, global ulong *row_list, uint cap,
                        global const int4 *box_rect, global const uint *box_far, global uint *tile_count,
                        global uint *tile_far, uint spread)
{
    int ty = tb_spread_group(spread).x * (int)get_local_size(0) + (int)get_local_id(0); /* common.h */
    if (ty >= tiles_y) return;
    /* rows that did not fit the list (cap): a void pass, run again */
    uint b0 = min(row_offset[ty], cap), n = min(row_offset[ty + 1], cap) - b0;
    global ulong *L = row_list + b0;
    for (int g = 0; g < 10; g++) {
        uint gap = tb_sort_gaps[g];
        for (uint i = gap; i < n; i++) {
            ulong k = L[i];
            uint j = i;
            for (; j >= gap && L[j - gap] > k; j -= gap)
                L[j] = L[j - gap];
            L[j] = k;
        }
    }
    global uint *count = tile_count + ty * tiles_x, *far = tile_far + ty * tiles_x;
    for (int tx = 0; tx < tiles_x; tx++) {
        count[tx] = 0;
        far[tx] = 0;
    }
    for (uint i = 0; i < n; i++) {
        uint b = (uint)L[i], f = box_far[b];
        int4 r = box_rect[b] / TB_TILE;
        for (int tx = r.x; tx <= r.z; tx++) {
            count[tx]++;
            far[tx] = max(far[tx], f);
        }
    }
}

/* Each row's sorted list expanded into its tiles' lists, in its order. */
kernel void raster_expand(global const uint *row_offset, int tiles_y, int tiles_x, global const ulong *row_list,
                          global const int4 *box_rect, global const uint *tile_offset, global uint *tile_cursor,
                          global ulong *tile_list, uint spread)
{
    int ty = tb_spread_group(spread).x * (int)get_local_size(0) + (int)get_local_id(0); /* common.h */
    if (ty >= tiles_y) return;
    uint b0 = row_offset[ty], n = row_offset[ty + 1] - b0;
    global const ulong *L = row_list + b0;
    global uint *cursor = tile_cursor + ty * tiles_x;
    global const uint *offset = tile_offset + ty * tiles_x;
    for (int tx = 0; tx < tiles_x; tx++) cursor[tx] = offset[tx];
    for (uint i = 0; i < n; i++) {
        ulong key = L[i];
        int4 r = box_rect[(uint)key] / TB_TILE;
        for (int tx = r.x; tx <= r.z; tx++) tile_list[cursor[tx]++] = key;
    }
}

/* raster_resolve's walk of one row's list; axial is a constant at each
 * call (tb_ray_box16). The stop is tested before each box a lane's ray may
 * enter, not before every entry: a test per entry slowed the short lists of
 * the high view (about 2 entries a tile), every 8 entries made the horizon
 * views test boxes after their rows were resolved. */
__attribute__((always_inline)) void tb_resolve_row(tb_rays16 r, float16 ix, float16 iy, float16 iz, int axial,
                                                   global const float8 *boxes, global const int4 *box_rect,
                                                   global const ulong *tile_list, uint begin, uint end, int px0,
                                                   int py, float16 *best_t, int16 *best)
{
    float16 bt = *best_t;
    int16 bb = *best;
    for (uint e = begin; e < end; e++) {
        ulong key = tile_list[e];
        int b = (int)(uint)key;
        /* outside its pixels no lane's ray enters it: tb_box_pixels */
        int4 br = box_rect[b];
        if (py < br.y || py > br.w || px0 + 15 < br.x || px0 > br.z) continue;
        if (tb_all16(bt + r.t0 < tb_key_near(key))) break;
        float8 bx = boxes[b];
        float16 tn, tf;
        int16 take = tb_ray_box16(r, ix, iy, iz, bx.s012, bx.s456, axial, &tn, &tf) &
                     ((tn < bt) | ((tn == bt) & (b < bb)));
        bt = select(bt, tn, take);
        bb = select(bb, (int16)(b), take);
    }
    *best_t = bt;
    *best = bb;
}

/* Per pixel: the first box entered (smallest entry t, ties to the smaller
 * index so the result does not depend on the scatter's atomic order), or -1.
 * entry_t is measured from the pixel's ray start (tb_pixel_ray), not the eye.
 * A work-item takes sixteen neighbouring pixels of one row as float16 lanes:
 * they share the tile's box list, so every lane tests every box and no lane
 * ever diverges. PoCL does not vectorize a loop over the list across
 * work-items (its trip count is not known to be uniform); lanes make the
 * SIMD explicit, 16 slab tests per instruction on AVX-512. The list is in
 * raster_sort's order: once every lane's best entry (from the eye) is below
 * the next box's near bound, no later box can win or tie, and the walk
 * stops with the same result the whole list gives. */
#if TB_TILE % 16
#error "TB_TILE must be a multiple of the sixteen lanes of raster_resolve"
#endif
/* The lanes set in a mask (a true lane is -1). */
int tb_count16(int16 m)
{
    int8 s8 = m.lo + m.hi;
    int4 s4 = s8.lo + s8.hi;
    return -(s4.x + s4.y + s4.z + s4.w);
}

/* With count_levels (a LOD frame), the work-items of every fourth row also
 * write to level_count how many of their pixels enter a box and, in the
 * high byte, how many of those enter one cast at a coarse level (the box's
 * s3, split.cl): the host's measure of how much the frame coarsens
 * (renderer.c). A quarter of the rows measure it as well as all of them, at
 * a quarter of the box loads (all rows cost a LOD frame 0.5 to 0.9 ms). */
#ifndef TB_COUNT_ROWS /* the host's (raster.h) */
#define TB_COUNT_ROWS 4
#endif
kernel void raster_resolve(global const float8 *boxes, global const int4 *box_rect, constant tb_frame *frame,
                           int w, int h, int tiles_x, global const uint *tile_offset, global const ulong *tile_list,
                           global int *entry_box, global float *entry_t, int count_levels,
                           global ushort *level_count)
{
    int px0 = 16 * (int)get_global_id(0), py = get_global_id(1);
    if (px0 >= w || py >= h) return;
    tb_rays16 r = tb_pixel_rays16(frame, px0, py, w, h);
    float16 ix = tb_inv_dir16(r.dx), iy = tb_inv_dir16(r.dy), iz = tb_inv_dir16(r.dz);
    int t = (py / TB_TILE) * tiles_x + px0 / TB_TILE;
    uint begin = tile_offset[t], end = tile_offset[t + 1];
    float16 best_t = (float16)(INFINITY);
    int16 best = (int16)(-1);
    /* A row whose rays all leave every axis (all but a few of a frame's)
     * tests its boxes without tb_slab's rule for rays along one. */
    if (tb_axial16(ix, iy, iz))
        tb_resolve_row(r, ix, iy, iz, 1, boxes, box_rect, tile_list, begin, end, px0, py, &best_t, &best);
    else
        tb_resolve_row(r, ix, iy, iz, 0, boxes, box_rect, tile_list, begin, end, px0, py, &best_t, &best);
    if (count_levels && py % TB_COUNT_ROWS == 0) {
        int n_in = 0, n_c = 0;
        if (tb_any16(best)) { /* some lane entered no box: not every lane may read one */
            int bb[16];
            vstore16(best, 0, bb);
            for (int i = 0; i < min(16, w - px0); i++)
                if (bb[i] >= 0) {
                    n_in++;
                    n_c += boxes[bb[i]].s3 > 0.0f;
                }
        } else {
#define TB_M(k) boxes[best.s##k].s3
            float16 m = (float16)(TB_M(0), TB_M(1), TB_M(2), TB_M(3), TB_M(4), TB_M(5), TB_M(6), TB_M(7), TB_M(8),
                                  TB_M(9), TB_M(a), TB_M(b), TB_M(c), TB_M(d), TB_M(e), TB_M(f));
#undef TB_M
            n_in = min(16, w - px0);
            n_c = tb_count16((m > 0.0f) & (vload16(0, tb_lane_ids) < n_in));
        }
        level_count[(size_t)(py / TB_COUNT_ROWS) * ((w + 15) / 16) + get_global_id(0)] = (ushort)((n_c << 8) | n_in);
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
