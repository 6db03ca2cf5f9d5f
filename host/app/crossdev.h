/* `terrabox render --device all`: one frame on every OpenCL device, each
 * depth map compared with the first device's. */
#ifndef TB_CROSSDEV_H
#define TB_CROSSDEV_H

#include <stdio.h>

#include "camera.h"
#include "dem.h"
#include "renderer.h"

/* How two depth maps agree: the criteria of the portability test. */
typedef struct tb_agreement {
    long pixels, hitmiss_differ, both_hit, rel_over;  /* rel_over: |a-b|/b > 1e-4 */
    double rel_max;
} tb_agreement;

void tb_agreement_measure(const float *a, const float *b, long n, tb_agreement *ag);

/* 1 when hit/miss agree on >= 99.9% of pixels and the relative difference
 * is <= 1e-4 on >= 99.9% of the pixels both hit. */
int tb_agreement_ok(const tb_agreement *ag);

/* Renders cam on every device (dem with scales sx, sy, sz, params p) and
 * prints one line per device to out; *all_agree says whether every device
 * agreed with device 0. depth0 (w*h floats, may be NULL) and rgba0 (w*h*4,
 * may be NULL) receive device 0's frame, for the outputs. */
tb_status tb_crossdev_run(const tb_dem *dem, double sx, double sy, double sz, const tb_camera *cam,
                          const tb_render_params *p, FILE *out, float *depth0, uint8_t *rgba0, int *all_agree,
                          tb_error *err);

#endif
