/* The shadow stage: for every pixel the ray cast hit, whether the sun sees
 * the hit. Built only for --shadows (host/stages/shadow.c). Writes a float
 * mask: 1 lit, 0 in shadow, NaN where the primary ray missed. In shadow:
 *   - the sun at or below the horizon (sun.z <= 0): every hit;
 *   - the exact (level-0) patch at the hit facing away from it: n . sun <= 0
 *     with its upward normal (-hs/sx, -hq/sy, 1) there (the ray cast's
 *     surf gradient, up to rounding, when it hit level 0);
 *   - otherwise, the secondary ray from the hit towards the sun meeting the
 *     bilinear surface: occlusion.h's any-hit walk of the max mipmap, from
 *     occlusion.h's start on the exact surface eps above the hit.
 * TB_LANES pixels of a row per work-item, their sun rays walked at once in
 * lanes (kernels/lanes.h): the same decisions as one ray per work-item. */
#include "common.h"
#include "lanes.h"
#include "occlusion.h"

kernel void shadow(global const tb_zs *z, float zq, int W, int H, constant tb_frame *frame, int w, int h,
                   global const tb_zs *mip, global const uint4 *levels, int nlev, float zmin, float zmax,
                   global const float *depth, global const float *surf, global float *mask)
{
    int px0 = (int)get_global_id(0) * TB_LANES, py = get_global_id(1);
    if (px0 >= w || py >= h) return;
    size_t npix = (size_t)w * h, pix0 = (size_t)py * w + px0;
    int nlive = min(w - px0, TB_LANES);
    float dp[TB_LANES];
    for (int l = 0; l < TB_LANES; l++) dp[l] = l < nlive ? depth[pix0 + l] : INFINITY;
    lfloat dep = lload(0, dp);
    lint hit = dep < INFINITY;
    float4 sun = frame->sun;
    int cw0 = W - 1, ch0 = H - 1;
    /* 1 lit, 0 in shadow (the sun down, the patch facing away, or the ray
     * blocked), NaN on a miss */
    lfloat res = select((lfloat)(NAN), (lfloat)(sun.z > 0.0f ? 1.0f : 0.0f), hit);
    if (sun.z > 0.0f && cw0 > 0 && ch0 > 0 && nlev > 0 && lany(hit)) {
        lrays r = lpixel_rays(frame, px0, py, w, h);
        tb_hit_start_l st = tb_hit_start_lanes(z, zq, W, cw0, ch0, frame, r, dep, hit, surf, pix0, npix, zmin, zmax);
        lint lit = hit & (sun.z - st.gx * sun.x - st.gy * sun.y > 0.0f); /* n . sun > 0, n = (-gx, -gy, 1) unnormalised */
        /* Where the ray leaves the terrain box: above zmax nothing blocks it. */
        float3 d = (float3)(sun.x * frame->cam.sb, sun.y * frame->cam.sf, sun.z);
        lrays sr = {st.ox, st.oy, st.oz, (lfloat)(d.x), (lfloat)(d.y), (lfloat)(d.z), (lfloat)(0.0f)};
        lfloat tb0, tb1;
        lint walk = lit & (st.oz <= zmax) &
                    lray_box(sr, linv_dir(sr.dx), linv_dir(sr.dy), linv_dir(sr.dz), (float3)(0.0f, 0.0f, zmin),
                             (float3)((float)cw0, (float)ch0, zmax), 1, &tb0, &tb1);
        lint blocked = lany(walk) ? tb_rays_blocked_l(z, zq, W, cw0, ch0, mip, levels, nlev, st.ox, st.oy, st.oz,
                                                      sr.dx, sr.dy, sr.dz, tb1, walk)
                                  : (lint)(0);
        res = select(res, (lfloat)(0.0f), hit & ~(lit & ~blocked));
    }
    float out[TB_LANES];
    lstore(res, 0, out);
    for (int l = 0; l < nlive; l++) mask[pix0 + l] = out[l];
}
