/* The paper's Table 1: frames per second of A (boxes), B (plain) and C
 * (maxmip) on the paper DEM at 1600x900 for tau from 4 to 4096, with A:B and
 * A:C. Every round times B once and A and C at every tau, so the ratios come
 * from the same run; the figures are medians over rounds of per-round
 * medians. Writes <out>.csv and prints a Markdown table. */
#include <stdlib.h>
#include <string.h>

#include "benchlib.h"

#define NTAU 11 /* 4 .. 4096 */

static double steps_mean(tb_renderer *r, uint32_t *steps, size_t n)
{
    bl_read(r, NULL, NULL, steps);
    double sum = 0;
    for (size_t i = 0; i < n; i++) sum += steps[i];
    return sum / (double)n;
}

int main(int argc, char **argv)
{
    bl_bench b;
    bl_start(argc, argv, "table1", &b);
    const bl_opts o = b.o;
    tb_renderer *r = &b.r;
    tb_camera cam = b.cam;
    size_t npix = (size_t)o.w * o.h;
    uint32_t *steps = malloc(npix * sizeof *steps);
    double *tb = calloc((size_t)o.rounds, sizeof *tb);
    double *ta = calloc((size_t)o.rounds * NTAU, sizeof *ta), *tc = calloc((size_t)o.rounds * NTAU, sizeof *tc);
    double sa[NTAU], sc[NTAU], sb = 0;
    unsigned boxes[NTAU];
    if (!steps || !tb || !ta || !tc) {
        fprintf(stderr, "table1: out of memory\n");
        return 1;
    }
    tb_render_params p = {.tau = 16, .lod_factor = 4, .march_step = 1, .sun = {0.408, 0.408, 0.816}};
    tb_frame_stats st;
    /* Untimed warm-up: the first frame of a method compiles its kernels. */
    for (int m = TB_METHOD_BOXES; m <= TB_METHOD_MAXMIP; m++) {
        p.method = (tb_method)m;
        bl_time(r, &cam, &p, 1, &st);
    }
    for (int k = 0; k < o.rounds; k++) {
        p.method = TB_METHOD_PLAIN;
        p.tau = 16;
        tb[k] = bl_time(r, &cam, &p, o.frames, &st);
        if (k == 0) sb = steps_mean(r, steps, npix);
        for (int t = 0; t < NTAU; t++) {
            p.tau = 4 << t;
            p.method = TB_METHOD_BOXES;
            ta[t * o.rounds + k] = bl_time(r, &cam, &p, o.frames, &st);
            boxes[t] = st.boxes;
            if (k == 0) sa[t] = steps_mean(r, steps, npix);
            p.method = TB_METHOD_MAXMIP;
            tc[t * o.rounds + k] = bl_time(r, &cam, &p, o.frames, &st);
            if (k == 0) sc[t] = steps_mean(r, steps, npix);
        }
        fprintf(stderr, "table1: round %d of %d done\n", k + 1, o.rounds);
    }
    char path[1024];
    FILE *csv = bl_open_csv(&b, "table1", path, sizeof path);
    double mb = bl_median(tb, o.rounds);
    fprintf(csv, "tau,boxes,a_ms,c_ms,b_ms,a_fps,c_fps,b_fps,a_over_b,a_over_c,a_steps,c_steps,b_steps\n");
    printf("| tau | boxes | A fps | C fps | B fps | A:B | A:C | steps/ray A | C | B |\n");
    printf("|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n");
    for (int t = 0; t < NTAU; t++) {
        double ma = bl_median(ta + t * o.rounds, o.rounds), mc = bl_median(tc + t * o.rounds, o.rounds);
        fprintf(csv, "%d,%u,%.3f,%.3f,%.3f,%.3f,%.3f,%.3f,%.3f,%.3f,%.3f,%.3f,%.3f\n", 4 << t, boxes[t], ma, mc, mb,
                1e3 / ma, 1e3 / mc, 1e3 / mb, mb / ma, mc / ma, sa[t], sc[t], sb);
        printf("| %d | %u | %.2f | %.2f | %.2f | %.1fx | %.2fx | %.2f | %.2f | %.1f |\n", 4 << t, boxes[t], 1e3 / ma,
               1e3 / mc, 1e3 / mb, mb / ma, mc / ma, sa[t], sc[t], sb);
    }
    fclose(csv);
    printf("(CSV: %s)\n", path);
    free(steps);
    free(tb);
    free(ta);
    free(tc);
    bl_finish(&b);
    return 0;
}
