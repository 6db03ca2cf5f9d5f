/* Kernels only the microbenchmarks (bench/micro.c) use: the bounds the real
 * kernels are judged against. mb_copy is the memory-bandwidth limit for the
 * mipmap reduction; mb_cell_test is the floor of a ray: its set-up and one
 * cell test, so a full ray cast can be stated as a multiple of it. */
#include "common.h"

/* A plain device copy: 16 bytes read and 16 written per work-item, nothing
 * else, so its bytes per second are what the memory system gives a kernel. */
kernel void mb_copy(global const float4 *src, global float4 *dst, uint n)
{
    uint i = get_global_id(0);
    if (i < n) dst[i] = src[i];
}

/* The floor of the ray cast. Per pixel: the set-up of kernels/raycast.cl
 * (the pixel's ray, the slab test against the terrain box), then ONE exact
 * bilinear patch test of one level-0 cell: its 4 height loads and the
 * quadratic, always solved (no cull). The cell is the one holding the ray's
 * point at near_t[pix] (the host passes the plain cast's depth, so for a hit
 * pixel it is the hit cell and out reproduces the depth: that is how the
 * result is checked), or at the terrain-box entry where near_t is infinite.
 * Writes the hit t, +inf if the ray does not meet the patch in that cell. No
 * DDA, sign carry between cells, shading or step count: those are the ray
 * cast's own work, which is what the floor is the measure of. Sixteen pixels
 * of a row per work-item in float16 lanes with gathered heights, as the lane
 * walks of A and B run (raycast_lanes), so that it is their floor. */
kernel void mb_cell_test(global const tb_zs *z, float zq, int W, int H, constant tb_frame *frame, int w, int h,
                         global const float *near_t, float zmin, float zmax, global float *out)
{
    int px0 = 16 * (int)get_global_id(0), py = get_global_id(1);
    if (px0 >= w || py >= h) return;
    size_t at = (size_t)py * w + px0;
    int nlive = min(w - px0, 16);
    tb_rays16 r = tb_pixel_rays16(frame, px0, py, w, h);
    float16 ix = tb_inv_dir16(r.dx), iy = tb_inv_dir16(r.dy), iz = tb_inv_dir16(r.dz);
    int cw0 = W - 1, ch0 = H - 1;
    float16 tb0, tb1;
    int16 in_box = tb_ray_box16(r, ix, iy, iz, (float3)(0.0f, 0.0f, zmin), (float3)((float)cw0, (float)ch0, zmax), 1,
                                &tb0, &tb1);
    float nt[16];
    for (int i = 0; i < 16; i++) nt[i] = i < nlive ? near_t[at + i] : INFINITY;
    float16 tn = vload16(0, nt) - r.t0; /* a depth, from the eye */
    float16 tp = select(select((float16)(0.0f), tb0, in_box), tn, tn < INFINITY);
    int16 a = clamp(convert_int16(floor(r.ox + tp * r.dx)), 0, cw0 - 1);
    int16 c = clamp(convert_int16(floor(r.oy + tp * r.dy)), 0, ch0 - 1);

    /* The cell's t-interval: its column clipped to the terrain's z range, as
     * the DDA's interval is clipped by the terrain box. A ray that misses the
     * column gets an empty one. */
    float16 fa = convert_float16(a), fc = convert_float16(c);
    float16 t0x = (fa - r.ox) * ix, t1x = (fa + 1.0f - r.ox) * ix;
    float16 t0y = (fc - r.oy) * iy, t1y = (fc + 1.0f - r.oy) * iy;
    float16 t0z = (zmin - r.oz) * iz, t1z = (zmax - r.oz) * iz;
    float16 t_in = fmax(fmax(fmin(t0x, t1x), fmin(t0y, t1y)), fmax(fmin(t0z, t1z), 0.0f));
    float16 t_out = fmax(fmin(fmin(fmax(t0x, t1x), fmax(t0y, t1y)), fmax(t0z, t1z)), t_in);

    long16 s00 = convert_long16(c) * W + convert_long16(a);
    long16 s10 = s00 + 1, s01 = s00 + W, s11 = s00 + W + 1;
    float16 h00 = TB_ZDECN(16, TB_GATHER16(tb_zs, z, s00), zq), h10 = TB_ZDECN(16, TB_GATHER16(tb_zs, z, s10), zq);
    float16 h01 = TB_ZDECN(16, TB_GATHER16(tb_zs, z, s01), zq), h11 = TB_ZDECN(16, TB_GATHER16(tb_zs, z, s11), zq);
    float16 qx = r.ox + t_in * r.dx, qy = r.oy + t_in * r.dy, qz = r.oz + t_in * r.dz;
    float16 s0 = qx - fa, q0 = qy - fc;
    float16 bb = h10 - h00, cc = h01 - h00, ee = h00 - h10 - h01 + h11;
    /* Height above the patch along the ray: C + B t' + A t'^2 (raycast.cl
     * with cells one texel wide). */
    float16 C = qz - (h00 + bb * s0 + cc * q0 + ee * s0 * q0);
    float16 B = r.dz - (bb * r.dx + cc * r.dy + ee * (s0 * r.dy + q0 * r.dx));
    float16 A = -ee * r.dx * r.dy;
    float16 L = t_out - t_in;
    float16 fb = C + L * (B + L * A);
    /* As in raycast.cl: a sign change is a crossing; the same sign at both
     * ends with the slope changing sign means a grazing ray may dip through
     * the patch and back (the vertex case); and an end within rounding of
     * the surface is a hit, since this cell is both the ray's first and its
     * last (a surface on a box face, like flat sea at the DEM's minimum). The
     * root is solved for every pixel, so every pixel pays one full test. */
    float16 hmax = fmax(fmax(h00, h10), fmax(h01, h11)), hmin = fmin(fmin(h00, h10), fmin(h01, h11));
    float16 tol = 4.0f * FLT_EPSILON * (fabs(r.oz) + fabs(t_in * r.dz) + fmax(fabs(hmax), fabs(hmin)));
    int16 crosses = (C < 0.0f) != (fb < 0.0f) || fb == 0.0f;
    float16 tvx = -B / (2.0f * A);
    float16 fv = C + tvx * (B + tvx * A);
    int16 dips = !crosses && (B < 0.0f) != (B + 2.0f * A * L < 0.0f) && ((fv < 0.0f) != (C < 0.0f) || fv == 0.0f);
    float16 rt = tb_first_root16(A, B, C, select(tvx, L, crosses), C, select(fv, fb, crosses));
    float16 root = select(select((float16)(-1.0f), rt, crosses || dips), (float16)(0.0f), fabs(C) <= tol);
    root = select(root, L, root < 0.0f && fabs(fb) <= tol);
    int16 hole = isnan(h00) || isnan(h10) || isnan(h01) || isnan(h11);
    float res[16];
    vstore16(select((float16)(INFINITY), r.t0 + (t_in + root), root >= 0.0f && !hole), 0, res);
    for (int i = 0; i < nlive; i++) out[at + i] = res[i];
}
