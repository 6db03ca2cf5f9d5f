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
 *   TB_RAMP_EXACT, TB_RAMP_NEAREST (with TB_RAMP_N) gdaldem's
 *              -exact_color_entry and -nearest_color_entry instead of
 *              interpolation;
 *   TB_NV      a ray that misses but crosses z = zmin inside the footprint
 *              went down a void: nv's colour there, unlit;
 *   TB_WATER   the plane z = water_z inside the footprint, in front of the
 *              terrain (or where the ray misses), and hits at or below it:
 *              flat water, lit with the normal (0, 0, 1);
 *   TB_SMOOTH  (the default look) the normal from Horn's gradients at the
 *              cell's four samples, interpolated bilinearly at the hit,
 *              instead of the patch's own gradient (hs, hq); reads the
 *              heights, so built with tb_terrain_options;
 *   TB_TEXTURE an RGB texture's bilinear colour replaces the ramp's;
 *   TB_FOG     aerial perspective: the colour mixed into the sky's by
 *              1 - 2^(-distance * fog_k);
 *   TB_SHADOWS shadow[i]: the shadow stage's mask (kernels/shadow.cl), 1 lit,
 *              0 in shadow: the direct light times it, so shadowed terrain
 *              keeps the ambient term alone;
 *   TB_AO      ao[i]: the AO stage's unblocked fraction (kernels/ao.cl): the
 *              ambient term times it. */
#include "common.h"

/* The elevation ramp: green lowland, brown, rock, snow; e in [0, 1]. */
float16 tb_ramp(float16 e, float lo, float mid, float rock, float snow)
{
    float16 a = mix((float16)(lo), (float16)(mid), e / 0.4f);
    float16 b = mix((float16)(mid), (float16)(rock), (e - 0.4f) / 0.35f);
    float16 c = mix((float16)(rock), (float16)(snow), (e - 0.75f) / 0.25f);
    return select(select(c, b, e < 0.75f), a, e < 0.4f);
}

#if defined(TB_RAMP_EXACT)
/* gdaldem's -exact_color_entry: an entry's colour where the height is within
 * tol of it (the later one where entries share a height), black elsewhere
 * (gdaldem's transparent 0,0,0,0; the image is opaque). */
void tb_ramp_lookup(constant float4 *ramp, float16 z, float tol, float16 *R, float16 *G, float16 *B)
{
    float16 r = (float16)(0.0f), g = r, b = r;
    for (int i = 0; i < TB_RAMP_N; i++) {
        float4 e = ramp[i];
        int16 m = fabs(z - e.x) <= tol;
        r = select(r, (float16)(e.y), m);
        g = select(g, (float16)(e.z), m);
        b = select(b, (float16)(e.w), m);
    }
    *R = r;
    *G = g;
    *B = b;
}
#elif defined(TB_RAMP_NEAREST)
/* gdaldem's -nearest_color_entry: each segment hands its lanes at or past
 * the midpoint to its upper entry (ties go up, as gdaldem's test), so after
 * the last one every lane holds its nearest entry's colour, the end colours
 * beyond the ends. */
void tb_ramp_lookup(constant float4 *ramp, float16 z, float16 *R, float16 *G, float16 *B)
{
    float4 lo = ramp[0];
    float16 r = (float16)(lo.y), g = (float16)(lo.z), b = (float16)(lo.w);
    for (int i = 1; i < TB_RAMP_N; i++) {
        float4 hi = ramp[i];
        int16 up = !(z - lo.x < hi.x - z);
        r = select(r, (float16)(hi.y), up);
        g = select(g, (float16)(hi.z), up);
        b = select(b, (float16)(hi.w), up);
        lo = hi;
    }
    *R = r;
    *G = g;
    *B = b;
}
#elif defined(TB_RAMP_N)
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
    return (*dist > 0.0f) & (u >= 0.0f) & (u <= umax) & (v >= 0.0f) & (v <= vmax);
}
#endif

#ifdef TB_SMOOTH
/* Horn's x and y gradients (per grid unit) at the samples of a 4x4 block
 * z[row][col]: Horn's 3x3 weighted differences, (1, 2, 1) across, divided
 * by the columns' (rows') index span, so that where the block was clamped at
 * the DEM's edge (a repeated index, span 1) the difference is one-sided:
 * the edge sample gets its edge cell's slope rather than half of it, as
 * edge replication would give. Corner (a, b) of the cell sits at z[b+1][a+1];
 * the four are interpolated at (fs, fq). A void in the block gives NaN. */
void tb_horn_bilinear(float16 z[4][4], float16 spx0, float16 spx1, float16 spy0, float16 spy1, float16 fs,
                      float16 fq, float16 *gs, float16 *gq)
{
    float16 gx[2][2], gy[2][2];
    for (int b = 0; b < 2; b++)
        for (int a = 0; a < 2; a++) {
            float16 right = z[b][a + 2] + 2.0f * z[b + 1][a + 2] + z[b + 2][a + 2];
            float16 left = z[b][a] + 2.0f * z[b + 1][a] + z[b + 2][a];
            float16 up = z[b + 2][a] + 2.0f * z[b + 2][a + 1] + z[b + 2][a + 2];
            float16 down = z[b][a] + 2.0f * z[b][a + 1] + z[b][a + 2];
            gx[b][a] = (right - left) / (4.0f * (a ? spx1 : spx0));
            gy[b][a] = (up - down) / (4.0f * (b ? spy1 : spy0));
        }
    *gs = mix(mix(gx[0][0], gx[0][1], fs), mix(gx[1][0], gx[1][1], fs), fq);
    *gq = mix(mix(gy[0][0], gy[0][1], fs), mix(gy[1][0], gy[1][1], fs), fq);
}
#endif

#ifdef TB_TEXTURE
/* Channel k (0 r, 1 g, 2 b) of packed texels, in [0, 1]. */
#define TB_TEXEL(p, k) (convert_float16(((p) >> (8 * (k))) & 0xffu) * (1.0f / 255.0f))
#endif

kernel void shade(constant tb_frame *frame, int w, int h, float zmin, float zmax, float sx, float sy,
                  global const float *depth, global const float *surf, global uchar *colour
#ifdef TB_RAMP_N
                  , constant float4 *ramp
#endif
#ifdef TB_RAMP_EXACT
                  , float ramp_tol
#endif
#ifdef TB_WATER
                  , float water_z
#endif
#if defined(TB_NV) || defined(TB_WATER)
                  , float umax, float vmax
#endif
#if defined(TB_SMOOTH) || defined(TB_TEXTURE)
                  , int W, int H
#endif
#ifdef TB_SMOOTH
                  , global const tb_zs *z, float zq
#endif
#ifdef TB_TEXTURE
                  , global const uint *tex, int tex_w, int tex_h, float tex_off
#endif
#ifdef TB_FOG
                  , float fog_k
#endif
#ifdef TB_SHADOWS
                  , global const float *shadow
#endif
#ifdef TB_AO
                  , global const float *ao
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
    float16 ps = hs, pq = hq; /* the patch's gradient; hs, hq may turn smooth */
    tb_rays16 r = tb_pixel_rays16(frame, px0, py, w, h);
#if defined(TB_SMOOTH) || defined(TB_TEXTURE)
    /* The hit's grid position, from the pixel's ray and its depth (the ray
     * starts t0 from the eye), and the cell holding it; misses take the
     * ray's start, clamped to the grid, and are masked below. */
    float16 th = select(dep - r.t0, (float16)(0.0f), !hit);
    float16 hu = clamp(r.ox + th * r.dx, 0.0f, (float)(W - 1)), hv = clamp(r.oy + th * r.dy, 0.0f, (float)(H - 1));
    int16 ci = convert_int16(fmin(floor(hu), (float)max(W - 2, 0)));
    int16 cj = convert_int16(fmin(floor(hv), (float)max(H - 2, 0)));
    float16 fs = clamp(hu - convert_float16(ci), 0.0f, 1.0f), fq = clamp(hv - convert_float16(cj), 0.0f, 1.0f);
#endif
#ifdef TB_SMOOTH
    /* Whole groups of sky skip the stencil (uniform per work-item). */
    if (any(hit)) {
        /* The 4x4 samples around the cell, indices clamped to the DEM.
         * Vector bounds: Oclgrind 21.10's min(int16, int) fills two lanes. */
        int16 zero = (int16)(0), wm = (int16)(W - 1), hm = (int16)(H - 1);
        float16 zz[4][4];
        for (int b = 0; b < 4; b++)
            for (int a = 0; a < 4; a++) {
                int16 idx = clamp(cj + (b - 1), zero, hm) * W + clamp(ci + (a - 1), zero, wm);
                TB_CAT(tb_zs, 16) q = TB_GATHER16(tb_zs, z, idx);
                zz[b][a] = TB_ZDECN(16, q, zq);
            }
        float16 gs, gq;
        tb_horn_bilinear(zz, convert_float16(min(ci + 1, wm) - max(ci - 1, zero)),
                         convert_float16(min(ci + 2, wm) - ci), convert_float16(min(cj + 1, hm) - max(cj - 1, zero)),
                         convert_float16(min(cj + 2, hm) - cj), fs, fq, &gs, &gq);
        /* A void in the stencil: the patch's own gradient. */
        int16 vd = isnan(gs) | isnan(gq);
        hs = select(gs, hs, vd);
        hq = select(gq, hq, vd);
    }
#endif
    /* World direction of the ray and the surface normal. */
    float16 wx = r.dx * sx, wy = r.dy * sy, wz = r.dz;
    float16 il = rsqrt(wx * wx + wy * wy + wz * wz);
    wx *= il;
    wy *= il;
    wz *= il;
    /* Two-sided: light the side we see, which the patch's own normal tells
     * (ps, pq, the surface the ray crossed). A smooth normal at a grazing
     * hit on a crest can face away from the eye while the ray came from
     * above: deciding by it lit the underside there, one dark pixel on
     * the silhouette. */
    float16 flip = select((float16)(1.0f), (float16)(-1.0f), wz - ps / sx * wx - pq / sy * wy > 0.0f);
    float16 nx = -hs / sx, ny = -hq / sy;
    float16 inl = rsqrt(nx * nx + ny * ny + 1.0f);
    nx *= inl;
    ny *= inl;
    float16 nz = inl;
    float4 sun = frame->sun;
    /* The direct light; a shadow term would scale it here. */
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
#ifdef TB_AO
    /* Ambient occlusion scales the ambient light only: the direct light's
     * occlusion is the shadows'. NaN on a miss, whose lanes take the sky. */
    float16 ambient;
    if (nlive == 16) {
        ambient = 0.25f * vload16(0, ao + at);
    } else {
        float m[16];
        for (int i = 0; i < 16; i++) m[i] = i < nlive ? ao[at + i] : 1.0f;
        ambient = 0.25f * vload16(0, m);
    }
    float16 lit = ambient + 0.75f * lambert;
#else
    float16 lit = 0.25f + 0.75f * lambert;
#endif
    float16 k = clamp(wz, 0.0f, 1.0f);
    /* The sky's gradient along this pixel's ray: a miss's colour, and fog's. */
    float16 skyR = mix((float16)(0.78f), (float16)(0.36f), k);
    float16 skyG = mix((float16)(0.86f), (float16)(0.55f), k);
    float16 skyB = mix((float16)(0.94f), (float16)(0.84f), k);
    /* The surface's own colour, unlit. */
    float16 cR, cG, cB;
#if defined(TB_TEXTURE)
    {
        /* Texel (c, j) is centred on grid point (c + tex_off, j + tex_off);
         * clamped to the edge texels. */
        float16 tu = clamp(hu - tex_off, 0.0f, (float)(tex_w - 1)), tv = clamp(hv - tex_off, 0.0f, (float)(tex_h - 1));
        int16 ti = convert_int16(fmin(floor(tu), (float)max(tex_w - 2, 0)));
        int16 tj = convert_int16(fmin(floor(tv), (float)max(tex_h - 2, 0)));
        float16 ts = clamp(tu - convert_float16(ti), 0.0f, 1.0f), tq = clamp(tv - convert_float16(tj), 0.0f, 1.0f);
        int16 i00 = tj * tex_w + ti;
        int16 dx = (int16)(tex_w > 1), dy = (int16)(tex_h > 1) * tex_w;
        uint16 p00 = TB_GATHER16(uint, tex, i00), p10 = TB_GATHER16(uint, tex, (i00 + dx));
        uint16 p01 = TB_GATHER16(uint, tex, (i00 + dy)), p11 = TB_GATHER16(uint, tex, (i00 + dx + dy));
        cR = mix(mix(TB_TEXEL(p00, 0), TB_TEXEL(p10, 0), ts), mix(TB_TEXEL(p01, 0), TB_TEXEL(p11, 0), ts), tq);
        cG = mix(mix(TB_TEXEL(p00, 1), TB_TEXEL(p10, 1), ts), mix(TB_TEXEL(p01, 1), TB_TEXEL(p11, 1), ts), tq);
        cB = mix(mix(TB_TEXEL(p00, 2), TB_TEXEL(p10, 2), ts), mix(TB_TEXEL(p01, 2), TB_TEXEL(p11, 2), ts), tq);
    }
#elif defined(TB_RAMP_EXACT)
    tb_ramp_lookup(ramp, zh, ramp_tol, &cR, &cG, &cB);
#elif defined(TB_RAMP_N)
    tb_ramp_lookup(ramp, zh, &cR, &cG, &cB);
#else
    cR = tb_ramp(e, 0.23f, 0.48f, 0.55f, 0.95f);
    cG = tb_ramp(e, 0.38f, 0.42f, 0.53f, 0.95f);
    cB = tb_ramp(e, 0.17f, 0.28f, 0.50f, 0.97f);
#endif
    float16 R = select(skyR, cR * lit, hit);
    float16 G = select(skyG, cG * lit, hit);
    float16 B = select(skyB, cB * lit, hit);
#ifdef TB_FOG
    float16 fog_d = dep; /* inf on a miss: all sky */
#endif
#ifdef TB_NV
    float16 dist_nv;
    int16 nv = ~hit & tb_plane_hit(r, zmin, umax, vmax, &dist_nv);
    float4 nvc = ramp[TB_RAMP_N];
    R = select(R, (float16)(nvc.y), nv);
    G = select(G, (float16)(nvc.z), nv);
    B = select(B, (float16)(nvc.w), nv);
#ifdef TB_FOG
    fog_d = select(fog_d, dist_nv, nv);
#endif
#endif
#ifdef TB_WATER
    /* The plane in front of the terrain hit (or of nothing), or a hit under
     * it (an eye below the water sees the terrain there tinted as water). */
    float16 dist_w;
    int16 front_w = tb_plane_hit(r, water_z, umax, vmax, &dist_w) & (dist_w < dep);
    int16 wet = front_w | (hit & (zh <= water_z));
    /* Two-sided, as the terrain: seen from below, lit from below. */
    float16 lit_w = 0.25f + 0.75f * fmax(select((float16)(sun.z), (float16)(-sun.z), wz > 0.0f), 0.0f);
    R = select(R, 0.20f * lit_w, wet);
    G = select(G, 0.42f * lit_w, wet);
    B = select(B, 0.68f * lit_w, wet);
#ifdef TB_FOG
    fog_d = select(fog_d, dist_w, front_w);
#endif
#endif
#ifdef TB_FOG
    /* Aerial perspective: half the way to the sky's colour at 1 / fog_k. */
    float16 f = 1.0f - exp2(-fog_d * fog_k);
    R = mix(R, skyR, f);
    G = mix(G, skyG, f);
    B = mix(B, skyB, f);
#endif
    /* +0.5 and truncation: an explicit rounding mode (_rte) is slow on CPUs. */
    uchar cr[16], cg[16], cb[16];
    vstore16(convert_uchar16_sat(R * 255.0f + 0.5f), 0, cr);
    vstore16(convert_uchar16_sat(G * 255.0f + 0.5f), 0, cg);
    vstore16(convert_uchar16_sat(B * 255.0f + 0.5f), 0, cb);
    for (int i = 0; i < nlive; i++) vstore4((uchar4)(cr[i], cg[i], cb[i], 255), at + i, colour);
}
