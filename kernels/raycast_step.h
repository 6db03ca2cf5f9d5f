/* One step of raycast_lanes' walk (kernels/raycast.cl), which includes it
 * twice. TB_SM and TB_SS are the level and the skipped-block mask the step
 * reads: the lanes' m and skip in one copy; the constant 0 in the other,
 * taken where every walking lane is at level 0 outside skipped blocks (most
 * of a LOD frame's near field), so that the compiler folds the level out of
 * it as out of exact frames' program (TB_ONE_LEVEL); that copy also has
 * TB_L0, for what the compiler cannot know there: a walking lane's cell is
 * one texel wide and inside the grid. What the step writes
 * goes to m and skip in both. It reads and writes raycast_lanes' locals: no
 * other file includes it. */
    nsteps -= walking; /* a true mask is -1 */
    lint wk = walking; /* the lanes that step a cell in this iteration */
#ifdef TB_FLYOVER
    lint flew = (lint)(0);
    /* Fly-over (the hybrid the paper leaves to future work): a lane
     * entering its leaf's box (tau x tau cells of level m, the mipmap's
     * node of level ltau + m) tests the node's max first, and when it
     * passes above all of it, as the min/max cull would find in every
     * cell, it goes to the box's exit in this one step. The exit is the
     * same boundary formula the cell walk would reach it by, and the carry
     * keeps its sign, so the image is bit for bit the cell walk's. Built
     * only for DEMs without voids: across a void cell the walk drops the
     * carry, which the skip would not; and only a leaf is flown over, since
     * a larger node may hold regions the frame skips, which drop it too. */
    lint lb = TB_FLY_LEVEL(TB_SM);
    lint fly = fresh & walking & ~TB_SS & (lb < nlev);
    fresh = (lint)(0);
    if (lany(fly)) {
        lint lvo, lvw; /* the node level's (offset, cells per row) */
        if (lall(~fly | (lb == ltau))) { /* blocks finer than their leaves: one level */
            uint4 lv = levels[ltau];
            lvo = (lint)((int)lv.x);
            lvw = (lint)((int)lv.y);
        } else {
            global const int *lvi = (global const int *)levels; /* (offset, cw, ch, 0) per level */
            lvo = TB_CAT(TB_GATHER, TB_LANES)(int, lvi, select((lint)(0), 4 * lb, fly));
            lvw = TB_CAT(TB_GATHER, TB_LANES)(int, lvi, select((lint)(0), 4 * lb + 1, fly));
        }
        lint bx = (a << TB_SM) >> lb, by = (c << TB_SM) >> lb;
        lfloat M = TB_ZDECN(TB_LANES, TB_CAT(TB_GATHER, TB_LANES)(tb_zs, mip, select((lint)(0), lvo + by * lvw + bx, fly)), zq);
        lint bu = select(bx << lb, min((bx + 1) << lb, (lint)(cw0)), dx > 0.0f);
        lint bv = select(by << lb, min((by + 1) << lb, (lint)(ch0)), dy > 0.0f);
        lfloat tbx = select((lto_float(bu) - ox) * iu, (lfloat)(INFINITY), dx == 0.0f);
        lfloat tby = select((lto_float(bv) - oy) * iv, (lfloat)(INFINITY), dy == 0.0f);
        lfloat tbe = lmax(lmin(lmin(tbx, tby), t_end), t_in);
        lfloat zi = oz + t_in * dz, ze = oz + tbe * dz;
        lfloat tolb = 4.0f * FLT_EPSILON * (fabs(oz) + fabs(t_in * dz) + fabs(M));
        lint over = fly & (lmin(zi, ze) - M > tolb) & ~(f_prev < 0.0f);
        if (lany(over)) {
            f_prev = select(f_prev, ze - M, over);
            lint stepb = tbx <= tby;
            lint crossedb = select(bv, bu, stepb);
            lint go = over & (tbe < t_end) &
                      ~select(select(bv <= 0, bv >= ch0, dy > 0.0f), select(bu <= 0, bu >= cw0, dx > 0.0f), stepb);
            /* The cell the cell walk would step into: across the
             * boundary crossed, the boundary's; along the other axis, the
             * one the walk is in at tbe by its own comparisons, not by
             * the position, which can round into the neighbour near a
             * corner. Then the walk's own re-levelling at that boundary. */
            lfloat qx = ox + tbe * dx, qy = oy + tbe * dy;
            /* per lane, the axis not crossed: v where stepb */
            lfloat qo = select(qx, qy, stepb), oo = select(ox, oy, stepb), io = select(iu, iv, stepb);
            lfloat dd = select(dx, dy, stepb);
            lint no = select(TB_NA(TB_SM), TB_NB(TB_SM), stepb);
            lint wo = tb_walk_cell_l(tb_start_cell_l(qo, dd, TB_SM, no), oo, io, dd, TB_SM, no,
                                     select((lint)(cw0), (lint)(ch0), stepb), tbe, ~stepb);
            /* and on the axis crossed, the cell past the boundary */
            lint cb = select(select((bv >> TB_SM) - 1, bv >> TB_SM, dy > 0.0f), select((bu >> TB_SM) - 1, bu >> TB_SM, dx > 0.0f),
                             stepb);
            a = select(a, select(wo, cb, stepb), go);
            c = select(c, select(cb, wo, stepb), go);
            lint rebinb = go & TB_LEAF_EDGE(crossedb, TB_SM, TB_SS);
            if (!one_level && lany(rebinb))
                tb_enter_block_l(levelmap, map_w, map_h, ltau, cw0, ch0, stepb, crossedb, qx, qy, dx, dy, rebinb,
                                 &m, &skip, &a, &c);
            t_in = select(t_in, tbe, go);
            walking = select(walking, go, over);
            fresh = go;
            flew = over;
            wk = wk & ~over;
        }
    }
#endif
    /* tb_cell_exit */
#ifdef TB_L0
    /* a walking lane's cell is inside the grid: its far corner needs no clamp */
    lint u0 = a, u1 = a + 1, v0 = c, v1 = c + 1;
#else
    lint u0 = a << TB_SM, u1 = min((a + 1) << TB_SM, (lint)(cw0));
    lint v0 = c << TB_SM, v1 = min((c + 1) << TB_SM, (lint)(ch0));
#endif
    tb_exit_l ex = tb_cell_exit_l(u0, u1, v0, v1, ox, oy, dx, dy, iu, iv, t_in, t_end);
    lfloat t_out = ex.t_out;
    lint last = ex.last, step_u = ex.step_u, crossed = ex.crossed;

    /* tb_cell_test: a hole breaks the carry; the min/max cull; the patch. */
#ifdef TB_PAGED
    lfloat h00, h10, h01, h11;
    tb_gather_cell(z, zq, page, plev, TB_SM, a, c, wk, &h00, &h10, &h01, &h11);
#elif defined(TB_Z16)
    /* u1 is u0 + 1 at level 0: the pairs hold all four corners there */
    lfloat h00, h10, h01, h11;
#ifdef TB_L0
    lidx i00 = tb_index_l(W, u0, v0, wk); /* and v1 = v0 + 1: the next row */
    tb_gather_pairs(z, zq, i00, &h00, &h10);
    tb_gather_pairs(z, zq, i00 + W, &h01, &h11);
#else
    tb_gather_pairs(z, zq, tb_index_l(W, u0, v0, wk), &h00, &h10);
    tb_gather_pairs(z, zq, tb_index_l(W, u0, v1, wk), &h01, &h11);
    lint coarse = wk & (TB_SM > 0);
    if (lany(coarse)) {
        h10 = select(h10, tb_gather_z(z, zq, W, u1, v0, coarse), coarse);
        h11 = select(h11, tb_gather_z(z, zq, W, u1, v1, coarse), coarse);
    }
#endif
#else
    lfloat h00 = tb_gather_z(z, zq, W, u0, v0, wk), h10 = tb_gather_z(z, zq, W, u1, v0, wk);
    lfloat h01 = tb_gather_z(z, zq, W, u0, v1, wk), h11 = tb_gather_z(z, zq, W, u1, v1, wk);
#endif
#ifdef TB_WALK_SOLID
    lint hole = TB_SS;
#else
    lint hole = TB_SS | isnan(h00) | isnan(h10) | isnan(h01) | isnan(h11);
#endif
    f_prev = select(f_prev, (lfloat)(NAN), wk & hole);
    lfloat hmax = lmax(lmax(h00, h10), lmax(h01, h11)), hmin = lmin(lmin(h00, h10), lmin(h01, h11));
    lfloat z_in = oz + t_in * dz, z_out = oz + t_out * dz;
    lfloat tol = 4.0f * FLT_EPSILON * (fabs(oz) + fabs(t_in * dz) + lmax(fabs(hmax), fabs(hmin)));
    lint clear = ((lmin(z_in, z_out) - hmax > tol) & ~(f_prev < 0.0f)) | ((hmin - lmax(z_in, z_out) > tol) & ~(f_prev >= 0.0f));
    lint culled = wk & ~hole & clear;
    f_prev = select(f_prev, z_out - select(hmin, hmax, z_out > hmax), culled);
    lint test = wk & ~hole & ~clear;
    lint hit = (lint)(0);
    if (lany(test)) { /* most steps are culled: the patch is the rare path */
#ifdef TB_L0
        lfloat wu = (lfloat)(1.0f), wv = wu; /* the divisions by them fold away */
#else
        lfloat wu = lto_float(u1 - u0), wv = lto_float(v1 - v0);
#endif
        lfloat qx = ox + t_in * dx, qy = oy + t_in * dy, qz = oz + t_in * dz;
        lfloat s0 = (qx - lto_float(u0)) / wu, q0 = (qy - lto_float(v0)) / wv;
        lfloat ds = dx / wu, dq = dy / wv;
        tb_patch_l pa = tb_patch_at_l(h00, h10, h01, h11, s0, q0, qz, ds, dq, dz);
        lfloat A = pa.A, B = pa.B, C = pa.C;
        lfloat L = t_out - t_in;
        lfloat fb = C + L * (B + L * A);
        lint first = t_in == t_start;
        lint at_entry = (C == 0.0f) | (first & (fabs(C) <= tol)) | (~isnan(f_prev) & ((f_prev < 0.0f) ^ (C < 0.0f)));
        lint crosses = ~at_entry & (((C < 0.0f) ^ (fb < 0.0f)) | (fb == 0.0f));
        lfloat tvx = -B / (2.0f * A);
        lfloat fv = C + tvx * (B + tvx * A);
        lint dips = ~at_entry & ~crosses & ((B < 0.0f) ^ (B + 2.0f * A * L < 0.0f)) &
                    (((fv < 0.0f) ^ (C < 0.0f)) | (fv == 0.0f));
        lfloat root = select((lfloat)(-1.0f), (lfloat)(0.0f), at_entry);
        lint solve = crosses | dips;
        if (lany(solve)) /* a patch tested is often missed by every lane */
            root = select(root, TB_CAT(tb_first_root, TB_LANES)(A, B, C, select(tvx, L, crosses), C, select(fv, fb, crosses)),
                          solve);
        root = select(root, L, (root < 0.0f) & last & (fabs(fb) <= tol));
        hit = test & (root >= 0.0f);
        lint miss = test & (root < 0.0f);
        f_prev = select(f_prev, fb, miss);
#ifdef TB_COLUMN_ROWS
        /* A hit in the walk's first cell: the side it came from, for the
         * row above (raycast_lanes); unknown where it is at the start. */
        f_prev = select(f_prev, C, hit & isnan(f_prev) & ~at_entry);
#endif
        hit_t = select(hit_t, t_in + root, hit);
#ifndef TB_NO_SURF
        hit_hs = select(hit_hs, (pa.bb + pa.ee * (q0 + root * dq)) / wu, hit);
        hit_hq = select(hit_hq, (pa.cc + pa.ee * (s0 + root * ds)) / wv, hit);
#endif
    }
    wk = wk & ~hit & ~last;
    a = select(a, a + select((lint)(-1), (lint)(1), dx > 0.0f), wk & step_u);
    c = select(c, c + select((lint)(-1), (lint)(1), dy > 0.0f), wk & ~step_u);
    wk = wk & (a >= 0) & (a < TB_NA(TB_SM)) & (c >= 0) & (c < TB_NB(TB_SM));
#if TB_METHOD == TB_BOXES
#ifdef TB_FLYOVER
    /* Into another leaf: its box's boundary, or another level. */
    fresh = fresh | (wk & ((crossed & ((((lint)(1)) << TB_FLY_LEVEL(TB_SM)) - 1)) == 0));
#endif
    /* Only on its leaf's boundary; the block being entered comes from the
     * exact boundary just crossed on one axis and the ray's position on
     * the other. one_level: raycast.h. */
    if (!one_level) {
        lint rebin = wk & TB_LEAF_EDGE(crossed, TB_SM, TB_SS);
        if (lany(rebin)) {
            lint relevel = tb_enter_block_l(levelmap, map_w, map_h, ltau, cw0, ch0, step_u, crossed,
                                            ox + t_out * dx, oy + t_out * dy, dx, dy, rebin, &m, &skip, &a, &c);
#ifdef TB_FLYOVER
            fresh = fresh | relevel;
#endif
        }
    }
#endif
#ifdef TB_FLYOVER
    t_in = select(t_out, t_in, flew); /* a lane that flew keeps the block's exit */
    walking = select(wk, walking, flew);
#else
    t_in = t_out;
    walking = wk;
#endif
