/* libFuzzer targets for every loader terrabox has. TB_FUZZ_TARGET picks one:
 *   1 TIFF/GeoTIFF, 2 SRTM .hgt, 3 PNG: the bytes become a file with that
 *     extension (the loaders read files), then tb_dem_info_read and
 *     tb_dem_load run on it;
 *   4 camera path: tb_path_parse on the bytes as text, then a few cameras;
 *   5 pyramid file (.tbpyr): as 1-3, then tb_pyramid_open, every tile and
 *     every level's whole window.
 * Built for fuzzing by scripts/fuzz.sh (clang -fsanitize=fuzzer), and without
 * libFuzzer by tests/CMakeLists.txt, where tests/fuzz/replay.c feeds it the
 * stored findings in tests/fuzz/corpus/ as a regression test. */
#define _POSIX_C_SOURCE 200809L
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "dem.h"
#include "path.h"
#include "pyramid.h"

#ifndef TB_FUZZ_TARGET
#error "define TB_FUZZ_TARGET (1 tiff, 2 hgt, 3 png, 4 path, 5 pyramid)"
#endif

#if TB_FUZZ_TARGET != 4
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
        tb_pyramid_stale(&p, &err);
        tb_pyramid_close(&p);
    }
#endif
    unlink(file);
#endif
    return 0;
}
