/* tb-height: the surface's height (../shared/SCENE.md: the bilinear patch of
 * a cell's four samples, times sz; tb_dem_surface, which a GPX track's points
 * without ele take too) at world points, so that bench/randviews.py --ground
 * can put a camera a given height above the ground it stands on.
 *   usage: tb-height DEM --sx S --sy S --sz S X,Y [X,Y ...]
 * Prints one height a line, in world units, "nan" outside the footprint;
 * exit status 0, 1 on a failure, 2 on a usage error. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "dem.h"

int main(int argc, char **argv)
{
    double sx = NAN, sy = NAN, sz = NAN;
    int i = 2;
    /* DEM, then the scales, then the points (which may be negative) */
    for (; i + 1 < argc && argv[i][0] == '-' && argv[i][1] == '-'; i += 2) {
        if (!strcmp(argv[i], "--sx")) sx = atof(argv[i + 1]);
        else if (!strcmp(argv[i], "--sy")) sy = atof(argv[i + 1]);
        else if (!strcmp(argv[i], "--sz")) sz = atof(argv[i + 1]);
        else break;
    }
    if (argc < 2 || argv[1][0] == '-' || i >= argc || (argv[i][0] == '-' && argv[i][1] == '-') || !(sx > 0) ||
        !(sy > 0) || !isfinite(sz)) {
        fprintf(stderr, "usage: tb-height DEM --sx S --sy S --sz S X,Y [X,Y ...]\n");
        return 2;
    }
    tb_dem dem;
    tb_error err = {0};
    if (tb_dem_load(argv[1], &dem, &err)) {
        fprintf(stderr, "tb-height: %s\n", err.msg);
        return 1;
    }
    int status = 0;
    for (; i < argc; i++) {
        double x, y;
        char tail;
        if (sscanf(argv[i], "%lf,%lf%c", &x, &y, &tail) != 2) {
            fprintf(stderr, "tb-height: '%s' is not a point X,Y\n", argv[i]);
            status = 2;
            break;
        }
        double u = x / sx, v = y / sy; /* grid point: tb_dem_surface clamps, the footprint ends here */
        if (!(u >= 0 && v >= 0 && u <= dem.width - 1 && v <= dem.height - 1)) printf("nan\n");
        else printf("%.3f\n", tb_dem_surface(&dem, sx, sy, sz, x, y));
    }
    tb_dem_free(&dem);
    return status;
}
