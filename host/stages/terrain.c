#include "terrain.h"

#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

/* The median of the non-nodata raw samples (of at most 2^20 evenly strided
 * ones: tb_dem_median_stride), times sz, is zref: any value would be
 * correct, this one is cheap. The median, not the middle of the range: most
 * heights then sit near 0, where float32 is finest, also when a few extremes
 * (a spike of 65535 on a plain of 0) would pull the middle of the range far
 * from the rest. */
static tb_status median_sample(const tb_dem *dem, double *med, tb_error *err)
{
    size_t n = (size_t)dem->width * dem->height, stride = tb_dem_median_stride(n), m = 0;
    float *v = malloc((n / stride + 1) * sizeof *v);
    if (!v) return tb_fail(err, TB_ENOMEM, "terrain: cannot allocate the median's samples");
    for (size_t i = 0; i < n; i += stride)
        if (!isnan(dem->h[i])) v[m++] = dem->h[i];
    /* A DEM whose strided samples are all nodata: any finite one will do. */
    for (size_t i = 0; m == 0 && i < n; i++)
        if (!isnan(dem->h[i])) v[m++] = dem->h[i];
    *med = m ? tb_dem_select_kth(v, m, (m - 1) / 2) : 0;
    free(v);
    return TB_OK;
}

/* Whether every non-nodata sample is an integer, their raw range (hmin >
 * hmax if all are nodata), and, without voids, the largest difference of
 * neighbours in a row and in a column (a float difference is the exact one
 * rounded; tb_terrain_describe's margin covers it). */
static void sample_stats(const tb_dem *dem, tb_terrain_stats *st)
{
    double lo = INFINITY, hi = -INFINITY, du = 0, dv = 0;
    int integral = 1, novoid = 1;
    for (int y = 0; y < dem->height; y++) {
        const float *row = dem->h + (size_t)y * dem->width, *above = y ? row - dem->width : NULL;
        for (int x = 0; x < dem->width; x++) {
            float h = row[x];
            if (isnan(h)) {
                novoid = 0;
                continue;
            }
            integral &= h == floorf(h);
            lo = fmin(lo, h);
            hi = fmax(hi, h);
            /* a NaN neighbour's difference compares false */
            if (x && fabsf(h - row[x - 1]) > du) du = fabsf(h - row[x - 1]);
            if (above && fabsf(h - above[x]) > dv) dv = fabsf(h - above[x]);
        }
    }
    st->W = dem->width;
    st->H = dem->height;
    st->integral = integral;
    st->novoid = novoid;
    st->hmin = lo;
    st->hmax = hi;
    st->lip_u = novoid ? du : NAN;
    st->lip_v = novoid ? dv : NAN;
}

void tb_terrain_describe(const tb_terrain_stats *st, double sx, double sy, double sz, tb_heights heights,
                         tb_terrain *t)
{
    memset(t, 0, sizeof *t);
    double hmin = st->hmin, hmax = st->hmax, med = st->median;
    /* 16 bits where every sample is an integer and they span at most 65534
     * steps: h - base then fits a short beside the nodata code. */
    int z16 = heights == TB_HEIGHTS_AUTO && st->integral && hmin <= hmax && hmax - hmin <= 65534;
    if (z16) {
        /* The median, moved only as far as needed for every q = h - base to
         * lie in [-32767, 32767]. Then z = q * zq is one float product of an
         * exact integer: the float path's (float)(h sz - zref) exactly when
         * sz is a power of two (metres, feet: sz = 1), within an ulp else. */
        double base = fmin(fmax(med, hmax - 32767), hmin + 32767);
        t->zbase = base;
        t->zref = base * sz;
        t->zq = (float)sz;
        /* The kernels' own products, so that the terrain box holds them. */
        t->zmin = (float)(hmin - base) * t->zq;
        t->zmax = (float)(hmax - base) * t->zq;
    } else {
        int any = hmin <= hmax;
        t->zref = any ? med * sz : 0;
        t->zq = 1;
        /* Rounding is monotonic: these are the min and max of the stored heights. */
        t->zmin = any ? (float)(hmin * sz - t->zref) : NAN;
        t->zmax = any ? (float)(hmax * sz - t->zref) : NAN;
    }
    t->z16 = z16;
    t->novoid = st->novoid;
    t->W = st->W;
    t->H = st->H;
    t->sx = sx;
    t->sy = sy;
    t->sz = sz;
    /* From the raw neighbour differences (sample_stats', or a pyramid's
     * header): scaled as the heights are, for float storage two ulps of the
     * largest height more for the rounding of each sample, and one part in
     * 2^20 more for the kernels' float rounding of the patch. */
    t->lip_u = t->lip_v = INFINITY;
    if (st->novoid && isfinite(st->lip_u) && isfinite(st->lip_v) && !isnan(t->zmin)) {
        double ulps = t->z16 ? 0 : 0x1p-22 * fmax(fabs(t->zmin), fabs(t->zmax));
        double scale = t->z16 ? fabs((double)t->zq) : fabs(sz);
        t->lip_u = (float)((st->lip_u * scale + ulps) * (1 + 0x1p-20));
        t->lip_v = (float)((st->lip_v * scale + ulps) * (1 + 0x1p-20));
    }
}

void tb_terrain_encode_row(const tb_terrain *t, const float *raw, size_t n, void *dst)
{
    if (t->z16) {
        cl_short *q = dst;
        for (size_t c = 0; c < n; c++) q[c] = isnan(raw[c]) ? -32768 : (cl_short)(raw[c] - t->zbase);
    } else {
        cl_float *z = dst;
        for (size_t c = 0; c < n; c++) z[c] = isnan(raw[c]) ? NAN : (float)(raw[c] * t->sz - t->zref);
    }
}

/* The samples as tb_terrain_upload stores them (malloc'd, in *samples, of
 * *nbytes), and every field of t but the buffer z. */
static tb_status tb_terrain_encode(const tb_dem *dem, double sx, double sy, double sz, tb_heights heights, tb_terrain *t,
                                   void **samples, size_t *nbytes, tb_error *err)
{
    memset(t, 0, sizeof *t);
    *samples = NULL;
    tb_terrain_stats st;
    sample_stats(dem, &st);
    tb_status s = median_sample(dem, &st.median, err);
    if (s) return s;
    tb_terrain_describe(&st, sx, sy, sz, heights, t);
    size_t n = (size_t)dem->width * (size_t)dem->height, each = t->z16 ? sizeof(cl_short) : sizeof(cl_float);
    unsigned char *buf = malloc(n * each);
    if (!buf) return tb_fail(err, TB_ENOMEM, "terrain: cannot allocate %zu bytes", n * each);
    for (int r = 0; r < dem->height; r++) /* rows flipped: v = 0 south */
        tb_terrain_encode_row(t, dem->h + (size_t)r * dem->width, (size_t)dem->width,
                              buf + (size_t)(dem->height - 1 - r) * dem->width * each);
    *samples = buf;
    *nbytes = n * each;
    return TB_OK;
}

tb_status tb_terrain_upload(tb_cl *cl, const tb_dem *dem, double sx, double sy, double sz, tb_heights heights,
                            tb_terrain *t, tb_error *err)
{
    return tb_terrain_upload_keep(cl, dem, sx, sy, sz, heights, t, NULL, err);
}

tb_status tb_terrain_upload_keep(tb_cl *cl, const tb_dem *dem, double sx, double sy, double sz, tb_heights heights,
                                 tb_terrain *t, void **keep, tb_error *err)
{
    void *buf = NULL;
    size_t bytes = 0;
    tb_status s = tb_terrain_encode(dem, sx, sy, sz, heights, t, &buf, &bytes, err);
    if (s) return s;
    /* Heights plus a max mipmap of about a third of a float per sample must fit. */
    size_t n = (size_t)dem->width * (size_t)dem->height, need = bytes + n * sizeof(cl_float) / 2;
    if (bytes > cl->max_alloc || need > cl->global_mem)
        s = tb_fail(err, TB_ELIMIT,
                    "terrain: a %dx%d DEM needs %zu MiB of device memory for its heights; %s allows %llu MiB "
                    "per buffer and %llu MiB in all",
                    dem->width, dem->height, bytes >> 20, cl->device_name,
                    (unsigned long long)(cl->max_alloc >> 20), (unsigned long long)(cl->global_mem >> 20));
    if (!s) s = tb_cl_buffer(cl, CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR, bytes, buf, &t->z, "terrain", err);
    if (keep && !s) *keep = buf;
    else free(buf);
    return s;
}

const char *tb_terrain_options(const tb_terrain *t)
{
    static const char *opts[2][2] = {{"", "-DTB_NO_VOIDS"}, {"-DTB_Z16", "-DTB_Z16 -DTB_NO_VOIDS"}};
    return opts[!!t->z16][!!t->novoid];
}

int tb_terrain_index32(const tb_terrain *t)
{
    return (uint64_t)t->W * (uint64_t)t->H < ((uint64_t)1 << 32);
}

const char *tb_terrain_format(const tb_terrain *t)
{
    return t->z16 ? "int16" : "float32";
}

void tb_terrain_zrange(const tb_terrain *t, float *zmin, float *zmax)
{
    *zmin = isnan(t->zmin) ? 0 : t->zmin;
    *zmax = isnan(t->zmax) ? 0 : t->zmax;
}

void tb_terrain_release(tb_terrain *t)
{
    if (t->z) clReleaseMemObject(t->z);
    t->z = NULL;
}
