/* The ambient-occlusion stage: for every pixel the ray cast hit, the
 * fraction of N rays over the hemisphere around the surface's normal that
 * leave it unblocked within a world distance R. Built only for --ao N
 * (host/stages/ao.c), with -DTB_AO_N=N. Writes a float per pixel in [0, 1],
 * NaN where the primary ray missed.
 *   - The start and normal are the exact (level-0) patch's at the hit, the
 *     start lifted eps above it: occlusion.h's, as the shadow stage's.
 *   - Directions: a cosine-weighted Fibonacci set in the normal's frame,
 *     ray k at u_k = (k + 0.5) / N, radius sqrt(u_k) on the unit disc,
 *     angle k * golden angle + rot, lifted to the hemisphere (z = sqrt(1 -
 *     u_k)); rot is a hash of the pixel index (tb_ao_rotation), so the
 *     pattern differs between neighbours but every run gives the same image.
 *     Fraction unoccluded of a cosine-weighted set: the cosine-weighted AO.
 *   - Each ray: occlusion.h's any-hit walk of the max mipmap, as the shadow
 *     stage's, for rays going down as well (a hemisphere on a slope dips
 *     below the horizontal), ending at R or where it leaves the footprint or the
 *     terrain box (unblocked), whose floor is lowered by eps so that a ray
 *     down onto ground at the DEM's lowest height meets it.
 *   - A hit whose visible side is the underside (an eye below the surface)
 *     gets 1: the set is cast over the upper side only.
 * TB_LANES pixels of a row per work-item, like the shadow stage: each of
 * the set's rays walked for all of them at once (kernels/lanes.h), its
 * direction from the lanes' sincos, whose last bit may round otherwise than
 * one pixel's (on the four bench views at 16 rays, one pixel of 5.76
 * million differs from one pixel a work-item's, by one ray). */
#include "common.h"
#include "lanes.h"
#include "occlusion.h"

#define TB_GOLDEN_ANGLE 2.39996322972865332f /* pi (3 - sqrt 5) */

/* The rotation of pixel pix's direction set, in [0, 2 pi): a 32-bit integer
 * hash (lowbias32) of the pixel index, its top 24 bits. tests/test-ao.c
 * computes the same. */
float tb_ao_rotation(uint pix)
{
    uint x = pix;
    x ^= x >> 16;
    x *= 0x7feb352du;
    x ^= x >> 15;
    x *= 0x846ca68bu;
    x ^= x >> 16;
    return (float)(x >> 8) * (6.28318530717958648f / 16777216.0f);
}

kernel void ao(global const tb_zs *z, float zq, int W, int H, constant tb_frame *frame, int w, int h,
               global const tb_zs *mip, global const uint4 *levels, int nlev, float zmin, float zmax, float radius,
               global const float *depth, global const float *surf, global float *out)
{
    int px0 = (int)get_global_id(0) * TB_LANES, py = get_global_id(1);
    if (px0 >= w || py >= h) return;
    size_t npix = (size_t)w * h, row = (size_t)py * w;
    float isx = frame->cam.sb, isy = frame->cam.sf; /* 1/sx, 1/sy */
    int cw0 = W - 1, ch0 = H - 1;
    /* Per lane: the fraction's numerator (NaN on a miss); for the lanes whose
     * set is cast, its rotation and the normal's frame (n, t1, t2), found
     * lane by lane as for one pixel; then each ray of the set in lanes. */
    float unblocked[TB_LANES], rot[TB_LANES], fr[9][TB_LANES];
    int cast[TB_LANES];
    int nlive = min(w - px0, TB_LANES);
    float dp[TB_LANES];
    for (int l = 0; l < TB_LANES; l++) dp[l] = l < nlive ? depth[row + px0 + l] : INFINITY;
    lfloat dep = lload(0, dp);
    lint hit = dep < INFINITY;
    lstore(select((lfloat)(NAN), (lfloat)((float)TB_AO_N), hit), 0, unblocked);
    if (cw0 > 0 && ch0 > 0 && nlev > 0 && lany(hit)) {
        lrays r = lpixel_rays(frame, px0, py, w, h);
        tb_hit_start_l st = tb_hit_start_lanes(z, zq, W, cw0, ch0, frame, r, dep, hit, surf, row + px0, npix, zmin, zmax);
        float gxs[TB_LANES], gys[TB_LANES], rdx[TB_LANES], rdy[TB_LANES], rdz[TB_LANES];
        int hits[TB_LANES];
        lstore(st.gx, 0, gxs);
        lstore(st.gy, 0, gys);
        lstore(r.dx, 0, rdx);
        lstore(r.dy, 0, rdy);
        lstore(r.dz, 0, rdz);
        lstore(hit, 0, hits);
        for (int l = 0; l < TB_LANES; l++) {
            cast[l] = 0;
            rot[l] = 0.0f;
            for (int c = 0; c < 9; c++) fr[c][l] = 0.0f;
            if (!hits[l]) continue;
            float gx = gxs[l], gy = gys[l];
            /* The upward unit normal and a frame around it (Frisvad's, n.z > 0 always). */
            float inl = rsqrt(gx * gx + gy * gy + 1.0f);
            float nx = -gx * inl, ny = -gy * inl, nz = inl;
            float ka = 1.0f / (1.0f + nz), kb = -nx * ny * ka;
            float3 t1 = (float3)(1.0f - nx * nx * ka, kb, -nx), t2 = (float3)(kb, 1.0f - ny * ny * ka, -ny);
            float3 n = (float3)(nx, ny, nz);
            /* The ray's world direction: seeing the underside, the set is not cast. */
            float3 wd = (float3)(rdx[l] / isx, rdy[l] / isy, rdz[l]);
            if (dot(wd, n) < 0.0f) {
                cast[l] = 1;
                rot[l] = tb_ao_rotation((uint)(row + px0 + l));
                fr[0][l] = n.x, fr[1][l] = n.y, fr[2][l] = n.z;
                fr[3][l] = t1.x, fr[4][l] = t1.y, fr[5][l] = t1.z;
                fr[6][l] = t2.x, fr[7][l] = t2.y, fr[8][l] = t2.z;
            }
        }
        lint lcast = lload(0, cast) != 0;
        if (lany(lcast)) {
            lfloat lrot = lload(0, rot), lun = lload(0, unblocked);
            lfloat nx = lload(0, fr[0]), ny = lload(0, fr[1]), nz = lload(0, fr[2]);
            lfloat ax = lload(0, fr[3]), ay = lload(0, fr[4]), az = lload(0, fr[5]);
            lfloat bx = lload(0, fr[6]), by = lload(0, fr[7]), bz = lload(0, fr[8]);
            lfloat zlo = zmin - st.eps; /* the box's floor: a ray down onto ground at zmin
                                           reaches it before the walk ends, whatever the rounding */
            for (int k = 0; k < TB_AO_N; k++) {
                float uk = ((float)k + 0.5f) / (float)TB_AO_N;
                float rr = sqrt(uk), lz = sqrt(1.0f - uk);
                lfloat cs, sn = sincos((float)k * TB_GOLDEN_ANGLE + lrot, &cs);
                /* world, unit; then grid */
                lfloat dx = (rr * cs * ax + rr * sn * bx + lz * nx) * isx;
                lfloat dy = (rr * cs * ay + rr * sn * by + lz * ny) * isy;
                lfloat dz = rr * cs * az + rr * sn * bz + lz * nz;
                /* tb_ray_box against [0, cw0] x [0, ch0] x [zlo, zmax] */
                lfloat ix = linv_dir(dx), iy = linv_dir(dy), iz = linv_dir(dz);
                lfloat a0, b0, a1, b1;
                TB_CAT(tb_slab, TB_LANES)(st.ox, ix, 0.0f, (float)cw0, 1, &a0, &b0);
                TB_CAT(tb_slab, TB_LANES)(st.oy, iy, 0.0f, (float)ch0, 1, &a1, &b1);
                lfloat z0 = (zlo - st.oz) * iz, z1 = (zmax - st.oz) * iz;
                lfloat a2 = lmin(z0, z1), b2 = lmax(z0, z1);
                lint along = (fabs(iz) >= (lfloat)(1e30f)) & (st.oz >= zlo) & (st.oz <= (lfloat)(zmax));
                a2 = select(a2, (lfloat)(-INFINITY), along);
                b2 = select(b2, (lfloat)(INFINITY), along);
                lfloat tn = lmax(lmax(a0, a1), lmax(a2, (lfloat)(0.0f))), tf = lmin(lmin(b0, b1), b2);
                lint live = lcast & (tn <= tf);
                if (lany(live))
                    lun -= select((lfloat)(0.0f), (lfloat)(1.0f),
                                  tb_rays_blocked_l(z, zq, W, cw0, ch0, mip, levels, nlev, st.ox, st.oy, st.oz, dx, dy,
                                                    dz, lmin(tf, (lfloat)(radius)), live));
            }
            lstore(lun, 0, unblocked);
        }
    }
    for (int l = 0; l < TB_LANES && px0 + l < w; l++) out[row + px0 + l] = unblocked[l] / (float)TB_AO_N;
}
