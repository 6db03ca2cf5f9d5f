/* tb-depthcmp: the error of one depth map against another, as the
 * benchmarks define it (benchlib.h bl_errors), for scripts that compare
 * renders they made with terrabox render --depth (bench/peers.sh).
 *   usage: tb-depthcmp DEPTH.tif REF.tif
 * Prints one JSON object; exit status 0, 1 on a failure, 2 on a usage error. */
#include <stdio.h>
#include <stdlib.h>

#include "benchlib.h"
#include "image_io.h"

int main(int argc, char **argv)
{
    if (argc != 3) {
        fprintf(stderr, "usage: tb-depthcmp DEPTH.tif REF.tif (float32 depth maps of one size)\n");
        return 2;
    }
    int w[2], h[2];
    float *d[2] = {NULL, NULL};
    tb_error err = {0};
    for (int i = 0; i < 2; i++)
        if (tb_read_tiff_float(argv[1 + i], &w[i], &h[i], &d[i], &err)) {
            fprintf(stderr, "tb-depthcmp: %s\n", err.msg);
            free(d[0]);
            return 1;
        }
    int rc = 0;
    bl_errors e;
    if (w[0] != w[1] || h[0] != h[1]) {
        fprintf(stderr, "tb-depthcmp: %s is %dx%d but %s is %dx%d\n", argv[1], w[0], h[0], argv[2], w[1], h[1]);
        rc = 1;
    } else if (bl_depth_errors(d[0], d[1], (size_t)w[0] * h[0], &e)) {
        fprintf(stderr, "tb-depthcmp: out of memory\n");
        rc = 1;
    } else {
        printf("{\"depth\": \"%s\", \"ref\": \"%s\", \"wrong_hitmiss\": %.6f, \"median_rel\": %.3g, \"p99_rel\": %.3g, "
               "\"max_rel\": %.3g, \"bad\": %.6f}\n",
               argv[1], argv[2], e.wrong, e.med_rel, e.p99_rel, e.max_rel, e.bad);
    }
    free(d[0]);
    free(d[1]);
    return rc;
}
