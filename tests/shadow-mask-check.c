/* For test-cli.sh: checks a --shadow mask against the --depth map of the
 * same render: every value 0, 1 or NaN, NaN exactly where the depth is
 * +inf. Prints the counts; exit 0 when it holds, 1 otherwise. With
 * --fraction first (an --ao-out map), values strictly between 0 and 1 are
 * allowed too, counted as partial. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "image_io.h"

int main(int argc, char **argv)
{
    int fraction = argc == 4 && !strcmp(argv[1], "--fraction");
    argv += fraction;
    argc -= fraction;
    if (argc != 3) {
        fprintf(stderr, "usage: shadow-mask-check [--fraction] MASK.tif DEPTH.tif\n");
        return 2;
    }
    tb_error err = {0};
    int w, h, dw, dh;
    float *m, *d;
    if (tb_read_tiff_float(argv[1], &w, &h, &m, &err) || tb_read_tiff_float(argv[2], &dw, &dh, &d, &err)) {
        fprintf(stderr, "shadow-mask-check: %s\n", err.msg);
        return 1;
    }
    long lit = 0, shadow = 0, partial = 0, nan = 0, bad = 0;
    if (w != dw || h != dh) bad = 1;
    for (long i = 0; !bad && i < (long)w * h; i++) {
        int miss = isinf(d[i]) && d[i] > 0;
        if (isnan(m[i])) nan++;
        else if (m[i] == 1) lit++;
        else if (m[i] == 0) shadow++;
        else if (fraction && m[i] > 0 && m[i] < 1) partial++;
        else bad++;
        if (isnan(m[i]) != miss) bad++;
    }
    if (fraction) printf("%dx%d: %ld at 1, %ld at 0, %ld partial, %ld NaN, %ld bad\n", w, h, lit, shadow, partial, nan, bad);
    else printf("%dx%d: %ld lit, %ld shadow, %ld NaN, %ld bad\n", w, h, lit, shadow, nan, bad);
    free(m);
    free(d);
    return bad ? 1 : 0;
}
