/* Raw SRTM .hgt tiles: n x n big-endian int16 samples, no header. The side
 * comes from the file length, the georeferencing from the file name. */
#define _POSIX_C_SOURCE 200809L

#include "dem.h"

#include <ctype.h>
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#define HGT_VOID (-32768)
#define HGT_CHUNK 65536 /* bytes per fread */

/* n with 2 n^2 == len, or 0 when there is none (or n < 2). */
static uint64_t hgt_side(uint64_t len)
{
    if (len % 2)
        return 0;
    uint64_t sq = len / 2;
    uint64_t n = (uint64_t)sqrt((double)sq);
    while (n > 0 && n * n > sq)
        n--;
    while ((n + 1) * (n + 1) <= sq)
        n++;
    return n >= 2 && n * n == sq ? n : 0;
}

int tb_hgt_parse_name(const char *path, int *lat, int *lon)
{
    const char *b = strrchr(path, '/');
    b = b ? b + 1 : path;
    char ns = (char)toupper((unsigned char)b[0]), ew = (char)toupper((unsigned char)b[3]);
    if ((ns != 'N' && ns != 'S') || (ew != 'E' && ew != 'W'))
        return 0;
    const int digit_at[5] = {1, 2, 4, 5, 6};
    for (int i = 0; i < 5; i++)
        if (!isdigit((unsigned char)b[digit_at[i]]))
            return 0;
    if (b[7] != '.' && b[7] != '\0')
        return 0;
    int la = (b[1] - '0') * 10 + (b[2] - '0');
    int lo = (b[4] - '0') * 100 + (b[5] - '0') * 10 + (b[6] - '0');
    if (la > 90 || lo > 180)
        return 0;
    *lat = ns == 'S' ? -la : la;
    *lon = ew == 'W' ? -lo : lo;
    return 1;
}

static void hgt_scale(const char *path, int n, tb_dem *dem)
{
    int lat = 0, lon = 0;
    dem->sx = dem->sy = dem->sz = 1;
    if (!tb_hgt_parse_name(path, &lat, &lon))
        return;
    /* A tile spans one degree, n samples including both edges. */
    tb_dem_geographic_scale(1.0 / (n - 1), 1.0 / (n - 1), lat + 0.5, &dem->sx, &dem->sy);
    dem->scale_from_file = 1;
    /* The first sample is the tile's north-west corner, whole degrees (what
     * --eye-lonlat and `info` place points by). */
    dem->has_origin = dem->geographic = 1;
    dem->x0 = lon;
    dem->y0 = lat + 1;
    dem->dx = dem->dy = 1.0 / (n - 1);
}

static tb_status hgt_samples(FILE *f, const char *path, tb_dem *dem, tb_error *err)
{
    unsigned char buf[HGT_CHUNK];
    size_t total = (size_t)dem->width * (size_t)dem->height, done = 0;
    while (done < total) {
        size_t want = total - done < HGT_CHUNK / 2 ? total - done : HGT_CHUNK / 2;
        size_t got = fread(buf, 2, want, f);
        if (got != want) {
            if (ferror(f))
                return tb_fail(err, TB_EIO, "%s: read error: %s", path, strerror(errno));
            return tb_fail(err, TB_EFORMAT, "%s: file ended after %zu of %zu samples", path,
                           done + got, total);
        }
        for (size_t i = 0; i < want; i++) {
            int v = (int16_t)(uint16_t)((buf[2 * i] << 8) | buf[2 * i + 1]);
            dem->h[done + i] = v == HGT_VOID ? NAN : (float)v;
        }
        done += want;
    }
    return TB_OK;
}

static tb_status hgt_read(FILE *f, const char *path, tb_dem *dem, int header_only, tb_error *err)
{
    struct stat sb;
    if (fstat(fileno(f), &sb) != 0)
        return tb_fail(err, TB_EIO, "%s: cannot stat: %s", path, strerror(errno));
    if (!S_ISREG(sb.st_mode))
        return tb_fail(err, TB_EIO, "%s: not a regular file", path);
    uint64_t len = (uint64_t)sb.st_size;
    uint64_t n = hgt_side(len);
    if (n == 0)
        return tb_fail(err, TB_EFORMAT, "%s: file length %llu is not 2*n*n (n >= 2) as SRTM .hgt needs",
                       path, (unsigned long long)len);
    tb_status st = tb_dem_check_size(n, n, path, err);
    if (st != TB_OK)
        return st;
    dem->width = dem->height = (int)n;
    snprintf(dem->format, sizeof dem->format, "SRTM hgt");
    snprintf(dem->sample_type, sizeof dem->sample_type, "int16");
    dem->has_nodata = 1;
    dem->nodata = HGT_VOID;
    hgt_scale(path, (int)n, dem);
    if (header_only)
        return TB_OK;
    st = tb_dem_alloc(dem, (int)n, (int)n, path, err);
    return st == TB_OK ? hgt_samples(f, path, dem, err) : st;
}

tb_status tb_dem_hgt_read(const char *path, tb_dem *dem, int header_only, tb_error *err)
{
    memset(dem, 0, sizeof *dem);
    FILE *f = fopen(path, "rb");
    if (!f)
        return tb_fail(err, TB_EIO, "%s: cannot open: %s", path, strerror(errno));
    tb_status st = hgt_read(f, path, dem, header_only, err);
    fclose(f);
    if (st != TB_OK)
        tb_dem_free(dem);
    return st;
}
