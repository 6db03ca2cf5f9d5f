/* libFuzzer targets for every loader terrabox has. TB_FUZZ_TARGET picks one:
 *   1 TIFF/GeoTIFF, 2 SRTM .hgt, 3 PNG: the bytes become a file with that
 *     extension (the loaders read files), then tb_dem_info_read and
 *     tb_dem_load run on it;
 *   4 camera path: tb_path_parse on the bytes as text, then a few cameras;
 *   5 pyramid file (.tbpyr): as 1-3, then tb_pyramid_open, every mipmap level, every tile and
 *     every level's whole window;
 *   6 GPX track: tb_gpx_parse on the bytes, then its camera path over a small
 *     geographic DEM, and a few cameras.
 * Built for fuzzing by scripts/fuzz.sh (clang -fsanitize=fuzzer), and without
 * libFuzzer by tests/CMakeLists.txt, where tests/fuzz/replay.c feeds it the
 * stored findings in tests/fuzz/corpus/ as a regression test. */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "dem.h"
#include "georef.h"
#include "gpx.h"
#include "path.h"
#include "pyramid.h"

#ifndef TB_FUZZ_TARGET
#error "define TB_FUZZ_TARGET (1 tiff, 2 hgt, 3 png, 4 path, 5 pyramid, 6 gpx)"
#endif

#if TB_FUZZ_TARGET != 4 && TB_FUZZ_TARGET != 6
static const char *const EXT[] = {"", "tif", "hgt", "png", "", "tbpyr"};
#endif

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    tb_error err = {0};
#if TB_FUZZ_TARGET == 4
    char *text = malloc(size + 1);
    if (!text) return 0;
    memcpy(text, data, size);
    text[size] = '\0';
    tb_path path = {0};
    if (tb_path_parse(text, "fuzz.path", &path, &err) == TB_OK) {
        tb_camera cam = {.w = 16, .h = 9};
        for (int f = 0; f < 5; f++) tb_path_camera(&path, f, 5, &cam);
    }
    tb_path_free(&path);
    free(text);
#elif TB_FUZZ_TARGET == 6
    tb_gpx gpx;
    if (tb_gpx_parse((const char *)data, size, "fuzz.gpx", &gpx, &err) == TB_OK) {
        /* 3 x 3 samples, one a void, 0.1 degree apart from (10 E, 45 N). */
        float h[9] = {1, 2, 3, 4, NAN, 6, 7, 8, 9};
        tb_dem dem = {.width = 3, .height = 3, .h = h, .has_origin = 1, .geographic = 1, .x0 = 10, .y0 = 45,
                      .dx = 0.1, .dy = 0.1, .min = 1, .max = 9};
        tb_dem_geographic_scale(0.1, 0.1, 44.9, &dem.sx, &dem.sy);
        tb_georef g;
        tb_path path = {0};
        tb_gpx_camera c = {300, 1000, 45};
        if (tb_georef_from_dem(&dem, "fuzz", "fuzz", dem.sx, dem.sy, 1, &g, &err) == TB_OK &&
            tb_gpx_path(&gpx, "fuzz.gpx", &g, &dem, 1, &c, &path, &err) == TB_OK) {
            tb_camera cam = {.w = 16, .h = 9};
            for (int f = 0; f < 5; f++) tb_path_camera(&path, f, 5, &cam);
        }
        tb_path_free(&path);
        tb_gpx_free(&gpx);
    }
#else
    /* Memory-backed and per process, so parallel fuzzers do not collide. */
    char file[96];
    snprintf(file, sizeof file, "/dev/shm/tbfuzz-%ld.%s", (long)getpid(), EXT[TB_FUZZ_TARGET]);
    FILE *f = fopen(file, "wb");
    if (!f) return 0;
    fwrite(data, 1, size, f);
    fclose(f);
    tb_dem dem = {0};
    tb_dem_info_read(file, &dem, &err);
    tb_dem_free(&dem);
    tb_dem_load(file, &dem, &err);
    tb_dem_free(&dem);
#if TB_FUZZ_TARGET == 5
    tb_pyramid p;
    if (tb_pyramid_open(file, &p, &err) == TB_OK) {
        for (int m = 0; m < p.nlevels; m++) {
            const tb_pyramid_level *l = &p.levels[m];
            for (int ty = 0; ty < l->tiles_y; ty++)
                for (int tx = 0; tx < l->tiles_x; tx++) {
                    tb_pyramid_tile t;
                    tb_pyramid_tile_get(&p, m, tx, ty, &t, &err);
                }
            /* The open checks bound a level by the file's size. */
            float *w = malloc(sizeof *w * (size_t)l->width * l->height);
            if (w) tb_pyramid_read_window(&p, m, 0, 0, l->width, l->height, w, &err);
            free(w);
        }
        for (int k = p.mip_first; k < p.mip_levels; k++) {
            const float *v;
            if (tb_pyramid_mip_get(&p, k, &v, &err) == TB_OK) {
                volatile float sink = v[(size_t)p.mip_cw[k] * p.mip_ch[k] - 1]; /* its last value is mapped */
                (void)sink;
            }
        }
        tb_pyramid_stale(&p, &err);
        tb_pyramid_close(&p);
    }
#endif
    unlink(file);
#endif
    return 0;
}
