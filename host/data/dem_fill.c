/* Interior voids filled by inverse-distance weighting, as GDALFillNodata:
 * one sweep from north to south keeps, per column, the nearest original
 * valid row at or above the current row and the nearest below it, so each
 * void finds its four quadrants' nearest samples in O(radius) steps. */
#define _POSIX_C_SOURCE 200809L
#include "dem_fill.h"
#include "clock.h"

#include <math.h>
#include <stdint.h>
#include <stdlib.h>

enum { VALID = 0, INTERIOR = 1, EDGE = 2, FILLED = 3 };

/* Marks as EDGE every void reachable from a border void through 4-neighbour
 * voids (the nodata outside a coverage), counting them. Sample indices fit in uint32_t:
 * TB_DEM_MAX_SAMPLES is 2^31. The stack grows as needed: each void is pushed
 * at most once. */
static tb_status mark_edge_voids(uint8_t *state, int w, int h, size_t *marked, tb_error *err)
{
    size_t cap = 1024, top = 0;
    *marked = 0;
    uint32_t *stack = malloc(cap * sizeof *stack);
    if (!stack) return tb_fail(err, TB_ENOMEM, "--fill-voids: cannot allocate its work space");
    tb_status s = TB_OK;
#define PUSH(i)                                                                          \
    do {                                                                                 \
        size_t i_ = (i);                                                                 \
        if (state[i_] != INTERIOR) break;                                                \
        state[i_] = EDGE;                                                                \
        ++*marked;                                                                       \
        if (top == cap) {                                                                \
            uint32_t *more = realloc(stack, 2 * cap * sizeof *stack);                    \
            if (!more) {                                                                 \
                s = tb_fail(err, TB_ENOMEM, "--fill-voids: cannot allocate its work space"); \
                goto done;                                                               \
            }                                                                            \
            stack = more;                                                                \
            cap *= 2;                                                                    \
        }                                                                                \
        stack[top++] = (uint32_t)i_;                                                     \
    } while (0)
    for (int x = 0; x < w; x++) {
        PUSH((size_t)x);
        PUSH((size_t)(h - 1) * w + x);
    }
    for (int y = 0; y < h; y++) {
        PUSH((size_t)y * w);
        PUSH((size_t)y * w + (w - 1));
    }
    while (top > 0) {
        size_t i = stack[--top];
        int x = (int)(i % (size_t)w), y = (int)(i / (size_t)w);
        if (x > 0) PUSH(i - 1);
        if (x < w - 1) PUSH(i + 1);
        if (y > 0) PUSH(i - (size_t)w);
        if (y < h - 1) PUSH(i + (size_t)w);
    }
#undef PUSH
done:
    free(stack);
    return s;
}

/* The nearest valid row below y in column x, or h: down[x] caches it and
 * only moves south, so a column is scanned once over the whole sweep. */
static int valid_below(const uint8_t *state, int w, int h, int *down, int x, int y)
{
    if (down[x] > y) return down[x];
    int r = y + 1; /* rows above y + 1 are behind the sweep */
    while (r < h && state[(size_t)r * w + x] != VALID) r++;
    return down[x] = r;
}

/* One void at (x, y): the IDW value of its quadrants' nearest samples, or NAN
 * when none lies within radius. Quadrants: 0 up-left (x' <= x, y' <= y),
 * 1 down-left (x' <= x, y' > y), 2 up-right (x' > x, y' <= y), 3 down-right. */
static float idw(const tb_dem *dem, const uint8_t *state, const int *up, int *down, int x, int y, int radius)
{
    const int w = dem->width, h = dem->height;
    const int64_t r2 = (int64_t)radius * radius;
    int64_t best[4] = {r2 + 1, r2 + 1, r2 + 1, r2 + 1};
    size_t at[4] = {0, 0, 0, 0};
    for (int s = 0; s <= radius; s++) {
        int64_t worst = best[0];
        for (int q = 1; q < 4; q++)
            if (best[q] > worst) worst = best[q];
        if ((int64_t)s * s > worst) break; /* no farther column can win a quadrant */
        int cols[2] = {x - s, s > 0 ? x + s : -1};
        if (cols[0] < 0 && (cols[1] < 0 || cols[1] >= w)) break;
        for (int side = 0; side < 2; side++) {
            int c = cols[side];
            if (c < 0 || c >= w) continue;
            int above = up[c], below = valid_below(state, w, h, down, c, y);
            /* strict: the first found, the smaller column offset, wins a tie */
            if (above >= 0) {
                int64_t d = (int64_t)s * s + (int64_t)(y - above) * (y - above);
                if (d < best[2 * side]) best[2 * side] = d, at[2 * side] = (size_t)above * w + c;
            }
            if (below < h) {
                int64_t d = (int64_t)s * s + (int64_t)(below - y) * (below - y);
                if (d < best[2 * side + 1]) best[2 * side + 1] = d, at[2 * side + 1] = (size_t)below * w + c;
            }
        }
    }
    /* quadrants in GDAL's order: up-left, down-left, up-right, down-right */
    double wsum = 0, vsum = 0;
    for (int q = 0; q < 4; q++) {
        if (best[q] > r2) continue;
        double wq = 1.0 / (double)best[q]; /* 1 / d^2 */
        wsum += wq;
        vsum += wq * dem->h[at[q]];
    }
    return wsum > 0 ? (float)(vsum / wsum) : NAN;
}

/* One smoothing pass: each filled sample becomes the mean of the valid and
 * filled samples of its 3x3 window, all read before any is written. */
static void smooth_pass(tb_dem *dem, const uint8_t *state, const uint32_t *filled, size_t nfilled, float *next)
{
    const int w = dem->width, h = dem->height;
    for (size_t k = 0; k < nfilled; k++) {
        size_t i = filled[k];
        int x = (int)(i % (size_t)w), y = (int)(i / (size_t)w);
        double sum = 0;
        int n = 0;
        for (int yy = y > 0 ? y - 1 : 0; yy <= y + 1 && yy < h; yy++)
            for (int xx = x > 0 ? x - 1 : 0; xx <= x + 1 && xx < w; xx++) {
                size_t j = (size_t)yy * w + xx;
                if (state[j] == VALID || state[j] == FILLED) sum += dem->h[j], n++;
            }
        next[k] = (float)(sum / n); /* n >= 1: the sample itself */
    }
    for (size_t k = 0; k < nfilled; k++) dem->h[filled[k]] = next[k];
}

tb_status tb_dem_fill_voids(tb_dem *dem, int radius, int smooth, tb_fill_report *report, tb_error *err)
{
    double t0 = tb_now_ms();
    *report = (tb_fill_report){0};
    if (radius < 1 || radius > TB_FILL_RADIUS_MAX)
        return tb_fail(err, TB_EUSAGE, "--fill-voids: radius %d is outside [1, %d] samples", radius, TB_FILL_RADIUS_MAX);
    if (smooth < 0 || smooth > TB_FILL_SMOOTH_MAX)
        return tb_fail(err, TB_EUSAGE, "--fill-smooth: %d is outside [0, %d] passes", smooth, TB_FILL_SMOOTH_MAX);
    const int w = dem->width, h = dem->height;
    const size_t n = (size_t)w * h;
    tb_status s = TB_OK;
    uint8_t *state = malloc(n);
    int *up = malloc((size_t)w * sizeof *up), *down = malloc((size_t)w * sizeof *down);
    uint8_t *void_rows = malloc((size_t)h);
    uint32_t *filled = NULL;
    float *next = NULL;
    if (!state || !up || !down || !void_rows) {
        s = tb_fail(err, TB_ENOMEM, "--fill-voids: cannot allocate its work space for %d x %d samples", w, h);
        goto done;
    }
    /* One pass over the samples; the rest reads the bytes of state, and
     * rows without voids (most, in a DEM with a few) cost nothing more. */
    size_t voids = 0;
    for (int y = 0; y < h; y++) {
        const float *src = dem->h + (size_t)y * w;
        uint8_t *dst = state + (size_t)y * w;
        size_t row = 0;
        for (int x = 0; x < w; x++) {
            uint8_t v = src[x] != src[x]; /* NaN; branch-free so it vectorizes */
            dst[x] = v; /* INTERIOR or VALID */
            row += v;
        }
        void_rows[y] = row > 0;
        voids += row;
    }
    report->voids = voids;
    if (voids == 0) goto done; /* not a bit changes */
    size_t edge;
    if ((s = mark_edge_voids(state, w, h, &edge, err))) goto done;
    const size_t interior = voids - edge;
    report->edge = edge;
    if (interior > 0) {
        filled = malloc(interior * sizeof *filled);
        next = smooth > 0 ? malloc(interior * sizeof *next) : NULL;
        if (!filled || (smooth > 0 && !next)) {
            s = tb_fail(err, TB_ENOMEM, "--fill-voids: cannot allocate its work space for %zu voids", interior);
            goto done;
        }
    }

    /* From here on nothing fails: dem changes only now. Filled samples are
     * marked FILLED as they go, so they never serve as sources (the sources
     * are VALID samples, found through up and down). */
    size_t nfilled = 0;
    /* up[x] is the last valid row at or above y in column x among rows with
     * voids; full_row, the last row without any, stands in for the others. */
    int full_row = -1;
    for (int x = 0; x < w; x++) up[x] = -1, down[x] = -1;
    for (int y = 0; y < h && interior > 0; y++) {
        if (!void_rows[y]) {
            full_row = y;
            continue;
        }
        const uint8_t *row = state + (size_t)y * w;
        int any = 0;
        for (int x = 0; x < w; x++) {
            if (row[x] == VALID) up[x] = y;
            else if (up[x] < full_row) up[x] = full_row;
            any |= row[x] == INTERIOR;
        }
        if (!any) continue;
        for (int x = 0; x < w; x++) {
            if (row[x] != INTERIOR) continue;
            float v = idw(dem, state, up, down, x, y, radius);
            if (isnan(v)) continue;
            size_t i = (size_t)y * w + x;
            dem->h[i] = v;
            state[i] = FILLED;
            filled[nfilled++] = (uint32_t)i;
        }
    }
    report->filled = nfilled;
    report->far = interior - nfilled;
    for (int p = 0; p < smooth && nfilled > 0; p++) smooth_pass(dem, state, filled, nfilled, next);
    /* Filled values are means of valid ones, but min and max are recomputed
     * from them rather than trusted to float rounding. */
    dem->nodata_count = voids - nfilled;
    for (size_t k = 0; k < nfilled; k++) {
        float v = dem->h[filled[k]];
        if (isnan(dem->min) || v < dem->min) dem->min = v;
        if (isnan(dem->max) || v > dem->max) dem->max = v;
    }
done:
    free(state);
    free(up);
    free(down);
    free(void_rows);
    free(filled);
    free(next);
    report->ms = tb_now_ms() - t0;
    return s;
}
