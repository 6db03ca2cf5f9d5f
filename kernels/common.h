/* Shared by the kernels: the packed camera and the ray of a pixel, and the
 * slab test, all in grid space (docs/DESIGN.md). Inlined into each kernel
 * file at build time, so every .cl file compiles on its own with -I kernels.
 *
 * The camera travels as one float16 (host/camera.c packs it):
 *   s012 eye in grid space   s3 tan(fov/2) * w/h
 *   s456 forward (world)     s7 tan(fov/2)
 *   s89a right (world)       sb 1/sx
 *   scde up (world)          sf 1/sy                                    */
#ifndef TB_KERNEL_COMMON_H
#define TB_KERNEL_COMMON_H

/* Grid-space direction of pixel (px, py); |d| = 1 in world space, so the ray
 * parameter t is world distance. Same formula as SCENE.md. */
float3 tb_pixel_dir(float16 cam, int px, int py, int w, int h)
{
    float x = (2.0f * ((float)px + 0.5f) / (float)w - 1.0f) * cam.s3;
    float y = (1.0f - 2.0f * ((float)py + 0.5f) / (float)h) * cam.s7;
    float3 d = normalize(cam.s456 + x * cam.s89a + y * cam.scde);
    return (float3)(d.x * cam.sb, d.y * cam.sf, d.z);
}

/* Slab test of o + t d against [lo, hi]. A zero direction component is
 * handled explicitly: 0 * inf would be NaN. Returns 1 with the entry (0 if o
 * is inside) and exit when the ray meets the box at some t >= 0. */
int tb_ray_box(float3 o, float3 d, float3 lo, float3 hi, float *t_enter, float *t_exit)
{
    float tn = 0.0f, tf = INFINITY;
    float oa[3] = {o.x, o.y, o.z}, da[3] = {d.x, d.y, d.z};
    float la[3] = {lo.x, lo.y, lo.z}, ha[3] = {hi.x, hi.y, hi.z};
    for (int a = 0; a < 3; a++) {
        if (da[a] == 0.0f) {
            if (oa[a] < la[a] || oa[a] > ha[a]) return 0;
            continue;
        }
        float inv = 1.0f / da[a];
        float t0 = (la[a] - oa[a]) * inv, t1 = (ha[a] - oa[a]) * inv;
        tn = fmax(tn, fmin(t0, t1));
        tf = fmin(tf, fmax(t0, t1));
    }
    *t_enter = tn;
    *t_exit = tf;
    return tn <= tf;
}

#endif
