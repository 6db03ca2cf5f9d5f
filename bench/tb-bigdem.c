/* tb-bigdem N OUT.tif [--deflate]: writes an N x N int16 GeoTIFF of the
 * procedural terrain of bench/bigdem.h (30 m samples, UTM zone 11N
 * georeferencing), for pyramid builds of DEMs larger than memory (issue 12).
 *
 * Streaming: tiles of 512 x 512 are computed and written one at a time, so
 * memory is one tile plus per-column tables of the waves (16 BIGDEM_WAVES
 * bytes per column), never the raster. Each wave's phase ax x + ay y + c is
 * split by angle addition into a column part (tabled once) and a row part
 * (two sines per row and tile), so a sample costs a few multiply-adds and
 * no sine.
 *
 * Uncompressed by default: writing is then bound by the arithmetic and the
 * disk, not by deflate (which at level 1 runs near 100 MB/s per core, the
 * slowest step by far), and reading it back costs the builder no inflate,
 * so a pyramid build's time is the builder's. --deflate (level 1, horizontal
 * differencing) halves the file for a disk that cannot take it. Files past
 * 4 GiB (N > about 46000) are BigTIFF.
 *
 * Written to OUT.tif.tmp and renamed at the end: a failed run leaves nothing. */
#define _POSIX_C_SOURCE 200809L

#include "bigdem.h"
#include "clock.h"
#include "tiff_log.h"

#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <tiffio.h>
#include <unistd.h>

#define TILE 512

static const TIFFFieldInfo geotiff_fields[] = {
    {33550, -1, -1, TIFF_DOUBLE, FIELD_CUSTOM, 1, 1, "ModelPixelScaleTag"},
    {33922, -1, -1, TIFF_DOUBLE, FIELD_CUSTOM, 1, 1, "ModelTiepointTag"},
    {34735, -1, -1, TIFF_SHORT, FIELD_CUSTOM, 1, 1, "GeoKeyDirectoryTag"},
};

static int usage(void)
{
    fprintf(stderr, "usage: tb-bigdem N OUT.tif [--deflate]   (N: 2 to 1048576 samples a side)\n");
    return 2;
}

int main(int argc, char **argv)
{
    if (argc < 3 || argc > 4 || (argc == 4 && strcmp(argv[3], "--deflate"))) return usage();
    char *end = NULL;
    long n = strtol(argv[1], &end, 10);
    if (*end || n < 2 || n > (1L << 20)) return usage();
    const char *out = argv[2];
    int deflate = argc == 4;
    char tmp[4096];
    if (snprintf(tmp, sizeof tmp, "%s.tmp", out) >= (int)sizeof tmp) return usage();

    /* Column tables: sin and cos of ax x per wave; row parts per tile row. */
    double ax[BIGDEM_WAVES], ay[BIGDEM_WAVES], c[BIGDEM_WAVES], amp[BIGDEM_WAVES];
    for (int k = 0; k < BIGDEM_WAVES; k++) bigdem_wave(k, &ax[k], &ay[k], &c[k], &amp[k]);
    double *cs = malloc(sizeof *cs * 2 * BIGDEM_WAVES * (size_t)n);
    int16_t *tile = calloc((size_t)TILE * TILE, sizeof *tile);
    double *r0 = malloc(sizeof *r0 * TILE); /* wave 0's ridge along a tile's row */
    if (!cs || !tile || !r0) {
        fprintf(stderr, "tb-bigdem: cannot allocate the tables for N = %ld\n", n);
        return 1;
    }
    /* Layout [k][sin row, cos row]: unit stride, so the column loops vectorise. */
    for (int k = 0; k < BIGDEM_WAVES; k++)
        for (long x = 0; x < n; x++) {
            cs[(size_t)2 * k * n + x] = sin(ax[k] * x);
            cs[(size_t)(2 * k + 1) * n + x] = cos(ax[k] * x);
        }

    tb_tiff_log log = {tmp, {0}};
    TIFFOpenOptions *opts = tb_tiff_log_options(&log);
    uint64_t bytes = (uint64_t)n * n * 2;
    TIFF *tif = opts ? TIFFOpenExt(tmp, bytes > 4000000000ull ? "w8" : "w", opts) : NULL;
    if (opts) TIFFOpenOptionsFree(opts);
    if (!tif) {
        fprintf(stderr, "tb-bigdem: %s: cannot create: %s\n", tmp, tb_tiff_log_why(&log));
        return 1;
    }
    TIFFMergeFieldInfo(tif, geotiff_fields, 3);
    double scale[3] = {BIGDEM_SPACING, BIGDEM_SPACING, 0};
    /* Raster (0, 0) is the north-west corner of sample (0, 0): PixelIsArea. */
    double tie[6] = {0, 0, 0, 300000.0, 4000000.0 + BIGDEM_SPACING * n, 0};
    /* GeoKeys: version 1.1.0, 4 keys: projected model, PixelIsArea, UTM 11N
     * (EPSG 32611), metres. */
    uint16_t keys[] = {1, 1, 0, 4, 1024, 0, 1, 1, 1025, 0, 1, 1, 3072, 0, 1, 32611, 3076, 0, 1, 9001};
    int ok = TIFFSetField(tif, TIFFTAG_IMAGEWIDTH, (uint32_t)n) && TIFFSetField(tif, TIFFTAG_IMAGELENGTH, (uint32_t)n) &&
             TIFFSetField(tif, TIFFTAG_BITSPERSAMPLE, 16) && TIFFSetField(tif, TIFFTAG_SAMPLESPERPIXEL, 1) &&
             TIFFSetField(tif, TIFFTAG_SAMPLEFORMAT, SAMPLEFORMAT_INT) &&
             TIFFSetField(tif, TIFFTAG_PHOTOMETRIC, PHOTOMETRIC_MINISBLACK) &&
             TIFFSetField(tif, TIFFTAG_PLANARCONFIG, PLANARCONFIG_CONTIG) &&
             TIFFSetField(tif, TIFFTAG_COMPRESSION, deflate ? COMPRESSION_ADOBE_DEFLATE : COMPRESSION_NONE) &&
             TIFFSetField(tif, TIFFTAG_TILEWIDTH, TILE) && TIFFSetField(tif, TIFFTAG_TILELENGTH, TILE) &&
             TIFFSetField(tif, 33550, 3, scale) && TIFFSetField(tif, 33922, 6, tie) &&
             TIFFSetField(tif, 34735, (uint32_t)(sizeof keys / sizeof keys[0]), keys);
    if (ok && deflate) ok = TIFFSetField(tif, TIFFTAG_PREDICTOR, PREDICTOR_HORIZONTAL) && TIFFSetField(tif, TIFFTAG_ZIPQUALITY, 1);

    double t0 = tb_now_s();
    clock_t cpu0 = clock();
    int16_t lo = INT16_MAX, hi = INT16_MIN;
    uint32_t index = 0;
    for (long ty = 0; ty < n && ok; ty += TILE)
        for (long tx = 0; tx < n && ok; tx += TILE, index++) {
            long cols = n - tx < TILE ? n - tx : TILE, rows = n - ty < TILE ? n - ty : TILE;
            if (cols < TILE || rows < TILE) memset(tile, 0, sizeof *tile * TILE * TILE);
            for (long r = 0; r < rows; r++) {
                long y = ty + r;
                /* sin(ax x + (ay y + c)) = sin(ax x) cos(b) + cos(ax x) sin(b). */
                const double *s0 = cs + tx, *c0 = cs + n + tx;
                double sb = sin(ay[0] * y + c[0]), cb = cos(ay[0] * y + c[0]);
                for (long i = 0; i < cols; i++) r0[i] = bigdem_ridge(s0[i] * cb + c0[i] * sb);
                int16_t *dst = tile + (size_t)r * TILE;
                /* Finer waves: h = 1400 + amp0 r0 + weight(r0) * sum_k amp_k ridge_k. */
                double fine[TILE];
                for (long i = 0; i < cols; i++) fine[i] = 0;
                for (int k = 1; k < BIGDEM_WAVES; k++) {
                    const double *sk = cs + (size_t)2 * k * n + tx, *ck = sk + n;
                    double s = sin(ay[k] * y + c[k]), co = cos(ay[k] * y + c[k]), a = amp[k];
                    for (long i = 0; i < cols; i++) fine[i] += a * bigdem_ridge(sk[i] * co + ck[i] * s);
                }
                /* Rounded half up: truncation of a positive h + 32768.5 (a
                 * conversion that vectorises; floor and lrint are calls without SSE4.1). */
                for (long i = 0; i < cols; i++)
                    dst[i] = (int16_t)((int32_t)(32768.5 + 1400.0 + amp[0] * r0[i] + bigdem_weight(r0[i]) * fine[i]) -
                                       32768);
                for (long i = 0; i < cols; i++) {
                    if (dst[i] < lo) lo = dst[i];
                    if (dst[i] > hi) hi = dst[i];
                }
            }
            if (TIFFWriteEncodedTile(tif, index, tile, sizeof *tile * TILE * TILE) < 0) ok = 0;
        }
    if (ok) ok = TIFFWriteDirectory(tif);
    TIFFClose(tif);
    double secs = tb_now_s() - t0, cpu = (double)(clock() - cpu0) / CLOCKS_PER_SEC;
    free(cs);
    free(tile);
    free(r0);
    if (!ok) {
        fprintf(stderr, "tb-bigdem: %s: cannot write: %s\n", tmp, tb_tiff_log_why(&log));
        unlink(tmp);
        return 1;
    }
    if (rename(tmp, out) != 0) {
        perror("tb-bigdem: rename");
        unlink(tmp);
        return 1;
    }
    printf("%s: %ld x %ld int16, heights %d .. %d m, %s, %.2f s (%.2f s of CPU), %.1f M samples/s, %.1f MB/s of "
           "samples\n", out, n, n, lo, hi, deflate ? "deflate" : "uncompressed", secs, cpu, (double)n * n / secs / 1e6,
           bytes / secs / 1e6);
    return 0;
}
