/* What the shadow and ambient-occlusion stages share (kernels/shadow.cl,
 * kernels/ao.cl, each including it after common.h): where a hit's secondary
 * rays start, and the any-hit walk that tells whether such a ray meets the
 * bilinear surface.
 *
 * The start is the hit's (u, v) on the exact, level-0 surface (a hit on a
 * coarser LOD level may lie below it, and would shadow itself), eps above it
 * (docs/PRECISION.md, "Shadows"): eps = 1e-5 (max|z| + R (1 + |grad h|)) in
 * world units, R = t + |o.x| sx + |o.y| sy (t the hit's distance from its
 * ray's start o, grad h the world slope there): some 80 float ulps of what
 * the hit point's rounding scales with, so that the hit's own patch (and a
 * neighbour across an edge it lies on) never blocks it by rounding. A ray
 * that, so lifted, touches or goes below the surface is blocked.
 *
 * The walk: the max mipmap per ray as raycast.cl's tb_walk_maxmip, without a
 * level map and from level 0 (the ray starts on the surface, where a descent
 * from the root would reach level 0 anyway), climbing as it leaves nodes; a
 * node the ray's lower end over it clears by more than rounding is skipped,
 * any other descended, down to level 0, where each cell is tested exactly.
 * Rays may go down as well as up (an AO hemisphere on a slope dips below the
 * horizontal); for a ray going up, as the sun's, the lower end is the near
 * one. It walks TB_LANES rays at once (kernels/lanes.h; include that first):
 * PoCL runs a one-ray loop scalar, and the stages' lanes, neighbouring
 * pixels, mostly cross the same nodes. */

/* The secondary rays' start of a hit for each lane of `hit` (pixels
 * px0 + lane of row py, their primary rays r, depth dep from the eye): grid
 * point (ox, oy, oz), oz lifted by eps, and the level-0 surface's world
 * slope (gx, gy) there. The scalar rule's operations lane by lane; lanes
 * outside `hit` read sample 0 and start at 0. */
typedef struct tb_hit_start_l {
    lfloat ox, oy, oz, gx, gy, eps;
} tb_hit_start_l;

__attribute__((always_inline)) tb_hit_start_l tb_hit_start_lanes(global const tb_zs *z, float zq, int W, int cw0,
                                                                int ch0, constant tb_frame *frame, lrays r,
                                                                lfloat dep, lint hit, global const float *surf,
                                                                size_t pix0, size_t npix, float zmin, float zmax)
{
    float isx = frame->cam.sb, isy = frame->cam.sf; /* 1/sx, 1/sy */
    lfloat th = dep - r.t0;
    /* Bounds as vectors: Oclgrind 21.10's min and clamp with scalar bounds
     * take the first lane alone. */
    lfloat u = select((lfloat)(0.0f), clamp(r.ox + th * r.dx, (lfloat)(0.0f), (lfloat)((float)cw0)), hit);
    lfloat v = select((lfloat)(0.0f), clamp(r.oy + th * r.dy, (lfloat)(0.0f), (lfloat)((float)ch0)), hit);
    lint a = min(lto_int(u), (lint)(cw0 - 1)), c = min(lto_int(v), (lint)(ch0 - 1));
    lfloat s = u - lto_float(a), q = v - lto_float(c);
    lfloat h00 = tb_gather_z(z, zq, W, a, c, hit), h10 = tb_gather_z(z, zq, W, a + 1, c, hit);
    lfloat h01 = tb_gather_z(z, zq, W, a, c + 1, hit), h11 = tb_gather_z(z, zq, W, a + 1, c + 1, hit);
    lfloat z0 = (h00 * (1.0f - s) + h10 * s) * (1.0f - q) + (h01 * (1.0f - s) + h11 * s) * q;
    lfloat hs = (h10 - h00) * (1.0f - q) + (h11 - h01) * q, hq = (h01 - h00) * (1.0f - s) + (h11 - h10) * s;
    lint own = hit & isnan(z0); /* an LOD hit over a void cell: the hit's own surface */
    if (lany(own)) {
        float b[3][TB_LANES];
        int ow[TB_LANES];
        lstore(own, 0, ow);
        for (int l = 0; l < TB_LANES; l++) {
            int o = ow[l] != 0; /* a lane of `hit` is a pixel of the frame */
            b[0][l] = o ? surf[pix0 + l] : 0.0f;
            b[1][l] = o ? surf[npix + pix0 + l] : 0.0f;
            b[2][l] = o ? surf[2 * npix + pix0 + l] : 0.0f;
        }
        z0 = select(z0, lload(0, b[0]), own);
        hs = select(hs, lload(0, b[1]), own);
        hq = select(hq, lload(0, b[2]), own);
    }
    tb_hit_start_l st;
    st.gx = hs * isx;
    st.gy = hq * isy;
    lfloat reach = fabs(th) + fabs(r.ox) / isx + fabs(r.oy) / isy; /* what the hit's rounding scales with */
    st.eps = 1e-5f * (fmax(fabs(zmin), fabs(zmax)) + reach * (1.0f + sqrt(st.gx * st.gx + st.gy * st.gy)));
    st.ox = u;
    st.oy = v;
    st.oz = select((lfloat)(0.0f), z0 + st.eps, hit);
    return st;
}

/* tb_mipdec of node i's stored max, lane by lane (-inf where every sample
 * below is void); a lane outside `live` reads entry 0. */
__attribute__((always_inline)) lfloat tb_mip_l(global const tb_zs *mip, float zq, lint i, lint live)
{
    lint at = select((lint)(0), i, live);
#ifdef TB_Z16
    lint q = lto_int(TB_CAT(TB_GATHER, TB_LANES)(tb_zs, mip, at));
    return select(lto_float(q) * zq, (lfloat)(-INFINITY), q == TB_Z_NODATA);
#else
    return TB_CAT(TB_GATHER, TB_LANES)(tb_zs, mip, at);
#endif
}

/* Any hit of each lane's o + t d (o inside the footprint) before its t_end,
 * for the lanes of `live`: the walk above, TB_LANES rays at once
 * (kernels/lanes.h), each lane doing the scalar walk's operations in the
 * same order, so that its answer is that walk's bit for bit. Each iteration
 * a lane either descends a level, or passes its node (skipped, or at level 0
 * its cell tested: the ray's height above the patch, C + B t' + A t'^2 with
 * t' = t - t_in, raycast.cl's cell-local form, blocks where its minimum over
 * the cell, at the ends or the vertex inside, is <= 0; a void cell blocks
 * nothing) and goes on into the next node. levels: (offset, cells per row,
 * cells per column, 0) per mipmap level. */
lint tb_rays_blocked_l(global const tb_zs *z, float zq, int W, int cw0, int ch0, global const tb_zs *mip,
                       global const uint4 *levels, int nlev, lfloat ox, lfloat oy, lfloat oz, lfloat dx, lfloat dy,
                       lfloat dz, lfloat t_end, lint live)
{
    global const int *lvi = (global const int *)levels;
    int top = nlev - 1;
    lfloat iu = 1.0f / dx, iv = 1.0f / dy;
    lfloat t = (lfloat)(0.0f), px = ox, py = oy;
    lint k = (lint)(0), blocked = (lint)(0), act = live;
    uint max_steps = (uint)((cw0 + ch0 + 4) * (top + 2));
    for (uint n = 0; n < max_steps && lany(act); n++) {
        lint lvo, lvw, lvh;
        if (lall(~act | (k == k.s0))) { /* one level for every walking lane: most iterations */
            uint4 lv = levels[k.s0];
            lvo = (lint)((int)lv.x);
            lvw = (lint)((int)lv.y);
            lvh = (lint)((int)lv.z);
        } else {
            lint at = select((lint)(0), 4 * k, act);
            lvo = TB_CAT(TB_GATHER, TB_LANES)(int, lvi, at);
            lvw = TB_CAT(TB_GATHER, TB_LANES)(int, lvi, at + 1);
            lvh = TB_CAT(TB_GATHER, TB_LANES)(int, lvi, at + 2);
        }
        lint i = tb_start_cell_l(px, dx, k, lvw), j = tb_start_cell_l(py, dy, k, lvh);
        lint u0 = i << k, u1 = min((i + 1) << k, (lint)(cw0));
        lint v0 = j << k, v1 = min((j + 1) << k, (lint)(ch0));
        tb_exit_l ex = tb_cell_exit_l(u0, u1, v0, v1, ox, oy, dx, dy, iu, iv, t, t_end);
        lfloat t_out = ex.t_out;
        lint last = ex.last, step_u = ex.step_u, crossed = ex.crossed;
        /* a node of level k > 0: skipped where the ray's lower end clears its max */
        lint node = act & (k > 0), descend = (lint)(0);
        if (lany(node)) {
            lfloat M = tb_mip_l(mip, zq, lvo + j * lvw + i, node);
            lfloat z_lo = oz + fmin(t * dz, t_out * dz);
            lfloat tol = 4.0f * FLT_EPSILON * (fabs(oz) + fmax(fabs(t * dz), fabs(t_out * dz)) + fabs(M));
            descend = node & ~(z_lo - M > tol) & (M != -INFINITY); /* -inf: all void, skipped */
        }
        /* a level-0 cell */
        lint cell = act & (k == 0);
        if (lany(cell)) {
#ifdef TB_Z16 /* a cell's corners as two pairs of row neighbours (lanes.h) */
            lfloat h00, h10, h01, h11;
            lidx i00 = tb_index_l(W, u0, v0, cell);
            tb_gather_pairs(z, zq, i00, &h00, &h10);
            tb_gather_pairs(z, zq, i00 + W, &h01, &h11);
#else
            lfloat h00 = tb_gather_z(z, zq, W, u0, v0, cell), h10 = tb_gather_z(z, zq, W, u0 + 1, v0, cell);
            lfloat h01 = tb_gather_z(z, zq, W, u0, v0 + 1, cell), h11 = tb_gather_z(z, zq, W, u0 + 1, v0 + 1, cell);
#endif
#ifdef TB_WALK_SOLID
            lint solid = (lint)(-1);
#else
            lint solid = ~(isnan(h00) | isnan(h10) | isnan(h01) | isnan(h11));
#endif
            lfloat hmax = fmax(fmax(h00, h10), fmax(h01, h11));
            lint low = ~(fmin(oz + t * dz, oz + t_out * dz) > hmax); /* not above the highest corner throughout */
            lfloat qx = ox + t * dx, qy = oy + t * dy, qz = oz + t * dz;
            lfloat s0 = qx - lto_float(u0), q0 = qy - lto_float(v0);
            tb_patch_l pa = tb_patch_at_l(h00, h10, h01, h11, s0, q0, qz, dx, dy, dz); /* level 0: unit cells */
            lfloat A = pa.A, B = pa.B, C = pa.C;
            lfloat L = t_out - t;
            lfloat fb = C + L * (B + L * A);
            lfloat tvx = -B / (2.0f * A);
            lint dips = ((B < 0.0f) ^ (B + 2.0f * A * L < 0.0f)) & (C + tvx * (B + tvx * A) <= 0.0f);
            blocked = blocked | (cell & solid & low & ((C <= 0.0f) | (fb <= 0.0f) | dips));
        }
        /* on into the next node (tb_leave_node), where the lane neither
         * descends nor is blocked, nor reaches its end or the grid's edge */
        lint edge = select(select(v0 <= 0, v1 >= ch0, dy > 0.0f), select(u0 <= 0, u1 >= cw0, dx > 0.0f), step_u);
        lint go = act & ~descend & ~blocked & ~last & ~edge;
        px = select(px, select(clamp(ox + t_out * dx, lto_float(u0), lto_float(u1)), lto_float(crossed), step_u), go);
        py = select(py, select(lto_float(crossed), clamp(oy + t_out * dy, lto_float(v0), lto_float(v1)), step_u), go);
        t = select(t, t_out, go);
        k = select(k, k + 1, go & (k < top) & ((crossed & (((lint)(2) << k) - 1)) == 0));
        k = select(k, k - 1, descend);
        act = descend | go;
    }
    return blocked;
}

