/* tb-height: the exact surface's height (../shared/SCENE.md: the bilinear
 * patch of a cell's four samples, times sz) at world points, so that
 * bench/randviews.py --ground can put a camera a given height above the
 * ground it stands on.
 *   usage: tb-height DEM --sx S --sy S --sz S X,Y [X,Y ...]
 * Prints one height a line, in world units, "nan" over a void or outside
 * the footprint; exit status 0, 1 on a failure, 2 on a usage error. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "dem.h"

static double sample(const tb_dem *d, int c, int r)
{
    return d->h[(size_t)r * d->width + c];
}

/* The surface at grid point (u, v), u east from column 0, v north from the
 * last row; NaN outside the grid or where a corner is nodata. */
static double surface(const tb_dem *d, double u, double v)
{
    int W = d->width, H = d->height;
    if (!(u >= 0 && v >= 0 && u <= W - 1 && v <= H - 1)) return NAN;
    int c = (int)floor(u), b = (int)floor(v);
    if (c > W - 2) c = W - 2 < 0 ? 0 : W - 2;
    if (b > H - 2) b = H - 2 < 0 ? 0 : H - 2;
    double fu = u - c, fv = v - b;
    int c1 = c + 1 < W ? c + 1 : c, b1 = b + 1 < H ? b + 1 : b;
    /* row H - 1 - v holds grid row v (SCENE.md: row 0 is the north edge) */
    double z00 = sample(d, c, H - 1 - b), z10 = sample(d, c1, H - 1 - b);
    double z01 = sample(d, c, H - 1 - b1), z11 = sample(d, c1, H - 1 - b1);
    return (1 - fv) * ((1 - fu) * z00 + fu * z10) + fv * ((1 - fu) * z01 + fu * z11);
}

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
        double z = surface(&dem, x / sx, y / sy) * sz;
        if (isnan(z)) printf("nan\n");
        else printf("%.3f\n", z);
    }
    tb_dem_free(&dem);
    return status;
}
