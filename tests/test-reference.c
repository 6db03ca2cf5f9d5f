/* Proves the reference itself right on cases with known answers (analytic
 * surfaces, brute force), independent of any device: the kernel tests trust
 * tests/reference.c, so it must be checked by something that is not it.
 * Fixed seeds; every check prints its values on failure (test.h). */
#include "reference.h"
#include "test.h"
#include "testlib.h"

#include <stdint.h>
#include <string.h>
#include <time.h>

/* ------------------------------------------------------------ helpers */

static uint64_t rng_state;

static uint64_t rng_next(void) /* splitmix64: tiny, fixed across platforms */
{
    uint64_t z = (rng_state += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
}

static double rng_uniform(double a, double b)
{
    return a + (b - a) * (double)(rng_next() >> 11) * (1.0 / 9007199254740992.0);
}

static float *dem_alloc(int W, int H)
{
    float *z = malloc((size_t)W * H * sizeof(float));
    CHECK(z != NULL);
    return z;
}

/* The worst relative error seen in a group of checks, for the report. */
static double worst;

static double rel_err(double a, double b)
{
    double e = fabs(a - b) / fmax(1.0, fabs(b));
    if (a != b && e > worst && isfinite(e))
        worst = e;
    return e;
}

/* The bilinear height of level-0 cell (i, j) at (u, v); NAN if void. */
static double bilinear0(const ref_terrain *t, int i, int j, double u, double v)
{
    const float *z = t->z;
    int W = t->W;
    double s = u - i, q = v - j;
    double z00 = z[j * W + i], z10 = z[j * W + i + 1], z01 = z[(j + 1) * W + i],
           z11 = z[(j + 1) * W + i + 1];
    return (1 - s) * (1 - q) * z00 + s * (1 - q) * z10 + (1 - s) * q * z01 + s * q * z11;
}

/* ------------------------------------------------------------ (e) ray-box */

static void test_ray_box(void)
{
    const double lo[3] = {0, 0, 0}, hi[3] = {1, 1, 1};
    double te, tx;

    /* Straight through along +u. */
    CHECK(ref_ray_box((double[]){-1, 0.5, 0.5}, (double[]){1, 0, 0}, lo, hi, &te, &tx));
    CHECK_NEAR(te, 1, 0);
    CHECK_NEAR(tx, 2, 0);
    /* Negative direction, scaled: t in units of the direction. */
    CHECK(ref_ray_box((double[]){3, 0.5, 0.5}, (double[]){-2, 0, 0}, lo, hi, &te, &tx));
    CHECK_NEAR(te, 1, 0);
    CHECK_NEAR(tx, 1.5, 0);
    /* Origin inside: entry clamped to 0. */
    CHECK(ref_ray_box((double[]){0.5, 0.5, 0.5}, (double[]){1, 0, 0}, lo, hi, &te, &tx));
    CHECK_NEAR(te, 0, 0);
    CHECK_NEAR(tx, 0.5, 0);
    /* Origin inside, oblique. */
    CHECK(ref_ray_box((double[]){0.5, 0.5, 0.5}, (double[]){0.25, 0.5, -1}, lo, hi, &te, &tx));
    CHECK_NEAR(te, 0, 0);
    CHECK_NEAR(tx, 0.5, 1e-15);
    /* Box behind the origin: no entry. */
    CHECK(!ref_ray_box((double[]){2, 0.5, 0.5}, (double[]){1, 0, 0}, lo, hi, &te, &tx));
    CHECK(!ref_ray_box((double[]){-1, 0.5, 0.5}, (double[]){-1, 0, 0}, lo, hi, &te, &tx));
    /* Parallel to a face, outside that slab: miss (no 0 * inf). */
    CHECK(!ref_ray_box((double[]){-1, 2, 0.5}, (double[]){1, 0, 0}, lo, hi, &te, &tx));
    CHECK(!ref_ray_box((double[]){-1, 0.5, -0.001}, (double[]){1, 0, 0}, lo, hi, &te, &tx));
    /* Parallel and lying in a face: the box is closed, hit. */
    CHECK(ref_ray_box((double[]){-1, 1, 0.5}, (double[]){1, 0, 0}, lo, hi, &te, &tx));
    CHECK_NEAR(te, 1, 0);
    CHECK_NEAR(tx, 2, 0);
    CHECK(ref_ray_box((double[]){-1, 0, 0}, (double[]){1, -0.0, 0.0}, lo, hi, &te, &tx));
    CHECK_NEAR(te, 1, 0);
    /* Straight down. */
    CHECK(ref_ray_box((double[]){0.25, 0.75, 5}, (double[]){0, 0, -1}, lo, hi, &te, &tx));
    CHECK_NEAR(te, 4, 0);
    CHECK_NEAR(tx, 5, 0);
    /* Diagonal through two opposite corners. */
    CHECK(ref_ray_box((double[]){-1, -1, -1}, (double[]){1, 1, 1}, lo, hi, &te, &tx));
    CHECK_NEAR(te, 1, 0);
    CHECK_NEAR(tx, 2, 0);
    /* Grazing one edge only: touching counts (te == tx). */
    CHECK(ref_ray_box((double[]){-1, 0.5, 0}, (double[]){1, 0, 1}, lo, hi, &te, &tx));
    CHECK_NEAR(te, 1, 0);
    CHECK_NEAR(tx, 1, 0);
    /* Passing beside the box diagonally: miss. */
    CHECK(!ref_ray_box((double[]){-1, 0.5, 1.5}, (double[]){1, 0, 1}, lo, hi, &te, &tx));
    /* Origin on a face, leaving: entry 0, exit 0. */
    CHECK(ref_ray_box((double[]){1, 0.5, 0.5}, (double[]){1, 0, 0}, lo, hi, &te, &tx));
    CHECK_NEAR(te, 0, 0);
    CHECK_NEAR(tx, 0, 0);
    /* Flat box (a node whose max is zmin): hit from above at one t. */
    const double flo[3] = {0, 0, 2}, fhi[3] = {4, 4, 2};
    CHECK(ref_ray_box((double[]){1, 1, 7}, (double[]){0, 0, -1}, flo, fhi, &te, &tx));
    CHECK_NEAR(te, 5, 0);
    CHECK_NEAR(tx, 5, 0);
    /* Inverted and -inf-topped boxes are empty. */
    CHECK(!ref_ray_box((double[]){0.5, 0.5, 5}, (double[]){0, 0, -1}, lo,
                       (double[]){1, 1, -1}, &te, &tx));
    CHECK(!ref_ray_box((double[]){0.5, 0.5, 5}, (double[]){0, 0, -1}, lo,
                       (double[]){1, 1, -INFINITY}, &te, &tx));
    CHECK(!ref_ray_box((double[]){0.5, 0.5, 0.5}, (double[]){0, 0, 0}, lo,
                       (double[]){1, 1, -INFINITY}, &te, &tx));
    /* NULL outputs are allowed. */
    CHECK(ref_ray_box((double[]){-1, 0.5, 0.5}, (double[]){1, 0, 0}, lo, hi, NULL, NULL));
    printf("ok ray-box\n");
}

/* ------------------------------------------------------------ pixel rays */

static void test_pixel_ray(void)
{
    /* Looking north from the origin: f = +Y, r = +X, u = +Z. */
    ref_camera cam = {{0, 0, 0}, {0, 10, 0}, {0, 0, 1}, 90.0, 2, 2};
    double o[3], d[3];
    ref_pixel_ray(&cam, 1, 1, 0, 0, o, d);
    double n = sqrt(0.25 + 1 + 0.25); /* x = -0.5, y = +0.5 at tan 45 = 1 */
    CHECK_NEAR(d[0], -0.5 / n, 1e-15);
    CHECK_NEAR(d[1], 1 / n, 1e-15);
    CHECK_NEAR(d[2], 0.5 / n, 1e-15);
    ref_pixel_ray(&cam, 1, 1, 1, 1, o, d);
    CHECK_NEAR(d[0], 0.5 / n, 1e-15);
    CHECK_NEAR(d[2], -0.5 / n, 1e-15);

    /* Wide image: x scales by w / h (real division); grid space divides u, v. */
    ref_camera c2 = {{4, 8, 3}, {4, 18, 3}, {0, 0, 1}, 60.0, 3, 2};
    ref_pixel_ray(&c2, 2, 4, 2, 0, o, d);
    double tn = tan(30.0 * 3.14159265358979323846 / 180.0);
    double x = (2 * 2.5 / 3 - 1) * tn * 1.5, y = (1 - 2 * 0.5 / 2) * tn;
    n = sqrt(x * x + 1 + y * y);
    CHECK_NEAR(o[0], 2, 0);
    CHECK_NEAR(o[1], 2, 0);
    CHECK_NEAR(o[2], 3, 0);
    CHECK_NEAR(d[0], x / n / 2, 1e-15);
    CHECK_NEAR(d[1], 1 / n / 4, 1e-15);
    CHECK_NEAR(d[2], y / n, 1e-15);

    /* Centre pixel of an odd image is f; world |d| = 1 for every pixel. */
    ref_camera c3 = {{1, 2, 3}, {-4, 7, -1}, {0, 0, 1}, 35.0, 5, 3};
    ref_pixel_ray(&c3, 1, 1, 2, 1, o, d);
    double f[3] = {-5, 5, -4}, fn = sqrt(66.0);
    for (int a = 0; a < 3; a++)
        CHECK_NEAR(d[a], f[a] / fn, 1e-15);
    for (int j = 0; j < 3; j++)
        for (int i = 0; i < 5; i++) {
            ref_pixel_ray(&c3, 2.5, 0.5, i, j, o, d);
            CHECK_NEAR(sqrt(d[0] * d[0] * 6.25 + d[1] * d[1] * 0.25 + d[2] * d[2]), 1, 1e-15);
        }
    printf("ok pixel-ray\n");
}

/* ------------------------------------------------------------ (c) mipmap */

/* The node's max from its definition: over the level-0 cells it covers, the
 * max of their corners that are not nodata (a void cell's finite corners
 * count too: DESIGN.md). */
static float brute_node_max(const ref_terrain *t, int k, int i, int j)
{
    int cw0 = t->W - 1, ch0 = t->H - 1;
    long long s = 1LL << k;
    float mx = -INFINITY;
    for (long long cj = j * s; cj < (j + 1) * s && cj < ch0; cj++)
        for (long long ci = i * s; ci < (i + 1) * s && ci < cw0; ci++) {
            float c[4] = {t->z[cj * t->W + ci], t->z[cj * t->W + ci + 1],
                          t->z[(cj + 1) * t->W + ci], t->z[(cj + 1) * t->W + ci + 1]};
            for (int q = 0; q < 4; q++)
                if (!isnan(c[q]) && c[q] > mx)
                    mx = c[q];
        }
    return mx;
}

static void check_mipmap(int W, int H, double pnan, int mode)
{
    float *z = dem_alloc(W, H);
    for (int q = 0; q < W * H; q++) {
        z[q] = (float)rng_uniform(-50, 50);
        if (rng_uniform(0, 1) < pnan || mode == 1)
            z[q] = NAN;
    }
    if (mode == 2) { /* all NaN but one isolated sample: no non-void cell, yet a finite max */
        for (int q = 0; q < W * H; q++)
            z[q] = NAN;
        z[(H / 2) * W + W / 2] = 7.5f;
    }
    ref_terrain t = {W, H, z, 1, 1};
    ref_mipmap mm;
    CHECK_INT_EQ(ref_mipmap_build(&t, &mm), 0);

    /* Level sizes: ceil-halving, the top the first 1 x 1; no overlap. */
    CHECK_INT_EQ(mm.cw[0], W - 1);
    CHECK_INT_EQ(mm.ch[0], H - 1);
    for (int k = 1; k < mm.nlevels; k++) {
        CHECK_INT_EQ(mm.cw[k], (mm.cw[k - 1] + 1) / 2);
        CHECK_INT_EQ(mm.ch[k], (mm.ch[k - 1] + 1) / 2);
        CHECK(!(mm.cw[k - 1] == 1 && mm.ch[k - 1] == 1));
        CHECK_GE((double)mm.offset[k], (double)(mm.offset[k - 1] + (size_t)mm.cw[k - 1] * mm.ch[k - 1]));
    }
    CHECK_INT_EQ(mm.cw[mm.nlevels - 1], 1);
    CHECK_INT_EQ(mm.ch[mm.nlevels - 1], 1);

    for (int k = 0; k < mm.nlevels; k++)
        for (int j = 0; j < mm.ch[k]; j++)
            for (int i = 0; i < mm.cw[k]; i++) {
                float got = mm.data[mm.offset[k] + (size_t)j * mm.cw[k] + i];
                float want = brute_node_max(&t, k, i, j);
                if (!(got == want)) {
                    fprintf(stderr, "mipmap %dx%d level %d (%d,%d): %g vs %g\n", W, H, k, i, j,
                            got, want);
                    exit(1);
                }
            }

    double zmin = INFINITY;
    for (int q = 0; q < W * H; q++)
        if (!isnan(z[q]) && z[q] < zmin)
            zmin = z[q];
    CHECK(mm.zmin == zmin);
    CHECK(mm.zmax == brute_node_max(&t, mm.nlevels - 1, 0, 0));
    if (mode == 1) {
        CHECK(mm.zmax == -INFINITY);
        CHECK(mm.zmin == INFINITY);
    }
    if (mode == 2) {
        CHECK(mm.zmax == 7.5);
        CHECK(mm.zmin == 7.5);
    }
    ref_mipmap_free(&mm);
    CHECK(mm.data == NULL);
    free(z);
}

static void test_mipmap(void)
{
    rng_state = 1234;
    const int sizes[][2] = {{2, 2}, {3, 2}, {2, 9}, {9, 2}, {3, 3}, {7, 5}, {5, 7},
                            {17, 17}, {33, 6}, {367, 359}};
    for (size_t q = 0; q < sizeof sizes / sizeof sizes[0]; q++) {
        check_mipmap(sizes[q][0], sizes[q][1], 0.0, 0);
        check_mipmap(sizes[q][0], sizes[q][1], 0.12, 0);
    }
    check_mipmap(6, 4, 0, 1);  /* all void */
    check_mipmap(9, 7, 0, 2);  /* one isolated sample */
    {
        /* 2 x 2: one cell, one level. */
        float z[4] = {1, 4, 2, 3};
        ref_terrain t = {2, 2, z, 1, 1};
        ref_mipmap mm;
        CHECK_INT_EQ(ref_mipmap_build(&t, &mm), 0);
        CHECK_INT_EQ(mm.nlevels, 1);
        CHECK(mm.zmin == 1 && mm.zmax == 4);
        ref_mipmap_free(&mm);
    }
    /* No cells. */
    float z5[5] = {1, 2, 3, 4, 5};
    const int none[][2] = {{1, 5}, {5, 1}, {1, 1}, {0, 0}, {0, 3}};
    for (size_t q = 0; q < sizeof none / sizeof none[0]; q++) {
        ref_terrain t = {none[q][0], none[q][1], z5, 1, 1};
        ref_mipmap mm;
        CHECK_INT_EQ(ref_mipmap_build(&t, &mm), -1);
        CHECK(mm.data == NULL && mm.nlevels == 0);
        ref_mipmap_free(&mm); /* harmless */
    }
    printf("ok mipmap\n");
}

static void test_node_box(void)
{
    rng_state = 99;
    float *z = dem_alloc(7, 5);
    for (int q = 0; q < 35; q++)
        z[q] = (float)(q % 11) - 3.0f;
    ref_terrain t = {7, 5, z, 1, 1};
    ref_mipmap mm;
    CHECK_INT_EQ(ref_mipmap_build(&t, &mm), 0);
    double lo[3], hi[3];
    ref_node_box(&mm, 1, 2, 1, lo, hi); /* cells [4,6) x [2,4) */
    CHECK(lo[0] == 4 && hi[0] == 6 && lo[1] == 2 && hi[1] == 4);
    CHECK(lo[2] == -3 && hi[2] == brute_node_max(&t, 1, 2, 1));
    ref_node_box(&mm, 2, 1, 0, lo, hi); /* clipped at CW0 = 6 */
    CHECK(lo[0] == 4 && hi[0] == 6 && lo[1] == 0 && hi[1] == 4);
    ref_node_box(&mm, mm.nlevels - 1, 0, 0, lo, hi);
    CHECK(lo[0] == 0 && hi[0] == 6 && lo[1] == 0 && hi[1] == 4 && hi[2] == mm.zmax);
    ref_node_box(&mm, 0, 5, 3, lo, hi);
    CHECK(lo[0] == 5 && hi[0] == 6 && lo[1] == 3 && hi[1] == 4);
    ref_mipmap_free(&mm);
    free(z);
    printf("ok node-box\n");
}

/* ------------------------------------------------- (a)(f) the tilted plane */

/* The ray's hit with z = a u + b v + c over the footprint: 1 and *t for a
 * hit at t >= t_start, 0 for a miss, -1 when too close to call (the hit on a
 * footprint edge or at t_start, or the ray in the plane). */
static int plane_expect(double a, double b, double c, int W, int H, const double o[3],
                        const double d[3], double t_start, double *t)
{
    double num = a * o[0] + b * o[1] + c - o[2];
    double den = d[2] - a * d[0] - b * d[1];
    if (den == 0)
        return num == 0 ? -1 : 0;
    double th = num / den;
    double scale = 1e-9 * (1 + fabs(th));
    if (fabs(th - t_start) < scale)
        return -1;
    if (th < t_start)
        return 0;
    double u = o[0] + th * d[0], v = o[1] + th * d[1];
    const double e = 1e-7;
    if (u < -e || u > W - 1 + e || v < -e || v > H - 1 + e)
        return 0;
    if (u < e || u > W - 1 - e || v < e || v > H - 1 - e)
        return -1;
    *t = th;
    return 1;
}

static void check_plane(double a, double b, double c, int W, int H, int m, int nrays, long *tested)
{
    float *z = dem_alloc(W, H);
    for (int v = 0; v < H; v++)
        for (int u = 0; u < W; u++) {
            z[v * W + u] = (float)(a * u + b * v + c);
            CHECK(z[v * W + u] == a * u + b * v + c); /* exact: the patches are the plane */
        }
    ref_terrain t = {W, H, z, 1, 1};
    ref_mipmap mm;
    CHECK_INT_EQ(ref_mipmap_build(&t, &mm), 0);
    double zlo = mm.zmin, zhi = mm.zmax, zr = zhi - zlo + 1;

    for (int r = 0; r < nrays; r++) {
        double o[3] = {rng_uniform(-0.4 * W, 1.4 * W), rng_uniform(-0.4 * H, 1.4 * H),
                       rng_uniform(zlo - zr, zhi + zr)};
        if (r % 7 == 0) { /* start inside the bounding box, often below the plane */
            o[0] = rng_uniform(0, W - 1);
            o[1] = rng_uniform(0, H - 1);
            o[2] = rng_uniform(zlo, zhi);
        }
        double tg[3] = {rng_uniform(-2, W + 1), rng_uniform(-2, H + 1), rng_uniform(zlo - 1, zhi + 1)};
        double sc = rng_uniform(0.3, 3);
        double d[3] = {(tg[0] - o[0]) * sc, (tg[1] - o[1]) * sc, (tg[2] - o[2]) * sc};
        switch (r % 10) { /* axis-parallel and degenerate directions */
        case 1: d[0] = 0; break;
        case 2: d[1] = 0; break;
        case 3: d[0] = d[1] = 0; break;              /* vertical */
        case 4: d[2] = 0; break;                     /* horizontal */
        case 5: d[1] = d[2] = 0; break;              /* along u */
        case 6: d[0] = d[2] = 0; break;              /* along v */
        case 7: d[0] = d[1] = 0; d[2] = -1; break;   /* straight down */
        default: break;
        }
        if (d[0] == 0 && d[1] == 0 && d[2] == 0)
            continue;
        double t_start = (r % 3 == 0) ? rng_uniform(0, 1.5 / sc) : 0;
        double want;
        int e = plane_expect(a, b, c, W, H, o, d, t_start, &want);
        if (e < 0)
            continue;
        long steps;
        double got = ref_cast(&t, &mm, o, d, m, t_start, &steps);
        if (e == 0 ? got != INFINITY : !(rel_err(got, want) <= 1e-9)) {
            fprintf(stderr,
                    "plane %g %g %g %dx%d m=%d ray %d: o=(%.17g %.17g %.17g) d=(%.17g %.17g %.17g) "
                    "t_start=%.17g: got %.17g want %s %.17g\n",
                    a, b, c, W, H, m, r, o[0], o[1], o[2], d[0], d[1], d[2], t_start, got,
                    e ? "hit" : "miss", e ? want : INFINITY);
            exit(1);
        }
        (*tested)++;
    }

    /* Hand cases: straight down on sample points, cell edges and the
     * footprint's edges and corners (closed), straight up from below. */
    const double pts[][2] = {{0, 0}, {W - 1, H - 1}, {W - 1, 0}, {0, H - 1}, {3, 2},
                             {2.5, 0}, {W - 1, 1.25}, {1.5, 1.5}};
    for (size_t q = 0; q < sizeof pts / sizeof pts[0]; q++) {
        double u = pts[q][0], v = pts[q][1], zs = a * u + b * v + c;
        if (u > W - 1 || v > H - 1)
            continue; /* the small DEMs */
        double got = ref_cast(&t, &mm, (double[]){u, v, zhi + 3}, (double[]){0, 0, -1}, m, 0, NULL);
        CHECK(rel_err(got, zhi + 3 - zs) <= 1e-12);
        got = ref_cast(&t, &mm, (double[]){u, v, zlo - 2}, (double[]){0, 0, 0.5}, m, 0, NULL);
        CHECK(rel_err(got, (zs - zlo + 2) / 0.5) <= 1e-12);
    }
    /* Just outside the footprint: nothing there. */
    CHECK(ref_cast(&t, &mm, (double[]){W - 1 + 1e-9, 1, zhi + 3}, (double[]){0, 0, -1}, m, 0, NULL) ==
          INFINITY);
    CHECK(ref_cast(&t, &mm, (double[]){1, -1e-9, zhi + 3}, (double[]){0, 0, -1}, m, 0, NULL) == INFINITY);
    ref_mipmap_free(&mm);
    free(z);
}

static void test_cast_plane(void)
{
    rng_state = 42;
    worst = 0;
    long tested = 0;
    /* Dyadic coefficients: the float samples are exact, so every bilinear
     * patch is exactly the plane. */
    check_plane(0.25, -0.375, 16, 53, 41, 0, 20000, &tested);
    check_plane(2, 1.5, -3, 19, 23, 0, 10000, &tested);
    check_plane(-0.0625, 0.125, 100, 200, 3, 0, 5000, &tested);
    check_plane(0.5, 0.25, 1, 2, 2, 0, 5000, &tested); /* one cell */
    /* Flat at a height that is no double fraction: the bounding box has no
     * height and each hit sits exactly on its face, where rounding of the
     * slab's t must not lose it. */
    check_plane(0, 0, (double)0.1f, 30, 20, 0, 5000, &tested);
    check_plane(0, 0, (double)-7.3f, 30, 20, 2, 5000, &tested);
    /* (f) Coarse levels: the point-sampled plane is still the plane, also in
     * the narrower last cells (52 = 6*8 + 4) and when one cell spans it all. */
    for (int m = 1; m <= 6; m++)
        check_plane(0.25, -0.375, 16, 53, 41, m, 5000, &tested);
    check_plane(0.25, -0.375, 16, 53, 41, 20, 3000, &tested);
    check_plane(2, 1.5, -3, 19, 23, 2, 5000, &tested);

    /* A flat DEM: the bounding box has no height; hits are exactly on its
     * top = bottom face. A ray lying in the plane hits where it enters. */
    {
        float z[6 * 5];
        for (int q = 0; q < 30; q++)
            z[q] = 5;
        ref_terrain t = {6, 5, z, 1, 1};
        ref_mipmap mm;
        CHECK_INT_EQ(ref_mipmap_build(&t, &mm), 0);
        for (int m = 0; m < 3; m++) {
            CHECK_NEAR(ref_cast(&t, &mm, (double[]){2.5, 1.5, 9}, (double[]){0, 0, -1}, m, 0, NULL), 4, 1e-12);
            CHECK_NEAR(ref_cast(&t, &mm, (double[]){-1, 1.5, 6}, (double[]){0.3, 0.01, -0.1}, m, 0, NULL),
                       10, 1e-12);
            CHECK_NEAR(ref_cast(&t, &mm, (double[]){-2, 1.5, 5}, (double[]){1, 0, 0}, m, 0, NULL), 2, 1e-12);
            CHECK_NEAR(ref_cast(&t, &mm, (double[]){-2, 1.5, 5}, (double[]){1, 0, 0}, m, 3.5, NULL), 3.5,
                       1e-12);
            CHECK(ref_cast(&t, &mm, (double[]){-2, 1.5, 5.01}, (double[]){1, 0, 0}, m, 0, NULL) == INFINITY);
            CHECK(ref_cast(&t, &mm, (double[]){2, 2, 5}, (double[]){0, 0, 0}, m, 0, NULL) == INFINITY);
        }
        ref_mipmap_free(&mm);
    }
    printf("ok cast-plane (%ld rays, levels 0..6 and 20; worst relative error %.1e)\n", tested, worst);
}

/* ---------------------------------------------- (b) the hyperbolic paraboloid */

static double saddle_f(const double o[3], const double d[3], double t)
{
    return o[2] + t * d[2] - (o[0] + t * d[0]) * (o[1] + t * d[1]);
}

/* The first zero of f on [t0, t1] by fine sampling and bisection. */
static double saddle_brute(const double o[3], const double d[3], double t0, double t1, int n)
{
    double fa = saddle_f(o, d, t0);
    if (fa == 0)
        return t0;
    for (int k = 1; k <= n; k++) {
        double tb = t0 + (t1 - t0) * k / n, ta = t0 + (t1 - t0) * (k - 1) / n;
        double fb = saddle_f(o, d, tb);
        if (fb == 0)
            return tb;
        if ((fb < 0) != (fa < 0)) {
            for (int it = 0; it < 200 && ta < tb; it++) {
                double tm = 0.5 * (ta + tb);
                if (tm <= ta || tm >= tb)
                    break;
                double fm = saddle_f(o, d, tm);
                if (fm == 0)
                    return tm;
                if ((fm < 0) == (fa < 0))
                    ta = tm;
                else
                    tb = tm;
            }
            return 0.5 * (ta + tb);
        }
        fa = fb;
    }
    return INFINITY;
}

static void test_cast_saddle(void)
{
    rng_state = 7;
    worst = 0;
    float z[4] = {0, 0, 0, 1}; /* z(u, v) = u v on [0,1]^2 */
    ref_terrain t = {2, 2, z, 1, 1};
    ref_mipmap mm;
    CHECK_INT_EQ(ref_mipmap_build(&t, &mm), 0);
    const int N = 4000;
    long tested = 0, skipped = 0, hits = 0;
    for (int r = 0; r < 20000; r++) {
        double o[3] = {rng_uniform(-1, 2), rng_uniform(-1, 2), rng_uniform(-1, 2)};
        if (r % 5 == 0) /* inside the box, above or below the saddle */
            o[0] = rng_uniform(0, 1), o[1] = rng_uniform(0, 1), o[2] = rng_uniform(0, 1);
        double tg[3] = {rng_uniform(0, 1), rng_uniform(0, 1), rng_uniform(0, 1)};
        double d[3] = {tg[0] - o[0], tg[1] - o[1], tg[2] - o[2]};
        if (d[0] == 0 || d[1] == 0 || d[2] == 0)
            continue;
        /* The box interval, by hand. */
        double t0 = 0, t1 = INFINITY;
        for (int a = 0; a < 3; a++) {
            double ta = (0 - o[a]) / d[a], tb = (1 - o[a]) / d[a];
            t0 = fmax(t0, fmin(ta, tb));
            t1 = fmin(t1, fmax(ta, tb));
        }
        double got = ref_cast(&t, &mm, o, d, 0, 0, NULL);
        if (t0 > t1) {
            CHECK(got == INFINITY);
            tested++;
            continue;
        }
        /* Two zeros closer than the sampling step, or a near-tangency, cannot
         * be resolved by the brute force: skip those (few). */
        double A = -d[0] * d[1], B = d[2] - o[0] * d[1] - o[1] * d[0], C = o[2] - o[0] * o[1];
        double D = B * B - 4 * A * C;
        if (fabs(D) < 1e-6 * (B * B + fabs(4 * A * C)) ||
            (D > 0 && sqrt(D) / fabs(A) < 3 * (t1 - t0) / N)) {
            skipped++;
            continue;
        }
        double want = saddle_brute(o, d, t0, t1, N);
        if (!(want == INFINITY ? got == INFINITY : rel_err(got, want) <= 1e-9)) {
            fprintf(stderr, "saddle ray %d: o=(%.17g %.17g %.17g) d=(%.17g %.17g %.17g): %.17g vs %.17g\n",
                    r, o[0], o[1], o[2], d[0], d[1], d[2], got, want);
            exit(1);
        }
        hits += want != INFINITY;
        tested++;
    }
    CHECK_LE(skipped, tested / 50);
    CHECK_GE(hits, tested / 4);

    /* Hand cases. Straight down: t = 2 - u v. */
    CHECK_NEAR(ref_cast(&t, &mm, (double[]){0.3, 0.7, 2}, (double[]){0, 0, -1}, 0, 0, NULL), 2 - 0.21, 1e-15);
    /* Along u at v = 0.5, z = 0.25: f = 0.25 - 0.5 u, zero at u = 0.5. */
    CHECK_NEAR(ref_cast(&t, &mm, (double[]){-1, 0.5, 0.25}, (double[]){1, 0, 0}, 0, 0, NULL), 1.5, 1e-15);
    /* A ruling line of the saddle (u = 0.5, z = v / 2): the ray lies in the
     * surface and hits where it enters the footprint. */
    CHECK_NEAR(ref_cast(&t, &mm, (double[]){0.5, -1, -0.5}, (double[]){0, 1, 0.5}, 0, 0, NULL), 1, 1e-15);
    /* Tangent at (0.5, 0.5, 0.25) along (1, -1, 0): f = (t - 1)^2 >= 0, a
     * touching hit at t = 1. */
    CHECK_NEAR(ref_cast(&t, &mm, (double[]){-0.5, 1.5, 0.25}, (double[]){1, -1, 0}, 0, 0, NULL), 1, 1e-12);
    /* Just above that tangent line: no hit. */
    CHECK(ref_cast(&t, &mm, (double[]){-0.5, 1.5, 0.2501}, (double[]){1, -1, 0}, 0, 0, NULL) == INFINITY);
    /* Two crossings: from below through the saddle and back. The first
     * crossing, then the second when starting past it. */
    {
        double o[3] = {-0.2, 0.5, 0.1}, d[3] = {1, 0.3, 0.02};
        /* f = 0.1 + 0.02 t - (t - 0.2)(0.5 + 0.3 t) = -0.3 t^2 - 0.42 t + 0.2 ... solve */
        double A = -0.3, B = 0.02 - (-0.2 * 0.3 + 0.5), C = 0.1 + 0.2 * 0.5;
        double r1 = (-B + sqrt(B * B - 4 * A * C)) / (2 * A), r2 = (-B - sqrt(B * B - 4 * A * C)) / (2 * A);
        double tfirst = fmin(r1, r2) > 0.2 ? fmin(r1, r2) : fmax(r1, r2);
        CHECK_NEAR(ref_cast(&t, &mm, o, d, 0, 0, NULL), tfirst, 1e-14);
    }
    ref_mipmap_free(&mm);
    printf("ok cast-saddle (%ld rays vs brute force, %ld hits, %ld near-tangent skipped; worst %.1e)\n",
           tested, hits, skipped, worst);
}

/* ------------------------------------------------------------ (g) voids */

static void test_cast_voids(void)
{
    /* A V-shaped valley z = |u - 4| (exact: each cell is linear in u). */
    const int W = 9, H = 5;
    float z[9 * 5];
    ref_terrain t = {W, H, z, 1, 1};
    ref_mipmap mm;
    double o[3] = {-1, 2.5, 2}, d[3] = {1, 0, 0};
    long steps;
    for (int v = 0; v < H; v++)
        for (int u = 0; u < W; u++)
            z[v * W + u] = (float)fabs(u - 4.0);
    CHECK_INT_EQ(ref_mipmap_build(&t, &mm), 0);
    /* A ray at z = 2 enters under the surface and crosses it at u = 2. */
    CHECK_NEAR(ref_cast(&t, &mm, o, d, 0, 0, NULL), 3, 1e-14);
    /* From t_start past it: the second crossing, u = 6. */
    CHECK_NEAR(ref_cast(&t, &mm, o, d, 0, 4, NULL), 7, 1e-14);
    ref_mipmap_free(&mm);

    /* Column u = 2 nodata: cells 1 and 2 void; the ray passes through them
     * and meets the far slope at u = 6, found on cell 5's edge. */
    for (int v = 0; v < H; v++)
        z[v * W + 2] = NAN;
    CHECK_INT_EQ(ref_mipmap_build(&t, &mm), 0);
    CHECK_NEAR(ref_cast(&t, &mm, o, d, 0, 0, &steps), 7, 1e-14);
    CHECK_INT_EQ(steps, 6);
    /* Level 1 samples u = 0,2,4,6,8: u = 2 is one, so coarse cells 0, 1 are
     * void too. */
    CHECK_NEAR(ref_cast(&t, &mm, o, d, 1, 0, &steps), 7, 1e-14);
    CHECK_INT_EQ(steps, 3);
    /* Straight down into a void cell: nothing. */
    CHECK(ref_cast(&t, &mm, (double[]){1.5, 2.5, 10}, (double[]){0, 0, -1}, 0, 0, &steps) == INFINITY);
    CHECK_INT_EQ(steps, 1);
    /* Straight down on the edge u = 3 shared by a void and a valid cell: the
     * valid cell's edge is surface. */
    CHECK_NEAR(ref_cast(&t, &mm, (double[]){3, 2.5, 10}, (double[]){0, 0, -1}, 0, 0, NULL), 9, 1e-14);
    ref_mipmap_free(&mm);

    /* Column u = 1 nodata instead: level-0 cells 0, 1 void, but u = 1 is not
     * a level-1 sample, so level 1 still has a surface there. At z = 2.5 the
     * crossings are u = 1.5 and u = 6.5. */
    for (int v = 0; v < H; v++)
        for (int u = 0; u < W; u++)
            z[v * W + u] = u == 1 ? NAN : (float)fabs(u - 4.0);
    CHECK_INT_EQ(ref_mipmap_build(&t, &mm), 0);
    o[2] = 2.5;
    CHECK_NEAR(ref_cast(&t, &mm, o, d, 0, 0, NULL), 7.5, 1e-14);
    CHECK_NEAR(ref_cast(&t, &mm, o, d, 1, 0, NULL), 2.5, 1e-14);
    ref_mipmap_free(&mm);

    /* A plane with a hole: a ray aimed into a void cell crosses the plane
     * there and misses (a line meets a plane once); aimed next to the hole
     * it hits at the analytic t. */
    {
        const int W2 = 12, H2 = 10;
        float p[12 * 10];
        for (int v = 0; v < H2; v++)
            for (int u = 0; u < W2; u++)
                p[v * W2 + u] = (float)(0.5 * u + 0.25 * v);
        p[5 * W2 + 6] = NAN; /* voids cells (5..6) x (4..5) */
        ref_terrain t2 = {W2, H2, p, 1, 1};
        CHECK_INT_EQ(ref_mipmap_build(&t2, &mm), 0);
        for (int q = 0; q < 200; q++) {
            double tu = 5.02 + 1.96 * (q % 14) / 13.0, tv = 4.02 + 1.96 * (q / 14) / 14.0;
            double tz = 0.5 * tu + 0.25 * tv;
            double oo[3] = {-3, -4 + 0.1 * (q % 5), 30}, dd[3] = {tu - oo[0], tv - oo[1], tz - oo[2]};
            CHECK(ref_cast(&t2, &mm, oo, dd, 0, 0, NULL) == INFINITY);
            tu += 3; /* cells 8..9: valid */
            dd[0] = tu - oo[0];
            dd[2] = 0.5 * tu + 0.25 * tv - oo[2];
            CHECK_NEAR(ref_cast(&t2, &mm, oo, dd, 0, 0, NULL), 1, 1e-12);
        }
        ref_mipmap_free(&mm);
    }
    printf("ok cast-voids\n");
}

/* -------------------------------- the DDA against a brute force over all cells */

typedef struct bf_result {
    double t;
    int ambiguous; /* a near-tangent or edge-of-cell root made the answer fragile */
} bf_result;

/* The ray o + t d against the bilinear patch over [u0, u0 + wu] x [v0, v0 + wv]
 * with corner heights z (u0v0, u1v0, u0v1, u1v1), on its stretch [tl, th]
 * over the patch: the plain quadratic in long double. Lowers res->t to the
 * first root there and returns 1 when it did; marks res ambiguous where a
 * root is double or on the cell's rim. */
static int brute_patch(bf_result *res, const double z[4], double u0, double wu, double v0, double wv,
                       const double o[3], const double d[3], double tl, double th)
{
    long double s0 = (o[0] - u0) / wu, s1 = d[0] / wu, q0 = (o[1] - v0) / wv, q1 = d[1] / wv;
    long double ea = z[1] - z[0], eb = z[2] - z[0], ec = (long double)z[0] - z[1] - z[2] + z[3];
    long double A = -ec * s1 * q1;
    long double B = d[2] - ea * s1 - eb * q1 - ec * (s0 * q1 + s1 * q0);
    long double C = o[2] - z[0] - ea * s0 - eb * q0 - ec * s0 * q0;
    long double r[2];
    int nr = 0, lowered = 0;
    long double scale = fabsl(B) + fabsl(A) * (fabsl(tl) + fabsl(th)) + 1e-300L;
    if (fabsl(A) * (th - tl + fabsl(tl)) < 1e-13L * scale) {
        if (B != 0)
            r[nr++] = -C / B;
        else if (C == 0)
            r[nr++] = tl;
    } else {
        long double D = B * B - 4 * A * C;
        if (fabsl(D) < 1e-10L * (B * B + fabsl(4 * A * C)))
            res->ambiguous = 1;
        if (D >= 0) {
            r[nr++] = (-B - sqrtl(D)) / (2 * A);
            r[nr++] = (-B + sqrtl(D)) / (2 * A);
        }
    }
    double tol = 1e-10 * (1 + fabs(th));
    for (int k = 0; k < nr; k++) {
        double x = (double)r[k];
        if (x >= tl - tol && x <= th + tol) {
            if (fabs(x - tl) < tol || fabs(x - th) < tol)
                res->ambiguous = 1; /* on the cell's rim: a neighbour decides */
            if (x < res->t) {
                res->t = fmax(x, tl);
                lowered = 1;
            }
        }
    }
    return lowered;
}

/* Every non-void cell of level m, each solved on its own with the plain
 * quadratic formula in long double. */
static bf_result brute_cast(const ref_terrain *t, const ref_mipmap *mm, const double o[3],
                            const double d[3], int m, double t_start)
{
    bf_result res = {INFINITY, 0};
    long long s = 1LL << m, W = t->W, H = t->H;
    long long na = (W - 1 + s - 1) / s, nb = (H - 1 + s - 1) / s;
    double blo[3] = {0, 0, mm->zmin}, bhi[3] = {W - 1, H - 1, mm->zmax};
    for (long long b = 0; b < nb; b++)
        for (long long a = 0; a < na; a++) {
            long long u0 = a * s, u1 = (a + 1) * s < W - 1 ? (a + 1) * s : W - 1;
            long long v0 = b * s, v1 = (b + 1) * s < H - 1 ? (b + 1) * s : H - 1;
            long long ua = a * s < W - 1 ? a * s : W - 1, ub = (a + 1) * s < W - 1 ? (a + 1) * s : W - 1;
            long long va = b * s < H - 1 ? b * s : H - 1, vb = (b + 1) * s < H - 1 ? (b + 1) * s : H - 1;
            double z00 = t->z[va * W + ua], z10 = t->z[va * W + ub], z01 = t->z[vb * W + ua],
                   z11 = t->z[vb * W + ub];
            if (isnan(z00) || isnan(z10) || isnan(z01) || isnan(z11))
                continue;
            /* This cell's column within the bounding box. */
            double lo[3] = {u0, v0, blo[2]}, hi[3] = {u1, v1, bhi[2]};
            double tl = t_start, th = INFINITY;
            int miss = 0;
            for (int k = 0; k < 3; k++) {
                if (d[k] == 0) {
                    if (o[k] < lo[k] || o[k] > hi[k])
                        miss = 1;
                    continue;
                }
                double ta = (lo[k] - o[k]) / d[k], tb = (hi[k] - o[k]) / d[k];
                tl = fmax(tl, fmin(ta, tb));
                th = fmin(th, fmax(ta, tb));
            }
            if (miss || tl > th)
                continue;
            const double z[4] = {z00, z10, z01, z11};
            brute_patch(&res, z, u0, u1 - u0, v0, v1 - v0, o, d, tl, th);
        }
    return res;
}

static void test_cast_brute(void)
{
    rng_state = 2024;
    worst = 0;
    const int W = 23, H = 17;
    float *z = dem_alloc(W, H);
    for (int q = 0; q < W * H; q++)
        z[q] = rng_uniform(0, 1) < 0.08 ? NAN : (float)rng_uniform(0, 10);
    ref_terrain t = {W, H, z, 1, 1};
    ref_mipmap mm;
    CHECK_INT_EQ(ref_mipmap_build(&t, &mm), 0);
    long tested = 0, skipped = 0, hits = 0;
    for (int m = 0; m <= 4; m++)
        for (int r = 0; r < 3000; r++) {
            double o[3] = {rng_uniform(-10, W + 10), rng_uniform(-10, H + 10), rng_uniform(-5, 25)};
            if (r % 6 == 0)
                o[0] = rng_uniform(0, W - 1), o[1] = rng_uniform(0, H - 1), o[2] = rng_uniform(0, 10);
            double tg[3] = {rng_uniform(0, W - 1), rng_uniform(0, H - 1), rng_uniform(0, 10)};
            double d[3] = {tg[0] - o[0], tg[1] - o[1], tg[2] - o[2]};
            if (r % 11 == 1)
                d[0] = 0;
            if (r % 11 == 2)
                d[1] = 0;
            if (r % 11 == 3)
                d[2] = 0;
            if (r % 11 == 4)
                d[0] = d[1] = 0;
            if (d[0] == 0 && d[1] == 0 && d[2] == 0)
                continue;
            double t_start = r % 4 == 0 ? rng_uniform(0, 1) : 0;
            bf_result want = brute_cast(&t, &mm, o, d, m, t_start);
            double got = ref_cast(&t, &mm, o, d, m, t_start, NULL);
            int same = want.t == INFINITY ? got == INFINITY : rel_err(got, want.t) <= 1e-9;
            if (!same && want.ambiguous) {
                skipped++;
                continue;
            }
            if (!same) {
                fprintf(stderr, "brute m=%d ray %d: o=(%.17g %.17g %.17g) d=(%.17g %.17g %.17g) "
                        "t_start=%g: %.17g vs %.17g\n", m, r, o[0], o[1], o[2], d[0], d[1], d[2],
                        t_start, got, want.t);
                exit(1);
            }
            hits += got != INFINITY;
            tested++;
        }
    CHECK_LE(skipped, tested / 100);
    CHECK_GE(hits, tested / 3);
    ref_mipmap_free(&mm);
    free(z);
    printf("ok cast-brute (%ld rays on levels 0..4 vs all cells, %ld hits, %ld fragile skipped; "
           "worst %.1e)\n", tested, hits, skipped, worst);
}

/* ------------------------------------------------------------ steps */

static void test_cast_steps(void)
{
    const int W = 17, H = 9;
    float z[17 * 9];
    for (int q = 0; q < W * H; q++)
        z[q] = 0;
    z[16] = 10; /* the peak at (16, 0) lifts zmax away from the path */
    ref_terrain t = {W, H, z, 1, 1};
    ref_mipmap mm;
    long steps;
    CHECK_INT_EQ(ref_mipmap_build(&t, &mm), 0);
    /* Along u over every cell of row 7: a miss after 16 cells; 4 at level 2. */
    CHECK(ref_cast(&t, &mm, (double[]){-1, 7.5, 5}, (double[]){1, 0, 0}, 0, 0, &steps) == INFINITY);
    CHECK_INT_EQ(steps, 16);
    CHECK(ref_cast(&t, &mm, (double[]){-1, 7.5, 5}, (double[]){1, 0, 0}, 2, 0, &steps) == INFINITY);
    CHECK_INT_EQ(steps, 4);
    CHECK(ref_cast(&t, &mm, (double[]){20, 7.5, 5}, (double[]){-3, 0, 0}, 3, 0, &steps) == INFINITY);
    CHECK_INT_EQ(steps, 2);
    /* Along the diagonal through cell corners: (0,0) .. (7,7), one each. */
    CHECK(ref_cast(&t, &mm, (double[]){-1, -1, 5}, (double[]){1, 1, 0}, 0, 0, &steps) == INFINITY);
    CHECK_INT_EQ(steps, 8);
    /* Straight down: one cell, also exactly on a sample point. */
    CHECK_NEAR(ref_cast(&t, &mm, (double[]){3.5, 4.5, 7}, (double[]){0, 0, -1}, 0, 0, &steps), 7, 0);
    CHECK_INT_EQ(steps, 1);
    CHECK_NEAR(ref_cast(&t, &mm, (double[]){3, 4, 7}, (double[]){0, 0, -1}, 0, 0, &steps), 7, 0);
    CHECK_INT_EQ(steps, 1);
    /* Above the box, or starting past its exit: no cell at all. */
    CHECK(ref_cast(&t, &mm, (double[]){-1, 7.5, 11}, (double[]){1, 0, 0}, 0, 0, &steps) == INFINITY);
    CHECK_INT_EQ(steps, 0);
    CHECK(ref_cast(&t, &mm, (double[]){-1, 7.5, 5}, (double[]){1, 0, 0}, 0, 18, &steps) == INFINITY);
    CHECK_INT_EQ(steps, 0);
    /* Starting exactly on the boundary u = 9, moving -u: cells 8..0 (the
     * cell it moves into, not the one behind it). */
    CHECK(ref_cast(&t, &mm, (double[]){20, 7.5, 5}, (double[]){-1, 0, 0}, 0, 11, &steps) == INFINITY);
    CHECK_INT_EQ(steps, 9);
    /* The walk starts at t_start: from u = 9.5 on, 7 cells. */
    CHECK(ref_cast(&t, &mm, (double[]){-1, 7.5, 5}, (double[]){1, 0, 0}, 0, 10.5, &steps) == INFINITY);
    CHECK_INT_EQ(steps, 7);
    ref_mipmap_free(&mm);
    printf("ok cast-steps\n");
}

/* ------------------------------------------------------------ (d) split */

typedef struct split_dem {
    int W, H;
    float *z;
    ref_terrain t;
    ref_mipmap mm;
} split_dem;

static void split_dem_make(split_dem *s, int W, int H, double sx, double sy)
{
    s->W = W;
    s->H = H;
    s->z = dem_alloc(W, H);
    for (int v = 0; v < H; v++)
        for (int u = 0; u < W; u++) {
            double h = 20 * sin(u / 9.0) * cos(v / 7.0) + 0.1 * u + 5 * sin((u + 2 * v) / 3.0);
            if ((u >= 40 && u <= 55 && v >= 30 && v <= 42) || rng_uniform(0, 1) < 0.01)
                h = NAN;
            s->z[v * W + u] = (float)h;
        }
    s->t = (ref_terrain){W, H, s->z, sx, sy};
    CHECK_INT_EQ(ref_mipmap_build(&s->t, &s->mm), 0);
}

static int cell_void(const split_dem *s, int i, int j)
{
    return s->mm.data[(size_t)j * s->mm.cw[0] + i] == -INFINITY;
}

/* Adds each node's level-0 cells to cover[]; checks the nodes exist. */
static void cover_add(const split_dem *s, const ref_leaf *n, long count, int *cover)
{
    int cw0 = s->mm.cw[0], ch0 = s->mm.ch[0];
    for (long q = 0; q < count; q++) {
        const ref_leaf *l = &n[q];
        CHECK(l->k >= 0 && l->k < s->mm.nlevels && l->i >= 0 && l->i < s->mm.cw[l->k] &&
              l->j >= 0 && l->j < s->mm.ch[l->k]);
        CHECK(s->mm.data[s->mm.offset[l->k] + (size_t)l->j * s->mm.cw[l->k] + l->i] != -INFINITY);
        for (long long j = (long long)l->j << l->k; j < ((long long)l->j + 1) << l->k && j < ch0; j++)
            for (long long i = (long long)l->i << l->k; i < ((long long)l->i + 1) << l->k && i < cw0; i++)
                cover[j * cw0 + i]++;
    }
}

/* Whether all 8 bbox corners of the terrain project strictly inside the
 * image, by plain projection (independent of the plane form). */
static int sees_all(const split_dem *s, const ref_camera *c)
{
    double f[3], r[3], u[3];
    for (int a = 0; a < 3; a++)
        f[a] = c->at[a] - c->eye[a];
    double n = sqrt(f[0] * f[0] + f[1] * f[1] + f[2] * f[2]);
    for (int a = 0; a < 3; a++)
        f[a] /= n;
    r[0] = f[1] * c->up[2] - f[2] * c->up[1];
    r[1] = f[2] * c->up[0] - f[0] * c->up[2];
    r[2] = f[0] * c->up[1] - f[1] * c->up[0];
    n = sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2]);
    for (int a = 0; a < 3; a++)
        r[a] /= n;
    u[0] = r[1] * f[2] - r[2] * f[1];
    u[1] = r[2] * f[0] - r[0] * f[2];
    u[2] = r[0] * f[1] - r[1] * f[0];
    double ty = tan(c->fov_deg * 3.14159265358979323846 / 360), tx = ty * c->w / c->h;
    for (int q = 0; q < 8; q++) {
        double p[3] = {((q & 1) ? s->W - 1 : 0) * s->t.sx - c->eye[0],
                       ((q & 2) ? s->H - 1 : 0) * s->t.sy - c->eye[1],
                       ((q & 4) ? s->mm.zmax : s->mm.zmin) - c->eye[2]};
        double pf = p[0] * f[0] + p[1] * f[1] + p[2] * f[2];
        double pr = p[0] * r[0] + p[1] * r[1] + p[2] * r[2];
        double pu = p[0] * u[0] + p[1] * u[1] + p[2] * u[2];
        if (!(pf > 0 && fabs(pr / (pf * tx)) < 0.99 && fabs(pu / (pf * ty)) < 0.99))
            return 0;
    }
    return 1;
}

/* Leaves disjoint; leaves + dropped cover every non-void cell exactly once;
 * no pixel ray meets a dropped node's box (it lies outside a side plane, so
 * no ray of the image can); every pixel's hit lies in a leaf. */
static void check_split_partition(const split_dem *s, const ref_camera *cam, int tau, double lod,
                                  int no_lod, long *nleaves_out)
{
    ref_leaf *lv, *dr;
    long nd;
    long n = ref_split_ex(&s->t, &s->mm, cam, tau, lod, no_lod, &lv, &dr, &nd);
    CHECK_GE(n, 1);
    int cw0 = s->mm.cw[0], ch0 = s->mm.ch[0];
    int *cl = calloc((size_t)cw0 * ch0, sizeof(int)), *cd = calloc((size_t)cw0 * ch0, sizeof(int));
    CHECK(cl && cd);
    cover_add(s, lv, n, cl);
    cover_add(s, dr, nd, cd);
    int ltau = 0;
    while ((1 << ltau) < tau)
        ltau++;
    for (long q = 0; q < n; q++) {
        CHECK_INT_EQ(lv[q].m, lv[q].k > ltau && !no_lod ? lv[q].k - ltau : 0);
        CHECK_GE(lv[q].margin, 0);
        CHECK_GE(lv[q].k, ltau < s->mm.nlevels - 1 ? ltau : s->mm.nlevels - 1);
    }
    for (int j = 0; j < ch0; j++)
        for (int i = 0; i < cw0; i++) {
            CHECK_LE(cl[j * cw0 + i] + cd[j * cw0 + i], 1);
            if (!cell_void(s, i, j))
                CHECK_INT_EQ(cl[j * cw0 + i] + cd[j * cw0 + i], 1);
        }
    for (long q = 0; q < nd; q++) {
        CHECK_INT_EQ(dr[q].m, -1);
        CHECK_GE(dr[q].margin, 0);
    }
    /* Pixel rays (a subsample of the image keeps the test quick). */
    for (int py = 0; py < cam->h; py += 3)
        for (int px = 0; px < cam->w; px += 3) {
            double o[3], d[3], lo[3], hi[3], te, tx;
            ref_pixel_ray(cam, s->t.sx, s->t.sy, px, py, o, d);
            for (long q = 0; q < nd; q++) {
                ref_node_box(&s->mm, dr[q].k, dr[q].i, dr[q].j, lo, hi);
                CHECK(!ref_ray_box(o, d, lo, hi, &te, &tx));
            }
            double th = ref_cast(&s->t, &s->mm, o, d, 0, 0, NULL);
            if (th == INFINITY)
                continue;
            /* The hit lies in a non-void cell touching (u, v); some such
             * cell must be a leaf's. */
            double u = o[0] + th * d[0], v = o[1] + th * d[1];
            int found = 0;
            for (int dj = -1; dj <= 0; dj++)
                for (int di = -1; di <= 0; di++) {
                    int i = (int)floor(u + 1e-9) + di, j = (int)floor(v + 1e-9) + dj;
                    if (i >= 0 && i < cw0 && j >= 0 && j < ch0 && u >= i - 1e-9 && u <= i + 1 + 1e-9 &&
                        v >= j - 1e-9 && v <= j + 1 + 1e-9 && !cell_void(s, i, j) && cl[j * cw0 + i])
                        found = 1;
                }
            CHECK(found);
        }
    free(cl);
    free(cd);
    free(lv);
    free(dr);
    *nleaves_out = n;
}

static int cmp_ref_leaf(const void *a, const void *b)
{
    const ref_leaf *x = a, *y = b;
    if (x->k != y->k) return x->k - y->k;
    if (x->j != y->j) return x->j - y->j;
    return x->i - y->i;
}

/* Whether every leaf of `fine` lies within some leaf of `coarse`. */
static int nested(const ref_leaf *fine, long nf, const ref_leaf *coarse, long nc)
{
    for (long a = 0; a < nf; a++) {
        int in = 0;
        for (long b = 0; b < nc && !in; b++) {
            int dk = coarse[b].k - fine[a].k;
            in = dk >= 0 && (fine[a].i >> dk) == coarse[b].i && (fine[a].j >> dk) == coarse[b].j;
        }
        if (!in)
            return 0;
    }
    return 1;
}

static void test_split(void)
{
    rng_state = 555;
    split_dem s;
    split_dem_make(&s, 129, 97, 2, 3);
    long n;

    /* Camera A sees the whole terrain: with --no-lod nothing is dropped,
     * and the leaves are those of the LOD rule at REF_EXACT_BOX_FACTOR, each
     * cast at level 0. With a factor of 1e-30 every node down to level 3
     * splits: the leaves are the level-3 nodes that exist. */
    ref_camera ca = {{128, 144 - 700, 600}, {128, 144, 0}, {0, 0, 1}, 50, 200, 150};
    CHECK(sees_all(&s, &ca));
    {
        ref_leaf *lv, *dr, *ll;
        long nd;
        n = ref_split_ex(&s.t, &s.mm, &ca, 8, 1, 1, &lv, &dr, &nd);
        CHECK_INT_EQ(nd, 0);
        CHECK_INT_EQ(ref_split(&s.t, &s.mm, &ca, 8, REF_EXACT_BOX_FACTOR, 0, &ll), n);
        qsort(lv, (size_t)n, sizeof *lv, cmp_ref_leaf);
        qsort(ll, (size_t)n, sizeof *ll, cmp_ref_leaf);
        int coarse = 0;
        for (long q = 0; q < n; q++) {
            CHECK_INT_EQ(lv[q].k, ll[q].k);
            CHECK_INT_EQ(lv[q].i, ll[q].i);
            CHECK_INT_EQ(lv[q].j, ll[q].j);
            CHECK_INT_EQ(lv[q].m, 0);
            coarse += lv[q].k > 3;
        }
        CHECK_GE(coarse, 1); /* the view's far nodes stay whole */
        free(lv);
        free(ll);
        free(dr);
        n = ref_split(&s.t, &s.mm, &ca, 8, 1e-30, 0, &lv);
        long want = 0;
        for (int j = 0; j < s.mm.ch[3]; j++)
            for (int i = 0; i < s.mm.cw[3]; i++)
                want += s.mm.data[s.mm.offset[3] + (size_t)j * s.mm.cw[3] + i] != -INFINITY;
        CHECK_INT_EQ(n, want);
        for (long q = 0; q < n; q++)
            CHECK_INT_EQ(lv[q].k, 3);
        free(lv);
    }
    check_split_partition(&s, &ca, 8, 1, 1, &n);
    check_split_partition(&s, &ca, 1, 1, 1, &n);
    check_split_partition(&s, &ca, 16, 1, 0, &n);

    /* Camera B is low, inside the terrain's box, and sees part of it. */
    ref_camera cb = {{120, 60, 30}, {200, 240, 0}, {0, 0, 1}, 40, 160, 90};
    check_split_partition(&s, &cb, 8, 1, 1, &n);
    check_split_partition(&s, &cb, 4, 1, 1, &n);

    /* LOD: a larger lod_factor only removes splits, so its leaves nest
     * around the smaller one's, and there are fewer of them. */
    const double lods[] = {0.25, 0.5, 1, 2, 4, 8, 16, 64};
    ref_leaf *prev = NULL;
    long nprev = -1, first = -1;
    for (size_t q = 0; q < sizeof lods / sizeof lods[0]; q++) {
        check_split_partition(&s, &cb, 4, lods[q], 0, &n);
        ref_leaf *lv;
        CHECK_INT_EQ(ref_split(&s.t, &s.mm, &cb, 4, lods[q], 0, &lv), n);
        if (prev) {
            CHECK_LE(n, nprev);
            CHECK(nested(prev, nprev, lv, n));
        } else {
            first = n;
        }
        free(prev);
        prev = lv;
        nprev = n;
    }
    CHECK_LE(nprev * 4, first);
    free(prev);

    /* An eye inside the terrain looking along it: the root's bottom face
     * has corners behind the eye, infinite area, so it splits whatever the
     * lod_factor. */
    ref_camera cc = {{128, 144, 40}, {256, 144, 40}, {0, 0, 1}, 60, 100, 60};
    ref_leaf *lv;
    n = ref_split(&s.t, &s.mm, &cc, 8, 1e30, 0, &lv);
    CHECK_GE(n, 2);
    free(lv);

    /* Invalid input. */
    CHECK_INT_EQ(ref_split(&s.t, &s.mm, &ca, 3, 1, 0, &lv), -1);
    CHECK_INT_EQ(ref_split(&s.t, &s.mm, &ca, 0, 1, 0, &lv), -1);
    ref_camera bad = {{0, 0, 10}, {0, 0, 0}, {0, 0, 1}, 50, 10, 10};
    CHECK_INT_EQ(ref_split(&s.t, &s.mm, &bad, 8, 1, 0, &lv), -1);
    ref_mipmap_free(&s.mm);
    free(s.z);

    /* The LOD rule by hand: a 3 x 3 DEM seen straight from above (up = +v)
     * at height 10, fov 90, 100 x 100 pixels: at the bottom face z = zmin = 0,
     * 5 pixels per unit, so the root's 2 x 2 bottom face covers 100 pixels
     * (its top face, at z = 2 from the one raised sample, would cover
     * 156.25). tau = 1. */
    {
        float z[9] = {0, 0, 0, 0, 0, 0, 0, 0, 2};
        ref_terrain t = {3, 3, z, 1, 1};
        ref_mipmap mm;
        CHECK_INT_EQ(ref_mipmap_build(&t, &mm), 0);
        ref_camera c = {{1, 1, 10}, {1, 1, 0}, {0, 1, 0}, 90, 100, 100};
        n = ref_split(&t, &mm, &c, 1, 99, 0, &lv); /* 100 >= 99: split */
        CHECK_INT_EQ(n, 4);
        for (long q = 0; q < n; q++) {
            CHECK_INT_EQ(lv[q].k, 0);
            CHECK_INT_EQ(lv[q].m, 0);
            CHECK_NEAR(lv[q].margin, 1.0 / 99, 1e-12);
        }
        free(lv);
        n = ref_split(&t, &mm, &c, 1, 101, 0, &lv); /* 100 < 101: one leaf */
        CHECK_INT_EQ(n, 1);
        CHECK_INT_EQ(lv[0].k, 1);
        CHECK_INT_EQ(lv[0].m, 1);
        CHECK_NEAR(lv[0].margin, 1.0 / 101, 1e-12);
        free(lv);
        n = ref_split(&t, &mm, &c, 1, 100, 0, &lv); /* on the threshold: >= splits */
        CHECK_INT_EQ(n, 4);
        CHECK_LE(lv[0].margin, 1e-12);
        free(lv);
        /* --no-lod: no LOD margin, only the frustum's. For leaf [0,1]^2 the
         * left plane (normal (1,0,-1)/sqrt 2) is the tightest; its best
         * corner is (1, 1, 0), right below the eye: sine 10/sqrt2 / 10.
         * The root's, (1 + 10)/sqrt2/sqrt(102), is larger. Symmetric for
         * the other leaves. */
        n = ref_split(&t, &mm, &c, 1, 1, 1, &lv);
        CHECK_INT_EQ(n, 4);
        double fm = 1 / sqrt(2.0);
        for (long q = 0; q < n; q++)
            CHECK_NEAR(lv[q].margin, fm, 1e-12);
        free(lv);
        /* Looking away: the root is dropped, no leaves; the drop's margin is
         * that of the plane that drops it. */
        ref_camera away = {{1, 1, 10}, {1, 1, 20}, {0, 1, 0}, 90, 100, 100};
        ref_leaf *dr;
        long nd;
        n = ref_split_ex(&t, &mm, &away, 1, 1, 0, &lv, &dr, &nd);
        CHECK_INT_EQ(n, 0);
        CHECK_INT_EQ(nd, 1);
        CHECK_INT_EQ(dr[0].k, 1);
        CHECK_GE(dr[0].margin, 0.1);
        free(lv);
        free(dr);
        ref_mipmap_free(&mm);
    }

    /* All void: no root, no leaves. */
    {
        float z[16];
        for (int q = 0; q < 16; q++)
            z[q] = NAN;
        ref_terrain t = {4, 4, z, 1, 1};
        ref_mipmap mm;
        CHECK_INT_EQ(ref_mipmap_build(&t, &mm), 0);
        ref_camera c = {{1, -10, 10}, {1, 1, 0}, {0, 0, 1}, 60, 10, 10};
        CHECK_INT_EQ(ref_split(&t, &mm, &c, 1, 1, 0, &lv), 0);
        free(lv);
        double o[3] = {1.5, 1.5, 5}, d[3] = {0, 0, -1};
        CHECK(ref_cast(&t, &mm, o, d, 0, 0, NULL) == INFINITY);
        ref_mipmap_free(&mm);
    }
    printf("ok split\n");
}

/* ------------------------- the LOD: level map and cast A against brute force */

/* A small DEM for the LOD checks, with its samples' range. */
typedef struct lod_dem {
    int W, H;
    float *z;
    ref_terrain t;
    ref_mipmap mm;
    double zmin;
    int L, cw[16];      /* top level; nodes per row of each level */
    float *top[16];     /* per level, every node's max by brute_node_max */
} lod_dem;

/* The camera basis of SCENE.md, written out again here (not the reference's). */
typedef struct lod_cam {
    double e[3], f[3], r[3], u[3], tx, ty;
    int w, h;
} lod_cam;

static void lod_cam_make(const ref_camera *c, lod_cam *b)
{
    double n = 0;
    for (int a = 0; a < 3; a++) {
        b->e[a] = c->eye[a];
        b->f[a] = c->at[a] - c->eye[a];
        n += b->f[a] * b->f[a];
    }
    for (int a = 0; a < 3; a++)
        b->f[a] /= sqrt(n);
    b->r[0] = b->f[1] * c->up[2] - b->f[2] * c->up[1];
    b->r[1] = b->f[2] * c->up[0] - b->f[0] * c->up[2];
    b->r[2] = b->f[0] * c->up[1] - b->f[1] * c->up[0];
    n = sqrt(b->r[0] * b->r[0] + b->r[1] * b->r[1] + b->r[2] * b->r[2]);
    for (int a = 0; a < 3; a++)
        b->r[a] /= n;
    b->u[0] = b->r[1] * b->f[2] - b->r[2] * b->f[1];
    b->u[1] = b->r[2] * b->f[0] - b->r[0] * b->f[2];
    b->u[2] = b->r[0] * b->f[1] - b->r[1] * b->f[0];
    b->ty = tan(c->fov_deg * 3.14159265358979323846 / 360);
    b->tx = b->ty * c->w / c->h;
    b->w = c->w;
    b->h = c->h;
}

static double dot(const double a[3], const double b[3])
{
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

/* The cast level of block (bi, bj) by DESIGN.md's split rule, applied top
 * down to the nodes that hold the block (a node of level >= log2 tau holds
 * whole blocks): -1 where a node on the way does not exist or is culled.
 * *margin: the relative distance of the closest decision from flipping. */
static int direct_level(const lod_dem *s, const lod_cam *c, int tau, double lod, int no_lod, int bi, int bj,
                        double *margin)
{
    int cw0 = s->W - 1, ch0 = s->H - 1, ltau = 0;
    while ((1 << ltau) < tau)
        ltau++;
    *margin = INFINITY;
    for (int k = s->L;; k--) {
        int i = (bi * tau) >> k, j = (bj * tau) >> k;
        float top = s->top[k][j * s->cw[k] + i];
        if (top == -INFINITY)
            return -1; /* every sample nodata: no node */
        double u0 = (double)i * (1 << k), v0 = (double)j * (1 << k);
        double u1 = fmin(u0 + (1 << k), cw0), v1 = fmin(v0 + (1 << k), ch0);
        /* Frustum: inward side-plane normals r + tx f, -r + tx f, u + ty f,
         * -u + ty f; culled when all 8 corners are strictly outside one. */
        double pn[4][3];
        for (int a = 0; a < 3; a++) {
            pn[0][a] = c->r[a] + c->tx * c->f[a];
            pn[1][a] = -c->r[a] + c->tx * c->f[a];
            pn[2][a] = c->u[a] + c->ty * c->f[a];
            pn[3][a] = -c->u[a] + c->ty * c->f[a];
        }
        for (int pl = 0; pl < 4; pl++) {
            double best = -INFINITY;
            for (int q = 0; q < 8; q++) {
                double p[3] = {((q & 1) ? u1 : u0) * s->t.sx - c->e[0], ((q & 2) ? v1 : v0) * s->t.sy - c->e[1],
                               ((q & 4) ? top : s->zmin) - c->e[2]};
                double sd = dot(p, pn[pl]) / sqrt(dot(p, p) * dot(pn[pl], pn[pl]));
                best = fmax(best, sd);
            }
            *margin = fmin(*margin, fabs(best));
            if (best < 0)
                return -1;
        }
        int split = 0;
        double fac = no_lod ? REF_EXACT_BOX_FACTOR : lod;
        if (k > ltau) {
            /* Pixel area of the bottom face, shoelace over the 4 corners. */
            const double cu[4] = {u0, u1, u1, u0}, cv[4] = {v0, v0, v1, v1};
            double px[4], py[4], area = 0;
            int behind = 0;
            for (int q = 0; q < 4; q++) {
                double p[3] = {cu[q] * s->t.sx - c->e[0], cv[q] * s->t.sy - c->e[1], s->zmin - c->e[2]};
                double pf = dot(p, c->f), len = sqrt(dot(p, p));
                *margin = fmin(*margin, fabs(pf / len - 1e-6));
                if (pf <= 1e-6 * len) {
                    behind = 1;
                    continue;
                }
                px[q] = (dot(p, c->r) / (pf * c->tx) + 1) * c->w / 2;
                py[q] = (1 - dot(p, c->u) / (pf * c->ty)) * c->h / 2;
            }
            if (behind) {
                area = INFINITY;
            } else {
                for (int q = 0; q < 4; q++)
                    area += px[q] * py[(q + 1) % 4] - px[(q + 1) % 4] * py[q];
                area = fabs(area) / 2;
                *margin = fmin(*margin, fabs(area - fac * tau * tau) / (fac * tau * tau));
            }
            split = area >= fac * tau * tau;
        }
        if (!split)
            return k > ltau && !no_lod ? k - ltau : 0;
    }
}

/* Method A's surface over level-0 cell (a, b) (testlib); none in a block
 * that no leaf covers. */
static int lod_patch(const lod_dem *s, const int *lv, int bw, int tau, long long a, long long b, double ext[4],
                     double cz[4])
{
    return tl_lod_patch(&s->t, lv, bw, tau, -1, (long)a, (long)b, ext, cz);
}

/* The first hit t >= t_start of method A's surface, by brute force: every
 * level-0 cell's stretch of the ray against the patch over it (plain
 * quadratic in long double), and every interior cell edge between two cells
 * with a surface, where the ray passing between the two heights hits the
 * wall. Independent of the reference's walk. */
static bf_result brute_cast_lod(const lod_dem *s, const int *lv, int bw, int tau, const double o[3],
                                const double d[3], double t_start, int *wall)
{
    bf_result res = {INFINITY, 0};
    long long W = s->W, H = s->H;
    *wall = 0;
    for (long long b = 0; b < H - 1; b++)
        for (long long a = 0; a < W - 1; a++) {
            double lo[2] = {(double)a, (double)b}, hi[2] = {(double)a + 1, (double)b + 1};
            double tl = t_start, th = INFINITY;
            int miss = 0;
            for (int k = 0; k < 2; k++) {
                if (d[k] == 0) {
                    miss |= o[k] < lo[k] || o[k] > hi[k];
                    continue;
                }
                double ta = (lo[k] - o[k]) / d[k], tb = (hi[k] - o[k]) / d[k];
                tl = fmax(tl, fmin(ta, tb));
                th = fmin(th, fmax(ta, tb));
            }
            double ext[4], cz[4]; /* th = INFINITY: a vertical ray, which these tests never cast */
            if (miss || tl > th || th == INFINITY || !lod_patch(s, lv, bw, tau, a, b, ext, cz))
                continue;
            if (brute_patch(&res, cz, ext[0], ext[1] - ext[0], ext[2], ext[3] - ext[2], o, d, tl, th))
                *wall = 0;
        }
    /* Walls: edge u = e (axis 0) or v = e (axis 1), between cells e-1 and e. */
    for (int ax = 0; ax < 2; ax++) {
        if (d[ax] == 0)
            continue;
        long long n = ax ? H : W, no = ax ? W : H;
        for (long long e = 1; e < n - 1; e++) {
            double te = (e - o[ax]) / d[ax];
            double other = o[1 - ax] + te * d[1 - ax], ze = o[2] + te * d[2];
            if (!(te > t_start) || other < 0 || other > no - 1)
                continue;
            long long c = (long long)floor(other);
            if (c == no - 1)
                c--;
            double e1[4], z1[4], e2[4], z2[4];
            long long a1 = ax ? c : e - 1, b1 = ax ? e - 1 : c, a2 = ax ? c : e, b2 = ax ? e : c;
            if (!lod_patch(s, lv, bw, tau, a1, b1, e1, z1) || !lod_patch(s, lv, bw, tau, a2, b2, e2, z2))
                continue;
            double u = ax ? other : (double)e, v = ax ? (double)e : other;
            double f1 = ze - tl_patch_height(e1, z1, u, v), f2 = ze - tl_patch_height(e2, z2, u, v);
            double sc = 1e-9 * (fabs(ze) + 1);
            if (fabs(f1) < sc || fabs(f2) < sc || fabs(other - c) < 1e-9 || fabs(other - c - 1) < 1e-9) {
                if ((f1 < 0) != (f2 < 0))
                    res.ambiguous = 1; /* at a corner, or the ray grazing a wall's rim */
                continue;
            }
            if ((f1 < 0) != (f2 < 0) && te < res.t)
                res.t = te, *wall = 1;
        }
    }
    return res;
}

static void lod_dem_make(lod_dem *s, int W, int H, double sx, double sy)
{
    s->W = W;
    s->H = H;
    s->z = dem_alloc(W, H);
    s->zmin = INFINITY;
    for (int v = 0; v < H; v++)
        for (int u = 0; u < W; u++) {
            double h = 8 * sin(u / 5.0) * cos(v / 4.0) + 3 * sin((u + 2 * v) / 2.3) + 0.05 * u * v / 10;
            if ((u >= 30 && u <= 34 && v >= 10 && v <= 13) || rng_uniform(0, 1) < 0.01)
                h = NAN;
            s->z[v * W + u] = (float)h;
            if (!isnan(h))
                s->zmin = fmin(s->zmin, s->z[v * W + u]);
        }
    s->t = (ref_terrain){W, H, s->z, sx, sy};
    CHECK_INT_EQ(ref_mipmap_build(&s->t, &s->mm), 0);
    /* Level k has ceil(CW0 / 2^k) x ceil(CH0 / 2^k) nodes; L is the first
     * level with one. */
    for (int k = 0;; k++) {
        CHECK(k < 16);
        long long st = 1LL << k, cw = (W - 1 + st - 1) / st, ch = (H - 1 + st - 1) / st;
        s->cw[k] = (int)cw;
        s->top[k] = malloc((size_t)(cw * ch) * sizeof(float));
        CHECK(s->top[k] != NULL);
        for (int j = 0; j < ch; j++)
            for (int i = 0; i < cw; i++)
                s->top[k][j * cw + i] = brute_node_max(&s->t, k, i, j);
        if (cw == 1 && ch == 1) {
            s->L = k;
            break;
        }
    }
}

static void test_cast_lod(void)
{
    rng_state = 909;
    worst = 0;
    /* Sizes whose cell counts are not multiples of tau or of the coarse
     * steps, so the narrow edge cells and edge blocks are exercised. */
    const int dims[][2] = {{61, 46}, {38, 53}};
    const double scales[][2] = {{2, 3}, {1.5, 1}};
    long tested = 0, skipped = 0, hits = 0, walls = 0, blocks = 0, fragile = 0;
    int levels_seen = 0; /* bit m set: some block was cast on level m */
    clock_t c0 = clock();
    for (int di = 0; di < 2; di++) {
        lod_dem s;
        lod_dem_make(&s, dims[di][0], dims[di][1], scales[di][0], scales[di][1]);
        double X = (s.W - 1) * s.t.sx, Y = (s.H - 1) * s.t.sy;
        /* Low oblique from the south, high from the south-west, from inside
         * the terrain looking across it, and almost straight down. */
        const ref_camera cams[] = {
            {{0.5 * X, -0.3 * Y, 25}, {0.5 * X, 0.8 * Y, 0}, {0, 0, 1}, 55, 64, 48},
            {{-0.4 * X, -0.5 * Y, 60}, {0.6 * X, 0.7 * Y, 0}, {0, 0, 1}, 40, 48, 48},
            {{0.3 * X, 0.2 * Y, 12}, {0.9 * X, 0.9 * Y, 2}, {0, 0, 1}, 70, 60, 40},
            {{0.45 * X, 0.5 * Y, 90}, {0.5 * X, 0.52 * Y, 0}, {0, 1, 0}, 60, 40, 40},
        };
        const int taus[] = {1, 2, 4, 8};
        const double lods[] = {0.5, 2, 6};
        for (size_t ci = 0; ci < sizeof cams / sizeof cams[0]; ci++)
            for (int ti = 0; ti < 4; ti++) {
                int tau = taus[(ti + (int)ci) % 4];
                double lod = lods[(ti + di) % 3];
                int no_lod = ti == 3 && ci == 0;
                lod_cam c;
                lod_cam_make(&cams[ci], &c);
                ref_leaf *lv;
                long n = ref_split(&s.t, &s.mm, &cams[ci], tau, lod, no_lod, &lv);
                CHECK_GE(n, 1);
                int bw, bh;
                int *map = ref_level_map(lv, n, s.W, s.H, tau, &bw, &bh);
                CHECK(map != NULL);
                CHECK_INT_EQ(bw, (s.W - 1 + tau - 1) / tau);
                CHECK_INT_EQ(bh, (s.H - 1 + tau - 1) / tau);
                /* Every block against the split rule applied directly. */
                int *mine = malloc((size_t)bw * bh * sizeof *mine);
                CHECK(mine != NULL);
                for (int bj = 0; bj < bh; bj++)
                    for (int bi = 0; bi < bw; bi++) {
                        double margin;
                        int want = direct_level(&s, &c, tau, lod, no_lod, bi, bj, &margin);
                        int got = map[bj * bw + bi];
                        if (want != got) {
                            if (margin < 1e-9) { /* a decision on its threshold */
                                fragile++;
                                want = got;
                            } else {
                                fprintf(stderr, "level map %dx%d cam %zu tau %d lod %g%s: block (%d, %d) "
                                        "is %d, the split rule gives %d (margin %.3g)\n", s.W, s.H, ci, tau,
                                        lod, no_lod ? " no-lod" : "", bi, bj, got, want, margin);
                                exit(1);
                            }
                        }
                        mine[bj * bw + bi] = want;
                        if (want >= 0)
                            levels_seen |= 1 << want;
                        blocks++;
                    }
                /* Half the pixels' rays (a checkerboard, for time), from the
                 * eye or from a point along the ray. */
                for (int py = 0; py < cams[ci].h; py++)
                    for (int px = (py + ti) % 2; px < cams[ci].w; px += 2) {
                        double o[3], d[3];
                        ref_pixel_ray(&cams[ci], s.t.sx, s.t.sy, px, py, o, d);
                        double t_start = (px + py) % 5 == 0 ? rng_uniform(0, 0.6 * hypot(X, Y)) : 0;
                        int wall;
                        bf_result want = brute_cast_lod(&s, mine, bw, tau, o, d, t_start, &wall);
                        double got = ref_cast_map(&s.t, &s.mm, o, d, map, bw, bh, tau, t_start, NULL);
                        int same = want.t == INFINITY ? got == INFINITY : rel_err(got, want.t) <= 1e-9;
                        if (!same && want.ambiguous) {
                            skipped++;
                            continue;
                        }
                        if (!same) {
                            fprintf(stderr, "cast-lod %dx%d cam %zu tau %d lod %g pixel (%d, %d) t_start %.17g: "
                                    "%.17g vs brute force %.17g%s\n", s.W, s.H, ci, tau, lod, px, py, t_start,
                                    got, want.t, wall ? " (a wall)" : "");
                            exit(1);
                        }
                        tested++;
                        hits += got != INFINITY;
                        walls += got != INFINITY && wall;
                    }
                /* Rays aimed at the walls: at a point between the two
                 * surfaces on an edge where blocks of two levels meet, from
                 * a random eye above (the pixel rays meet few walls). */
                long long *edges = malloc(2 * (size_t)s.W * s.H * sizeof *edges), ne = 0;
                CHECK(edges != NULL);
                for (int ax = 0; ax < 2; ax++) /* edge = (axis, e, c) coded as one number */
                    for (long long e = tau; e < (ax ? s.H : s.W) - 1; e += tau)
                        for (long long c = 0; c < (ax ? s.W : s.H) - 1; c++) {
                            long long a1 = ax ? c : e - 1, b1 = ax ? e - 1 : c, a2 = ax ? c : e, b2 = ax ? e : c;
                            double e1[4], z1[4];
                            if (mine[(b1 / tau) * bw + a1 / tau] != mine[(b2 / tau) * bw + a2 / tau] &&
                                lod_patch(&s, mine, bw, tau, a1, b1, e1, z1) &&
                                lod_patch(&s, mine, bw, tau, a2, b2, e1, z1))
                                edges[ne++] = (ax * 100000LL + e) * 100000LL + c;
                        }
                for (int r = 0; r < 400 && ne > 0; r++) {
                    long long code = edges[rng_next() % (uint64_t)ne];
                    int ax = (int)(code / 10000000000LL);
                    long long e = code / 100000 % 100000, c = code % 100000;
                    double other = c + rng_uniform(0.01, 0.99);
                    long long a1 = ax ? c : e - 1, b1 = ax ? e - 1 : c, a2 = ax ? c : e, b2 = ax ? e : c;
                    double e1[4], z1[4], e2[4], z2[4];
                    lod_patch(&s, mine, bw, tau, a1, b1, e1, z1);
                    lod_patch(&s, mine, bw, tau, a2, b2, e2, z2);
                    double tg[3] = {ax ? other : (double)e, ax ? (double)e : other, 0};
                    double h1 = tl_patch_height(e1, z1, tg[0], tg[1]), h2 = tl_patch_height(e2, z2, tg[0], tg[1]);
                    tg[2] = h1 + rng_uniform(0.05, 0.95) * (h2 - h1);
                    double o[3] = {tg[0] + rng_uniform(-8, 8), tg[1] + rng_uniform(-8, 8), tg[2] + rng_uniform(0, 6)};
                    double d[3] = {tg[0] - o[0], tg[1] - o[1], tg[2] - o[2]};
                    int wall;
                    bf_result want = brute_cast_lod(&s, mine, bw, tau, o, d, 0, &wall);
                    double got = ref_cast_map(&s.t, &s.mm, o, d, map, bw, bh, tau, 0, NULL);
                    int same = want.t == INFINITY ? got == INFINITY : rel_err(got, want.t) <= 1e-9;
                    if (!same && want.ambiguous) {
                        skipped++;
                        continue;
                    }
                    if (!same) {
                        fprintf(stderr, "cast-lod %dx%d cam %zu tau %d lod %g wall ray %d o=(%.17g %.17g %.17g) "
                                "d=(%.17g %.17g %.17g): %.17g vs brute force %.17g%s\n", s.W, s.H, ci, tau, lod,
                                r, o[0], o[1], o[2], d[0], d[1], d[2], got, want.t, wall ? " (a wall)" : "");
                        exit(1);
                    }
                    tested++;
                    hits += got != INFINITY;
                    walls += got != INFINITY && wall;
                }
                free(edges);
                free(mine);
                free(map);
                free(lv);
            }
        ref_mipmap_free(&s.mm);
        free(s.z);
        for (int k = 0; k <= s.L; k++)
            free(s.top[k]);
    }
    CHECK_LE(skipped, tested / 100);
    CHECK_LE(fragile, blocks / 1000);
    CHECK_GE(hits, tested / 3);
    CHECK_GE(walls, 1000);               /* the cracks' walls were exercised */
    CHECK_INT_EQ(levels_seen & 0xF, 0xF); /* levels 0..3 all occurred */
    printf("ok cast-lod (%ld blocks' levels vs the split rule, %ld on a threshold; %ld rays vs brute force, "
           "%ld hits, %ld on walls, %ld fragile skipped; worst %.1e; %.1f s)\n", blocks, fragile, tested, hits,
           walls, skipped, worst, (double)(clock() - c0) / CLOCKS_PER_SEC);
}

/* ------------------------------------------- a realistic size, and its speed */

/* Every pixel of a 200 x 150 image over a 1025^2 DEM: the hit must lie on
 * the surface (residual of the bilinear height), and the time shows the
 * reference is usable per pixel in the kernel tests. */
static void test_cast_scale(void)
{
    rng_state = 77;
    const int W = 1025, H = 1025;
    float *z = dem_alloc(W, H);
    for (int v = 0; v < H; v++)
        for (int u = 0; u < W; u++) {
            double h = 60 * sin(u / 97.0) * cos(v / 131.0) + 15 * sin((u + 3 * v) / 23.0) +
                       3 * cos((5 * u - 2 * v) / 7.0);
            if ((u - 600) * (u - 600) + (v - 500) * (v - 500) < 40 * 40)
                h = NAN;
            z[(size_t)v * W + u] = (float)h;
        }
    ref_terrain t = {W, H, z, 10, 10};
    ref_mipmap mm;
    CHECK_INT_EQ(ref_mipmap_build(&t, &mm), 0);
    ref_camera cam = {{5120, -300, 150}, {5120, 6000, 0}, {0, 0, 1}, 40, 200, 150};
    clock_t c0 = clock();
    long hits = 0, steps_total = 0;
    for (int py = 0; py < cam.h; py++)
        for (int px = 0; px < cam.w; px++) {
            double o[3], d[3];
            long steps;
            ref_pixel_ray(&cam, t.sx, t.sy, px, py, o, d);
            double th = ref_cast(&t, &mm, o, d, 0, 0, &steps);
            steps_total += steps;
            if (th == INFINITY)
                continue;
            hits++;
            double u = o[0] + th * d[0], v = o[1] + th * d[1], zr = o[2] + th * d[2];
            int i = (int)floor(u), j = (int)floor(v);
            double best = INFINITY;
            for (int dj = -1; dj <= 1; dj++)
                for (int di = -1; di <= 1; di++) {
                    int ci = i + di, cj = j + dj;
                    if (ci < 0 || cj < 0 || ci >= W - 1 || cj >= H - 1 || u < ci - 1e-9 ||
                        u > ci + 1 + 1e-9 || v < cj - 1e-9 || v > cj + 1 + 1e-9)
                        continue;
                    double hz = bilinear0(&t, ci, cj, u, v);
                    if (!isnan(hz) && fabs(zr - hz) < best)
                        best = fabs(zr - hz);
                }
            CHECK_LE(best, 1e-9);
        }
    double secs = (double)(clock() - c0) / CLOCKS_PER_SEC;
    CHECK_GE(hits, cam.w * cam.h / 3);
    ref_mipmap_free(&mm);
    free(z);
    printf("ok cast-scale (1025^2, 200x150: %ld hits, %.0f cells/ray, %.2f s)\n", hits,
           (double)steps_total / (cam.w * cam.h), secs);
}

int main(void)
{
    test_ray_box();
    test_pixel_ray();
    test_mipmap();
    test_node_box();
    test_cast_plane();
    test_cast_saddle();
    test_cast_voids();
    test_cast_brute();
    test_cast_steps();
    test_split();
    test_cast_lod();
    test_cast_scale();
    printf("all reference tests passed\n");
    return 0;
}
