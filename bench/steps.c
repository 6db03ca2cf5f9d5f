/* tb-steps: where a frame's walk spends its steps, from the counts that
 * `terrabox render --steps FILE.tif` writes (one float32 per pixel): the
 * mean over the pixels and over the rays that walk, percentiles of the
 * latter, the rays of more than --long steps (default 20) with their share
 * of the steps and the rows holding the middle 90% of those steps, and the
 * walk's lane use: groups of --lanes pixels of a row (default 8), as
 * raycast_lanes casts them, an iteration of a group lasting while any of its
 * lanes walks (a work-item's rows run one after another, so a group's cost
 * is the sum of its rows' longest walks). Two ways of filling idle lanes,
 * priced in iterations (bench/RESULTS.md, "What was tried", sixteenth
 * block): each lane on its own column's rows of a work-item of --rows rows
 * (64, the column bound's), a work-item lasting while its busiest lane has
 * steps left, with and without one set-up iteration per walking row; and,
 * with --cap K, rays of more than K steps handed to a second pass of lane
 * groups in pixel order (and its ideal, their remaining steps over the
 * lanes).
 *   usage: tb-steps STEPS.tif [--lanes N] [--long N] [--rows R] [--cap K]
 * Prints one JSON object; exit status 0, 1 on a failure, 2 on a usage error. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "image_io.h"

static int cmp_u32(const void *a, const void *b)
{
    unsigned x = *(const unsigned *)a, y = *(const unsigned *)b;
    return (x > y) - (x < y);
}

int main(int argc, char **argv)
{
    const char *path = NULL;
    int lanes = 8, longer = 20, rows = 64, cap = -1, bad = 0;
    for (int i = 1; i < argc; i++) {
        if (!strcmp(argv[i], "--lanes") && i + 1 < argc) lanes = atoi(argv[++i]);
        else if (!strcmp(argv[i], "--long") && i + 1 < argc) longer = atoi(argv[++i]);
        else if (!strcmp(argv[i], "--rows") && i + 1 < argc) rows = atoi(argv[++i]);
        else if (!strcmp(argv[i], "--cap") && i + 1 < argc) cap = atoi(argv[++i]);
        else if (argv[i][0] != '-' && !path) path = argv[i];
        else bad = 1;
    }
    if (bad || !path || lanes < 1 || longer < 0 || rows < 1 || (cap < 0 && cap != -1)) {
        fprintf(stderr, "usage: tb-steps STEPS.tif [--lanes N] [--long N] [--rows R] [--cap K] "
                        "(terrabox render --steps STEPS.tif)\n");
        return 2;
    }
    tb_error err = {0};
    int w, h;
    float *f;
    if (tb_read_tiff_float(path, &w, &h, &f, &err)) {
        fprintf(stderr, "tb-steps: %s\n", err.msg);
        return 1;
    }
    size_t n = (size_t)w * h, walking = 0;
    unsigned *walks = malloc((n ? n : 1) * sizeof *walks);
    double *long_by_row = calloc((size_t)h + 1, sizeof *long_by_row);
    if (!walks || !long_by_row) {
        fprintf(stderr, "tb-steps: out of memory for %dx%d counts\n", w, h);
        return 1;
    }
    double total = 0, long_steps = 0, iterations = 0;
    size_t long_rays = 0;
    unsigned max = 0;
    for (int y = 0; y < h; y++)
        for (int x0 = 0; x0 < w; x0 += lanes) {
            unsigned group = 0;
            for (int x = x0; x < x0 + lanes && x < w; x++) {
                float v = f[(size_t)y * w + x];
                if (!(v >= 0 && v == floorf(v) && v < 16777216.0f)) {
                    fprintf(stderr, "tb-steps: %s: pixel (%d, %d) holds %g, not a step count\n", path, x, y, v);
                    return 1;
                }
                unsigned s = (unsigned)v;
                total += s;
                if (s > max) max = s;
                if (s > group) group = s;
                if (s > 0) walks[walking++] = s;
                if (s > (unsigned)longer) {
                    long_rays++;
                    long_steps += s;
                    long_by_row[y] += s;
                }
            }
            iterations += group;
        }
    /* Own rows: per work-item, the busiest lane's column sum (plus, for the
     * set-up variant, one iteration per row it walks). The counts are
     * integers below 2^24 (checked above), exact in float. */
    double own = 0, own_setup = 0;
    for (int y0 = 0; y0 < h; y0 += rows)
        for (int x0 = 0; x0 < w; x0 += lanes) {
            double busiest = 0, busiest_setup = 0;
            for (int x = x0; x < x0 + lanes && x < w; x++) {
                double sum = 0, sum_setup = 0;
                for (int y = y0; y < y0 + rows && y < h; y++) {
                    float v = f[(size_t)y * w + x];
                    sum += v;
                    sum_setup += v + (v > 0);
                }
                if (sum > busiest) busiest = sum;
                if (sum_setup > busiest_setup) busiest_setup = sum_setup;
            }
            own += busiest;
            own_setup += busiest_setup;
        }
    /* The cap: a first pass of at most K iterations a group; the longer rays'
     * remaining steps in groups of `lanes` in pixel order, each group its
     * longest remainder plus a set-up iteration. */
    double pass1 = 0, pass2 = 0, rest = 0, group2 = 0;
    size_t deferred = 0, in_group = 0;
    if (cap >= 0)
        for (int y = 0; y < h; y++)
            for (int x0 = 0; x0 < w; x0 += lanes) {
                double group = 0;
                for (int x = x0; x < x0 + lanes && x < w; x++) {
                    double v = f[(size_t)y * w + x];
                    if (v > group) group = v;
                    if (v > cap) {
                        deferred++;
                        rest += v - cap;
                        if (v - cap > group2) group2 = v - cap;
                        if (++in_group == (size_t)lanes) {
                            pass2 += group2 + 1;
                            group2 = 0;
                            in_group = 0;
                        }
                    }
                }
                pass1 += group < cap ? group : cap;
            }
    if (in_group) pass2 += group2 + 1;
    qsort(walks, walking, sizeof *walks, cmp_u32);
    const double q[4] = {0.5, 0.9, 0.99, 0.999};
    unsigned pct[4] = {0, 0, 0, 0};
    for (int i = 0; i < 4 && walking; i++) pct[i] = walks[(size_t)(q[i] * (double)(walking - 1))];
    /* the rows holding the middle 90% of the long rays' steps */
    int row_lo = -1, row_hi = -1;
    double acc = 0;
    for (int y = 0; y < h && long_steps > 0; y++) {
        acc += long_by_row[y];
        if (row_lo < 0 && acc > 0.05 * long_steps) row_lo = y;
        if (row_hi < 0 && acc >= 0.95 * long_steps) row_hi = y;
    }
    printf("{\"steps\": \"%s\", \"size\": \"%dx%d\", \"steps_total\": %.0f, \"steps_mean\": %.4f, \"walking\": %zu, "
           "\"steps_mean_walking\": %.4f, \"p50\": %u, \"p90\": %u, \"p99\": %u, \"p999\": %u, \"steps_max\": %u, "
           "\"long\": %d, \"long_rays\": %zu, \"long_share\": %.4f, \"long_rows\": [%d, %d], \"lanes\": %d, "
           "\"lane_iterations\": %.0f, \"lane_efficiency\": %.4f, \"rows\": %d, \"own_rows_iterations\": %.0f, "
           "\"own_rows_setup_iterations\": %.0f",
           path, w, h, total, n ? total / (double)n : 0.0, walking, walking ? total / (double)walking : 0.0, pct[0],
           pct[1], pct[2], pct[3], max, longer, long_rays, total > 0 ? long_steps / total : 0.0, row_lo, row_hi,
           lanes, iterations, iterations > 0 ? total / (lanes * iterations) : 0.0, rows, own, own_setup);
    if (cap >= 0)
        printf(", \"cap\": %d, \"cap_pass1\": %.0f, \"cap_deferred\": %zu, \"cap_pass2\": %.0f, \"cap_pass2_ideal\": %.1f",
               cap, pass1, deferred, pass2, rest / lanes);
    printf("}\n");
    free(walks);
    free(long_by_row);
    free(f);
    return 0;
}
