/* The shade stage: every pixel's colour from what the ray cast found there
 * (its depth, the hit's height and the surface gradient): an elevation ramp
 * lit by the sun, two-sided, and a sky gradient where the ray missed. Sixteen
 * pixels of a row per work-item in float16 lanes, branch-free: PoCL left the
 * one-pixel form (normalize(), a branch on the hit) scalar, at 40 ms a frame
 * of 1600x900, more than a high view's whole ray cast. The view as in
 * common.h; surf as raycast.h describes it.
 * Options, each compiled only when given (host/stages/shade.c):
 *   TB_RAMP_N  a colour ramp of that many entries replaces tb_ramp: ramp[i] =
 *              (height above zref, r, g, b), sorted, then nv's colour;
 *   TB_NV      a ray that misses but crosses z = zmin inside the footprint
 *              went down a void: nv's colour there, unlit;
 *   TB_WATER   the plane z = water_z inside the footprint, in front of the
 *              terrain (or where the ray misses), and hits at or below it:
 *              flat water, lit with the normal (0, 0, 1);
 *   TB_SHADOWS shadow[i]: the shadow stage's mask (kernels/shadow.cl), 1 lit,
 *              0 in shadow: the direct light times it, so shadowed terrain
 *              keeps the ambient term alone. */
#include "common.h"

/* The elevation ramp: green lowland, brown, rock, snow; e in [0, 1]. */
float16 tb_ramp(float16 e, float lo, float mid, float rock, float snow)
{
    float16 a = mix((float16)(lo), (float16)(mid), e / 0.4f);
    float16 b = mix((float16)(mid), (float16)(rock), (e - 0.4f) / 0.35f);
    float16 c = mix((float16)(rock), (float16)(snow), (e - 0.75f) / 0.25f);
    return select(select(c, b, e < 0.75f), a, e < 0.4f);
}

#ifdef TB_RAMP_N
/* Linear between entries, the end colours beyond them: each segment mixes
 * towards its upper entry by the lane's place in it (0 below, 1 above), so
 * after the last one every lane holds its own segment's colour. A segment of
 * zero height is a step to its upper entry. */
void tb_ramp_lookup(constant float4 *ramp, float16 z, float16 *R, float16 *G, float16 *B)
{
    float4 lo = ramp[0];
    float16 r = (float16)(lo.y), g = (float16)(lo.z), b = (float16)(lo.w);
    for (int i = 1; i < TB_RAMP_N; i++) {
        float4 hi = ramp[i];
        float span = hi.x - lo.x;
        float16 t = span > 0.0f ? clamp((z - lo.x) / span, 0.0f, 1.0f)
                                : select((float16)(0.0f), (float16)(1.0f), z >= hi.x);
        r = mix(r, (float16)(hi.y), t);
        g = mix(g, (float16)(hi.z), t);
        b = mix(b, (float16)(hi.w), t);
        lo = hi;
    }
    *R = r;
    *G = g;
    *B = b;
}
#endif

#if defined(TB_NV) || defined(TB_WATER)
/* Where the rays meet the plane z = zp: its distance from the eye in *dist
 * (inf or NaN where they run along it), and a mask of those that meet it in
 * front of the eye inside the footprint [0, umax] x [0, vmax]. */
int16 tb_plane_hit(tb_rays16 r, float zp, float umax, float vmax, float16 *dist)
{
    float16 t = (zp - r.oz) / r.dz;
    float16 u = r.ox + t * r.dx, v = r.oy + t * r.dy;
    *dist = r.t0 + t;
    return *dist > 0.0f && u >= 0.0f && u <= umax && v >= 0.0f && v <= vmax;
}
#endif

kernel void shade(constant tb_frame *frame, int w, int h, float zmin, float zmax, float sx, float sy,
                  global const float *depth, global const float *surf, global uchar *colour
#ifdef TB_RAMP_N
                  , constant float4 *ramp
#endif
#ifdef TB_WATER
                  , float water_z
#endif
#if defined(TB_NV) || defined(TB_WATER)
                  , float umax, float vmax
#endif
#ifdef TB_SHADOWS
                  , global const float *shadow
#endif
                  )
{
    int px0 = 16 * (int)get_global_id(0), py = get_global_id(1);
    if (px0 >= w || py >= h) return;
    size_t npix = (size_t)w * h, at = (size_t)py * w + px0;
    int nlive = min(w - px0, 16);
    float16 dep, zh, hs, hq;
    if (nlive == 16) {
        dep = vload16(0, depth + at);
        zh = vload16(0, surf + at);
        hs = vload16(0, surf + npix + at);
        hq = vload16(0, surf + 2 * npix + at);
    } else { /* the row's last, partial group */
        float b[4][16];
        for (int i = 0; i < 16; i++) {
            int live = i < nlive;
            b[0][i] = live ? depth[at + i] : INFINITY;
            b[1][i] = live ? surf[at + i] : 0.0f;
            b[2][i] = live ? surf[npix + at + i] : 0.0f;
            b[3][i] = live ? surf[2 * npix + at + i] : 0.0f;
        }
        dep = vload16(0, b[0]);
        zh = vload16(0, b[1]);
        hs = vload16(0, b[2]);
        hq = vload16(0, b[3]);
    }
    int16 hit = dep < INFINITY;
    tb_rays16 r = tb_pixel_rays16(frame, px0, py, w, h);
    /* World direction of the ray and the surface normal. */
    float16 wx = r.dx * sx, wy = r.dy * sy, wz = r.dz;
    float16 il = rsqrt(wx * wx + wy * wy + wz * wz);
    wx *= il;
    wy *= il;
    wz *= il;
    float16 nx = -hs / sx, ny = -hq / sy;
    float16 inl = rsqrt(nx * nx + ny * ny + 1.0f);
    nx *= inl;
    ny *= inl;
    float16 nz = inl;
    /* Two-sided: light the side we see. */
    float16 flip = select((float16)(1.0f), (float16)(-1.0f), nx * wx + ny * wy + nz * wz > 0.0f);
    float4 sun = frame->sun;
    float16 lambert = fmax(flip * (nx * sun.x + ny * sun.y + nz * sun.z), 0.0f);
#ifdef TB_SHADOWS
    /* Cast shadows: the direct light times the mask (NaN on a miss, whose
     * lanes take the sky). */
    if (nlive == 16) {
        lambert *= vload16(0, shadow + at);
    } else {
        float m[16];
        for (int i = 0; i < 16; i++) m[i] = i < nlive ? shadow[at + i] : 1.0f;
        lambert *= vload16(0, m);
    }
#endif
    float16 e = zmax > zmin ? clamp((zh - zmin) / (zmax - zmin), 0.0f, 1.0f) : (float16)(0.5f);
    float16 lit = 0.25f + 0.75f * lambert;
    float16 k = clamp(wz, 0.0f, 1.0f);
#ifdef TB_RAMP_N
    float16 tr, tg, tbl;
    tb_ramp_lookup(ramp, zh, &tr, &tg, &tbl);
    float16 R = select(mix((float16)(0.78f), (float16)(0.36f), k), tr * lit, hit);
    float16 G = select(mix((float16)(0.86f), (float16)(0.55f), k), tg * lit, hit);
    float16 B = select(mix((float16)(0.94f), (float16)(0.84f), k), tbl * lit, hit);
#else
    float16 R = select(mix((float16)(0.78f), (float16)(0.36f), k), tb_ramp(e, 0.23f, 0.48f, 0.55f, 0.95f) * lit, hit);
    float16 G = select(mix((float16)(0.86f), (float16)(0.55f), k), tb_ramp(e, 0.38f, 0.42f, 0.53f, 0.95f) * lit, hit);
    float16 B = select(mix((float16)(0.94f), (float16)(0.84f), k), tb_ramp(e, 0.17f, 0.28f, 0.50f, 0.97f) * lit, hit);
#endif
#ifdef TB_NV
    float16 dist_nv;
    int16 nv = !hit && tb_plane_hit(r, zmin, umax, vmax, &dist_nv);
    float4 nvc = ramp[TB_RAMP_N];
    R = select(R, (float16)(nvc.y), nv);
    G = select(G, (float16)(nvc.z), nv);
    B = select(B, (float16)(nvc.w), nv);
#endif
#ifdef TB_WATER
    /* The plane in front of the terrain hit (or of nothing), or a hit under
     * it (an eye below the water sees the terrain there tinted as water). */
    float16 dist_w;
    int16 wet = (tb_plane_hit(r, water_z, umax, vmax, &dist_w) && dist_w < dep) || (hit && zh <= water_z);
    /* Two-sided, as the terrain: seen from below, lit from below. */
    float16 lit_w = 0.25f + 0.75f * fmax(select((float16)(sun.z), (float16)(-sun.z), wz > 0.0f), 0.0f);
    R = select(R, 0.20f * lit_w, wet);
    G = select(G, 0.42f * lit_w, wet);
    B = select(B, 0.68f * lit_w, wet);
#endif
    /* +0.5 and truncation: an explicit rounding mode (_rte) is slow on CPUs. */
    uchar cr[16], cg[16], cb[16];
    vstore16(convert_uchar16_sat(R * 255.0f + 0.5f), 0, cr);
    vstore16(convert_uchar16_sat(G * 255.0f + 0.5f), 0, cg);
    vstore16(convert_uchar16_sat(B * 255.0f + 0.5f), 0, cb);
    for (int i = 0; i < nlive; i++) vstore4((uchar4)(cr[i], cg[i], cb[i], 255), at + i, colour);
}
