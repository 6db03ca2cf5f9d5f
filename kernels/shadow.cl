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
 * One ray per work-item, like the C walk (kernels/raycast.cl). */
#include "common.h"
#include "occlusion.h"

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
    int cw0 = W - 1, ch0 = H - 1, lit = sun.z > 0.0f;
    if (lit && cw0 > 0 && ch0 > 0 && nlev > 0) {
        tb_ray r = tb_pixel_ray(frame, px, py, w, h);
        tb_hit_start st = tb_hit_start_at(z, zq, W, cw0, ch0, frame, r, dep - r.t0, surf, pix, npix, zmin, zmax);
        lit = sun.z - st.gx * sun.x - st.gy * sun.y > 0.0f; /* n . sun > 0, n = (-gx, -gy, 1) unnormalised */
        float3 d = (float3)(sun.x * frame->cam.sb, sun.y * frame->cam.sf, sun.z);
        /* Where the ray leaves the terrain box: above zmax nothing blocks it. */
        float tb0, tb1;
        if (lit && st.o.z <= zmax &&
            tb_ray_box(st.o, tb_inv_dir(d), (float3)(0.0f, 0.0f, zmin), (float3)((float)cw0, (float)ch0, zmax), &tb0,
                       &tb1))
            lit = !tb_ray_blocked(z, zq, W, cw0, ch0, mip, levels, nlev, st.o, d, tb1);
    }
    mask[pix] = lit ? 1.0f : 0.0f;
}
