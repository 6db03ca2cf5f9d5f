/* The ray cast: from a start point, walk the cells along the ray with a 2D
 * DDA and intersect each cell's bilinear patch exactly (docs/DESIGN.md).
 * TB_START_AT_ROOT = 1 is method B: start at the terrain box, every cell at
 * level 0. 0 is method A: start at the pixel's first box; each region is
 * walked at the level of the leaf covering it (the frame's level map), so a
 * ray that leaves its box goes on at the level of each box it passes. */
#include "common.h"

#ifndef TB_START_AT_ROOT
#define TB_START_AT_ROOT 0
#endif

/* The cell of a level with cells of 2^m texels (n of them) holding x; on a
 * boundary, the one a ray going in direction dir enters. */
int tb_start_cell(float x, float dir, int m, int n)
{
    float cs = (float)(1 << m);
    int c = (int)floor(x / cs);
    if (dir < 0.0f && (float)c * cs == x) c--;
    return clamp(c, 0, n - 1);
}

/* Sample (u, v) of the device DEM (row v = 0 south). */
#define TB_Z(u, v) z[(size_t)(v) * W + (u)]

/* Smallest root of A t^2 + B t + C in [0, tmax] given that one exists there
 * (the caller saw a sign change); the cancellation-free form needs no special
 * case for A = 0. The secant fallback covers roots lost to rounding. */
float tb_first_root(float A, float B, float C, float tmax, float fa, float fb)
{
    float disc = fmax(B * B - 4.0f * A * C, 0.0f);
    float qq = -0.5f * (B + copysign(sqrt(disc), B));
    float r1 = qq != 0.0f ? C / qq : INFINITY;
    float r2 = A != 0.0f ? qq / A : INFINITY;
    float tol = 1e-5f * tmax;
    float best = INFINITY;
    if (r1 >= -tol && r1 <= tmax + tol) best = r1;
    if (r2 >= -tol && r2 <= tmax + tol) best = fmin(best, r2);
    if (best == INFINITY) best = fa / (fa - fb) * tmax;
    return clamp(best, 0.0f, tmax);
}

kernel void raycast(global const float *z, int W, int H, float16 cam, int w, int h,
                    global const int *entry_box, global const float *entry_t,
                    global const int *levelmap, int map_w, int ltau,
                    float zmin, float zmax,
                    float4 sun, float sx, float sy,
                    global uchar4 *colour, global float *depth, global uint *steps)
{
    int px = get_global_id(0), py = get_global_id(1);
    if (px >= w || py >= h) return;
    size_t pix = (size_t)py * w + px;
    float3 o = cam.s012, d = tb_pixel_dir(cam, px, py, w, h);
    float3 dw = normalize((float3)(d.x * sx, d.y * sy, d.z)); /* world direction */

    float t_hit = INFINITY, hs = 0, hq = 0, cell_w = 1, cell_h = 1;
    uint nsteps = 0;
    float tb0, tb1;
    int cw0 = W - 1, ch0 = H - 1;
    int have_box = cw0 > 0 && ch0 > 0 &&
                   tb_ray_box(o, tb_inv_dir(d), (float3)(0.0f, 0.0f, zmin),
                              (float3)((float)cw0, (float)ch0, zmax), &tb0, &tb1);
#if TB_START_AT_ROOT
    float t_start = tb0;
#else
    int b = entry_box[pix];
    have_box = have_box && b >= 0;
    float t_start = have_box ? fmax(entry_t[pix], tb0) : 0.0f;
#endif
    if (have_box) {
        float3 p = o + t_start * d;
        int su = d.x > 0.0f ? 1 : -1, sv = d.y > 0.0f ? 1 : -1;
        float iu = 1.0f / d.x, iv = 1.0f / d.y;
        /* The level of the region at p: -1 (no leaf: culled or void) is
         * walked as one empty cell per block. */
#if TB_START_AT_ROOT
        int m = 0, skip = 0;
#else
        int map_h = ((ch0 - 1) >> ltau) + 1;
        int m = levelmap[tb_start_cell(p.y, d.y, ltau, map_h) * map_w + tb_start_cell(p.x, d.x, ltau, map_w)];
        int skip = m < 0;
        if (skip) m = ltau;
#endif
        int na = ((cw0 - 1) >> m) + 1, nb = ((ch0 - 1) >> m) + 1;
        int a = tb_start_cell(p.x, d.x, m, na), c = tb_start_cell(p.y, d.y, m, nb);
        float t_in = t_start, f_prev = 0.0f;
        int have_prev = 0;
        /* Each step enters a new cell, at least as large as a level-0 cell,
         * or re-levels in place once: a bound no correct walk reaches. */
        uint max_steps = (uint)(2 * (cw0 + ch0) + 4);
        while (nsteps < max_steps) {
            nsteps++;
            int u0 = a << m, u1 = min((a + 1) << m, cw0);
            int v0 = c << m, v1 = min((c + 1) << m, ch0);
            /* Exit of this cell: the next u or v boundary, or the terrain box. */
            float tu = d.x == 0.0f ? INFINITY : ((float)(d.x > 0.0f ? u1 : u0) - o.x) * iu;
            float tv = d.y == 0.0f ? INFINITY : ((float)(d.y > 0.0f ? v1 : v0) - o.y) * iv;
            float t_out = fmin(fmin(tu, tv), tb1);
            t_out = fmax(t_out, t_in);

            float h00 = TB_Z(u0, v0), h10 = TB_Z(u1, v0), h01 = TB_Z(u0, v1), h11 = TB_Z(u1, v1);
            float hmax = fmax(fmax(h00, h10), fmax(h01, h11)), hmin = fmin(fmin(h00, h10), fmin(h01, h11));
            float z_in = o.z + t_in * d.z, z_out = o.z + t_out * d.z;
            /* Rounding of o.z + t d.z and of the heights: a sign within tol of
             * zero is not trusted (see the end-of-ray cases below). */
            float tol = 4e-6f * (fabs(o.z) + fabs(t_in * d.z) + fmax(fabs(hmax), fabs(hmin)));
            int last = t_out >= tb1;
            if (skip || isnan(h00) || isnan(h10) || isnan(h01) || isnan(h11)) {
                have_prev = 0; /* a hole: the sign of the last cell does not carry */
            } else if ((fmin(z_in, z_out) - hmax > tol && !(have_prev && f_prev < 0.0f)) ||
                       (hmin - fmax(z_in, z_out) > tol && !(have_prev && f_prev >= 0.0f))) {
                /* The patch lies between its lowest and highest corner: a ray
                 * clear of that range over the whole cell, on the side it was
                 * on, cannot meet it. This is most cells, so the quadratic
                 * below is the rare path. */
                f_prev = z_out - (z_out > hmax ? hmax : hmin);
                have_prev = 1;
            } else {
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
                /* A hit at the cell's entry when: the ray starts on the
                 * surface; or, in its first cell, it is within rounding of
                 * it (a surface lying on a box face, like flat sea at a box's
                 * max, gives f = +-rounding); or the sign carried from the
                 * previous cell's exit differs from this cell's. Across a
                 * shared edge of one level the two agree up to rounding, so
                 * no ray slips between patches; where regions of two levels
                 * meet, it is the wall that closes the crack between them. */
                if (C == 0.0f || (nsteps == 1 && fabs(C) <= tol) || (have_prev && (f_prev < 0.0f) != (C < 0.0f))) {
                    root = 0.0f;
                } else if ((C < 0.0f) != (fb < 0.0f) || fb == 0.0f) {
                    root = tb_first_root(A, B, C, L, C, fb);
                } else if ((B < 0.0f) != (B + 2.0f * A * L < 0.0f)) {
                    /* Same sign at both ends but the slope changes sign: the
                     * ray may dip through the patch and back around the
                     * quadratic's vertex. */
                    float tvx = -B / (2.0f * A);
                    float fv = C + tvx * (B + tvx * A);
                    if ((fv < 0.0f) != (C < 0.0f) || fv == 0.0f) root = tb_first_root(A, B, C, tvx, C, fv);
                }
                if (root < 0.0f && last && fabs(fb) <= tol) root = L;
                if (root >= 0.0f) {
                    t_hit = t_in + root;
                    float s = s0 + root * ds, qh = q0 + root * dq;
                    hs = (bb + ee * qh) / wu;
                    hq = (cc + ee * s) / wv;
                    break;
                }
                f_prev = fb;
                have_prev = 1;
            }
            if (t_out >= tb1) break;
            int step_u = tu <= tv;
            if (step_u) a += su; else c += sv;
            if (a < 0 || a >= na || c < 0 || c >= nb) break;
#if !TB_START_AT_ROOT
            /* Only a boundary on a multiple of tau can lead into another
             * block. The block being entered comes from the exact boundary
             * just crossed on one axis and the ray's position on the other. */
            int crossed = step_u ? (d.x > 0.0f ? u1 : u0) : (d.y > 0.0f ? v1 : v0);
            if (crossed & ((1 << ltau) - 1)) {
                t_in = t_out;
                continue;
            }
            float px = step_u ? (float)crossed : o.x + t_out * d.x;
            float py = step_u ? o.y + t_out * d.y : (float)crossed;
            int mn = levelmap[tb_start_cell(py, d.y, ltau, map_h) * map_w + tb_start_cell(px, d.x, ltau, map_w)];
            int skip_n = mn < 0;
            if (skip_n) mn = ltau;
            if (mn != m || skip_n != skip) {
                /* A region of another level: find the cell of that level. */
                m = mn;
                skip = skip_n;
                na = ((cw0 - 1) >> m) + 1;
                nb = ((ch0 - 1) >> m) + 1;
                a = tb_start_cell(px, d.x, m, na);
                c = tb_start_cell(py, d.y, m, nb);
            }
#endif
            t_in = t_out;
        }
    }

    float3 rgb;
    if (t_hit < INFINITY) {
        float3 n = normalize((float3)(-hs / sx, -hq / sy, 1.0f));
        if (dot(n, dw) > 0.0f) n = -n; /* two-sided: light the side we see */
        float zh = o.z + t_hit * d.z;
        float e = zmax > zmin ? clamp((zh - zmin) / (zmax - zmin), 0.0f, 1.0f) : 0.5f;
        float3 lowc = (float3)(0.23f, 0.38f, 0.17f), midc = (float3)(0.48f, 0.42f, 0.28f);
        float3 rock = (float3)(0.55f, 0.53f, 0.50f), snow = (float3)(0.95f, 0.95f, 0.97f);
        float3 base = e < 0.4f ? mix(lowc, midc, e / 0.4f)
                    : e < 0.75f ? mix(midc, rock, (e - 0.4f) / 0.35f)
                    : mix(rock, snow, (e - 0.75f) / 0.25f);
        float lambert = fmax(dot(n, sun.xyz), 0.0f);
        rgb = base * (0.25f + 0.75f * lambert);
    } else {
        float k = clamp(dw.z, 0.0f, 1.0f);
        rgb = mix((float3)(0.78f, 0.86f, 0.94f), (float3)(0.36f, 0.55f, 0.84f), k);
    }
    /* +0.5 and truncation: an explicit rounding mode (_rte) is slow on CPUs. */
    colour[pix] = convert_uchar4_sat((float4)(rgb * 255.0f + 0.5f, 255.0f));
    depth[pix] = t_hit;
    steps[pix] = nsteps;
}
