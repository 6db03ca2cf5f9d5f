/* The ambient-occlusion stage: for every pixel the ray cast hit, the
 * fraction of N rays over the hemisphere around the surface's normal that
 * leave it unblocked within a world distance R. Built only for --ao N
 * (host/stages/ao.c), with -DTB_AO_N=N. Writes a float per pixel in [0, 1],
 * NaN where the primary ray missed.
 *   - The start and normal are the exact (level-0) patch's at the hit, the
 *     start lifted eps above it: the shadow stage's rule (kernels/shadow.cl,
 *     docs/PRECISION.md "Shadows").
 *   - Directions: a cosine-weighted Fibonacci set in the normal's frame,
 *     ray k at u_k = (k + 0.5) / N, radius sqrt(u_k) on the unit disc,
 *     angle k * golden angle + rot, lifted to the hemisphere (z = sqrt(1 -
 *     u_k)); rot is a hash of the pixel index (tb_ao_rotation), so the
 *     pattern differs between neighbours but every run gives the same image.
 *     Fraction unoccluded of a cosine-weighted set: the cosine-weighted AO.
 *   - Each ray: an any-hit walk of the max mipmap as the shadow stage's, but
 *     for rays going down as well (a hemisphere on a slope dips below the
 *     horizontal), ending at R or where it leaves the footprint or the
 *     terrain box (unblocked), whose floor is lowered by eps so that a ray
 *     down onto ground at the DEM's lowest height meets it.
 *   - A hit whose visible side is the underside (an eye below the surface)
 *     gets 1: the set is cast over the upper side only.
 * One pixel per work-item, like the shadow stage. */
#include "common.h"

#define TB_Z(u, v) tb_zdec(z[(size_t)(v) * W + (u)], zq)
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

/* The cell of a level with cells of 2^m texels (n of them) holding x; on a
 * boundary, the one a ray going in direction dir enters (raycast.cl's). */
__attribute__((always_inline)) int tb_start_cell(float x, float dir, int m, int n)
{
    float cs = (float)(1 << m);
    int c = (int)floor(x / cs);
    if (dir < 0.0f && (float)c * cs == x) c--;
    return clamp(c, 0, n - 1);
}

/* Whether o + t d meets the patch of level-0 cell (u0, v0) for t in [t_in,
 * t_out]: shadow.cl's test, its early out taking the ray's lower end, since
 * d.z may be negative here. */
__attribute__((always_inline)) int tb_cell_blocks(global const tb_zs *z, float zq, int W, int u0, int v0, float3 o,
                                                  float3 d, float t_in, float t_out)
{
    float h00 = TB_Z(u0, v0), h10 = TB_Z(u0 + 1, v0), h01 = TB_Z(u0, v0 + 1), h11 = TB_Z(u0 + 1, v0 + 1);
    if (isnan(h00) || isnan(h10) || isnan(h01) || isnan(h11)) return 0;
    float hmax = fmax(fmax(h00, h10), fmax(h01, h11));
    if (fmin(o.z + t_in * d.z, o.z + t_out * d.z) > hmax) return 0; /* above the cell's highest corner throughout */
    float3 q = o + t_in * d;
    float s0 = q.x - (float)u0, q0 = q.y - (float)v0;
    float bb = h10 - h00, cc = h01 - h00, ee = h00 - h10 - h01 + h11;
    float C = q.z - (h00 + bb * s0 + cc * q0 + ee * s0 * q0);
    float B = d.z - (bb * d.x + cc * d.y + ee * (s0 * d.y + q0 * d.x));
    float A = -ee * d.x * d.y;
    float L = t_out - t_in;
    float fb = C + L * (B + L * A);
    if (C <= 0.0f || fb <= 0.0f) return 1;
    if ((B < 0.0f) != (B + 2.0f * A * L < 0.0f)) {
        float tv = -B / (2.0f * A);
        if (C + tv * (B + tv * A) <= 0.0f) return 1;
    }
    return 0;
}

/* Any hit of o + t d (o inside the footprint, either sign of d.z) before
 * t_end: shadow.cl's tb_sun_blocked, a node skipped when the ray's lower end
 * over it clears the node's max height. */
int tb_ao_blocked(global const tb_zs *z, float zq, int W, int cw0, int ch0, global const tb_zs *mip,
                  global const uint4 *levels, int nlev, float3 o, float3 d, float t_end)
{
    int top = nlev - 1, k = 0;
    float iu = 1.0f / d.x, iv = 1.0f / d.y;
    float t = 0.0f, px = o.x, py = o.y;
    uint max_steps = (uint)((cw0 + ch0 + 4) * (top + 2));
    for (uint n = 0; n < max_steps; n++) {
        uint4 lv = levels[k];
        int i = tb_start_cell(px, d.x, k, (int)lv.y), j = tb_start_cell(py, d.y, k, (int)lv.z);
        int u0 = i << k, u1 = min((i + 1) << k, cw0), v0 = j << k, v1 = min((j + 1) << k, ch0);
        float tu = d.x == 0.0f ? INFINITY : ((float)(d.x > 0.0f ? u1 : u0) - o.x) * iu;
        float tv = d.y == 0.0f ? INFINITY : ((float)(d.y > 0.0f ? v1 : v0) - o.y) * iv;
        float t_out = fmax(fmin(fmin(tu, tv), t_end), t);
        int last = t_out >= t_end;
        if (k > 0) {
            float M = tb_mipdec(mip[lv.x + (uint)j * lv.y + (uint)i], zq);
            float z_lo = o.z + fmin(t * d.z, t_out * d.z);
            float tol = 4.0f * FLT_EPSILON * (fabs(o.z) + fmax(fabs(t * d.z), fabs(t_out * d.z)) + fabs(M));
            if (!(z_lo - M > tol)) { /* the ray may meet something inside: look closer (-inf: all void, skipped) */
                if (M != -INFINITY) {
                    k--;
                    continue;
                }
            }
        } else if (tb_cell_blocks(z, zq, W, u0, v0, o, d, t, t_out)) {
            return 1;
        }
        if (last) break;
        int step_u = tu <= tv;
        int crossed = step_u ? (d.x > 0.0f ? u1 : u0) : (d.y > 0.0f ? v1 : v0);
        if (step_u ? (d.x > 0.0f ? u1 >= cw0 : u0 <= 0) : (d.y > 0.0f ? v1 >= ch0 : v0 <= 0)) break;
        /* The exact boundary on the crossed axis (docs/PRECISION.md, "Boundaries recomputed"). */
        px = step_u ? (float)crossed : clamp(o.x + t_out * d.x, (float)u0, (float)u1);
        py = step_u ? clamp(o.y + t_out * d.y, (float)v0, (float)v1) : (float)crossed;
        t = t_out;
        if (k < top && !(crossed & ((2 << k) - 1))) k++;
    }
    return 0;
}

kernel void ao(global const tb_zs *z, float zq, int W, int H, constant tb_frame *frame, int w, int h,
               global const tb_zs *mip, global const uint4 *levels, int nlev, float zmin, float zmax, float radius,
               global const float *depth, global const float *surf, global float *out)
{
    int px = get_global_id(0), py = get_global_id(1);
    if (px >= w || py >= h) return;
    size_t npix = (size_t)w * h, pix = (size_t)py * w + px;
    float dep = depth[pix];
    if (!(dep < INFINITY)) {
        out[pix] = NAN;
        return;
    }
    float isx = frame->cam.sb, isy = frame->cam.sf; /* 1/sx, 1/sy */
    int cw0 = W - 1, ch0 = H - 1;
    float unblocked = (float)TB_AO_N;
    if (cw0 > 0 && ch0 > 0 && nlev > 0) {
        tb_ray r = tb_pixel_ray(frame, px, py, w, h);
        float th = dep - r.t0;
        float u = clamp(r.o.x + th * r.d.x, 0.0f, (float)cw0), v = clamp(r.o.y + th * r.d.y, 0.0f, (float)ch0);
        /* The start and its normal on the exact (level-0) surface (shadow.cl). */
        int a = min((int)u, cw0 - 1), c = min((int)v, ch0 - 1);
        float s = u - (float)a, q = v - (float)c;
        float h00 = TB_Z(a, c), h10 = TB_Z(a + 1, c), h01 = TB_Z(a, c + 1), h11 = TB_Z(a + 1, c + 1);
        float z0 = (h00 * (1.0f - s) + h10 * s) * (1.0f - q) + (h01 * (1.0f - s) + h11 * s) * q;
        float hs = (h10 - h00) * (1.0f - q) + (h11 - h01) * q, hq = (h01 - h00) * (1.0f - s) + (h11 - h10) * s;
        if (isnan(z0)) { /* an LOD hit over a void cell: the hit's own surface */
            z0 = surf[pix];
            hs = surf[npix + pix];
            hq = surf[2 * npix + pix];
        }
        float gx = hs * isx, gy = hq * isy; /* world slope */
        float reach = fabs(th) + fabs(r.o.x) / isx + fabs(r.o.y) / isy;
        float eps = 1e-5f * (fmax(fabs(zmin), fabs(zmax)) + reach * (1.0f + sqrt(gx * gx + gy * gy)));
        /* The upward unit normal and a frame around it (Frisvad's, n.z > 0 always). */
        float inl = rsqrt(gx * gx + gy * gy + 1.0f);
        float nx = -gx * inl, ny = -gy * inl, nz = inl;
        float ka = 1.0f / (1.0f + nz), kb = -nx * ny * ka;
        float3 t1 = (float3)(1.0f - nx * nx * ka, kb, -nx), t2 = (float3)(kb, 1.0f - ny * ny * ka, -ny);
        float3 n = (float3)(nx, ny, nz);
        /* The ray's world direction: seeing the underside, the set is not cast. */
        float3 wd = (float3)(r.d.x / isx, r.d.y / isy, r.d.z);
        if (dot(wd, n) < 0.0f) {
            float3 o = (float3)(u, v, z0 + eps);
            float rot = tb_ao_rotation((uint)pix);
            for (int k = 0; k < TB_AO_N; k++) {
                float uk = ((float)k + 0.5f) / (float)TB_AO_N;
                float rr = sqrt(uk), lz = sqrt(1.0f - uk);
                float cs, sn = sincos((float)k * TB_GOLDEN_ANGLE + rot, &cs);
                float3 dw = rr * cs * t1 + rr * sn * t2 + lz * n; /* world, unit */
                float3 d = (float3)(dw.x * isx, dw.y * isy, dw.z);
                float tb0, tb1;
                /* The box's floor eps below zmin: a ray down onto ground at zmin
                 * reaches it before the walk ends, whatever the rounding. */
                if (tb_ray_box(o, tb_inv_dir(d), (float3)(0.0f, 0.0f, zmin - eps), (float3)((float)cw0, (float)ch0, zmax),
                               &tb0, &tb1) &&
                    tb_ao_blocked(z, zq, W, cw0, ch0, mip, levels, nlev, o, d, fmin(tb1, radius)))
                    unblocked -= 1.0f;
            }
        }
    }
    out[pix] = unblocked / (float)TB_AO_N;
}
