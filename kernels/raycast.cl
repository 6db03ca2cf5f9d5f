/* The ray cast: walk the cells along a ray and intersect each cell's
 * bilinear patch exactly (docs/DESIGN.md). TB_METHOD picks the walk:
 *   TB_BOXES  (A) from the pixel's first box, each region at its leaf's level
 *             (the frame's level map), a 2D DDA that re-levels at blocks and,
 *             on DEMs without voids, flies over a leaf's box or a tau-texel
 *             block it passes above (TB_FLYOVER, below);
 *   TB_PLAIN  (B) from the terrain box, every level-0 cell, a 2D DDA;
 *   TB_MAXMIP (C) from the terrain box, a per-ray descent of the maximum
 *             mipmap (Tevs et al. 2008) down to each region's level;
 *   TB_MARCH  fixed steps of `march_step` texels with a refinement between
 *             the last two samples (misses thin features: that is its point).
 * All but march share one cell test, so their surfaces are the same.
 *
 * The helpers below are always_inline: PoCL 3.1 left tb_cell_test a call,
 * with its carry and hit behind pointers to private memory, and the walks
 * ran 1.5x (A) to 2x (B) slower. Do not drop the attribute without timing. */
#include "common.h"

#define TB_BOXES 0
#define TB_PLAIN 1
#define TB_MAXMIP 2
#define TB_MARCH 3
#ifndef TB_METHOD
#define TB_METHOD TB_BOXES
#endif

/* Helpers of the one-ray walks, C and march: a lane build (A, B) compiles
 * only its own code below. */
#if TB_METHOD == TB_MAXMIP || TB_METHOD == TB_MARCH

/* Sample (u, v) of the device DEM (row v = 0 south). */
#define TB_Z(u, v) tb_zdec(z[(size_t)(v) * W + (u)], g.zq)

/* What a walk carries from cell to cell: the sign of the ray's height above
 * the surface where it left the last non-void cell. */
typedef struct tb_carry {
    float f_prev;
    int have_prev;
} tb_carry;

/* A hit: its t and the surface gradient there (per grid unit). */
typedef struct tb_hit {
    float t, hs, hq;
} tb_hit;

/* The terrain as the walks see it. */
typedef struct tb_grid {
    global const tb_zs *z;
    float zq; /* the heights' scale (common.h) */
    int W, cw0, ch0;
} tb_grid;

/* Tests the level-m cell (a, c) over the ray's [t_in, t_out]. first: t_in is
 * where the ray starts; last: t_out is where it leaves the terrain box. A
 * skipped cell (no leaf there) or a void one breaks the sign carry. */
__attribute__((always_inline)) int tb_cell_test(tb_grid g, int m, int a, int c, int skip, float3 o, float3 d, float t_in, float t_out,
                 int first, int last, tb_carry *cr, tb_hit *hit)
{
    global const tb_zs *z = g.z;
    int W = g.W;
    int u0 = a << m, u1 = min((a + 1) << m, g.cw0);
    int v0 = c << m, v1 = min((c + 1) << m, g.ch0);
    float h00 = TB_Z(u0, v0), h10 = TB_Z(u1, v0), h01 = TB_Z(u0, v1), h11 = TB_Z(u1, v1);
    if (skip || isnan(h00) || isnan(h10) || isnan(h01) || isnan(h11)) {
        cr->have_prev = 0; /* a hole: the sign of the last cell does not carry */
        return 0;
    }
    float hmax = fmax(fmax(h00, h10), fmax(h01, h11)), hmin = fmin(fmin(h00, h10), fmin(h01, h11));
    float z_in = o.z + t_in * d.z, z_out = o.z + t_out * d.z;
    /* Rounding of o.z + t d.z and of the heights: a sign within tol of zero
     * is not trusted (see the end-of-ray cases below). */
    float tol = 4.0f * FLT_EPSILON * (fabs(o.z) + fabs(t_in * d.z) + fmax(fabs(hmax), fabs(hmin)));
    if ((fmin(z_in, z_out) - hmax > tol && !(cr->have_prev && cr->f_prev < 0.0f)) ||
        (hmin - fmax(z_in, z_out) > tol && !(cr->have_prev && cr->f_prev >= 0.0f))) {
        /* The patch lies between its lowest and highest corner: a ray clear
         * of that range over the whole cell, on the side it was on, cannot
         * meet it. This is most cells, so the quadratic below is the rare path. */
        cr->f_prev = z_out - (z_out > hmax ? hmax : hmin);
        cr->have_prev = 1;
        return 0;
    }
    float wu = (float)(u1 - u0), wv = (float)(v1 - v0);
    float3 q = o + t_in * d;
    float s0 = (q.x - (float)u0) / wu, q0 = (q.y - (float)v0) / wv;
    float ds = d.x / wu, dq = d.y / wv;
    float bb = h10 - h00, cc = h01 - h00, ee = h00 - h10 - h01 + h11;
    /* Height above the patch along the ray: C + B t' + A t'^2. */
    float C = q.z - (h00 + bb * s0 + cc * q0 + ee * s0 * q0);
    float B = d.z - (bb * ds + cc * dq + ee * (s0 * dq + q0 * ds));
    float A = -ee * ds * dq;
    float L = t_out - t_in;
    float fb = C + L * (B + L * A);
    float root = -1.0f;
    /* A hit at the cell's entry when: the ray starts on the surface; or, in
     * its first cell, it is within rounding of it (a surface lying on a box
     * face, like flat sea at a box's max, gives f = +-rounding); or the sign
     * carried from the previous cell's exit differs from this cell's. Across a
     * shared edge of one level the two agree up to rounding, so no ray slips
     * between patches; where regions of two levels meet, it is the wall that
     * closes the crack between them. */
    if (C == 0.0f || (first && fabs(C) <= tol) || (cr->have_prev && (cr->f_prev < 0.0f) != (C < 0.0f))) {
        root = 0.0f;
    } else if ((C < 0.0f) != (fb < 0.0f) || fb == 0.0f) {
        root = tb_first_root(A, B, C, L, C, fb);
    } else if ((B < 0.0f) != (B + 2.0f * A * L < 0.0f)) {
        /* Same sign at both ends but the slope changes sign: the ray may dip
         * through the patch and back around the quadratic's vertex. */
        float tvx = -B / (2.0f * A);
        float fv = C + tvx * (B + tvx * A);
        if ((fv < 0.0f) != (C < 0.0f) || fv == 0.0f) root = tb_first_root(A, B, C, tvx, C, fv);
    }
    if (root < 0.0f && last && fabs(fb) <= tol) root = L;
    if (root < 0.0f) {
        cr->f_prev = fb;
        cr->have_prev = 1;
        return 0;
    }
    hit->t = t_in + root;
    hit->hs = (bb + ee * (q0 + root * dq)) / wu;
    hit->hq = (cc + ee * (s0 + root * ds)) / wv;
    return 1;
}

/* The level at p of the frame's level map, or (with *skip) ltau where no leaf
 * covers it. */
__attribute__((always_inline)) int tb_map_level(global const int *levelmap, int map_w, int map_h, int ltau, float px, float py, float3 d,
                 int *skip)
{
    int m = levelmap[tb_start_cell(py, d.y, ltau, map_h) * map_w + tb_start_cell(px, d.x, ltau, map_w)];
    *skip = m < 0;
    return m < 0 ? ltau : m;
}

/* Method C: the maximum mipmap walked per ray. At each point the ray is in
 * a node of level k: if the ray stays above the node's max height it skips
 * the node (and goes up a level when it leaves the parent too), otherwise it
 * descends; at the region's cast level (the level map: the same LOD rule as
 * A) it tests the cell. levels[k] = (offset, cw, ch) of mip level k. */
__attribute__((always_inline)) int tb_walk_maxmip(tb_grid g, global const tb_zs *mip, global const uint4 *levels, int nlev,
                   global const int *levelmap, int map_w, int map_h, int ltau, float3 o, float3 d,
                   float t_start, float t_end, uint *nsteps, tb_hit *hit)
{
    int cw0 = g.cw0, ch0 = g.ch0, top = nlev - 1;
    float iu = 1.0f / d.x, iv = 1.0f / d.y;
    float t = t_start;
    float px = o.x + t * d.x, py = o.y + t * d.y;
    int k = top;
    tb_carry cr = {0.0f, 0};
    uint max_steps = (uint)((cw0 + ch0 + 4) * (top + 2));
    while (*nsteps < max_steps) {
        (*nsteps)++;
        int skip, mt = min(tb_map_level(levelmap, map_w, map_h, ltau, px, py, d, &skip), top);
        k = max(k, mt);
        uint4 lv = levels[k];
        int i = tb_start_cell(px, d.x, k, (int)lv.y), j = tb_start_cell(py, d.y, k, (int)lv.z);
        tb_exit e = tb_cell_exit(k, i, j, cw0, ch0, o, d, iu, iv, t, t_end);
        float t_out = e.t_out;
        int last = e.last;
        if (k > mt) {
            float M = tb_mipdec(mip[lv.x + (uint)j * lv.y + (uint)i], g.zq);
            float z_lo = fmin(o.z + t * d.z, o.z + t_out * d.z);
            float tol = 4.0f * FLT_EPSILON * (fabs(o.z) + fabs(t * d.z) + fabs(M));
            if (M == -INFINITY) {
                cr.have_prev = 0; /* all void below: nothing to hit, no sign to carry */
            } else if (z_lo - M > tol && !(cr.have_prev && cr.f_prev < 0.0f)) {
                cr.f_prev = z_lo - M; /* above every patch of the node */
                cr.have_prev = 1;
            } else {
                k--; /* the ray may meet something inside: look closer */
                continue;
            }
        } else if (tb_cell_test(g, k, i, j, skip, o, d, t, t_out, t == t_start, last, &cr, hit)) {
            return 1;
        }
        if (last || !tb_leave_node(e, o, d, cw0, ch0, top, &px, &py, &k)) break;
        t = t_out;
    }
    return 0;
}

#endif /* the one-ray walks */

#if TB_METHOD == TB_BOXES || TB_METHOD == TB_PLAIN
/* Methods A and B: a 2D DDA over the cells of each region's level (A: the
 * level map; B: level 0 everywhere), TB_LANES neighbouring pixels of a row
 * per work-item, one ray per lane. PoCL runs a per-ray loop scalar (POCL.md:
 * LLVM vectorizes innermost loops only), so the lanes are explicit: every
 * value below is a vector of the lanes' values, branches are select() masks
 * and the loop runs while any lane walks. Each lane does exactly what
 * tb_cell_test and tb_cell_exit do for one ray, the same operations in the
 * same order, so the image is the scalar walk's bit for bit. */
#if TB_METHOD == TB_BOXES && defined(TB_NO_VOIDS) && !defined(TB_NO_FLYOVER)
#define TB_FLYOVER /* the fly-over in the walk below (render --no-flyover leaves it out) */
#endif
/* TB_WALK_SOLID (lanes.h) in a tile pool: the void tile stands for tiles no
 * leaf reads. A lane there is in a skipped block (a hole by its skip mask),
 * or, in an exact frame's one level, above a block the frustum dropped,
 * where its 16-bit samples, the lowest code, sit below the terrain box and
 * every cell is culled as the in-core walk culls the real ones (float
 * samples are NaN, which no cell test passes). test-tiles holds the two
 * walks to one image. */
#include "lanes.h"

#ifdef TB_PAGED
/* The four corners of level-m cell (a, c) from a tile pool (host/stages/
 * tilepool.h): the cell's tile through the page table, then its samples,
 * all four in that tile thanks to its apron. plev holds per level the page
 * table's offset and the tiles per row; page entry 0 is the void tile, so a
 * lane outside `live` or in a region the frame skips reads nodata. */
#define TB_TP ((1 << TB_TILE_LOG) + 1) /* a tile's row pitch, apron included */
__attribute__((always_inline)) void tb_gather_cell(global const tb_zs *pool, float zq, global const int *page,
                                                   global const int *plev, lint m, lint a, lint c, lint live,
                                                   lfloat *h00, lfloat *h10, lfloat *h01, lfloat *h11)
{
    lint pofs = TB_CAT(TB_GATHER, TB_LANES)(int, plev, 2 * m), ptw = TB_CAT(TB_GATHER, TB_LANES)(int, plev, 2 * m + 1);
    lint at = select((lint)(0), pofs + (c >> TB_TILE_LOG) * ptw + (a >> TB_TILE_LOG), live);
    lint slot = TB_CAT(TB_GATHER, TB_LANES)(int, page, at);
    lint tm = (1 << TB_TILE_LOG) - 1;
#ifdef TB_INDEX32 /* the host's, where the pool has fewer than 2^32 samples */
    lidx i = TB_CAT(convert_uint, TB_LANES)(slot) * (uint)(TB_TP * TB_TP) +
             TB_CAT(convert_uint, TB_LANES)((c & tm) * TB_TP + (a & tm));
#else
    lidx i = TB_CAT(convert_long, TB_LANES)(slot) * (TB_TP * TB_TP) +
             TB_CAT(convert_long, TB_LANES)((c & tm) * TB_TP + (a & tm));
#endif
#ifdef TB_Z16
    tb_gather_pairs(pool, zq, i, h00, h10);
    tb_gather_pairs(pool, zq, i + TB_TP, h01, h11);
#else
    *h00 = TB_ZDECN(TB_LANES, TB_CAT(TB_GATHER, TB_LANES)(tb_zs, pool, i), zq);
    *h10 = TB_ZDECN(TB_LANES, TB_CAT(TB_GATHER, TB_LANES)(tb_zs, pool, i + 1), zq);
    *h01 = TB_ZDECN(TB_LANES, TB_CAT(TB_GATHER, TB_LANES)(tb_zs, pool, i + TB_TP), zq);
    *h11 = TB_ZDECN(TB_LANES, TB_CAT(TB_GATHER, TB_LANES)(tb_zs, pool, i + TB_TP + 1), zq);
#endif
}
#endif

#if TB_METHOD == TB_BOXES
/* tb_map_level, lane by lane. */
__attribute__((always_inline)) lint tb_map_level_l(global const int *levelmap, int map_w, int map_h, int ltau,
                                                 lfloat px, lfloat py, lfloat dx, lfloat dy, lint *skip)
{
    lint cy = tb_start_cell_l(py, dy, (lint)(ltau), (lint)(map_h));
    lint cx = tb_start_cell_l(px, dx, (lint)(ltau), (lint)(map_w));
    lint at = cy * map_w + cx;
    lint m = TB_CAT(TB_GATHER, TB_LANES)(int, levelmap, at);
    *skip = m < 0;
    return select(m, (lint)(ltau), m < 0);
}

/* Cells per row and column of level m, for the cw0 x ch0 cells of the
 * caller's scope: recomputed where needed, since every vector kept across
 * the walk competes for the vector registers (16 on AVX2, 32 on AVX-512). */
#define TB_NA(m) ((((lint)(cw0 - 1)) >> (m)) + 1)
#define TB_NB(m) ((((lint)(ch0 - 1)) >> (m)) + 1)
/* Whether boundary x is one of the lane's leaf, the only kind that can lead
 * into another level: a lane at level m is in a leaf of level ltau + m
 * (DESIGN.md), one in a skipped block in a block of tau texels. */
#define TB_LEAF_EDGE(x, m, skip) (((x) & ((((lint)(1)) << select((m) + ltau, (lint)(ltau), (skip))) - 1)) == 0)

/* Where a lane crosses into another block: the exact boundary `crossed` on
 * the axis it crossed (u where step_u), its position (qx, qy) on the other.
 * Lanes of `rebin` that reach another level, or another side of the frame's
 * skipped regions, take the block's level and the cell holding the point.
 * Returns the lanes that took them. */
__attribute__((always_inline)) lint tb_enter_block_l(global const int *levelmap, int map_w, int map_h, int ltau,
                                                   int cw0, int ch0, lint step_u, lint crossed, lfloat qx,
                                                   lfloat qy, lfloat dx, lfloat dy, lint rebin, lint *m,
                                                   lint *skip, lint *a, lint *c)
{
    lfloat bx = select(qx, lto_float(crossed), step_u);
    lfloat by = select(lto_float(crossed), qy, step_u);
    lint skip_n, mn = tb_map_level_l(levelmap, map_w, map_h, ltau, bx, by, dx, dy, &skip_n);
    lint take = rebin & ((mn != *m) | (skip_n != *skip));
    if (lany(take)) { /* most crossings lead into a block of the same level */
        *m = select(*m, mn, take);
        *skip = select(*skip, skip_n, take);
        *a = select(*a, tb_start_cell_l(bx, dx, *m, TB_NA(*m)), take);
        *c = select(*c, tb_start_cell_l(by, dy, *m, TB_NB(*m)), take);
    }
    return take;
}
#else
#define TB_NA(m) ((((lint)(cw0 - 1)) >> (m)) + 1)
#define TB_NB(m) ((((lint)(ch0 - 1)) >> (m)) + 1)
#endif

#ifdef TB_FLYOVER
/* Along one axis (origin o, 1 / direction inv, direction d, cells of 2^m
 * texels, n of them, the last ending at cmax), the cell a lane's walk is in
 * at time t when it steps on the other axis, from an estimate e at most one
 * cell off: the walk steps u first at a tie, so on the u axis (lanes is_u) it has
 * left a cell whose exit time is <= t, on the v axis one whose exit is < t.
 * The exit times are tb_cell_exit's, to the bit. */
__attribute__((always_inline)) lint tb_walk_cell_l(lint e, lfloat o, lfloat inv, lfloat d, lint m, lint n, lint cmax,
                                                 lfloat t, lint is_u)
{
#define TB_EXIT_T(k) ((lto_float(select((k) << m, min(((k) + 1) << m, cmax), d > 0.0f)) - o) * inv)
    lint fwd = select((lint)(-1), (lint)(1), d > 0.0f), moving = d != 0.0f;
    lfloat te = TB_EXIT_T(e);
    lint left = moving & ((te < t) | (is_u & (te == t))) & (e + fwd >= 0) & (e + fwd < n);
    e = select(e, e + fwd, left);
    lint p = e - fwd;
    lfloat tp = TB_EXIT_T(p);
    lint before = moving & (p >= 0) & (p < n) & ((tp > t) | (~is_u & (tp == t)));
#undef TB_EXIT_T
    return select(e, p, before);
}
#endif

#ifdef TB_COLUMN_ROWS
/* The height of an eye at grid point e above the bilinear surface under it,
 * less the rounding of both; -inf off the footprint, and, in a tile pool,
 * where the eye's tile is not resident (the void tile). */
__attribute__((always_inline)) float tb_eye_clearance(global const tb_zs *z, float zq, global const int *page,
                                                      global const int *plev, int W, int cw0, int ch0, float4 e)
{
    if (!(cw0 > 0 && ch0 > 0 && e.x >= 0.0f && e.x <= (float)cw0 && e.y >= 0.0f && e.y <= (float)ch0))
        return -INFINITY;
    int a = min((int)e.x, cw0 - 1), c = min((int)e.y, ch0 - 1);
#ifdef TB_PAGED
    int slot = page[plev[0] + (c >> TB_TILE_LOG) * plev[1] + (a >> TB_TILE_LOG)];
    if (slot == 0) return -INFINITY;
    int tm = (1 << TB_TILE_LOG) - 1;
    size_t i = (size_t)slot * (TB_TP * TB_TP) + (size_t)((c & tm) * TB_TP + (a & tm)), row = TB_TP;
#else
    size_t i = (size_t)c * W + a, row = W;
#endif
    float h00 = tb_zdec(z[i], zq), h10 = tb_zdec(z[i + 1], zq);
    float h01 = tb_zdec(z[i + row], zq), h11 = tb_zdec(z[i + row + 1], zq);
    float s = e.x - (float)a, q = e.y - (float)c;
    float h = (h00 * (1.0f - s) + h10 * s) * (1.0f - q) + (h01 * (1.0f - s) + h11 * s) * q;
    float hm = fmax(fmax(fabs(h00), fabs(h10)), fmax(fabs(h01), fabs(h11)));
    return e.z - h - 0x1p-20f * (fabs(e.z) + 4.0f * hm);
}
#endif

kernel void raycast_lanes(global const tb_zs *z, float zq, global const int *page, global const int *plev, int W, int H, constant tb_frame *frame, int w, int h,
                          global const int *entry_box, global const float *entry_t,
                          global const uint *tile_far, int tiles_x, int rtile,
                          global const int *levelmap, int map_w, int ltau,
                          global const tb_zs *mip, global const uint4 *levels, int nlev, float march_step,
                          float zmin, float zmax, global float *surf, global float *depth, global uint *steps,
                          int want_surf, int one_level, float lip_u, float lip_v, uint spread)
{
#ifdef TB_ONE_LEVEL
    /* An exact frame's own program (host/stages/raycast.c): with one_level a
     * constant, no lane ever re-levels, so m and skip stay the constant 0 and
     * the compiler folds them out of every step (6% to 16% of exact frames'
     * ray cast on PoCL, bench/RESULTS.md). */
    one_level = 1;
#endif
#ifdef TB_NO_SURF
    /* A frame that reads no surface (a depth map, a timing): its program
     * leaves out the hits' gradients (host/stages/raycast.c). */
    want_surf = 0;
#endif
#ifdef TB_COLUMN_ROWS
    /* the groups in an order spread across the image (common.h; host/
     * stages/raycast.c says where) */
    int2 sg = tb_spread_group(spread);
    int gx = sg.x * (int)get_local_size(0) + (int)get_local_id(0);
    int gy = sg.y * (int)get_local_size(1) + (int)get_local_id(1);
#else
    int gx = (int)get_global_id(0), gy = (int)get_global_id(1);
#endif
    int px0 = TB_LANES * gx;
#ifdef TB_COLUMN_ROWS
    /* The column bound (docs/DESIGN.md): a work-item casts TB_COLUMN_ROWS
     * rows of its lanes' columns from the bottom up, and each lane starts
     * where the ray below it in its column proved it cannot hit before.
     * b_s: that ray's horizontal distance (world units) to its hit, or to
     * its end where it missed, above the surface all the way (-inf: no
     * bound); b_ss where it started; b_m, b_gu, b_gv its climb and grid
     * motion per horizontal world unit. */
    int py_top = TB_COLUMN_ROWS * gy;
    if (px0 >= w || py_top >= h) return;
    lfloat b_s = (lfloat)(-INFINITY), b_ss = (lfloat)(0.0f), b_m = b_ss, b_gu = b_ss, b_gv = b_ss;
    float sxw = 1.0f / frame->cam.sb, syw = 1.0f / frame->cam.sf; /* world units per texel */
    /* From an eye over the footprint and above the surface there (so above
     * the boxes' bottom, zmin), where every ray starts (k = 0), the ray
     * below was over the footprint all the way to its end, and before its
     * first box it was in none, so above the surface: it bounds this ray
     * from the eye on, wherever this ray's own walk starts. Near the eye,
     * where the gap times the distance is within the rounding bound, the
     * rays still clear the surface where the eye clears it by more than that
     * distance times the surface's slopes (an eye inside its block's box,
     * whose rays all start at the eye). docs/DESIGN.md, "The column bound". */
    float4 eye = frame->org;
    float eye_clear = eye.w == 0.0f ? tb_eye_clearance(z, zq, page, plev, W, W - 1, H - 1, eye) : -INFINITY;
    lint from_eye = (lint)(eye_clear > 0.0f ? -1 : 0); /* above the surface, so above zmin */
    for (int py = min(py_top + TB_COLUMN_ROWS, h) - 1; py >= py_top; py--) {
#else
    {
    int py = gy;
    if (px0 >= w || py >= h) return;
#endif
    size_t pix0 = (size_t)py * w + px0;
    int nlive = min(w - px0, TB_LANES);
    size_t npix = (size_t)w * h;
#if TB_METHOD == TB_BOXES
    if (nlive == TB_LANES && lall(lload(0, entry_box + pix0) < 0)) {
        /* No box under any lane (sky, or beside the terrain): misses, with
         * no ray to set up. surf is unspecified on a miss. */
        if (want_surf) lstore((lfloat)(INFINITY), 0, surf + pix0);
        lstore((lfloat)(INFINITY), 0, depth + pix0);
        lstore((TB_CAT(uint, TB_LANES))(0), 0, steps + pix0);
#ifdef TB_COLUMN_ROWS
        b_s = (lfloat)(-INFINITY); /* rays that never walked prove nothing */
        continue;
#else
        return;
#endif
    }
#endif
    lint valid = lload(0, tb_lane_ids) < nlive;
    lrays r = lpixel_rays(frame, px0, py, w, h);
    lfloat ox = r.ox, oy = r.oy, oz = r.oz, dx = r.dx, dy = r.dy, dz = r.dz;
    int cw0 = W - 1, ch0 = H - 1;
    int map_h = ((ch0 - 1) >> ltau) + 1;

    lfloat tb0, tb1;
    lint walking = valid & lray_box(r, linv_dir(dx), linv_dir(dy), linv_dir(dz), (float3)(0.0f, 0.0f, zmin),
                                    (float3)((float)cw0, (float)ch0, zmax), 1, &tb0, &tb1);
    if (!(cw0 > 0 && ch0 > 0)) walking = (lint)(0);
#if TB_METHOD == TB_BOXES
    lint eb;
    lfloat et;
    if (nlive == TB_LANES) {
        eb = lload(0, entry_box + pix0);
        et = lload(0, entry_t + pix0);
    } else { /* the row's last, partial group */
        int b[TB_LANES];
        float t[TB_LANES];
        for (int i = 0; i < TB_LANES; i++) {
            b[i] = i < nlive ? entry_box[pix0 + i] : -1;
            t[i] = i < nlive ? entry_t[pix0 + i] : 0.0f;
        }
        eb = lload(0, b);
        et = lload(0, t);
    }
    walking = walking & (eb >= 0);
    lfloat t_start = select((lfloat)(0.0f), fmax(et, tb0), walking);
#else
    lfloat t_start = tb0;
#endif
    lfloat t_end = tb1;
#if TB_METHOD == TB_BOXES
    /* Beyond the farthest reach of its tile's boxes a ray is in none, so
     * above the terrain (kernels/raster.cl, raster_count): a ray that has
     * passed over the boxes near the eye ends there, not where it leaves the
     * terrain's box. The group's lanes lie in one tile (rtile % lanes == 0);
     * rtile 0: no tile_far (a caller without the rasterizer's). */
    if (rtile > 0) t_end = fmin(t_end, (lfloat)(as_float(tile_far[(py / rtile) * tiles_x + px0 / rtile])) - r.t0);
#endif
    /* The carry of tb_cell_test, NaN where it has none (its have_prev): a
     * comparison with NaN is false, so the tests need no mask of their own,
     * one vector fewer across the walk. */
    lfloat f_prev = (lfloat)(NAN);
#ifdef TB_COLUMN_ROWS
    /* This ray against the one below (docs/DESIGN.md, "The column bound"):
     * at horizontal distance s from the eye both are at the eye's height
     * plus s times their climb, and their grid points are s times the
     * difference of their grid motions apart, across which the bilinear
     * surface changes by at most lip_u and lip_v a texel. Where the climb
     * exceeds the change, this ray is above the surface wherever the one
     * below was: not before that one's distance. Rounding: the two rays'
     * lines miss a common eye by their starts' rounding and their
     * directions' over the distance t0 back to the eye; the gap at our
     * start must exceed that (2^-21 of those coordinates, through the
     * surface's slopes), and we start 1e-5 of the distance earlier. */
    lfloat hl = sqrt(dx * sxw * (dx * sxw) + dy * syw * (dy * syw));
    lfloat ihl = 1.0f / hl;
    lfloat c_m = dz * ihl, c_gu = dx * ihl, c_gv = dy * ihl;
    lfloat s_own = (r.t0 + t_start) * hl;
    /* the rounding of the climbs and grid motions the gap is made of */
    lfloat rnd = 1e-6f * (fabs(c_m) + lip_u * fabs(c_gu) + lip_v * fabs(c_gv));
    lfloat gap = (c_m - b_m) - (lip_u * fabs(c_gu - b_gu) + lip_v * fabs(c_gv - b_gv)) - rnd;
    /* Where the terrain's box reaches the eye's plane (k = 0, host/stages/
     * camera.c; so wherever the eye is over the footprint) every ray starts
     * at the eye: the starts are one float point, x and y times zero vectors
     * added to it, so the lines meet exactly and only the directions'
     * rounding is left, which rnd covers. */
    lfloat off = eye.w > 0.0f ? lip_u * fabs(ox) + lip_v * fabs(oy) : (lfloat)(0.0f);
    lfloat err = 0x1p-21f * (fabs(oz) + fmax(fabs(zmin), fabs(zmax)) + off +
                             r.t0 * (fabs(dz) + lip_u * fabs(dx) + lip_v * fabs(dy)));
    /* the ray's least clearance gained per horizontal world unit */
    lfloat climb = c_m - (lip_u * fabs(c_gu) + lip_v * fabs(c_gv)) - rnd;
    lint near_ok = (s_own * gap > err) | (from_eye & (eye_clear + 1.001f * (err / gap) * fmin(climb, 0.0f) > 0.0f));
    lint bound = walking & (b_s > -INFINITY) & (hl > 0.0f) & ((s_own >= b_ss) | from_eye) & (gap > 0.0f) & near_ok;
    lfloat t_b = b_s * (1.0f - 1e-5f) * ihl - r.t0;
    lint proved = bound & (t_b >= t_end); /* above the surface to its end: a miss */
    t_start = select(t_start, fmax(t_start, t_b), bound & ~proved);
    f_prev = select(f_prev, (lfloat)(1.0f), proved);
    walking = walking & ~proved;
#endif

    /* The walk's start: the cell holding o + t_start d, at its region's level. */
    lfloat iu = 1.0f / dx, iv = 1.0f / dy;
    lfloat sx0 = ox + t_start * dx, sy0 = oy + t_start * dy;
    lint skip = (lint)(0), m = (lint)(0);
#if TB_METHOD == TB_BOXES
    /* In one level (one_level) no lane starts in a skipped block either: the
     * entry point, on its box's face, can round into a neighbour the frustum
     * test dropped, which a walk that never re-levels would never leave. */
    if (!one_level) m = tb_map_level_l(levelmap, map_w, map_h, ltau, sx0, sy0, dx, dy, &skip);
#endif
    lint a = tb_start_cell_l(sx0, dx, m, TB_NA(m)), c = tb_start_cell_l(sy0, dy, m, TB_NB(m));
    lfloat t_in = t_start;
    lint nsteps = (lint)(0);
    lfloat hit_t = (lfloat)(INFINITY), hit_hs = (lfloat)(0.0f), hit_hq = (lfloat)(0.0f);
    /* As tb_cell_exit's bound: each step enters a new cell or re-levels. */
    int max_steps = 2 * (cw0 + ch0) + 4;
#ifdef TB_FLYOVER
    /* The mipmap level of the node a lane at level m flies over: its leaf
     * (level ltau + m), or the tau-texel block (ltau) where the leaf's cells
     * are finer than that. */
#define TB_FLY_LEVEL(m) select((lint)(ltau), (m) + ltau, (m) >= ltau)
    /* Where the walk starts, inside its first box, only a block finer than
     * the leaf may be flown over: the ray entered the leaf below its max. At
     * level 0 the block is the leaf (TB_FLY_LEVEL), so nothing may. */
    lint fresh = walking & (m > 0) & (m < ltau);
#endif
    for (int it = 0; it < max_steps && lany(walking); it++) {
        /* The level folded out where every walking lane is at level 0
         * outside skipped blocks (raycast_step.h); exact frames' program
         * (TB_ONE_LEVEL) always takes the first copy. */
        if (lall(~walking | ((m == 0) & ~skip))) {
#define TB_SM ((lint)(0))
#define TB_SS ((lint)(0))
#define TB_L0
#include "raycast_step.h"
#undef TB_L0
#undef TB_SM
#undef TB_SS
        } else {
#define TB_SM m
#define TB_SS skip
#include "raycast_step.h"
#undef TB_SM
#undef TB_SS
        }
    }
    lfloat t_hit = hit_t; /* inf where no lane hit */
#ifdef TB_COLUMN_ROWS
    /* For the row above: a ray above the surface up to its hit (the carry
     * before it, positive) or to its end (a miss), from its own start. */
    lfloat s_end = (r.t0 + fmin(t_hit, t_end)) * hl;
    b_s = select((lfloat)(-INFINITY), s_end, (f_prev > 0.0f) & (hl > 0.0f) & ~walking);
    b_ss = s_own;
    b_m = c_m;
    b_gu = c_gu;
    b_gv = c_gv;
#endif
#undef TB_NA
#undef TB_NB
#undef TB_FLY_LEVEL
#undef TB_LEAF_EDGE
    lfloat zh = oz + t_hit * dz, dep = r.t0 + t_hit; /* from the eye; inf stays inf */
    TB_CAT(uint, TB_LANES) ns = lto_uint(nsteps);
    if (nlive == TB_LANES) {
        if (want_surf) {
            lstore(zh, 0, surf + pix0);
            lstore(hit_hs, 0, surf + npix + pix0);
            lstore(hit_hq, 0, surf + 2 * npix + pix0);
        }
        lstore(dep, 0, depth + pix0);
        lstore(ns, 0, steps + pix0);
    } else {
        float b[4][TB_LANES];
        uint n[TB_LANES];
        lstore(zh, 0, b[0]);
        lstore(hit_hs, 0, b[1]);
        lstore(hit_hq, 0, b[2]);
        lstore(dep, 0, b[3]);
        lstore(ns, 0, n);
        for (int i = 0; i < nlive; i++) {
            if (want_surf) {
                surf[pix0 + i] = b[0][i];
                surf[npix + pix0 + i] = b[1][i];
                surf[2 * npix + pix0 + i] = b[2][i];
            }
            depth[pix0 + i] = b[3][i];
            steps[pix0 + i] = n[i];
        }
    }
    } /* the rows */
}
#endif

#if TB_METHOD == TB_MAXMIP || TB_METHOD == TB_MARCH /* their helpers, the march and the one-ray kernel */
/* Height of the exact surface at (u, v) inside the footprint, NaN over a
 * void cell; the gradient (per grid unit) in *hs, *hq. */
float tb_height_at(tb_grid g, float u, float v, float *hs, float *hq)
{
    global const tb_zs *z = g.z;
    int W = g.W;
    int a = clamp((int)floor(u), 0, g.cw0 - 1), c = clamp((int)floor(v), 0, g.ch0 - 1);
    float s = u - (float)a, q = v - (float)c;
    float h00 = TB_Z(a, c), h10 = TB_Z(a + 1, c), h01 = TB_Z(a, c + 1), h11 = TB_Z(a + 1, c + 1);
    *hs = (h10 - h00) * (1.0f - q) + (h11 - h01) * q;
    *hq = (h01 - h00) * (1.0f - s) + (h11 - h10) * s;
    return (h00 * (1.0f - s) + h10 * s) * (1.0f - q) + (h01 * (1.0f - s) + h11 * s) * q;
}

/* The march: samples every `step` texels of horizontal travel (at least two
 * samples, the last on the terrain box's exit), and between the first two
 * samples of opposite sign a few regula-falsi refinements. */
int tb_walk_march(tb_grid g, float step, float3 o, float3 d, float t_start, float t_end, uint *nsteps,
                  tb_hit *hit)
{
    float hs, hq;
    float dt = fmin(step / fmax(length(d.xy), 1e-20f), t_end - t_start);
    if (!(dt > 0.0f)) dt = t_end - t_start;
    float t0 = t_start, f0 = o.z + t0 * d.z - tb_height_at(g, o.x + t0 * d.x, o.y + t0 * d.y, &hs, &hq);
    uint max_steps = (uint)ceil((t_end - t_start) / fmax(dt, 1e-30f)) + 2;
    while (*nsteps < max_steps) {
        (*nsteps)++;
        float t1 = fmin(t0 + dt, t_end);
        float f1 = o.z + t1 * d.z - tb_height_at(g, o.x + t1 * d.x, o.y + t1 * d.y, &hs, &hq);
        if (f0 == 0.0f) {
            t1 = t0;
            f1 = 0.0f;
        }
        if (!isnan(f0) && !isnan(f1) && ((f0 < 0.0f) != (f1 < 0.0f) || f1 == 0.0f)) {
            float a = t0, b = t1, fa = f0, fb = f1;
            for (int it = 0; it < 8 && fb != 0.0f; it++) {
                float tm = fa != fb ? a + (b - a) * fa / (fa - fb) : 0.5f * (a + b);
                float fm = o.z + tm * d.z - tb_height_at(g, o.x + tm * d.x, o.y + tm * d.y, &hs, &hq);
                if (isnan(fm)) break;
                if ((fm < 0.0f) == (fa < 0.0f)) { a = tm; fa = fm; } else { b = tm; fb = fm; }
            }
            hit->t = fabs(fa) < fabs(fb) ? a : b;
            tb_height_at(g, o.x + hit->t * d.x, o.y + hit->t * d.y, &hit->hs, &hit->hq);
            return 1;
        }
        if (t1 >= t_end) break;
        t0 = t1;
        f0 = f1;
    }
    return 0;
}


/* C and march: one ray per work-item. Writes the hit's distance from the eye
 * (inf on a miss), the surface there for the shade stage (height above zref,
 * gradient per grid unit) and the steps taken. */
kernel void raycast(global const tb_zs *z, float zq, global const int *page, global const int *plev, int W, int H, constant tb_frame *frame, int w, int h,
                    global const int *entry_box, global const float *entry_t,
                    global const uint *tile_far, int tiles_x, int rtile, /* A's only */
                    global const int *levelmap, int map_w, int ltau,
                    global const tb_zs *mip, global const uint4 *levels, int nlev, float march_step,
                    float zmin, float zmax, global float *surf, global float *depth, global uint *steps,
                    int want_surf, int one_level)
{
    int px = get_global_id(0), py = get_global_id(1);
    if (px >= w || py >= h) return;
    size_t pix = (size_t)py * w + px;
    tb_ray ray = tb_pixel_ray(frame, px, py, w, h);
    float3 o = ray.o, d = ray.d;
    tb_grid g = {z, zq, W, W - 1, H - 1};
    int map_h = ((g.ch0 - 1) >> ltau) + 1;

    tb_hit hit = {INFINITY, 0.0f, 0.0f};
    uint nsteps = 0;
    float tb0, tb1;
    int have_box = g.cw0 > 0 && g.ch0 > 0 &&
                   tb_ray_box(o, tb_inv_dir(d), (float3)(0.0f, 0.0f, zmin),
                              (float3)((float)g.cw0, (float)g.ch0, zmax), &tb0, &tb1);
    int found = 0;
    if (have_box) {
#if TB_METHOD == TB_MAXMIP
        found = tb_walk_maxmip(g, mip, levels, nlev, levelmap, map_w, map_h, ltau, o, d, tb0, tb1, &nsteps, &hit);
#else
        found = tb_walk_march(g, march_step, o, d, tb0, tb1, &nsteps, &hit);
#endif
    }
    float t_hit = found ? hit.t : INFINITY;
    size_t npix = (size_t)w * h;
    if (want_surf) {
        surf[pix] = o.z + t_hit * d.z;
        surf[npix + pix] = hit.hs;
        surf[2 * npix + pix] = hit.hq;
    }
    depth[pix] = ray.t0 + t_hit; /* from the eye; inf stays inf */
    steps[pix] = nsteps;
}
#endif
