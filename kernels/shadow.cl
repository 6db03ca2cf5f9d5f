/* The shadow stage: for every pixel the ray cast hit, whether the sun sees
 * the hit. Built only for --shadows (host/stages/shadow.c). Writes a float
 * mask: 1 lit, 0 in shadow, NaN where the primary ray missed. In shadow:
 *   - the sun at or below the horizon (sun.z <= 0): every hit;
 *   - the exact (level-0) patch at the hit facing away from it: n . sun <= 0
 *     with its upward normal (-hs/sx, -hq/sy, 1) there (the ray cast's
 *     surf gradient, up to rounding, when it hit level 0);
 *   - otherwise, the secondary ray from the hit towards the sun meeting the
 *     bilinear surface: an "any hit" walk of the max mipmap (levels from 1 up,
 *     as stored), each level-0 cell tested exactly.
 * The secondary ray starts at the hit's (u, v) on the exact, level-0 surface
 * (a hit on a coarser LOD level may lie below it) and eps above it
 * (docs/PRECISION.md, "Shadows"): eps = 1e-5 (max|z| + R (1 + |grad h|)) in
 * world units, R = t + |o.x| sx + |o.y| sy (t the hit's distance from its
 * ray's start o, grad h the world slope there): some 80 float ulps of what
 * the hit point's rounding scales with, so the hit's own patch (and a
 * neighbour across an edge it lies on) never shadows it by rounding. A ray
 * that, so lifted, touches or goes below the surface is blocked. One ray per work-item, like the C walk (kernels/raycast.cl). */
#include "common.h"

#define TB_Z(u, v) tb_zdec(z[(size_t)(v) * W + (u)], zq)

/* The cell of a level with cells of 2^m texels (n of them) holding x; on a
 * boundary, the one a ray going in direction dir enters (raycast.cl's). */
__attribute__((always_inline)) int tb_start_cell(float x, float dir, int m, int n)
{
    float cs = (float)(1 << m);
    int c = (int)floor(x / cs);
    if (dir < 0.0f && (float)c * cs == x) c--;
    return clamp(c, 0, n - 1);
}

/* Whether the ray o + t d meets the patch of level-0 cell (u0, v0) for t in
 * [t_in, t_out]: its height above the patch there is C + B t' + A t'^2
 * (t' = t - t_in, raycast.cl's cell-local form), blocked where its minimum
 * over the interval (the ends, or the vertex inside) is <= 0. A void cell
 * blocks nothing. */
__attribute__((always_inline)) int tb_cell_blocks(global const tb_zs *z, float zq, int W, int u0, int v0, float3 o,
                                                  float3 d, float t_in, float t_out)
{
    float h00 = TB_Z(u0, v0), h10 = TB_Z(u0 + 1, v0), h01 = TB_Z(u0, v0 + 1), h11 = TB_Z(u0 + 1, v0 + 1);
    if (isnan(h00) || isnan(h10) || isnan(h01) || isnan(h11)) return 0;
    float hmax = fmax(fmax(h00, h10), fmax(h01, h11));
    if (o.z + t_in * d.z > hmax) return 0; /* d.z > 0: above the cell's highest corner throughout */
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

/* Any hit of o + t d (d.z > 0, o inside the footprint) before t_end: the
 * max mipmap walked per ray as tb_walk_maxmip does, without a level map: a
 * node the ray passes above (its max height below the ray's lowest point
 * over the node, by more than rounding) is skipped, any other is descended
 * down to level 0, where the cells are tested. */
int tb_sun_blocked(global const tb_zs *z, float zq, int W, int cw0, int ch0, global const tb_zs *mip,
                   global const uint4 *levels, int nlev, float3 o, float3 d, float t_end)
{
    /* From level 0: the ray starts on the surface, where a descent from the
     * root would reach level 0 anyway; it climbs as it leaves nodes. */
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
            float z_lo = o.z + t * d.z;
            float tol = 4.0f * FLT_EPSILON * (fabs(o.z) + fabs(t * d.z) + fabs(M));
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
        /* The exact boundary on the crossed axis, the other clamped into the
         * node just left (docs/PRECISION.md, "Boundaries recomputed"). */
        px = step_u ? (float)crossed : clamp(o.x + t_out * d.x, (float)u0, (float)u1);
        py = step_u ? clamp(o.y + t_out * d.y, (float)v0, (float)v1) : (float)crossed;
        t = t_out;
        if (k < top && !(crossed & ((2 << k) - 1))) k++;
    }
    return 0;
}

kernel void shadow(global const tb_zs *z, float zq, int W, int H, constant tb_frame *frame, int w, int h,
                   global const tb_zs *mip, global const uint4 *levels, int nlev, float zmin, float zmax,
                   global const float *depth, global const float *surf, global float *mask)
{
    int px = get_global_id(0), py = get_global_id(1);
    if (px >= w || py >= h) return;
    size_t npix = (size_t)w * h, pix = (size_t)py * w + px;
    float dep = depth[pix];
    if (!(dep < INFINITY)) {
        mask[pix] = NAN;
        return;
    }
    float4 sun = frame->sun;
    float isx = frame->cam.sb, isy = frame->cam.sf; /* 1/sx, 1/sy */
    int cw0 = W - 1, ch0 = H - 1, lit = sun.z > 0.0f;
    if (lit && cw0 > 0 && ch0 > 0 && nlev > 0) {
        tb_ray r = tb_pixel_ray(frame, px, py, w, h);
        float th = dep - r.t0;
        float u = clamp(r.o.x + th * r.d.x, 0.0f, (float)cw0), v = clamp(r.o.y + th * r.d.y, 0.0f, (float)ch0);
        /* The start and its normal on the exact (level-0) surface: a hit on
         * a coarser LOD level can lie below it, and would shadow itself. */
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
        lit = sun.z - gx * sun.x - gy * sun.y > 0.0f; /* n . sun > 0, n = (-gx, -gy, 1) unnormalised */
        float reach = fabs(th) + fabs(r.o.x) / isx + fabs(r.o.y) / isy; /* what the hit's rounding scales with */
        float eps = 1e-5f * (fmax(fabs(zmin), fabs(zmax)) + reach * (1.0f + sqrt(gx * gx + gy * gy)));
        float3 o = (float3)(u, v, z0 + eps);
        float3 d = (float3)(sun.x * isx, sun.y * isy, sun.z);
        /* Where the ray leaves the terrain box: above zmax nothing blocks it. */
        float tb0, tb1;
        if (lit && o.z <= zmax &&
            tb_ray_box(o, tb_inv_dir(d), (float3)(0.0f, 0.0f, zmin), (float3)((float)cw0, (float)ch0, zmax), &tb0,
                       &tb1))
            lit = !tb_sun_blocked(z, zq, W, cw0, ch0, mip, levels, nlev, o, d, tb1);
    }
    mask[pix] = lit ? 1.0f : 0.0f;
}
