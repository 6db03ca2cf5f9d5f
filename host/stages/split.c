#include "split.h"

#include <math.h>
#include <string.h>

static const char *STAGE = "split";

/* split_pass's work-group (at most 4096, its scan's packing). */
#define TB_SPLIT_GROUP 256

tb_status tb_split_init(tb_cl *cl, const tb_terrain *t, tb_split *sp, tb_error *err)
{
    memset(sp, 0, sizeof *sp);
    tb_status s = tb_cl_build(cl, "split", tb_terrain_options(t), &sp->prog, err);
    if (!s) s = tb_cl_kernel(sp->prog, "split_classify", STAGE, &sp->k_classify, err);
    if (!s) s = tb_cl_kernel(sp->prog, "split_scatter", STAGE, &sp->k_scatter, err);
    if (!s) s = tb_cl_kernel(sp->prog, "split_levelmap", STAGE, &sp->k_levelmap, err);
    if (!s) s = tb_cl_kernel(sp->prog, "split_raster_boxes", STAGE, &sp->k_raster_boxes, err);
    if (!s) s = tb_cl_kernel(sp->prog, "split_pass", STAGE, &sp->k_pass, err);
    /* The first pass reads the root from a buffer of its own, written once
     * here: a frame enqueues no host write, and the passes' ping-pong
     * buffers are written by kernels only. */
    cl_int root[2] = {0, 0};
    if (!s) s = tb_cl_buffer(cl, CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR, sizeof root, root, &sp->root, STAGE, err);
    if (!s) s = tb_cl_buffer(cl, CL_MEM_READ_WRITE, sizeof(cl_uint), NULL, &sp->counter, STAGE, err);
    if (s) tb_split_release(sp);
    else sp->one_group = TB_SPLIT_ONE_GROUP;
    return s;
}

static int log2_int(int v)
{
    int l = 0;
    while ((1 << (l + 1)) <= v) l++;
    return l;
}

/* split_raster_boxes: four slots per leaf, and the count of those used. */
static tb_status raster_boxes(tb_cl *cl, tb_split *sp, const tb_terrain *t, const tb_mipmap *mm,
                              const tb_split_params *p, double *ms, tb_error *err)
{
    size_t nl = sp->nboxes, ns = 4 * nl;
    const cl_uint zero = 0;
    cl_uint n = sp->nboxes;
    int cw0 = mm->cw[0], ch0 = mm->ch[0];
    float zmin = t->zmin, gain = TB_SUBBOX_GAIN;
    int min_level = TB_SUBBOX_MIN_LEVEL;
    tb_status s = tb_cl_reserve(cl, &sp->rboxes, &sp->rboxes_cap, ns * sizeof(cl_float8), STAGE, err);
    if (s) return s;
    TB_CL_TRY(clEnqueueFillBuffer(cl->queue, sp->counter, &zero, sizeof zero, 0, sizeof zero, 0, NULL, NULL), STAGE,
              err);
    s = tb_cl_args(sp->k_raster_boxes, STAGE, err, 14, sizeof(cl_mem), &sp->leaves, sizeof(cl_mem), &sp->boxes,
                   sizeof(cl_uint), &n, sizeof(cl_mem), &mm->buf, sizeof(float), &t->zq, sizeof(cl_mem), &mm->levels, sizeof(int), &cw0,
                   sizeof(int), &ch0, sizeof(float), &zmin, sizeof(cl_mem), &p->frame, sizeof(float), &gain,
                   sizeof(int), &min_level, sizeof(cl_mem), &sp->rboxes, sizeof(cl_mem), &sp->counter);
    if (!s) s = tb_cl_run(cl, sp->k_raster_boxes, 1, &nl, NULL, ms, STAGE, err);
    if (s) return s;
    /* Only a statistic: read without waiting, valid once the frame is done
     * (the rasterizer takes all 4 slots a leaf). */
    TB_CL_TRY(clEnqueueReadBuffer(cl->queue, sp->counter, CL_FALSE, 0, sizeof sp->raster_boxes, &sp->raster_boxes, 0,
                                  NULL, NULL), STAGE, err);
    sp->nrboxes = (unsigned)ns;
    return TB_OK;
fail:
    return TB_ECL;
}

tb_status tb_split_run(tb_cl *cl, tb_split *sp, tb_scan *sc, const tb_terrain *t, const tb_mipmap *mm,
                       const tb_split_params *p, double *ms, tb_error *err)
{
    sp->nboxes = 0;
    sp->nrboxes = 0;
    sp->raster_boxes = 0;
    sp->passes = 0;
    int ltau = log2_int(p->tau), no_lod = p->no_lod;
    int cw0 = mm->nlevels ? mm->cw[0] : 0, ch0 = mm->nlevels ? mm->ch[0] : 0;
    sp->ltau = ltau;
    sp->map_w = (cw0 + p->tau - 1) / p->tau;
    sp->map_h = (ch0 + p->tau - 1) / p->tau;
    size_t map_n = (size_t)sp->map_w * sp->map_h;
    const cl_int none = -1;
    tb_status s = tb_cl_reserve(cl, &sp->levelmap, &sp->levelmap_cap, map_n * sizeof(cl_int), STAGE, err);
    if (s) return s;
    if (map_n)
        TB_CL_TRY(clEnqueueFillBuffer(cl->queue, sp->levelmap, &none, sizeof none, 0, map_n * sizeof(cl_int), 0, NULL,
                                      NULL), STAGE, err);
    if (mm->nlevels == 0 || mm->top == -INFINITY) return TB_OK; /* nothing to render */
    if (ltau < mm->first)
        return tb_fail(err, TB_EUSAGE, "%s: tau %d reads mipmap level %d, which this mipmap does not store (its finest "
                       "is level %d: tau %d or more)", STAGE, p->tau, ltau, mm->first, 1 << mm->first);

    float zmin = t->zmin, split_area = (float)tb_split_area(p);
    /* A pass of up to one_group nodes runs as one work-group
     * (split_pass: one command instead of four or more), its count on the
     * device, so that its passes queue back to back: each read-back of a
     * count left the device idle and its threads asleep, 50 to 120 us a
     * pass, for passes of 1 to 30 us of work (bench/RESULTS.md). */
    size_t group = tb_cl_local_1d(cl, sp->k_pass, TB_SPLIT_GROUP);
    int npass = mm->nlevels - (ltau < mm->nlevels ? ltau : mm->nlevels - 1);
    s = tb_cl_reserve(cl, &sp->info, &sp->info_cap, 2 * ((size_t)npass + 1) * sizeof(cl_uint), STAGE, err);
    if (s) return s;
    const cl_uint root_info[2] = {1, 0}; /* one node, leaves from slot 0 */
    TB_CL_TRY(clEnqueueFillBuffer(cl->queue, sp->info, root_info, sizeof root_info, 0, sizeof root_info, 0, NULL,
                                  NULL), STAGE, err);
    /* n, leaf_total: this pass's nodes and the leaves before it, or bounds on
     * them after a split_pass; dev: info holds this pass's. The loop ends
     * on counts, read back or the host's own: a pass that can have no
     * children (k <= ltau) reads them back. */
    size_t n = 1, leaf_total = 0;
    int dev = 1;
    cl_mem cur = sp->root;
    int nxt = 0;

    for (int k = mm->nlevels - 1, pass = 0; k >= 0 && n > 0; k--, pass++) {
        sp->passes++;
        cl_uint nn = (cl_uint)n, off_k = (cl_uint)mm->offset[k];
        /* A level-0 pass has no children; its child-level arguments are unused. */
        int kc = k > 0 ? k - 1 : 0;
        cl_uint off_c = (cl_uint)mm->offset[kc];
        if (dev && n <= sp->one_group) {
            /* Only nodes above tau's level split, each into 4 at most. */
            size_t bound = k > ltau ? 4 * n : 0, cells = (size_t)mm->cw[kc] * mm->ch[kc];
            if (bound > cells) bound = cells;
            s = tb_cl_reserve(cl, &sp->nodes[nxt], &sp->nodes_cap[nxt], (bound ? bound : 1) * sizeof(cl_int2),
                              STAGE, err);
            if (!s) s = tb_cl_grow(cl, &sp->leaves, &sp->leaves_cap, (leaf_total + n) * sizeof(cl_int4),
                                   leaf_total * sizeof(cl_int4), STAGE, err);
            if (!s) s = tb_cl_grow(cl, &sp->boxes, &sp->boxes_cap, (leaf_total + n) * sizeof(cl_float8),
                                   leaf_total * sizeof(cl_float8), STAGE, err);
            /* One group size for every pass: PoCL compiles a kernel once
             * per local size, and a size per pass (1 to 256) made a cold
             * start's compile 2.5 s longer (and valgrind's runs of it
             * minutes longer), for a few microseconds a small pass saves. */
            if (!s) s = tb_cl_args(sp->k_pass, STAGE, err, 24, sizeof(cl_mem), &cur, sizeof(cl_mem), &sp->info,
                                   sizeof(int), &pass, sizeof(int), &k, sizeof(cl_mem), &mm->buf, sizeof(float),
                                   &t->zq, sizeof(cl_uint), &off_k, sizeof(int), &mm->cw[k], sizeof(cl_uint), &off_c,
                                   sizeof(int), &mm->cw[kc], sizeof(int), &mm->ch[kc], sizeof(int), &cw0,
                                   sizeof(int), &ch0, sizeof(float), &zmin, sizeof(cl_mem), &p->frame,
                                   sizeof(int), &p->w, sizeof(int), &p->h, sizeof(float), &split_area,
                                   sizeof(int), &ltau, sizeof(int), &no_lod, sizeof(cl_mem), &sp->nodes[nxt],
                                   sizeof(cl_mem), &sp->leaves, sizeof(cl_mem), &sp->boxes,
                                   group * sizeof(cl_uint), NULL);
            if (!s) s = tb_cl_run(cl, sp->k_pass, 1, &group, &group, ms, STAGE, err);
            if (s) return s;
            leaf_total += n;
            n = bound;
            if (n > sp->one_group || n == 0) {
                cl_uint next[2]; /* the next pass's count and first leaf slot */
                TB_CL_TRY(clEnqueueReadBuffer(cl->queue, sp->info, CL_TRUE, (2 * (size_t)pass + 2) * sizeof(cl_uint),
                                              sizeof next, next, 0, NULL, NULL), STAGE, err);
                n = next[0];
                leaf_total = next[1];
            }
        } else {
            dev = 0; /* from here on the host holds the counts (exact) */
            s = tb_cl_reserve(cl, &sp->counts, &sp->counts_cap, (2 * n + 1) * sizeof(cl_uint), STAGE, err);
            if (!s) s = tb_cl_reserve(cl, &sp->flags, &sp->flags_cap, n, STAGE, err);
            if (s) return s;
            s = tb_cl_args(sp->k_classify, STAGE, err, 20, sizeof(cl_mem), &cur, sizeof(cl_uint), &nn,
                           sizeof(int), &k, sizeof(cl_mem), &mm->buf, sizeof(float), &t->zq, sizeof(cl_uint), &off_k, sizeof(int), &mm->cw[k],
                           sizeof(cl_uint), &off_c, sizeof(int), &mm->cw[kc], sizeof(int), &mm->ch[kc],
                           sizeof(int), &cw0, sizeof(int), &ch0, sizeof(float), &zmin,
                           sizeof(cl_mem), &p->frame, sizeof(int), &p->w,
                           sizeof(int), &p->h, sizeof(float), &split_area, sizeof(int), &ltau,
                           sizeof(cl_mem), &sp->counts, sizeof(cl_mem), &sp->flags);
            if (!s) s = tb_cl_run(cl, sp->k_classify, 1, &n, NULL, ms, STAGE, err);
            if (!s) s = tb_scan_run(cl, sc, sp->counts, sp->counts, 2 * n, 2 * n + 1, ms, err);
            if (s) return s;

            /* The one read-back of the pass: how many children and leaves. */
            cl_uint tot[2];
            TB_CL_TRY(clEnqueueReadBuffer(cl->queue, sp->counts, CL_FALSE, n * sizeof(cl_uint), sizeof(cl_uint),
                                          &tot[0], 0, NULL, NULL), STAGE, err);
            TB_CL_TRY(clEnqueueReadBuffer(cl->queue, sp->counts, CL_TRUE, 2 * n * sizeof(cl_uint), sizeof(cl_uint),
                                          &tot[1], 0, NULL, NULL), STAGE, err);
            size_t nchild = tot[0], nleaf = tot[1] - tot[0];

            s = tb_cl_reserve(cl, &sp->nodes[nxt], &sp->nodes_cap[nxt], nchild * sizeof(cl_int2), STAGE, err);
            if (!s) s = tb_cl_grow(cl, &sp->leaves, &sp->leaves_cap, (leaf_total + nleaf) * sizeof(cl_int4),
                                   leaf_total * sizeof(cl_int4), STAGE, err);
            if (!s) s = tb_cl_grow(cl, &sp->boxes, &sp->boxes_cap, (leaf_total + nleaf) * sizeof(cl_float8),
                                   leaf_total * sizeof(cl_float8), STAGE, err);
            if (s) return s;
            cl_uint base = (cl_uint)leaf_total;
            s = tb_cl_args(sp->k_scatter, STAGE, err, 18, sizeof(cl_mem), &cur, sizeof(cl_uint), &nn,
                           sizeof(int), &k, sizeof(cl_mem), &sp->flags, sizeof(cl_mem), &sp->counts,
                           sizeof(cl_mem), &mm->buf, sizeof(float), &t->zq, sizeof(cl_uint), &off_k, sizeof(int), &mm->cw[k],
                           sizeof(int), &cw0, sizeof(int), &ch0, sizeof(float), &zmin, sizeof(int), &ltau,
                           sizeof(int), &no_lod, sizeof(cl_mem), &sp->nodes[nxt], sizeof(cl_mem), &sp->leaves, sizeof(cl_mem), &sp->boxes,
                           sizeof(cl_uint), &base);
            if (!s) s = tb_cl_run(cl, sp->k_scatter, 1, &n, NULL, ms, STAGE, err);
            if (s) return s;
            leaf_total += nleaf;
            n = nchild;
        }
        cur = sp->nodes[nxt];
        nxt = 1 - nxt;
    }
    sp->nboxes = (unsigned)leaf_total;
    size_t nl = leaf_total;
    s = tb_cl_args(sp->k_levelmap, STAGE, err, 7, sizeof(cl_mem), &sp->leaves, sizeof(cl_uint), &sp->nboxes,
                   sizeof(int), &ltau, sizeof(int), &cw0, sizeof(int), &ch0, sizeof(int), &sp->map_w,
                   sizeof(cl_mem), &sp->levelmap);
    if (!s) s = tb_cl_run(cl, sp->k_levelmap, 1, &nl, NULL, ms, STAGE, err);
    sp->raster_boxes = sp->nboxes;
    if (!s && p->subboxes && nl) s = raster_boxes(cl, sp, t, mm, p, ms, err);
    return s;
fail:
    return TB_ECL;
}

void tb_split_release(tb_split *sp)
{
    cl_mem *bufs[] = {&sp->root,   &sp->nodes[0], &sp->nodes[1], &sp->counts,  &sp->flags, &sp->info,
                      &sp->leaves, &sp->boxes,    &sp->levelmap, &sp->rboxes, &sp->counter};
    for (size_t i = 0; i < sizeof bufs / sizeof bufs[0]; i++)
        if (*bufs[i]) clReleaseMemObject(*bufs[i]);
    if (sp->k_classify) clReleaseKernel(sp->k_classify);
    if (sp->k_scatter) clReleaseKernel(sp->k_scatter);
    if (sp->k_levelmap) clReleaseKernel(sp->k_levelmap);
    if (sp->k_raster_boxes) clReleaseKernel(sp->k_raster_boxes);
    if (sp->k_pass) clReleaseKernel(sp->k_pass);
    if (sp->prog) clReleaseProgram(sp->prog);
    memset(sp, 0, sizeof *sp);
}
