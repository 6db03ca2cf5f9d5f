/* The ray cast: walk the cells along a ray and intersect each cell's
 * bilinear patch exactly (docs/DESIGN.md). TB_METHOD picks the walk:
 *   TB_BOXES  (A) from the pixel's first box, each region at its leaf's level
 *             (the frame's level map), a 2D DDA that re-levels at blocks;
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

/* The cell of a level with cells of 2^m texels (n of them) holding x; on a
 * boundary, the one a ray going in direction dir enters. */
__attribute__((always_inline)) int tb_start_cell(float x, float dir, int m, int n)
{
    float cs = (float)(1 << m);
    int c = (int)floor(x / cs);
    if (dir < 0.0f && (float)c * cs == x) c--;
    return clamp(c, 0, n - 1);
}

/* Sample (u, v) of the device DEM (row v = 0 south). */
#define TB_Z(u, v) z[(size_t)(v) * W + (u)]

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
    global const float *z;
    int W, cw0, ch0;
} tb_grid;

/* Tests the level-m cell (a, c) over the ray's [t_in, t_out]. first: t_in is
 * where the ray starts; last: t_out is where it leaves the terrain box. A
 * skipped cell (no leaf there) or a void one breaks the sign carry. */
__attribute__((always_inline)) int tb_cell_test(tb_grid g, int m, int a, int c, int skip, float3 o, float3 d, float t_in, float t_out,
                 int first, int last, tb_carry *cr, tb_hit *hit)
{
    global const float *z = g.z;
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

/* The level-m cell (a, c) of a walk and how the ray leaves it: its extent,
 * the next u and v boundaries (tu, tv; inf along a zero component), the exit
 * t_out clipped to [t_in, t_end], whether that is the terrain box's exit
 * (last), and the boundary crossed there (step_u: a u boundary, at crossed). */
typedef struct tb_exit {
    int u0, u1, v0, v1, last, step_u, crossed;
    float tu, tv, t_out;
} tb_exit;

__attribute__((always_inline)) tb_exit tb_cell_exit(int m, int a, int c, int cw0, int ch0, float3 o, float3 d,
                                                    float iu, float iv, float t_in, float t_end)
{
    tb_exit e;
    e.u0 = a << m;
    e.u1 = min((a + 1) << m, cw0);
    e.v0 = c << m;
    e.v1 = min((c + 1) << m, ch0);
    e.tu = d.x == 0.0f ? INFINITY : ((float)(d.x > 0.0f ? e.u1 : e.u0) - o.x) * iu;
    e.tv = d.y == 0.0f ? INFINITY : ((float)(d.y > 0.0f ? e.v1 : e.v0) - o.y) * iv;
    e.t_out = fmax(fmin(fmin(e.tu, e.tv), t_end), t_in);
    e.last = e.t_out >= t_end;
    e.step_u = e.tu <= e.tv;
    e.crossed = e.step_u ? (d.x > 0.0f ? e.u1 : e.u0) : (d.y > 0.0f ? e.v1 : e.v0);
    return e;
}

/* Methods A and B: a 2D DDA from t_start to t_end over the cells of each
 * region's level (A: the level map; B: level 0 everywhere). */
__attribute__((always_inline)) int tb_walk_dda(tb_grid g, global const int *levelmap, int map_w, int map_h, int ltau, float3 o, float3 d,
                float t_start, float t_end, uint *nsteps, tb_hit *hit)
{
    int cw0 = g.cw0, ch0 = g.ch0;
    float3 p = o + t_start * d;
    int su = d.x > 0.0f ? 1 : -1, sv = d.y > 0.0f ? 1 : -1;
    float iu = 1.0f / d.x, iv = 1.0f / d.y;
#if TB_METHOD == TB_BOXES
    int skip, m = tb_map_level(levelmap, map_w, map_h, ltau, p.x, p.y, d, &skip);
#else
    int skip = 0, m = 0;
#endif
    int na = ((cw0 - 1) >> m) + 1, nb = ((ch0 - 1) >> m) + 1;
    int a = tb_start_cell(p.x, d.x, m, na), c = tb_start_cell(p.y, d.y, m, nb);
    float t_in = t_start;
    tb_carry cr = {0.0f, 0};
    /* Each step enters a new cell, at least as large as a level-0 cell, or
     * re-levels in place once: a bound no correct walk reaches. */
    uint max_steps = (uint)(2 * (cw0 + ch0) + 4);
    while (*nsteps < max_steps) {
        (*nsteps)++;
        tb_exit e = tb_cell_exit(m, a, c, cw0, ch0, o, d, iu, iv, t_in, t_end);
        float t_out = e.t_out;
        if (tb_cell_test(g, m, a, c, skip, o, d, t_in, t_out, t_in == t_start, e.last, &cr, hit)) return 1;
        if (e.last) break;
        int step_u = e.step_u;
        if (step_u) a += su; else c += sv;
        if (a < 0 || a >= na || c < 0 || c >= nb) break;
#if TB_METHOD == TB_BOXES
        /* Only a boundary on a multiple of tau can lead into another block.
         * The block being entered comes from the exact boundary just crossed
         * on one axis and the ray's position on the other. */
        int crossed = e.crossed;
        if (!(crossed & ((1 << ltau) - 1))) {
            float px = step_u ? (float)crossed : o.x + t_out * d.x;
            float py = step_u ? o.y + t_out * d.y : (float)crossed;
            int skip_n, mn = tb_map_level(levelmap, map_w, map_h, ltau, px, py, d, &skip_n);
            if (mn != m || skip_n != skip) {
                /* A region of another level: find the cell of that level. */
                m = mn;
                skip = skip_n;
                na = ((cw0 - 1) >> m) + 1;
                nb = ((ch0 - 1) >> m) + 1;
                a = tb_start_cell(px, d.x, m, na);
                c = tb_start_cell(py, d.y, m, nb);
            }
        }
#endif
        t_in = t_out;
    }
    return 0;
}

/* Method C: the maximum mipmap walked per ray. At each point the ray is in
 * a node of level k: if the ray stays above the node's max height it skips
 * the node (and goes up a level when it leaves the parent too), otherwise it
 * descends; at the region's cast level (the level map: the same LOD rule as
 * A) it tests the cell. levels[k] = (offset, cw, ch) of mip level k. */
__attribute__((always_inline)) int tb_walk_maxmip(tb_grid g, global const float *mip, global const uint4 *levels, int nlev,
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
            float M = mip[lv.x + (uint)j * lv.y + (uint)i];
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
        if (last) break;
        /* Leave the node through the boundary it reaches first, placed
         * exactly so that the next node is found without rounding. */
        int step_u = e.step_u, crossed = e.crossed;
        int u0 = e.u0, u1 = e.u1, v0 = e.v0, v1 = e.v1;
        if (step_u ? (d.x > 0.0f ? u1 >= cw0 : u0 <= 0) : (d.y > 0.0f ? v1 >= ch0 : v0 <= 0)) break;
        /* The other coordinate stays inside this node: rounded freely, it
         * could fall past the node's corner and send the walk back and forth
         * between the two nodes beside it until the step bound. */
        px = step_u ? (float)crossed : clamp(o.x + t_out * d.x, (float)u0, (float)u1);
        py = step_u ? clamp(o.y + t_out * d.y, (float)v0, (float)v1) : (float)crossed;
        t = t_out;
        /* Leaving the parent too: go up, where the next steps may be larger. */
        if (k < top && !(crossed & ((2 << k) - 1))) k++;
    }
    return 0;
}

/* Height of the exact surface at (u, v) inside the footprint, NaN over a
 * void cell; the gradient (per grid unit) in *hs, *hq. */
float tb_height_at(tb_grid g, float u, float v, float *hs, float *hq)
{
    global const float *z = g.z;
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

kernel void raycast(global const float *z, int W, int H, constant tb_frame *frame, int w, int h,
                    global const int *entry_box, global const float *entry_t,
                    global const int *levelmap, int map_w, int ltau,
                    global const float *mip, global const uint4 *levels, int nlev, float march_step,
                    float zmin, float zmax, float sx, float sy,
                    global uchar4 *colour, global float *depth, global uint *steps)
{
    int px = get_global_id(0), py = get_global_id(1);
    if (px >= w || py >= h) return;
    size_t pix = (size_t)py * w + px;
    tb_ray ray = tb_pixel_ray(frame, px, py, w, h);
    float3 o = ray.o, d = ray.d;
    float3 dw = normalize((float3)(d.x * sx, d.y * sy, d.z)); /* world direction */
    tb_grid g = {z, W, W - 1, H - 1};
    int map_h = ((g.ch0 - 1) >> ltau) + 1;

    tb_hit hit = {INFINITY, 0.0f, 0.0f};
    uint nsteps = 0;
    float tb0, tb1;
    int have_box = g.cw0 > 0 && g.ch0 > 0 &&
                   tb_ray_box(o, tb_inv_dir(d), (float3)(0.0f, 0.0f, zmin),
                              (float3)((float)g.cw0, (float)g.ch0, zmax), &tb0, &tb1);
#if TB_METHOD == TB_BOXES
    int b = entry_box[pix];
    have_box = have_box && b >= 0;
    float t_start = have_box ? fmax(entry_t[pix], tb0) : 0.0f;
#else
    float t_start = tb0;
#endif
    int found = 0;
    if (have_box) {
#if TB_METHOD == TB_MAXMIP
        found = tb_walk_maxmip(g, mip, levels, nlev, levelmap, map_w, map_h, ltau, o, d, t_start, tb1, &nsteps, &hit);
#elif TB_METHOD == TB_MARCH
        found = tb_walk_march(g, march_step, o, d, t_start, tb1, &nsteps, &hit);
#else
        found = tb_walk_dda(g, levelmap, map_w, map_h, ltau, o, d, t_start, tb1, &nsteps, &hit);
#endif
    }
    float t_hit = found ? hit.t : INFINITY, hs = hit.hs, hq = hit.hq;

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
        float lambert = fmax(dot(n, frame->sun.xyz), 0.0f);
        rgb = base * (0.25f + 0.75f * lambert);
    } else {
        float k = clamp(dw.z, 0.0f, 1.0f);
        rgb = mix((float3)(0.78f, 0.86f, 0.94f), (float3)(0.36f, 0.55f, 0.84f), k);
    }
    /* +0.5 and truncation: an explicit rounding mode (_rte) is slow on CPUs. */
    colour[pix] = convert_uchar4_sat((float4)(rgb * 255.0f + 0.5f, 255.0f));
    depth[pix] = ray.t0 + t_hit; /* from the eye; inf stays inf */
    steps[pix] = nsteps;
}
