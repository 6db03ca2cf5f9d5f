/* Cross-device agreement: every OpenCL device found renders the same scenes
 * (every method that casts the exact surface, and A with its default LOD),
 * and each device's depth maps must match the first device's: the same
 * hit/miss on >= 99.9% of pixels and relative depth differences <= 1e-4 on
 * >= 99.9% of pixels both hit. Prints the device pairs compared. ctest runs it
 * with POCL_DEVICES="pthread basic" and Intel's OpenCL runtime beside PoCL,
 * and requires both (TB_REQUIRE_DEVICES), so two compilers are compared. */
#define _DEFAULT_SOURCE
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "test.h"
#include "testlib.h"

#define NSCENES 3
#define NMODES 4
#define PW 160
#define PH 90

typedef struct mode { tb_method m; int no_lod; } mode;
static const mode MODES[NMODES] = {
    {TB_METHOD_BOXES, 1}, {TB_METHOD_PLAIN, 1}, {TB_METHOD_MAXMIP, 1}, {TB_METHOD_BOXES, 0}};

/* Renders every scene and mode on device `dev` into depth[scene][mode]. */
static void render_all(int dev, tb_dem *dems, float (*depth)[NMODES][PW * PH], char *name, size_t name_n)
{
    char sel[16];
    snprintf(sel, sizeof sel, "%d", dev);
    tb_cl cl;
    tb_error err = {0};
    if (tb_cl_open(&cl, sel, &err)) {
        fprintf(stderr, "device %d: %s\n", dev, err.msg);
        exit(1);
    }
    snprintf(name, name_n, "%s on %s", cl.device_name, cl.platform_name);
    for (int s = 0; s < NSCENES; s++) {
        tb_renderer r;
        if (tb_renderer_init(&r, &cl, &dems[s], 1, 1, 1, &err)) {
            fprintf(stderr, "%s: %s\n", cl.device_name, err.msg);
            exit(1);
        }
        tb_camera cam = tl_camera_orbit(&dems[s], 1, 1, 1, 25.0 + 40 * s, 12.0 + 10 * s, 0.7, PW, PH);
        for (int k = 0; k < NMODES; k++) {
            tb_render_params p = {.method = MODES[k].m, .no_lod = MODES[k].no_lod, .tau = 16, .lod_factor = 4,
                                  .march_step = 1, .sun = {0, 0, 1}};
            tb_frame_stats st;
            if (tb_renderer_frame(&r, &cam, &p, &st, &err) ||
                tb_renderer_read(&r, NULL, depth[s][k], NULL, &err)) {
                fprintf(stderr, "%s: %s\n", cl.device_name, err.msg);
                exit(1);
            }
        }
        tb_renderer_release(&r);
    }
    tb_cl_close(&cl);
}

/* Every name in $TB_REQUIRE_DEVICES (comma-separated platform or device name
 * substrings, as --device takes them) must be among the devices: a missing
 * implementation fails the test instead of shrinking it. Returns 77 where the
 * only one missing is Intel's runtime on a CPU it refuses, else 0 or 1. */
static int check_required(void)
{
    const char *req = getenv("TB_REQUIRE_DEVICES");
    char list[256];
    snprintf(list, sizeof list, "%s", req ? req : "");
    int missing = 0, refused = 0;
    for (char *save, *name = strtok_r(list, ",", &save); name; name = strtok_r(NULL, ",", &save)) {
        tb_cl cl;
        tb_error err = {0};
        if (tb_cl_open(&cl, name, &err) == TB_OK) {
            tb_cl_close(&cl);
            continue;
        }
        char why[512];
        if (strstr(name, "Intel") && tl_intel_refuses_cpu(why, sizeof why)) {
            printf("SKIP: %s\n", why);
            refused = 1;
        } else {
            fprintf(stderr, "required device \"%s\" missing: %s\n", name, err.msg);
            missing = 1;
        }
    }
    return missing ? 1 : refused ? TB_SKIP_CODE : 0;
}

int main(void)
{
    int n = tb_cl_device_count();
    printf("%d OpenCL device(s)\n", n);
    if (n < 1) {
        fprintf(stderr, "no OpenCL device\n");
        return 1;
    }
    int req = check_required();
    if (req == 1) return 1;
    tb_dem dems[NSCENES];
    tl_dem_hills(&dems[0], 257, 193, 30, 0, 7);
    tl_dem_hills(&dems[1], 301, 211, 20, 13, 8); /* with voids */
    tl_dem_hills(&dems[2], 129, 389, 60, 0, 9);  /* steep, taller than wide */
    size_t bytes = sizeof(float[NSCENES][NMODES][PW * PH]);
    float(*ref)[NMODES][PW * PH] = malloc(bytes), (*other)[NMODES][PW * PH] = malloc(bytes);
    CHECK(ref && other);
    char ref_name[600], name[600];
    render_all(0, dems, ref, ref_name, sizeof ref_name);
    int ok = 1;
    for (int dev = 1; dev < n; dev++) {
        render_all(dev, dems, other, name, sizeof name);
        printf("comparing device %d (%s) with device 0 (%s)\n", dev, name, ref_name);
        double *b = malloc(PW * PH * sizeof *b);
        CHECK(b != NULL);
        for (int s = 0; s < NSCENES; s++)
            for (int k = 0; k < NMODES; k++) {
                for (int i = 0; i < PW * PH; i++) b[i] = ref[s][k][i];
                tl_depth_cmp c = tl_compare_depth(other[s][k], b, PW * PH, 1e-4);
                char what[96];
                snprintf(what, sizeof what, "  scene %d %s%s", s, tb_method_name(MODES[k].m),
                         MODES[k].no_lod ? " no-lod" : "");
                ok &= tl_depth_ok(what, &c, 1e-4);
            }
        free(b);
    }
    if (n == 1) printf("only one device: nothing to compare (set POCL_DEVICES=\"pthread basic\")\n");
    free(ref);
    free(other);
    for (int s = 0; s < NSCENES; s++) tb_dem_free(&dems[s]);
    CHECK(ok);
    return n > 1 ? req : TB_SKIP_CODE;
}
