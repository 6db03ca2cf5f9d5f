/* The paper's Fig. 8: steps per ray of B (plain), C (maxmip) and A (boxes)
 * on the same frame, as heat maps side by side in one PNG (<out>_<view>.png),
 * with the mean and max steps per ray printed for each. */
#include <stdlib.h>
#include <string.h>

#include "benchlib.h"
#include "heatmap.h"
#include "image_io.h"

int main(int argc, char **argv)
{
    bl_bench b;
    bl_start(argc, argv, "fig8", &b);
    const bl_opts o = b.o;
    tb_renderer *r = &b.r;
    tb_camera cam = b.cam;
    size_t npix = (size_t)o.w * o.h;
    const int gap = 8, W = 3 * o.w + 2 * gap;
    uint32_t *steps = malloc(npix * sizeof *steps);
    uint8_t *panel = malloc(npix * 4), *img = calloc((size_t)W * o.h * 4, 1);
    if (!steps || !panel || !img) {
        fprintf(stderr, "fig8: out of memory\n");
        return 1;
    }
    bl_header(stdout, "fig8", &o, &b.cl);
    const tb_method order[3] = {TB_METHOD_PLAIN, TB_METHOD_MAXMIP, TB_METHOD_BOXES};
    const char *label[3] = {"B (plain)", "C (maxmip)", "A (boxes)"};
    printf("| panel | method | steps/ray mean | max | frame ms |\n|---|---|---:|---:|---:|\n");
    for (int k = 0; k < 3; k++) {
        tb_render_params p = {.method = order[k], .tau = 16, .lod_factor = 4, .march_step = 1,
                              .sun = {0.408, 0.408, 0.816}};
        tb_frame_stats st;
        double ms = bl_time(r, &cam, &p, o.frames, &st);
        bl_read(r, NULL, NULL, steps);
        double sum = 0;
        uint32_t mx = 0;
        for (size_t i = 0; i < npix; i++) {
            sum += steps[i];
            if (steps[i] > mx) mx = steps[i];
        }
        printf("| %s | %s | %.2f | %u | %.1f |\n", k == 0 ? "left" : k == 1 ? "middle" : "right", label[k],
               sum / (double)npix, mx, ms);
        tb_heatmap_steps(steps, npix, panel);
        for (int y = 0; y < o.h; y++)
            memcpy(img + ((size_t)y * W + (size_t)k * (o.w + gap)) * 4, panel + (size_t)y * o.w * 4, (size_t)o.w * 4);
    }
    for (int y = 0; y < o.h; y++) /* white separators */
        for (int k = 1; k < 3; k++)
            memset(img + ((size_t)y * W + (size_t)k * (o.w + gap) - gap) * 4, 255, (size_t)gap * 4);
    char path[1024];
    snprintf(path, sizeof path, "%s_%s.png", o.out, o.view);
    tb_error err = {0};
    if (tb_write_png_rgba(path, W, o.h, img, &err)) {
        fprintf(stderr, "fig8: %s\n", err.msg);
        return 1;
    }
    printf("(image: %s; colour scale: log2 of steps, 1 to 4096, dark blue to red to white)\n", path);
    free(steps);
    free(panel);
    free(img);
    bl_finish(&b);
    return 0;
}
