#include "terrain.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

/* The k-th smallest of v[0..n) (Hoare's selection; v is reordered). */
static float select_kth(float *v, size_t n, size_t k)
{
    size_t lo = 0, hi = n - 1;
    while (lo < hi) {
        float pivot = v[lo + (hi - lo) / 2];
        size_t i = lo, j = hi;
        while (i <= j) {
            while (v[i] < pivot) i++;
            while (v[j] > pivot) j--;
            if (i <= j) {
                float t = v[i];
                v[i] = v[j];
                v[j] = t;
                i++;
                if (j == 0) break;
                j--;
            }
        }
        if (k <= j) hi = j;
        else if (k >= i) lo = i;
        else break;
    }
    return v[k];
}

/* zref: the median of the non-nodata heights (of at most 2^20 evenly strided
 * samples; any value would be correct, this one is cheap). The median, not
 * the middle of the range: most heights then sit near 0, where float32 is
 * finest, also when a few extremes (a spike of 65535 on a plain of 0) would
 * pull the middle of the range far from the rest. */
static tb_status median_height(const tb_dem *dem, double sz, double *zref, tb_error *err)
{
    size_t n = (size_t)dem->width * dem->height, stride = n > (1u << 20) ? n / (1u << 20) : 1, m = 0;
    float *v = malloc((n / stride + 1) * sizeof *v);
    if (!v) return tb_fail(err, TB_ENOMEM, "terrain: cannot allocate the median's samples");
    for (size_t i = 0; i < n; i += stride)
        if (!isnan(dem->h[i])) v[m++] = dem->h[i];
    /* A DEM whose strided samples are all nodata: any finite one will do. */
    for (size_t i = 0; m == 0 && i < n; i++)
        if (!isnan(dem->h[i])) v[m++] = dem->h[i];
    *zref = m ? select_kth(v, m, (m - 1) / 2) * sz : 0;
    free(v);
    return TB_OK;
}

tb_status tb_terrain_upload(tb_cl *cl, const tb_dem *dem, double sx, double sy, double sz,
                            tb_terrain *t, tb_error *err)
{
    memset(t, 0, sizeof *t);
    size_t n = (size_t)dem->width * (size_t)dem->height;
    size_t bytes = n * sizeof(float);
    /* Heights plus a max mipmap of about a third of them must fit. */
    if (bytes > cl->max_alloc || bytes + bytes / 2 > cl->global_mem)
        return tb_fail(err, TB_ELIMIT,
                       "terrain: a %dx%d DEM needs %zu MiB of device memory for its heights; %s allows %llu MiB "
                       "per buffer and %llu MiB in all",
                       dem->width, dem->height, bytes >> 20, cl->device_name,
                       (unsigned long long)(cl->max_alloc >> 20), (unsigned long long)(cl->global_mem >> 20));
    float *z = malloc(bytes);
    if (!z) return tb_fail(err, TB_ENOMEM, "terrain: cannot allocate %zu bytes", bytes);
    tb_status s;
    double wmin = INFINITY, wmax = -INFINITY;
    for (size_t i = 0; i < n; i++)
        if (!isnan(dem->h[i])) {
            wmin = fmin(wmin, dem->h[i] * sz);
            wmax = fmax(wmax, dem->h[i] * sz);
        }
    double zref = 0;
    if (wmin <= wmax && (s = median_height(dem, sz, &zref, err))) {
        free(z);
        return s;
    }
    for (int r = 0; r < dem->height; r++) {
        const float *src = dem->h + (size_t)r * dem->width;
        float *dst = z + (size_t)(dem->height - 1 - r) * dem->width;
        for (int c = 0; c < dem->width; c++) dst[c] = isnan(src[c]) ? NAN : (float)(src[c] * sz - zref);
    }
    s = tb_cl_buffer(cl, CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR, bytes, z, &t->z, "terrain", err);
    free(z);
    if (s) return s;
    t->W = dem->width;
    t->H = dem->height;
    t->sx = sx;
    t->sy = sy;
    t->sz = sz;
    t->zref = zref;
    /* Rounding is monotonic: these are the min and max of the stored heights. */
    t->zmin = wmin <= wmax ? (float)(wmin - zref) : NAN;
    t->zmax = wmin <= wmax ? (float)(wmax - zref) : NAN;
    return TB_OK;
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
