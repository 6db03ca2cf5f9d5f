/* The shade stage: every pixel's colour from what the ray cast found there
 * (its depth, the hit's height and the surface gradient): an elevation ramp
 * lit by the sun, two-sided, and a sky gradient where the ray missed. A
 * straight-line kernel, so that PoCL's work-item loops vectorize it; the ray
 * casts stay free of everything but the walk. The view as in common.h. */
#include "common.h"

kernel void shade(constant tb_frame *frame, int w, int h, float zmin, float zmax, float sx, float sy,
                  global const float *depth, global const float4 *surf, global uchar4 *colour)
{
    int px = get_global_id(0), py = get_global_id(1);
    if (px >= w || py >= h) return;
    size_t pix = (size_t)py * w + px;
    tb_ray ray = tb_pixel_ray(frame, px, py, w, h);
    float3 d = ray.d;
    float3 dw = normalize((float3)(d.x * sx, d.y * sy, d.z)); /* world direction */
    float4 s = surf[pix]; /* height above zref, gradient per grid unit */
    float3 rgb;
    if (depth[pix] < INFINITY) {
        float3 n = normalize((float3)(-s.y / sx, -s.z / sy, 1.0f));
        if (dot(n, dw) > 0.0f) n = -n; /* two-sided: light the side we see */
        float e = zmax > zmin ? clamp((s.x - zmin) / (zmax - zmin), 0.0f, 1.0f) : 0.5f;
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
}
