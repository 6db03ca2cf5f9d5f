/* Error against run time for every setting that trades accuracy for speed:
 * A and C with LOD factors 1..16 and tau 4..256, A at each of those with the
 * command line's cut too (--lod-exact-below TB_LOD_EXACT_BELOW: frames that
 * few rays enter coarse are cast at level 0, so the command line's default,
 * tau 16 and factor 4 with the cut, is a point of its own), march with steps
 * 0.5..8 texels, and the exact settings (B, A and C with --no-lod) for
 * reference.
 * Error is measured against B's image (the exact surface; tests check it
 * against the double-precision reference): pixels with the wrong hit/miss,
 * median and 99th-percentile relative depth error over pixels both hit,
 * PSNR of the colour image, and `bad`, the fraction of pixels with the wrong
 * hit/miss or a depth off by more than 0.1%, which ranks the settings.
 * Frame times are medians over rounds of per-round medians, settings
 * interleaved within each round. Writes <out>_<view>.csv with a `pareto`
 * column (1: no other setting is both faster and less wrong). */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "benchlib.h"

typedef struct setting {
    tb_render_params p;
    double *ms;              /* per round */
    double frame_ms, wrong, med_rel, p99_rel, bad, psnr;
    int pareto;
    int level0;              /* the frame was cast at level 0 (the cut) */
    int is_ref;              /* B itself: its errors are zero by definition, not measured */
} setting;

/* Errors of (depth, rgba) against the reference (rd, rc). */
static void measure(setting *s, const float *depth, const uint8_t *rgba, const float *rd, const uint8_t *rc,
                    size_t n)
{
    bl_errors e;
    if (bl_depth_errors(depth, rd, n, &e)) {
        fprintf(stderr, "pareto: out of memory\n");
        exit(1);
    }
    s->wrong = e.wrong;
    s->bad = e.bad;
    s->med_rel = e.med_rel;
    s->p99_rel = e.p99_rel;
    double se = 0;
    for (size_t i = 0; i < n; i++)
        for (int c = 0; c < 3; c++) {
            double d = (double)rgba[4 * i + c] - rc[4 * i + c];
            se += d * d;
        }
    double mse = se / (3.0 * n);
    s->psnr = mse > 0 ? 10 * log10(255.0 * 255.0 / mse) : INFINITY;
}

int main(int argc, char **argv)
{
    bl_bench b;
    bl_start(argc, argv, "pareto", &b);
    const bl_opts o = b.o;
    tb_renderer *r = &b.r;
    tb_camera cam = b.cam;

    setting set[128];
    memset(set, 0, sizeof set); /* every field defined, whichever the loop below fills */
    int ns = 0;
    const tb_render_params base = {.tau = 16, .lod_factor = 4, .march_step = 1, .sun = {0.408, 0.408, 0.816}};
    tb_render_params p = base;
    p.method = TB_METHOD_PLAIN;
    /* The reference itself, first: the image the others are compared with,
     * so its errors are exactly zero (PSNR infinite) by definition. */
    set[ns] = (setting){.p = p, .is_ref = 1, .psnr = INFINITY};
    ns++;
    const tb_method lodded[2] = {TB_METHOD_BOXES, TB_METHOD_MAXMIP};
    for (int m = 0; m < 2; m++) {
        p = base;
        p.method = lodded[m];
        p.no_lod = 1;
        set[ns++].p = p;
        p.no_lod = 0;
        for (int t = 4; t <= 256; t *= 2)
            for (double f = 1; f <= 16; f *= 2) {
                p.tau = t;
                p.lod_factor = f;
                p.lod_exact_below = 0; /* the paper's LOD, kept at every share */
                set[ns++].p = p;
                if (lodded[m] != TB_METHOD_BOXES) continue;
                p.lod_exact_below = TB_LOD_EXACT_BELOW;
                set[ns++].p = p;
            }
    }
    for (double st = 0.5; st <= 8; st *= 2) {
        p = base;
        p.method = TB_METHOD_MARCH;
        p.march_step = st;
        set[ns++].p = p;
    }
    size_t n = (size_t)o.w * o.h;
    float *rd = malloc(n * sizeof *rd), *depth = malloc(n * sizeof *depth);
    uint8_t *rc = malloc(n * 4), *rgba = malloc(n * 4);
    if (!rd || !depth || !rc || !rgba) {
        fprintf(stderr, "pareto: out of memory\n");
        return 1;
    }
    for (int i = 0; i < ns; i++) {
        set[i].ms = calloc((size_t)o.rounds, sizeof(double));
        if (!set[i].ms) return 1;
    }
    tb_frame_stats st;
    for (int k = 0; k < o.rounds; k++) {
        for (int i = 0; i < ns; i++) {
            if (k == 0) bl_time(r, &cam, &set[i].p, 1, &st); /* warm-up: kernels compile on first use */
            set[i].ms[k] = bl_time(r, &cam, &set[i].p, o.frames, &st);
            if (k > 0) continue;
            set[i].level0 = st.level0_cast;
            /* Errors are deterministic: measured once, in the first round. */
            if (i == 0) {
                bl_read(r, rc, rd, NULL);
            } else {
                bl_read(r, rgba, depth, NULL);
                measure(&set[i], depth, rgba, rd, rc, n);
            }
        }
        fprintf(stderr, "pareto: round %d of %d done\n", k + 1, o.rounds);
    }
    for (int i = 0; i < ns; i++) set[i].frame_ms = bl_median(set[i].ms, o.rounds);
    for (int i = 0; i < ns; i++) {
        set[i].pareto = 1;
        for (int j = 0; j < ns && set[i].pareto; j++)
            if (j != i && set[j].frame_ms <= set[i].frame_ms && set[j].bad <= set[i].bad &&
                (set[j].frame_ms < set[i].frame_ms || set[j].bad < set[i].bad))
                set[i].pareto = 0;
    }
    char path[1024];
    FILE *csv = bl_open_csv(&b, "pareto", path, sizeof path);
    fprintf(csv, "# plain is the reference: its error columns are 0 (psnr inf) by definition, not measured\n");
    fprintf(csv, "method,tau,lod_factor,no_lod,step,lod_exact_below,level0_cast,frame_ms,wrong_hitmiss,median_rel,"
                 "p99_rel,bad,psnr_db,pareto\n");
    printf("B plain is the reference: its errors are 0 by definition (not measured), shown as \"ref\". \"cut\": "
           "--lod-exact-below, and \"level 0\" where the frame was cast there; tau 16, lod 4 with the cut is the "
           "command line's default.\n");
    printf("| method | tau | lod | cut | step | frame ms | wrong hit/miss | median rel | p99 rel | bad | PSNR dB | front |\n");
    printf("|---|---:|---:|---|---:|---:|---:|---:|---:|---:|---:|:---:|\n");
    for (int i = 0; i < ns; i++) {
        const tb_render_params *q = &set[i].p;
        int lodded = q->method == TB_METHOD_BOXES || q->method == TB_METHOD_MAXMIP;
        fprintf(csv, "%s,%d,%g,%d,%g,%g,%d,%.3f,%.6g,%.6g,%.6g,%.6g,%.3f,%d\n", tb_method_name(q->method), q->tau,
                q->lod_factor, q->no_lod, q->march_step, q->lod_exact_below, set[i].level0, set[i].frame_ms,
                set[i].wrong, set[i].med_rel, set[i].p99_rel, set[i].bad, set[i].psnr, set[i].pareto);
        char tau[16] = "", lod[16] = "", step[16] = "", cut[32] = "";
        if (q->lod_exact_below > 0 && !q->no_lod)
            snprintf(cut, sizeof cut, "%g%s", q->lod_exact_below, set[i].level0 ? " (level 0)" : "");
        if (lodded) snprintf(tau, sizeof tau, "%d", q->tau);
        if (lodded) snprintf(lod, sizeof lod, "%s", q->no_lod ? "off" : "");
        if (lodded && !q->no_lod) snprintf(lod, sizeof lod, "%g", q->lod_factor);
        if (q->method == TB_METHOD_MARCH) snprintf(step, sizeof step, "%g", q->march_step);
        if (set[i].is_ref) {
            printf("| %s | %s | %s | %s | %s | %.1f | ref | ref | ref | ref | ref | %s |\n", tb_method_name(q->method),
                   tau, lod, cut, step, set[i].frame_ms, set[i].pareto ? "yes" : "");
            continue;
        }
        printf("| %s | %s | %s | %s | %s | %.1f | %.4f%% | %.2e | %.2e | %.4f%% | %.1f | %s |\n",
               tb_method_name(q->method), tau, lod, cut, step, set[i].frame_ms, 100 * set[i].wrong, set[i].med_rel, set[i].p99_rel, 100 * set[i].bad,
               set[i].psnr, set[i].pareto ? "yes" : "");
    }
    fclose(csv);
    printf("(CSV: %s)\n", path);
    for (int i = 0; i < ns; i++) free(set[i].ms);
    free(rd);
    free(depth);
    free(rc);
    free(rgba);
    bl_finish(&b);
    return 0;
}
