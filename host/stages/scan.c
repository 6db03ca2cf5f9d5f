#include "scan.h"

#include <string.h>

static const char *STAGE = "scan";

tb_status tb_scan_init(tb_cl *cl, tb_scan *sc, tb_error *err)
{
    memset(sc, 0, sizeof *sc);
    tb_status s = tb_cl_build(cl, "scan", "", &sc->prog, err);
    if (!s) s = tb_cl_kernel(sc->prog, "scan_block", STAGE, &sc->k_block, err);
    if (!s) s = tb_cl_kernel(sc->prog, "scan_add", STAGE, &sc->k_add, err);
    if (s) {
        tb_scan_release(sc);
        return s;
    }
    /* Both kernels must run with the same group size; the local array holds
     * two uints per work-item and must fit the device's local memory. */
    size_t l = tb_cl_local_1d(cl, sc->k_block, 256), la = tb_cl_local_1d(cl, sc->k_add, 256);
    if (la < l) l = la;
    while (l > 1 && 2 * l * sizeof(cl_uint) > cl->local_mem / 2) l /= 2;
    sc->local = l;
    return TB_OK;
}

static tb_status scan_level(tb_cl *cl, tb_scan *sc, cl_mem in, cl_mem out, size_t n_in, size_t n_out,
                            int depth, double *ms, tb_error *err)
{
    if (depth >= TB_SCAN_DEPTH) return tb_fail(err, TB_ELIMIT, "%s: %zu elements is too many", STAGE, n_out);
    size_t per = 2 * sc->local;
    size_t groups = (n_out + per - 1) / per;
    tb_status s = tb_cl_reserve(cl, &sc->sums[depth], &sc->cap[depth], groups * sizeof(cl_uint), STAGE, err);
    if (s) return s;
    cl_uint ni = (cl_uint)n_in, no = (cl_uint)n_out;
    s = tb_cl_args(sc->k_block, STAGE, err, 6, sizeof(cl_mem), &in, sizeof(cl_mem), &out, sizeof(cl_mem),
                   &sc->sums[depth], sizeof(cl_uint), &ni, sizeof(cl_uint), &no, per * sizeof(cl_uint), NULL);
    size_t g = groups * sc->local, l = sc->local;
    if (!s) s = tb_cl_run(cl, sc->k_block, 1, &g, &l, ms, STAGE, err);
    if (s || groups == 1) return s;
    /* Scan the block sums in place, then add them back. */
    s = scan_level(cl, sc, sc->sums[depth], sc->sums[depth], groups, groups, depth + 1, ms, err);
    if (!s) s = tb_cl_args(sc->k_add, STAGE, err, 3, sizeof(cl_mem), &out, sizeof(cl_mem), &sc->sums[depth],
                           sizeof(cl_uint), &no);
    if (!s) s = tb_cl_run(cl, sc->k_add, 1, &g, &l, ms, STAGE, err);
    return s;
}

tb_status tb_scan_run(tb_cl *cl, tb_scan *sc, cl_mem in, cl_mem out, size_t n_in, size_t n_out,
                      double *ms, tb_error *err)
{
    if (n_out == 0) return TB_OK;
    if (n_out > 0xffffffffu) return tb_fail(err, TB_ELIMIT, "%s: %zu elements exceed 2^32", STAGE, n_out);
    return scan_level(cl, sc, in, out, n_in, n_out, 0, ms, err);
}

void tb_scan_release(tb_scan *sc)
{
    for (int i = 0; i < TB_SCAN_DEPTH; i++)
        if (sc->sums[i]) clReleaseMemObject(sc->sums[i]);
    if (sc->k_block) clReleaseKernel(sc->k_block);
    if (sc->k_add) clReleaseKernel(sc->k_add);
    if (sc->prog) clReleaseProgram(sc->prog);
    memset(sc, 0, sizeof *sc);
}
