/* bench/tb-bigdem: its N = 1025 output (two rows and columns of 512-sample
 * tiles, the last ones partial) read by tb_dem_load against bigdem.h's
 * terrain evaluated here directly (double sines, no tables), its
 * georeferencing, --deflate giving the same samples, a pyramid of it through
 * the TIFF window reader equal to one of the loaded DEM, and a failed write
 * leaving nothing. argv[1]: the tb-bigdem executable. */
#define _POSIX_C_SOURCE 200809L

#include "../bench/bigdem.h"
#include "dem.h"
#include "pyramid.h"
#include "test.h"
#include "test_tmpdir.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

static char tmpdir[64];

static void run(const char *tool, const char *args, int want_ok)
{
    char cmd[1024];
    snprintf(cmd, sizeof cmd, "'%s' %s > /dev/null 2>&1", tool, args);
    int rc = system(cmd);
    if ((rc == 0) != want_ok) {
        fprintf(stderr, "%s: exit status %d\n", cmd, rc);
        exit(1);
    }
}

int main(int argc, char **argv)
{
    CHECK(argc == 2);
    tb_test_make_tmpdir(tmpdir, sizeof tmpdir, "bigdem");
    const int n = 1025;
    char plain[128], zipped[128], args[512];
    snprintf(plain, sizeof plain, "%s/plain.tif", tmpdir);
    snprintf(zipped, sizeof zipped, "%s/deflate.tif", tmpdir);
    snprintf(args, sizeof args, "%d %s", n, plain);
    run(argv[1], args, 1);
    snprintf(args, sizeof args, "%d %s --deflate", n, zipped);
    run(argv[1], args, 1);

    tb_error err = {0};
    tb_dem d, z;
    CHECK_INT_EQ(tb_dem_load(plain, &d, &err), TB_OK);
    CHECK_INT_EQ(tb_dem_load(zipped, &z, &err), TB_OK);
    CHECK(d.width == n && d.height == n && !strcmp(d.sample_type, "int16") && !strcmp(d.format, "GeoTIFF"));
    CHECK(d.sx == 30 && d.sy == 30 && d.scale_from_file && d.nodata_count == 0 && !d.has_nodata);
    /* Sample (0, 0)'s centre: half a sample in from the tiepoint's corner. */
    CHECK(d.has_origin && !d.geographic);
    CHECK_NEAR(d.x0, 300015.0, 1e-9);
    CHECK_NEAR(d.y0, 4000000.0 + 30.0 * n - 15.0, 1e-9);
    /* Every third sample and the whole last row and column (the partial tiles). */
    size_t checked = 0;
    double worst = 0;
    for (int y = 0; y < n; y++)
        for (int x = 0; x < n; x++) {
            if (x % 3 && y % 3 && x != n - 1 && y != n - 1) continue;
            double want = bigdem_height(x, y), got = d.h[(size_t)y * n + x];
            worst = fmax(worst, fabs(got - want));
            if (!(fabs(got - want) <= 0.5 + 1e-6)) {
                fprintf(stderr, "sample (%d, %d): %g, the terrain %.6f\n", x, y, got, want);
                exit(1);
            }
            checked++;
        }
    CHECK(d.max - d.min > 1000); /* relief, not a flat file */
    for (size_t i = 0; i < (size_t)n * n; i++) CHECK(d.h[i] == z.h[i]);
    printf("tb-bigdem %d: %zu samples within %.3f m of the terrain (heights %g .. %g m); --deflate the same\n", n,
           checked, worst, d.min, d.max);

    /* Through the window reader (512-sample tiles, partial at the edge). */
    tb_pyramid_source sa, sb;
    char pa_path[160], pb_path[160];
    snprintf(pa_path, sizeof pa_path, "%s/a.tbpyr", tmpdir);
    snprintf(pb_path, sizeof pb_path, "%s/b.tbpyr", tmpdir);
    CHECK_INT_EQ(tb_pyramid_source_file(&sa, plain, &err), TB_OK);
    CHECK(sa.window != NULL);
    CHECK_INT_EQ(tb_pyramid_source_dem(&sb, &d, "in memory", &err), TB_OK);
    CHECK_INT_EQ(tb_pyramid_build(&sa, pa_path, 0, NULL, NULL, &err), TB_OK);
    CHECK_INT_EQ(tb_pyramid_build(&sb, pb_path, 0, NULL, NULL, &err), TB_OK);
    tb_pyramid pa, pb;
    CHECK_INT_EQ(tb_pyramid_open(pa_path, &pa, &err), TB_OK);
    CHECK_INT_EQ(tb_pyramid_open(pb_path, &pb, &err), TB_OK);
    CHECK(pa.ntiles == pb.ntiles && pa.nlevels == pb.nlevels);
    size_t per = (size_t)(pa.tile_size + 1) * (pa.tile_size + 1);
    for (int m = 0; m < pa.nlevels; m++)
        for (int ty = 0; ty < pa.levels[m].tiles_y; ty++)
            for (int tx = 0; tx < pa.levels[m].tiles_x; tx++) {
                tb_pyramid_tile a, b;
                CHECK_INT_EQ(tb_pyramid_tile_get(&pa, m, tx, ty, &a, &err), TB_OK);
                CHECK_INT_EQ(tb_pyramid_tile_get(&pb, m, tx, ty, &b, &err), TB_OK);
                CHECK(a.min == b.min && a.max == b.max);
                for (size_t i = 0; i < per; i++) CHECK(a.h[i] == b.h[i] || (isnan(a.h[i]) && isnan(b.h[i])));
            }
    printf("pyramid of it through the window reader equals the DEM's (%llu tiles)\n", (unsigned long long)pa.ntiles);
    tb_pyramid_close(&pa);
    tb_pyramid_close(&pb);
    tb_pyramid_source_free(&sa);
    tb_pyramid_source_free(&sb);

    /* A directory that does not exist: an error, and no file left. */
    char bad[160];
    snprintf(bad, sizeof bad, "%s/no/such.tif", tmpdir);
    snprintf(args, sizeof args, "64 %s", bad);
    run(argv[1], args, 0);
    CHECK(access(bad, F_OK) != 0);
    run(argv[1], "1", 0);
    tb_dem_free(&d);
    tb_dem_free(&z);
    printf("bigdem tests passed\n");
    return 0;
}
