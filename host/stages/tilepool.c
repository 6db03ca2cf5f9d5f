#define _POSIX_C_SOURCE 200809L
#include "tilepool.h"
#include "clock.h"

#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

static const char *STAGE = "tile pool";

#define TB_TILE (1 << TB_TILE_LOG)
#define TB_PITCH (TB_TILE + 1)

size_t tb_tilepool_tile_bytes(const tb_tilepool *tp)
{
    return (size_t)TB_PITCH * TB_PITCH * (tp->z16 ? sizeof(cl_short) : sizeof(cl_float));
}

size_t tb_tilepool_samples(const tb_tilepool *tp)
{
    return (size_t)tp->nslots * TB_PITCH * TB_PITCH;
}

/* The staging tile from the pyramid: level m's tile (tx, ty) is the
 * pyramid's where it has level m; above its top level s (one tile), level-m
 * sample x is level-s sample min(x 2^(m-s), n_s - 1) (both are the grid's
 * min(x 2^m, n - 1)), up to the level's last sample, nodata past it. */
static tb_status cut_pyramid_tile(tb_tilepool *tp, int m, int tx, int ty, tb_error *err)
{
    tb_pyramid *p = tp->pyr;
    int s = m < p->nlevels ? m : p->nlevels - 1, sh = m - s;
    size_t each = tp->z16 ? sizeof(cl_short) : sizeof(cl_float);
    unsigned char *dst = tp->staging;
    if (tx >= tp->tiles_w[m]) { /* the void tile */
        for (int i = 0; i < TB_PITCH; i++) tp->raw[i] = NAN;
        for (int y = 0; y < TB_PITCH; y++) tb_terrain_encode_row(&tp->enc, tp->raw, TB_PITCH, dst + (size_t)y * TB_PITCH * each);
        return TB_OK;
    }
    tb_pyramid_tile tile;
    tb_status st = tb_pyramid_tile_get(p, s, sh ? 0 : tx, sh ? 0 : ty, &tile, err);
    if (st) return st;
    if (!sh) {
        for (int y = 0; y < TB_PITCH; y++)
            tb_terrain_encode_row(&tp->enc, tile.h + (size_t)y * TB_PITCH, TB_PITCH, dst + (size_t)y * TB_PITCH * each);
    } else {
        int last_x = tp->cells_w[m], last_y = tp->cells_h[m], ns_w = tile.width, ns_h = tile.height;
        for (int y = 0; y < TB_PITCH; y++) {
            long ly = (long)ty * TB_TILE + y, sy = ly << sh < ns_h - 1 ? ly << sh : ns_h - 1;
            for (int x = 0; x < TB_PITCH; x++) {
                long lx = (long)tx * TB_TILE + x, sx = lx << sh < ns_w - 1 ? lx << sh : ns_w - 1;
                tp->raw[x] = lx <= last_x && ly <= last_y ? tile.h[(size_t)sy * TB_PITCH + sx] : NAN;
            }
            tb_terrain_encode_row(&tp->enc, tp->raw, TB_PITCH, dst + (size_t)y * TB_PITCH * each);
        }
    }
    tb_pyramid_tile_drop(p, s, sh ? 0 : tx, sh ? 0 : ty); /* copied: its pages need not stay resident */
    return TB_OK;
}

/* Fills the staging tile with page p's samples (level m, tile tx, ty). */
static tb_status cut_tile(tb_tilepool *tp, int m, int tx, int ty, tb_error *err)
{
    if (tp->pyr) return cut_pyramid_tile(tp, m, tx, ty, err);
    int cw0 = tp->W - 1, ch0 = tp->H - 1;
    int last_x = tp->cells_w[m], last_y = tp->cells_h[m]; /* the level's last sample */
    for (int y = 0; y < TB_PITCH; y++) {
        int ly = ty * TB_TILE + y;
        long v = ly <= last_y ? (long)ly << m : -1;
        if (v > ch0) v = ch0;
        for (int x = 0; x < TB_PITCH; x++) {
            int lx = tx * TB_TILE + x;
            long u = lx <= last_x ? (long)lx << m : -1;
            if (u > cw0) u = cw0;
            size_t at = (size_t)y * TB_PITCH + x;
            int in = u >= 0 && v >= 0;
            if (tp->z16) {
                const cl_short *s = tp->src;
                ((cl_short *)tp->staging)[at] = in ? s[(size_t)v * tp->W + u] : (cl_short)-32768;
            } else {
                const cl_float *s = tp->src;
                ((cl_float *)tp->staging)[at] = in ? s[(size_t)v * tp->W + u] : NAN;
            }
        }
    }
    return TB_OK;
}

static tb_status pool_init(tb_cl *cl, const tb_terrain *t, int nlevels, size_t pool_bytes, tb_tilepool *tp,
                           tb_error *err);

tb_status tb_tilepool_init(tb_cl *cl, const tb_terrain *t, void *src, int nlevels, size_t pool_bytes,
                           tb_tilepool *tp, tb_error *err)
{
    memset(tp, 0, sizeof *tp);
    tp->src = src;
    return pool_init(cl, t, nlevels, pool_bytes, tp, err);
}

tb_status tb_tilepool_init_pyramid(tb_cl *cl, const tb_terrain *t, tb_pyramid *p, int nlevels, size_t pool_bytes,
                                   tb_tilepool *tp, tb_error *err)
{
    memset(tp, 0, sizeof *tp);
    if (p->tile_size != TB_TILE)
        return tb_fail(err, TB_EUSAGE, "%s: %s has tiles of %d cells; a tile pool takes %d (terrabox pyramid --tile %d)",
                       STAGE, p->path, p->tile_size, TB_TILE, TB_TILE);
    if (p->width != t->W || p->height != t->H)
        return tb_fail(err, TB_EUSAGE, "%s: %s is %dx%d, the terrain %dx%d", STAGE, p->path, p->width, p->height, t->W, t->H);
    tp->pyr = p;
    /* TERRABOX_PREFETCH=0 turns the read-ahead off (for benchmarks that compare). */
    const char *pf = getenv("TERRABOX_PREFETCH");
    tp->prefetch = !(pf && !strcmp(pf, "0"));
    tp->enc = *t;
    tp->enc.z = NULL;
    tp->raw = malloc(sizeof *tp->raw * TB_PITCH);
    if (!tp->raw) return tb_fail(err, TB_ENOMEM, "%s: cannot allocate a row", STAGE);
    return pool_init(cl, t, nlevels, pool_bytes, tp, err);
}

/* The page tables and the pool, with the void tile in slot 0. */
static tb_status pool_init(tb_cl *cl, const tb_terrain *t, int nlevels, size_t pool_bytes, tb_tilepool *tp,
                           tb_error *err)
{
    tp->W = t->W;
    tp->H = t->H;
    tp->z16 = t->z16;
    if (nlevels < 1 || nlevels > TB_TILE_MAX_LEVELS || t->W < 2 || t->H < 2) {
        tb_tilepool_release(tp);
        return tb_fail(err, TB_EUSAGE, "%s: a %dx%d DEM has no cells to tile", STAGE, t->W, t->H);
    }
    tp->nlevels = nlevels;
    int cw0 = t->W - 1, ch0 = t->H - 1;
    for (int m = 0; m < nlevels; m++) {
        tp->cells_w[m] = ((cw0 - 1) >> m) + 1;
        tp->cells_h[m] = ((ch0 - 1) >> m) + 1;
        tp->tiles_w[m] = ((tp->cells_w[m] - 1) >> TB_TILE_LOG) + 1;
        tp->tiles_h[m] = ((tp->cells_h[m] - 1) >> TB_TILE_LOG) + 1;
        tp->page_off[m] = tp->npages;
        tp->npages += tp->tiles_w[m] * tp->tiles_h[m];
    }
    size_t tb = tb_tilepool_tile_bytes(tp), most = pool_bytes / tb;
    /* No more slots than pages (plus the void tile), and no more than one buffer holds. */
    if (most > (size_t)tp->npages + 1) most = (size_t)tp->npages + 1;
    if (most > cl->max_alloc / tb) most = cl->max_alloc / tb;
    tb_status s = TB_OK;
    if (most < 2)
        s = tb_fail(err, TB_EUSAGE, "%s: %zu bytes hold no tile besides the void one (a tile is %zu bytes)", STAGE,
                    pool_bytes, tb);
    tp->nslots = (int)most;
    tp->page_slot = calloc((size_t)tp->npages, sizeof *tp->page_slot);
    tp->page_stamp = calloc((size_t)tp->npages, sizeof *tp->page_stamp);
    tp->slot_page = malloc((size_t)tp->nslots * sizeof *tp->slot_page);
    tp->slot_stamp = calloc((size_t)tp->nslots, sizeof *tp->slot_stamp);
    tp->staging = malloc(tb);
    if (!s && !(tp->page_slot && tp->page_stamp && tp->slot_page && tp->slot_stamp && tp->staging))
        s = tb_fail(err, TB_ENOMEM, "%s: cannot allocate the page table of %d pages", STAGE, tp->npages);
    if (!s) {
        for (int i = 0; i < tp->nslots; i++) tp->slot_page[i] = -1;
        s = tb_cl_buffer(cl, CL_MEM_READ_ONLY, (size_t)tp->nslots * tb, NULL, &tp->pool, STAGE, err);
    }
    if (!s) s = tb_cl_buffer(cl, CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR, (size_t)tp->npages * sizeof(cl_int),
                             tp->page_slot, &tp->page, STAGE, err);
    if (!s) {
        cl_int plev[2 * TB_TILE_MAX_LEVELS];
        for (int m = 0; m < nlevels; m++) {
            plev[2 * m] = tp->page_off[m];
            plev[2 * m + 1] = tp->tiles_w[m];
        }
        s = tb_cl_buffer(cl, CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR, 2 * (size_t)nlevels * sizeof(cl_int), plev,
                         &tp->plev, STAGE, err);
    }
    if (!s) s = cut_tile(tp, 0, tp->tiles_w[0] + 1, 0, err); /* a tile past the level's samples: all nodata */
    if (!s) { /* the void tile in slot 0 */
        TB_CL_TRY(clEnqueueWriteBuffer(cl->queue, tp->pool, CL_TRUE, 0, tb, tp->staging, 0, NULL, NULL), STAGE, err);
    }
    if (s) tb_tilepool_release(tp);
    return s;
fail:
    tb_tilepool_release(tp);
    return TB_ECL;
}

/* The slot for a page about to be loaded: a free one, else the least
 * recently used one this frame does not need; 0 when none is left. */
static int take_slot(tb_tilepool *tp)
{
    int best = 0;
    for (int i = 1; i < tp->nslots; i++) {
        if (tp->slot_page[i] < 0) return i;
        if (tp->slot_stamp[i] != tp->frame && (!best || tp->slot_stamp[i] < tp->slot_stamp[best])) best = i;
    }
    return best;
}

/* The tiles next to this frame's (same level, the 8 around each) that are
 * not resident: the kernel reads them from the pyramid file ahead, while
 * the frame renders, so that a camera moving on finds them in the page
 * cache instead of waiting for the disk. A hint: nothing is loaded into the
 * pool, and a wrong guess costs only reads. */
static void prefetch_neighbours(tb_tilepool *tp)
{
    tb_pyramid *p = tp->pyr;
    tp->prefetched = 0;
    for (int m = 0; m < tp->nlevels && m < p->nlevels; m++)
        for (int ty = 0; ty < tp->tiles_h[m]; ty++)
            for (int tx = 0; tx < tp->tiles_w[m]; tx++) {
                int pg = tp->page_off[m] + ty * tp->tiles_w[m] + tx;
                if (tp->page_stamp[pg] != tp->frame) continue;
                for (int dy = -1; dy <= 1; dy++)
                    for (int dx = -1; dx <= 1; dx++) {
                        int x = tx + dx, y = ty + dy;
                        if (x < 0 || y < 0 || x >= tp->tiles_w[m] || y >= tp->tiles_h[m]) continue;
                        int q = tp->page_off[m] + y * tp->tiles_w[m] + x;
                        if (tp->page_slot[q] || tp->page_stamp[q] == tp->frame) continue;
                        tp->prefetched += tb_pyramid_tile_prefetch(p, m, x, y);
                    }
            }
}

/* The level-m tiles (t: x0, y0, x1, y1, inclusive) that node (k, i, j)'s
 * cells lie in. */
static void leaf_tiles(const tb_tilepool *tp, int k, int i, int j, int m, int t[4])
{
    long cw0 = tp->W - 1, ch0 = tp->H - 1;
    long u0 = (long)i << k, u1 = ((long)(i + 1) << k) < cw0 ? (long)(i + 1) << k : cw0;
    long v0 = (long)j << k, v1 = ((long)(j + 1) << k) < ch0 ? (long)(j + 1) << k : ch0;
    t[0] = (int)((u0 >> m) >> TB_TILE_LOG);
    t[1] = (int)((v0 >> m) >> TB_TILE_LOG);
    t[2] = (int)(((u1 - 1) >> m) >> TB_TILE_LOG);
    t[3] = (int)(((v1 - 1) >> m) >> TB_TILE_LOG);
}

size_t tb_tilepool_count(const tb_tilepool *tp, const cl_int4 *leaves, size_t n, int level0)
{
    unsigned char *seen = calloc((size_t)tp->npages, 1);
    if (!seen) return SIZE_MAX; /* as if they did not fit */
    size_t count = 0;
    for (size_t l = 0; l < n; l++) {
        int k = leaves[l].s[0], i = leaves[l].s[1], j = leaves[l].s[2], m = level0 ? 0 : leaves[l].s[3];
        if (m < 0 || m >= tp->nlevels || k < m) continue; /* tb_tilepool_frame refuses it */
        int t[4];
        leaf_tiles(tp, k, i, j, m, t);
        for (int ty = t[1]; ty <= t[3]; ty++)
            for (int tx = t[0]; tx <= t[2]; tx++) {
                int p = tp->page_off[m] + ty * tp->tiles_w[m] + tx;
                count += !seen[p];
                seen[p] = 1;
            }
    }
    free(seen);
    return count;
}

tb_status tb_tilepool_frame(tb_cl *cl, tb_tilepool *tp, const cl_int4 *leaves, size_t n, tb_error *err)
{
    double t0 = tb_now_ms();
    tp->frame++;
    tp->needed = tp->loaded = tp->evicted = 0;
    int changed = 0;
    tb_status s = TB_OK;
    /* The tiles each leaf's cells lie in, at the leaf's cast level. */
    for (size_t l = 0; l < n; l++) {
        int k = leaves[l].s[0], i = leaves[l].s[1], j = leaves[l].s[2], m = leaves[l].s[3];
        if (m < 0 || m >= tp->nlevels || k < m) {
            s = tb_fail(err, TB_EUSAGE, "%s: leaf (%d, %d, %d) casts at level %d, outside the pool's %d levels",
                           STAGE, k, i, j, m, tp->nlevels);
            goto out;
        }
        int t[4];
        leaf_tiles(tp, k, i, j, m, t);
        for (int ty = t[1]; ty <= t[3]; ty++)
            for (int tx = t[0]; tx <= t[2]; tx++) {
                int p = tp->page_off[m] + ty * tp->tiles_w[m] + tx;
                if (tp->page_stamp[p] == tp->frame) continue;
                tp->page_stamp[p] = tp->frame;
                tp->needed++;
                int slot = tp->page_slot[p];
                if (slot) {
                    tp->slot_stamp[slot] = tp->frame;
                    continue;
                }
                slot = take_slot(tp);
                if (!slot) {
                    s = tb_fail(err, TB_ELIMIT,
                                   "%s: the frame needs more than the pool's %d tiles of %dx%d samples (%zu MiB); "
                                   "give it more with --tile-pool", STAGE, tp->nslots - 1, TB_PITCH, TB_PITCH,
                                   ((size_t)tp->nslots * tb_tilepool_tile_bytes(tp)) >> 20);
                    goto out;
                }
                if (tp->slot_page[slot] >= 0) { /* evicted */
                    tp->page_slot[tp->slot_page[slot]] = 0;
                    tp->evicted++;
                }
                tp->slot_page[slot] = p;
                tp->slot_stamp[slot] = tp->frame;
                tp->page_slot[p] = slot;
                if ((s = cut_tile(tp, m, tx, ty, err))) { /* the slot holds nothing now */
                    tp->page_slot[p] = 0;
                    tp->slot_page[slot] = -1;
                    goto out;
                }
                size_t tb = tb_tilepool_tile_bytes(tp);
                /* Blocking: the staging tile is refilled for the next one. */
                TB_CL_TRY(clEnqueueWriteBuffer(cl->queue, tp->pool, CL_TRUE, (size_t)slot * tb, tb, tp->staging, 0,
                                               NULL, NULL), STAGE, err);
                tp->loaded++;
                changed = 1;
            }
    }
    if (tp->pyr && tp->prefetch) prefetch_neighbours(tp);
out:
    /* Also after a failure: the device's table must match the host's for the next frame. */
    if (changed)
        TB_CL_TRY(clEnqueueWriteBuffer(cl->queue, tp->page, CL_TRUE, 0, (size_t)tp->npages * sizeof(cl_int),
                                       tp->page_slot, 0, NULL, NULL), STAGE, err);
    tp->load_ms = tb_now_ms() - t0;
    return s;
fail:
    return TB_ECL;
}

size_t tb_tilepool_device_bytes(const tb_tilepool *tp)
{
    return (size_t)tp->nslots * tb_tilepool_tile_bytes(tp) + (size_t)tp->npages * sizeof(cl_int) +
           2 * (size_t)tp->nlevels * sizeof(cl_int);
}

unsigned tb_tilepool_resident(const tb_tilepool *tp)
{
    unsigned n = 0;
    for (int i = 1; i < tp->nslots; i++) n += tp->slot_page[i] >= 0;
    return n;
}

void tb_tilepool_release(tb_tilepool *tp)
{
    if (tp->pool) clReleaseMemObject(tp->pool);
    if (tp->page) clReleaseMemObject(tp->page);
    if (tp->plev) clReleaseMemObject(tp->plev);
    free((void *)tp->src);
    free(tp->raw);
    free(tp->page_slot);
    free(tp->page_stamp);
    free(tp->slot_page);
    free(tp->slot_stamp);
    free(tp->staging);
    memset(tp, 0, sizeof *tp);
}
