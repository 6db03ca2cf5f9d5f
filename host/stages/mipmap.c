#include "mipmap.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

static const char *STAGE = "mipmap";

static tb_status upload_levels(tb_cl *cl, tb_mipmap *mm, tb_error *err);

tb_status tb_mipmap_build(tb_cl *cl, const tb_terrain *t, int level0, tb_mipmap *mm, double *ms, tb_error *err)
{
    memset(mm, 0, sizeof *mm);
    mm->top = -INFINITY;
    if (t->W < 2 || t->H < 2) return TB_OK; /* no cells, no surface */
    tb_status s = tb_cl_build(cl, "mipmap", tb_terrain_options(t), &mm->prog, err);
    if (!s) s = tb_cl_kernel(mm->prog, "mip_base", STAGE, &mm->k_base, err);
    if (!s) s = tb_cl_kernel(mm->prog, "mip_reduce", STAGE, &mm->k_reduce, err);
    if (s) goto fail;

    int cw = t->W - 1, ch = t->H - 1;
    for (int k = 0;; k++) {
        mm->cw[k] = cw;
        mm->ch[k] = ch;
        mm->nlevels = k + 1;
        if (cw == 1 && ch == 1) break;
        cw = (cw + 1) / 2;
        ch = (ch + 1) / 2;
    }
    mm->first = level0 || mm->nlevels == 1 ? 0 : 1;
    size_t total = 0;
    for (int k = 0; k < mm->nlevels; k++) {
        mm->offset[k] = k < mm->first ? (size_t)TB_MIP_NOT_STORED : total;
        if (k >= mm->first) total += (size_t)mm->cw[k] * (size_t)mm->ch[k];
    }
    size_t cap = 0;
    mm->z16 = t->z16;
    mm->zq = t->zq;
    s = tb_cl_reserve(cl, &mm->buf, &cap, total * (t->z16 ? sizeof(cl_short) : sizeof(cl_float)), STAGE, err);
    if (s) goto fail;

    {
        int f = mm->first, step = 1 << f;
        size_t g[2] = {(size_t)mm->cw[f], (size_t)mm->ch[f]};
        s = tb_cl_args(mm->k_base, STAGE, err, 7, sizeof(cl_mem), &t->z, sizeof(int), &t->W, sizeof(int), &t->H,
                       sizeof(int), &step, sizeof(cl_mem), &mm->buf, sizeof(int), &mm->cw[f], sizeof(int), &mm->ch[f]);
        if (!s) s = tb_cl_run(cl, mm->k_base, 2, g, NULL, ms, STAGE, err);
    }
    for (int k = mm->first + 1; k < mm->nlevels && !s; k++) {
        size_t g[2] = {(size_t)mm->cw[k], (size_t)mm->ch[k]};
        cl_uint src = (cl_uint)mm->offset[k - 1], dst = (cl_uint)mm->offset[k];
        s = tb_cl_args(mm->k_reduce, STAGE, err, 7, sizeof(cl_mem), &mm->buf, sizeof(cl_uint), &src,
                       sizeof(int), &mm->cw[k - 1], sizeof(int), &mm->ch[k - 1], sizeof(cl_uint), &dst,
                       sizeof(int), &mm->cw[k], sizeof(int), &mm->ch[k]);
        if (!s) s = tb_cl_run(cl, mm->k_reduce, 2, g, NULL, ms, STAGE, err);
    }
    if (!s) s = tb_cl_finish(cl, STAGE, err);
    if (!s) s = tb_mipmap_read(cl, mm, mm->nlevels - 1, &mm->top, err);
    if (!s) s = upload_levels(cl, mm, err);
    if (s) goto fail;
    return TB_OK;
fail:
    tb_mipmap_release(mm);
    return s;
}

/* The per-level table kernels that walk levels read. */
static tb_status upload_levels(tb_cl *cl, tb_mipmap *mm, tb_error *err)
{
    cl_uint4 lv[TB_MIP_MAX_LEVELS];
    for (int k = 0; k < mm->nlevels; k++)
        lv[k] = (cl_uint4){{(cl_uint)mm->offset[k], (cl_uint)mm->cw[k], (cl_uint)mm->ch[k], 0}};
    return tb_cl_buffer(cl, CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR, (size_t)mm->nlevels * sizeof(cl_uint4), lv,
                        &mm->levels, STAGE, err);
}

tb_status tb_mipmap_alloc_levels(tb_cl *cl, const tb_terrain *t, int nlevels, int first, const int *cw, const int *ch,
                                 tb_mipmap *mm, tb_error *err)
{
    memset(mm, 0, sizeof *mm);
    mm->top = -INFINITY;
    if (nlevels == 0) return TB_OK; /* no cells, no surface */
    if (nlevels > TB_MIP_MAX_LEVELS || first < 0 || first >= nlevels)
        return tb_fail(err, TB_EUSAGE, "%s: levels %d to %d are not a mipmap's", STAGE, first, nlevels - 1);
    mm->nlevels = nlevels;
    mm->first = first;
    mm->z16 = t->z16;
    mm->zq = t->zq;
    size_t total = 0, cap = 0;
    for (int k = 0; k < nlevels; k++) {
        mm->cw[k] = cw[k];
        mm->ch[k] = ch[k];
        mm->offset[k] = k < first ? (size_t)TB_MIP_NOT_STORED : total;
        if (k >= first) total += (size_t)cw[k] * (size_t)ch[k];
    }
    tb_status s = tb_cl_reserve(cl, &mm->buf, &cap, total * (t->z16 ? sizeof(cl_short) : sizeof(cl_float)), STAGE, err);
    if (!s) s = upload_levels(cl, mm, err);
    if (s) tb_mipmap_release(mm);
    return s;
}

tb_status tb_mipmap_write_level(tb_cl *cl, tb_mipmap *mm, const tb_terrain *t, int k, const float *raw, size_t first,
                                 size_t count, tb_error *err)
{
    if (k < mm->first || k >= mm->nlevels) return tb_fail(err, TB_EUSAGE, "%s: level %d is not stored", STAGE, k);
    size_t size = (size_t)mm->cw[k] * mm->ch[k], each = t->z16 ? sizeof(cl_short) : sizeof(cl_float);
    if (first > size || count > size - first)
        return tb_fail(err, TB_EUSAGE, "%s: values %zu to %zu are outside level %d's %zu", STAGE, first,
                       first + count, k, size);
    /* In chunks: a level of a huge DEM never sits in host memory twice. */
    size_t chunk = count < ((size_t)1 << 20) ? count : (size_t)1 << 20;
    unsigned char *host = malloc(chunk * each);
    if (!host) return tb_fail(err, TB_ENOMEM, "%s: cannot allocate %zu values", STAGE, chunk);
    tb_status s = TB_OK;
    for (size_t at = 0; at < count && !s; at += chunk) {
        size_t m = count - at < chunk ? count - at : chunk;
        for (size_t i = 0; i < m; i++) {
            float v = raw[at + i];
            /* -inf (a void node) is the stored nodata: what mip_base leaves there. */
            if (t->z16) ((cl_short *)host)[i] = v == -INFINITY ? (cl_short)-32768 : (cl_short)(v - t->zbase);
            else ((cl_float *)host)[i] = v == -INFINITY ? -INFINITY : (float)(v * t->sz - t->zref);
        }
        cl_int e = clEnqueueWriteBuffer(cl->queue, mm->buf, CL_TRUE, (mm->offset[k] + first + at) * each, m * each,
                                        host, 0, NULL, NULL);
        if (e != CL_SUCCESS) s = tb_fail(err, TB_ECL, "%s: writing level %d failed: %s", STAGE, k, tb_cl_error_name(e));
    }
    free(host);
    if (!s && k == mm->nlevels - 1 && first + count == size) s = tb_mipmap_read(cl, mm, k, &mm->top, err);
    return s;
}

tb_status tb_mipmap_read(tb_cl *cl, const tb_mipmap *mm, int k, float *out, tb_error *err)
{
    if (k < 0 || k >= mm->nlevels) return tb_fail(err, TB_EUSAGE, "%s: no level %d", STAGE, k);
    if (k < mm->first) return tb_fail(err, TB_EUSAGE, "%s: level %d is not stored (built without level 0)", STAGE, k);
    size_t n = (size_t)mm->cw[k] * mm->ch[k], size = mm->z16 ? sizeof(cl_short) : sizeof(cl_float);
    TB_CL_TRY(clEnqueueReadBuffer(cl->queue, mm->buf, CL_TRUE, mm->offset[k] * size, n * size, out, 0, NULL, NULL),
              STAGE, err);
    /* Shorts decoded as the kernels decode them (tb_mipdec), last first: in place. */
    for (size_t i = n; mm->z16 && i-- > 0;) {
        cl_short q = ((const cl_short *)out)[i];
        out[i] = q == -32768 ? -INFINITY : (float)q * mm->zq;
    }
    return TB_OK;
fail:
    return TB_ECL;
}

void tb_mipmap_release(tb_mipmap *mm)
{
    if (mm->k_base) clReleaseKernel(mm->k_base);
    if (mm->k_reduce) clReleaseKernel(mm->k_reduce);
    if (mm->prog) clReleaseProgram(mm->prog);
    if (mm->buf) clReleaseMemObject(mm->buf);
    if (mm->levels) clReleaseMemObject(mm->levels);
    memset(mm, 0, sizeof *mm);
}
