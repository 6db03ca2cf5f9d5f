/* The tiled rasterizer's first box per pixel equals a brute-force loop of
 * the reference slab test over every box of the frame, in double. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "test.h"
#include "testlib.h"

static void check_case(tb_renderer *r, const tb_camera *cam, int tau, double lodf, int no_lod, const char *what)
{
    tb_error err = {0};
    tb_split_params sp;
    tl_split(r, cam, tau, lodf, no_lod, &sp);
    double ms = 0;
    if (tb_raster_run(r->cl, &r->raster, &r->scan, r->split.boxes, r->split.nboxes, sp.frame, cam->w, cam->h, &ms,
                      &err) ||
        tb_cl_finish(r->cl, "raster", &err)) {
        fprintf(stderr, "%s: %s\n", what, err.msg);
        exit(1);
    }
    long nb = r->split.nboxes, npix = (long)cam->w * cam->h;
    float (*boxes)[8] = malloc((size_t)(nb ? nb : 1) * sizeof *boxes); /* float8 each; malloc does not align cl_float8 */
    cl_int *eb = malloc((size_t)npix * sizeof *eb);
    cl_float *et = malloc((size_t)npix * sizeof *et);
    CHECK(boxes && eb && et);
    if (nb)
        CHECK(clEnqueueReadBuffer(r->cl->queue, r->split.boxes, CL_TRUE, 0, (size_t)nb * sizeof *boxes, boxes, 0,
                                  NULL, NULL) == CL_SUCCESS);
    CHECK(clEnqueueReadBuffer(r->cl->queue, r->raster.entry_box, CL_TRUE, 0, (size_t)npix * sizeof *eb, eb, 0, NULL,
                              NULL) == CL_SUCCESS);
    CHECK(clEnqueueReadBuffer(r->cl->queue, r->raster.entry_t, CL_TRUE, 0, (size_t)npix * sizeof *et, et, 0, NULL,
                              NULL) == CL_SUCCESS);
    ref_camera rc = tl_to_ref_camera(cam);
    double zref = r->terrain.zref; /* boxes are in the device frame, heights from zref */
    tb_frame_consts fc = tl_read_view(r);
    long covered = 0, bad = 0;
    for (int py = 0; py < cam->h; py++)
        for (int px = 0; px < cam->w; px++) {
            double o[3], d[3];
            ref_pixel_ray(&rc, r->terrain.sx, r->terrain.sy, px, py, o, d);
            double best = INFINITY;
            for (long b = 0; b < nb; b++) {
                double lo[3] = {boxes[b][0], boxes[b][1], boxes[b][2] + zref};
                double hi[3] = {boxes[b][4], boxes[b][5], boxes[b][6] + zref};
                double tn, tf;
                if (ref_ray_box(o, d, lo, hi, &tn, &tf) && tn < best) best = tn;
            }
            long p = (long)py * cam->w + px;
            int b = eb[p];
            double et_eye = et[p] + tl_ray_start(&fc, cam, px, py);
            covered += isfinite(best) != 0;
            double tol = 1e-4 * fabs(best) + 1e-4;
            int ok;
            if (!isfinite(best)) {
                ok = b == -1;
            } else {
                ok = b >= 0 && b < nb && fabs(et_eye - best) <= tol;
                if (ok) {
                    /* The chosen box must itself be entered at that distance. */
                    double lo[3] = {boxes[b][0], boxes[b][1], boxes[b][2] + zref};
                    double hi[3] = {boxes[b][4], boxes[b][5], boxes[b][6] + zref};
                    double tn, tf;
                    ok = ref_ray_box(o, d, lo, hi, &tn, &tf) && fabs(tn - best) <= tol;
                }
            }
            if (!ok && bad++ < 5)
                fprintf(stderr, "  pixel (%d,%d): device box %d t %.7g, reference t %.7g\n", px, py, b, et_eye, best);
        }
    printf("%-44s boxes %6ld covered %6ld/%ld mismatched %ld\n", what, nb, covered, npix, bad);
    /* Grazing rays along a box edge may round either way in float. */
    CHECK_LE(bad, npix / 1000);
    free(boxes);
    free(eb);
    free(et);
}

int main(void)
{
    tb_cl cl;
    tl_open_device(&cl);
    tb_error err = {0};
    tb_dem dem;
    tl_dem_hills(&dem, 700, 433, 30, 0, 5);
    tb_renderer r;
    CHECK(tb_renderer_init(&r, &cl, &dem, 1, 1, 1, &err) == TB_OK);
    struct { double az, el, dist; int w, h; const char *what; } views[] = {
        {0, 25, 0.9, 320, 180, "oblique"}, {40, 4, 0.5, 320, 180, "low, towards the horizon"},
        {180, 80, 0.6, 200, 200, "nearly straight down"}, {90, 2, 0.08, 256, 144, "near the ground"},
        {0, 25, 0.9, 7, 3, "7x3 image"}, {0, 25, 0.9, 1, 1, "1x1 image"}};
    for (size_t v = 0; v < sizeof views / sizeof views[0]; v++) {
        tb_camera cam = tl_camera_orbit(&dem, 1, 1, 1, views[v].az, views[v].el, views[v].dist, views[v].w, views[v].h);
        check_case(&r, &cam, 16, 4, 0, views[v].what);
        check_case(&r, &cam, 8, 2, 0, views[v].what);
        check_case(&r, &cam, 16, 4, 1, views[v].what);
    }
    /* Straight down with an axis-aligned basis: zero direction components. */
    tb_camera down = {.eye = {350, 216, 500}, .at = {350, 216, 0}, .up = {0, 1, 0}, .fov = 60, .w = 160, .h = 160};
    check_case(&r, &down, 16, 4, 0, "straight down, axis-aligned");
    tb_renderer_release(&r);
    tb_dem_free(&dem);
    tb_cl_close(&cl);
    return 0;
}
