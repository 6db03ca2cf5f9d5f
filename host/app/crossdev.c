#include "crossdev.h"

#include <math.h>
#include <stdlib.h>

void tb_agreement_measure(const float *a, const float *b, long n, tb_agreement *ag)
{
    *ag = (tb_agreement){.pixels = n};
    for (long i = 0; i < n; i++) {
        int ha = isfinite(a[i]), hb = isfinite(b[i]);
        if (ha != hb) {
            ag->hitmiss_differ++;
        } else if (ha) {
            double e = fabs((double)a[i] - b[i]) / fmax(b[i], 1e-30);
            ag->both_hit++;
            ag->rel_over += e > 1e-4;
            if (e > ag->rel_max) ag->rel_max = e;
        }
    }
}

int tb_agreement_ok(const tb_agreement *ag)
{
    return ag->hitmiss_differ * 1000 <= ag->pixels && ag->rel_over * 1000 <= ag->both_hit;
}

/* One frame on device `dev` into depth (and rgba when not NULL). Its time
 * is a first frame's, so it includes compiling the kernels for that device. */
static tb_status render_on(int dev, const tb_dem *dem, double sx, double sy, double sz, const tb_camera *cam,
                           const tb_render_params *p, float *depth, uint8_t *rgba, char *name, size_t name_n,
                           double *ms, tb_error *err)
{
    char sel[16];
    snprintf(sel, sizeof sel, "%d", dev);
    tb_cl cl;
    tb_renderer r;
    tb_status s = tb_cl_open(&cl, sel, err);
    if (s) return s;
    snprintf(name, name_n, "%s", cl.device_name);
    tb_renderer_opts ropts = tb_renderer_opts_of(p);
    s = tb_renderer_init_with(&r, &cl, dem, sx, sy, sz, &ropts, err);
    if (!s) {
        tb_frame_stats st;
        s = tb_renderer_frame(&r, cam, p, &st, err);
        if (!s) s = tb_renderer_read(&r, rgba, depth, NULL, err);
        *ms = st.frame_ms;
        tb_renderer_release(&r);
    }
    tb_cl_close(&cl);
    return s;
}

tb_status tb_crossdev_run(const tb_dem *dem, double sx, double sy, double sz, const tb_camera *cam,
                          const tb_render_params *p, FILE *out, float *depth0, uint8_t *rgba0, int *all_agree,
                          tb_error *err)
{
    int n = tb_cl_device_count();
    if (n < 1) return tb_fail(err, TB_ECL, "devices: no OpenCL device found");
    long npix = (long)cam->w * cam->h;
    float *ref = malloc((size_t)npix * sizeof *ref), *depth = malloc((size_t)npix * sizeof *depth);
    tb_status s = TB_OK;
    if (!ref || !depth) {
        s = tb_fail(err, TB_ENOMEM, "render: cannot allocate depth maps for %dx%d", cam->w, cam->h);
        goto done;
    }
    *all_agree = 1;
    char name[256];
    double ms = 0;
    for (int dev = 0; dev < n && !s; dev++) {
        s = render_on(dev, dem, sx, sy, sz, cam, p, dev ? depth : ref, dev || p->no_colour ? NULL : rgba0, name, sizeof name, &ms,
                      err);
        if (s) break;
        if (dev == 0) {
            fprintf(out, "device 0 (%s): %.1f ms, the reference\n", name, ms);
            continue;
        }
        tb_agreement ag;
        tb_agreement_measure(depth, ref, npix, &ag);
        int ok = tb_agreement_ok(&ag);
        *all_agree &= ok;
        fprintf(out, "device %d (%s): %.1f ms; against device 0: hit/miss differ on %ld of %ld pixels, "
                     "relative depth difference > 1e-4 on %ld of %ld, max %.2e: %s\n",
                dev, name, ms, ag.hitmiss_differ, ag.pixels, ag.rel_over, ag.both_hit, ag.rel_max,
                ok ? "agree" : "DISAGREE");
    }
    if (!s && n == 1) fprintf(out, "only one device: nothing to compare\n");
    if (!s && depth0) for (long i = 0; i < npix; i++) depth0[i] = ref[i];
done:
    free(ref);
    free(depth);
    return s;
}
