/* Device-side exclusive prefix sum of uint (kernels/scan.cl): the stream
 * compaction the split and the tile binning share. */
#ifndef TB_SCAN_H
#define TB_SCAN_H

#include "clctx.h"

#define TB_SCAN_DEPTH 8

typedef struct tb_scan {
    cl_program prog;
    cl_kernel k_block, k_add;
    size_t local;                        /* work-items per group; 2x elements */
    cl_mem sums[TB_SCAN_DEPTH];          /* block sums of each recursion depth */
    size_t cap[TB_SCAN_DEPTH];
} tb_scan;

tb_status tb_scan_init(tb_cl *cl, tb_scan *sc, tb_error *err);

/* out[i] = in[0] + ... + in[i-1] for i < n_out, reading in[j] = 0 for
 * j >= n_in (so n_out = n_in + 1 leaves the total in out[n_in]). in and out
 * may be the same buffer. Adds device time to *ms. */
tb_status tb_scan_run(tb_cl *cl, tb_scan *sc, cl_mem in, cl_mem out, size_t n_in, size_t n_out,
                      double *ms, tb_error *err);

void tb_scan_release(tb_scan *sc);

#endif
