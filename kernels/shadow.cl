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
#ifdef TB_NO_VOIDS
#define TB_WALK_SOLID /* no sample is nodata: the gathers skip its decode */
#endif
#include "lanes.h"
#include "occlusion.h"

kernel void shadow(global const tb_zs *z, float zq, int W, int H, constant tb_frame *frame, int w, int h,
                   global const tb_zs *mip, global const uint4 *levels, int nlev, float zmin, float zmax,
                   global const float *depth, global const float *surf, global float *mask)
{
    int px0 = (int)get_global_id(0) * TB_LANES, py = get_global_id(1);
    if (px0 >= w || py >= h) return;
    size_t npix = (size_t)w * h, row = (size_t)py * w;
    float4 sun = frame->sun;
    int cw0 = W - 1, ch0 = H - 1;
    float3 d = (float3)(sun.x * frame->cam.sb, sun.y * frame->cam.sf, sun.z);
    /* Per lane, without a walk: NaN (a miss), 0 (the sun down or the patch
     * facing away) or 1; and the start and end of the lanes that walk. */
    float res[TB_LANES], sx[TB_LANES], sy[TB_LANES], sz[TB_LANES], se[TB_LANES];
    int walks[TB_LANES];
    for (int l = 0; l < TB_LANES; l++) {
        int px = px0 + l;
        res[l] = NAN;
        sx[l] = sy[l] = sz[l] = se[l] = 0.0f;
        walks[l] = 0;
        if (px >= w || !(depth[row + px] < INFINITY)) continue;
        size_t pix = row + px;
        int lit = sun.z > 0.0f;
        if (lit && cw0 > 0 && ch0 > 0 && nlev > 0) {
            tb_ray r = tb_pixel_ray(frame, px, py, w, h);
            tb_hit_start st =
                tb_hit_start_at(z, zq, W, cw0, ch0, frame, r, depth[pix] - r.t0, surf, pix, npix, zmin, zmax);
            lit = sun.z - st.gx * sun.x - st.gy * sun.y > 0.0f; /* n . sun > 0, n = (-gx, -gy, 1) unnormalised */
            /* Where the ray leaves the terrain box: above zmax nothing blocks it. */
            float tb0, tb1;
            if (lit && st.o.z <= zmax &&
                tb_ray_box(st.o, tb_inv_dir(d), (float3)(0.0f, 0.0f, zmin), (float3)((float)cw0, (float)ch0, zmax),
                           &tb0, &tb1)) {
                walks[l] = 1;
                sx[l] = st.o.x;
                sy[l] = st.o.y;
                sz[l] = st.o.z;
                se[l] = tb1;
            }
        }
        res[l] = lit ? 1.0f : 0.0f;
    }
    lint live = lload(0, walks) != 0;
    int blocked[TB_LANES];
    lstore(lany(live) ? tb_rays_blocked_l(z, zq, W, cw0, ch0, mip, levels, nlev, lload(0, sx), lload(0, sy),
                                          lload(0, sz), (lfloat)(d.x), (lfloat)(d.y), (lfloat)(d.z), lload(0, se), live)
                      : (lint)(0),
           0, blocked);
    for (int l = 0; l < TB_LANES && px0 + l < w; l++) mask[row + px0 + l] = blocked[l] ? 0.0f : res[l];
}
