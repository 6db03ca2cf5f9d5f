/* The built-in terrain: domain-warped ridged multifractal gradient noise
 * (Musgrave's ridged multifractal over Perlin noise), modulated by a broad
 * mask so that some regions are high mountains and others low valleys.
 *
 * Everything up to the final conversion to float is integer arithmetic in
 * Q16 fixed point with integer hashing: no libm, no rand(), no floating-point
 * contraction, so every compiler and machine produces the same samples. The
 * terrain at a sample depends only on its (column, row) and the seed, so a
 * larger DEM extends a smaller one. */
#define _DEFAULT_SOURCE /* sysconf(_SC_NPROCESSORS_ONLN) */
#include "dem.h"

#include <pthread.h>
#include <stdio.h>
#include <string.h>
#include <unistd.h>

#define ONE ((int64_t)1 << 16) /* 1.0 in Q16 */

/* Feature sizes in samples (30 m each): the largest ridges repeat about
 * every 11 km, the smallest detail every 90 m. */
#define OCTAVES 8
#define BASE_PERIOD 384      /* lattice cell of octave 0; octave i has BASE_PERIOD >> i */
#define WARP_PERIOD 1024
#define WARP_AMPLITUDE 200   /* how far the domain warp moves a point */
#define MASK_PERIOD 2048
#define MAX_HEIGHT 1500      /* metres */

/* 16 unit gradients, Q16. */
static const int32_t GRAD[16][2] = {
    {65536, 0}, {60547, 25080}, {46341, 46341}, {25080, 60547},
    {0, 65536}, {-25080, 60547}, {-46341, 46341}, {-60547, 25080},
    {-65536, 0}, {-60547, -25080}, {-46341, -46341}, {-25080, -60547},
    {0, -65536}, {25080, -60547}, {46341, -46341}, {60547, -25080},
};

/* Octave i rotates the plane by a Pythagorean triple (a, b, c): exact
 * rational rotations, so lattices of different octaves never line up. */
static const int32_t ROT[OCTAVES][3] = {
    {3, 4, 5}, {5, -12, 13}, {8, 15, 17}, {7, -24, 25},
    {20, 21, 29}, {12, -35, 37}, {9, 40, 41}, {28, -45, 53},
};

/* Octave amplitudes 2^(-0.9 i), Q16 (spectral exponent H = 0.9). */
static const int32_t AMP[OCTAVES] = {65536, 35120, 18820, 10086, 5405, 2896, 1552, 832};

/* Keeps lattice coordinates positive so shifts act as floor. */
#define LATTICE_BIAS ((int64_t)1 << 60)

static inline int64_t mulq(int64_t a, int64_t b)
{
    return a * b / ONE;
}

static int64_t clampq(int64_t v, int64_t lo, int64_t hi)
{
    return v < lo ? lo : v > hi ? hi : v;
}

/* lowbias32 (C. Wellons): a well-mixed 32-bit integer hash. */
static inline uint32_t hash32(uint32_t x)
{
    x ^= x >> 16;
    x *= 0x7feb352dU;
    x ^= x >> 15;
    x *= 0x846ca68bU;
    x ^= x >> 16;
    return x;
}

static inline uint32_t lattice_hash(uint32_t ix, uint32_t iy, uint32_t salt)
{
    return hash32(ix * 0x8da6b343U ^ hash32(iy * 0xd8163841U ^ salt));
}

/* Gradient at a lattice corner dotted with the offset (dx, dy), Q16. */
static inline int64_t corner(uint32_t ix, uint32_t iy, uint32_t salt, int64_t dx, int64_t dy)
{
    const int32_t *g = GRAD[lattice_hash(ix, iy, salt) & 15];
    return (g[0] * dx + g[1] * dy) / ONE;
}

/* Perlin's quintic fade 6t^5 - 15t^4 + 10t^3, t in [0, ONE]. */
static inline int64_t fade(int64_t t)
{
    int64_t t3 = mulq(mulq(t, t), t);
    return mulq(t3, mulq(t, t * 6 - 15 * ONE) + 10 * ONE);
}

/* 2D gradient noise at lattice position (X, Y) >= 0 in Q16; result about
 * [-1, 1] in Q16. */
static int64_t perlin(int64_t X, int64_t Y, uint32_t salt)
{
    uint32_t ix = (uint32_t)(X >> 16), iy = (uint32_t)(Y >> 16);
    int64_t fx = X & (ONE - 1), fy = Y & (ONE - 1);
    int64_t n00 = corner(ix, iy, salt, fx, fy);
    int64_t n10 = corner(ix + 1, iy, salt, fx - ONE, fy);
    int64_t n01 = corner(ix, iy + 1, salt, fx, fy - ONE);
    int64_t n11 = corner(ix + 1, iy + 1, salt, fx - ONE, fy - ONE);
    int64_t u = fade(fx), v = fade(fy);
    int64_t a = n00 + mulq(n10 - n00, u);
    int64_t b = n01 + mulq(n11 - n01, u);
    /* 2D Perlin noise peaks at sqrt(1/2): scale by sqrt 2 to reach about 1. */
    return mulq(a + mulq(b - a, v), 92682);
}

/* Unrotated lattice position (Q16) of a coordinate in Q8 sample units, for
 * a lattice of `period` samples, offset to stay positive. */
static int64_t to_lattice(int64_t q8, int period)
{
    return (q8 << 8) / period + ((int64_t)1 << 36);
}

typedef struct octave {
    int64_t a, b;   /* rotation numerators, pre-multiplied by the scale */
    uint32_t salt;
} octave;

static void octaves_init(octave oct[OCTAVES], uint32_t seed)
{
    for (int i = 0; i < OCTAVES; i++) {
        /* Q8 sample units -> Q16 lattice units is (q8 << 32) / (c * period)
         * followed by >> 24; fold the rotation and scale into one factor. */
        int64_t scale = ((int64_t)1 << 32) / ((int64_t)ROT[i][2] * (BASE_PERIOD >> i));
        oct[i].a = ROT[i][0] * scale;
        oct[i].b = ROT[i][1] * scale;
        oct[i].salt = hash32(seed ^ hash32(0x51ed270bU + (uint32_t)i));
    }
}

/* Ridged multifractal at (xq, yq), Q8 samples: sharp crests where the noise
 * crosses zero; each octave is weighted by the previous one, so detail
 * collects on the ridges and valleys stay smooth. Result in [0, 2.1], mostly
 * below 1.5. */
static int64_t ridged(const octave oct[OCTAVES], int64_t xq, int64_t yq)
{
    int64_t sum = 0, weight = ONE;
    for (int i = 0; i < OCTAVES; i++) {
        int64_t X = (oct[i].a * xq - oct[i].b * yq + LATTICE_BIAS) >> 24;
        int64_t Y = (oct[i].b * xq + oct[i].a * yq + LATTICE_BIAS) >> 24;
        int64_t n = perlin(X, Y, oct[i].salt);
        int64_t s = ONE - (n < 0 ? -n : n);
        s = mulq(s, s);
        s = mulq(s, weight);
        weight = clampq(2 * s, 0, ONE);
        sum += mulq(s, AMP[i]);
    }
    return sum;
}

typedef struct terrain {
    octave oct[OCTAVES];
    uint32_t warp_salt[2], mask_salt;
} terrain;

/* Maps the modulated ridge value (Q16, about 0..1.5) to a fraction of the
 * height range: squaring part of it widens the valley floors the way
 * sediment does, and a soft knee above 0.85 keeps the highest peaks from
 * being cut flat at the top. */
static int64_t shape(int64_t v)
{
    int64_t f = v * 100 / 125;
    if (f < 0)
        f = 0;
    f = (f + 3 * mulq(f, f)) / 4;
    const int64_t knee = ONE * 85 / 100, room = ONE - knee;
    if (f > knee)
        f = knee + room - mulq(room, room * ONE / (room + f - knee));
    return f;
}

/* Height at sample (c, r) in Q16 metres. */
static int64_t terrain_height(const terrain *t, int c, int r)
{
    /* Shifted far from the origin so every coordinate below stays positive. */
    int64_t xq = ((int64_t)c + (1 << 16)) * 256, yq = ((int64_t)r + (1 << 16)) * 256;
    int64_t lx = to_lattice(xq, WARP_PERIOD), ly = to_lattice(yq, WARP_PERIOD);
    /* Domain warp bends the ridge lines so they do not follow the lattice. */
    xq += perlin(lx, ly, t->warp_salt[0]) * WARP_AMPLITUDE * 256 / ONE;
    yq += perlin(lx, ly, t->warp_salt[1]) * WARP_AMPLITUDE * 256 / ONE;
    /* Broad mask, mostly 0.3..0.9: mountain ranges here, low hills there. */
    int64_t m = perlin(to_lattice(xq, MASK_PERIOD), to_lattice(yq, MASK_PERIOD), t->mask_salt);
    int64_t mask = clampq(ONE * 11 / 20 + mulq(m, ONE * 9 / 20), ONE / 10, ONE);
    return shape(mulq(ridged(t->oct, xq, yq), mask)) * MAX_HEIGHT;
}

/* Rows r0 .. r1 - 1 of the terrain into dem. */
typedef struct rows_job {
    const terrain *t;
    tb_dem *dem;
    int r0, r1;
} rows_job;

static void *rows_thread(void *arg)
{
    const rows_job *j = arg;
    int w = j->dem->width;
    for (int r = j->r0; r < j->r1; r++)
        for (int c = 0; c < w; c++)
            /* int64 -> double is exact here and /65536 is exact: one rounding. */
            j->dem->h[(size_t)r * w + c] = (float)((double)terrain_height(j->t, c, r) / 65536.0);
    return NULL;
}

tb_status tb_dem_procedural(int width, int height, uint32_t seed, tb_dem *dem, tb_error *err)
{
    memset(dem, 0, sizeof *dem);
    tb_status st = tb_dem_alloc(dem, width, height, "procedural terrain", err);
    if (st != TB_OK)
        return st;
    terrain t;
    octaves_init(t.oct, seed);
    t.warp_salt[0] = hash32(seed ^ 0x2c1b3c6dU);
    t.warp_salt[1] = hash32(seed ^ 0x297a2d39U);
    t.mask_salt = hash32(seed ^ 0x6a09e667U);
    /* Rows in bands, one thread a core: every sample depends on its position
     * alone, so the bands give the one-thread terrain bit for bit (a
     * thread that cannot start leaves its band to this one). */
    enum { MAX_THREADS = 16 };
    long cores = sysconf(_SC_NPROCESSORS_ONLN);
    int nt = cores < 1 ? 1 : cores > MAX_THREADS ? MAX_THREADS : (int)cores;
    if (nt > height) nt = height;
    rows_job job[MAX_THREADS];
    pthread_t th[MAX_THREADS];
    int started[MAX_THREADS] = {0};
    for (int k = 0; k < nt; k++)
        job[k] = (rows_job){&t, dem, (int)((long long)height * k / nt), (int)((long long)height * (k + 1) / nt)};
    for (int k = 1; k < nt; k++) started[k] = pthread_create(&th[k], NULL, rows_thread, &job[k]) == 0;
    rows_thread(&job[0]);
    for (int k = 1; k < nt; k++) {
        if (started[k]) pthread_join(th[k], NULL);
        else rows_thread(&job[k]);
    }
    dem->sx = dem->sy = 30;
    dem->sz = 1;
    dem->scale_from_file = 0;
    snprintf(dem->format, sizeof dem->format, "procedural");
    snprintf(dem->sample_type, sizeof dem->sample_type, "float32");
    tb_dem_update_stats(dem);
    return TB_OK;
}
