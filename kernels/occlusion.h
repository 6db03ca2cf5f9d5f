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
 * one. */

#define TB_OZ(u, v) tb_zdec(z[(size_t)(v) * W + (u)], zq)

/* A hit's secondary rays' start: grid point o (z lifted by eps) and the
 * level-0 surface's world slope (gx, gy) there; r is the pixel's primary
 * ray, th the hit's distance along it from r.o. */
typedef struct tb_hit_start {
    float3 o;
    float gx, gy, eps;
} tb_hit_start;

__attribute__((always_inline)) tb_hit_start tb_hit_start_at(global const tb_zs *z, float zq, int W, int cw0, int ch0,
                                                           constant tb_frame *frame, tb_ray r, float th,
                                                           global const float *surf, size_t pix, size_t npix,
                                                           float zmin, float zmax)
{
    float isx = frame->cam.sb, isy = frame->cam.sf; /* 1/sx, 1/sy */
    float u = clamp(r.o.x + th * r.d.x, 0.0f, (float)cw0), v = clamp(r.o.y + th * r.d.y, 0.0f, (float)ch0);
    int a = min((int)u, cw0 - 1), c = min((int)v, ch0 - 1);
    float s = u - (float)a, q = v - (float)c;
    float h00 = TB_OZ(a, c), h10 = TB_OZ(a + 1, c), h01 = TB_OZ(a, c + 1), h11 = TB_OZ(a + 1, c + 1);
    float z0 = (h00 * (1.0f - s) + h10 * s) * (1.0f - q) + (h01 * (1.0f - s) + h11 * s) * q;
    float hs = (h10 - h00) * (1.0f - q) + (h11 - h01) * q, hq = (h01 - h00) * (1.0f - s) + (h11 - h10) * s;
    if (isnan(z0)) { /* an LOD hit over a void cell: the hit's own surface */
        z0 = surf[pix];
        hs = surf[npix + pix];
        hq = surf[2 * npix + pix];
    }
    tb_hit_start st;
    st.gx = hs * isx;
    st.gy = hq * isy;
    float reach = fabs(th) + fabs(r.o.x) / isx + fabs(r.o.y) / isy; /* what the hit's rounding scales with */
    st.eps = 1e-5f * (fmax(fabs(zmin), fabs(zmax)) + reach * (1.0f + sqrt(st.gx * st.gx + st.gy * st.gy)));
    st.o = (float3)(u, v, z0 + st.eps);
    return st;
}

/* Whether o + t d meets the patch of level-0 cell (u0, v0) for t in [t_in,
 * t_out]: its height above the patch there is C + B t' + A t'^2 (t' = t -
 * t_in, raycast.cl's cell-local form), blocked where its minimum over the
 * interval (the ends, or the vertex inside) is <= 0. A void cell blocks
 * nothing. */
__attribute__((always_inline)) int tb_cell_blocks(global const tb_zs *z, float zq, int W, int u0, int v0, float3 o,
                                                  float3 d, float t_in, float t_out)
{
    float h00 = TB_OZ(u0, v0), h10 = TB_OZ(u0 + 1, v0), h01 = TB_OZ(u0, v0 + 1), h11 = TB_OZ(u0 + 1, v0 + 1);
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

/* Any hit of o + t d (o inside the footprint) before t_end. */
int tb_ray_blocked(global const tb_zs *z, float zq, int W, int cw0, int ch0, global const tb_zs *mip,
                   global const uint4 *levels, int nlev, float3 o, float3 d, float t_end)
{
    int top = nlev - 1, k = 0;
    float iu = 1.0f / d.x, iv = 1.0f / d.y;
    float t = 0.0f, px = o.x, py = o.y;
    uint max_steps = (uint)((cw0 + ch0 + 4) * (top + 2));
    for (uint n = 0; n < max_steps; n++) {
        uint4 lv = levels[k];
        int i = tb_start_cell(px, d.x, k, (int)lv.y), j = tb_start_cell(py, d.y, k, (int)lv.z);
        tb_exit e = tb_cell_exit(k, i, j, cw0, ch0, o, d, iu, iv, t, t_end);
        float t_out = e.t_out;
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
        } else if (tb_cell_blocks(z, zq, W, e.u0, e.v0, o, d, t, t_out)) {
            return 1;
        }
        if (e.last || !tb_leave_node(e, o, d, cw0, ch0, top, &px, &py, &k)) break;
        t = t_out;
    }
    return 0;
}

#undef TB_OZ
