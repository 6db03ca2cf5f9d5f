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
 * cast's own work, which is what the floor is the measure of. */
kernel void mb_cell_test(global const float *z, int W, int H, constant tb_frame *frame, int w, int h,
                         global const float *near_t, float zmin, float zmax, global float *out)
{
    int px = get_global_id(0), py = get_global_id(1);
    if (px >= w || py >= h) return;
    size_t pix = (size_t)py * w + px;
    tb_ray ray = tb_pixel_ray(frame, px, py, w, h);
    float3 o = ray.o, d = ray.d, inv = tb_inv_dir(d);
    int cw0 = W - 1, ch0 = H - 1;
    float tb0, tb1;
    int in_box = tb_ray_box(o, inv, (float3)(0.0f, 0.0f, zmin), (float3)((float)cw0, (float)ch0, zmax), &tb0, &tb1);
    float tn = near_t[pix] - ray.t0; /* a depth, from the eye */
    float3 p = o + (tn < INFINITY ? tn : in_box ? tb0 : 0.0f) * d;
    int a = clamp((int)floor(p.x), 0, cw0 - 1), c = clamp((int)floor(p.y), 0, ch0 - 1);

    /* The cell's t-interval: its column clipped to the terrain's z range, as
     * the DDA's interval is clipped by the terrain box. A ray that misses the
     * column gets an empty one. */
    float t_in, t_out;
    tb_ray_box(o, inv, (float3)((float)a, (float)c, zmin), (float3)((float)(a + 1), (float)(c + 1), zmax),
               &t_in, &t_out);
    t_out = fmax(t_out, t_in);

    size_t s00 = (size_t)c * W + a;
    float h00 = z[s00], h10 = z[s00 + 1], h01 = z[s00 + W], h11 = z[s00 + W + 1];
    float3 q = o + t_in * d;
    float s0 = q.x - (float)a, q0 = q.y - (float)c;
    float bb = h10 - h00, cc = h01 - h00, ee = h00 - h10 - h01 + h11;
    /* Height above the patch along the ray: C + B t' + A t'^2 (raycast.cl
     * with cells one texel wide). */
    float C = q.z - (h00 + bb * s0 + cc * q0 + ee * s0 * q0);
    float B = d.z - (bb * d.x + cc * d.y + ee * (s0 * d.y + q0 * d.x));
    float A = -ee * d.x * d.y;
    float L = t_out - t_in;
    float fb = C + L * (B + L * A);
    /* As in raycast.cl: a sign change is a crossing; the same sign at both
     * ends with the slope changing sign means a grazing ray may dip through
     * the patch and back (the vertex case); and an end within rounding of
     * the surface is a hit, since this cell is both the ray's first and its
     * last (a surface on a box face, like flat sea at the DEM's minimum). The
     * root is solved for every pixel, so every pixel pays one full test. */
    float hmax = fmax(fmax(h00, h10), fmax(h01, h11)), hmin = fmin(fmin(h00, h10), fmin(h01, h11));
    float tol = 4.0f * FLT_EPSILON * (fabs(o.z) + fabs(t_in * d.z) + fmax(fabs(hmax), fabs(hmin)));
    float r = tb_first_root(A, B, C, L, C, fb);
    float root = fabs(C) <= tol ? 0.0f : ((C < 0.0f) != (fb < 0.0f) || fb == 0.0f) ? r : -1.0f;
    if (root < 0.0f && (B < 0.0f) != (B + 2.0f * A * L < 0.0f)) {
        float tvx = -B / (2.0f * A);
        float fv = C + tvx * (B + tvx * A);
        if ((fv < 0.0f) != (C < 0.0f) || fv == 0.0f) root = tb_first_root(A, B, C, tvx, C, fv);
    }
    if (root < 0.0f && fabs(fb) <= tol) root = L;
    int hole = isnan(h00) || isnan(h10) || isnan(h01) || isnan(h11);
    out[pix] = root >= 0.0f && !hole ? ray.t0 + (t_in + root) : INFINITY;
}
