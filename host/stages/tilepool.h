/* The heights as a device pool of fixed-size tiles behind a page table, so
 * that a frame holds only the tiles its split selects (issue 12), instead of
 * the whole DEM in one buffer (terrain.h).
 *
 * A tile of level m holds level-m samples: sample (x, y) of level m is
 * level-0 sample (min(x 2^m, W - 1), min(y 2^m, H - 1)), which is what the
 * ray cast's level-m cells read in one buffer (their far corner clipped to
 * the DEM's edge), and what a pyramid file's levels hold (docs/PYRAMID.md).
 * Tile (tx, ty) covers the level's cells [tx T, tx T + T) x [ty T, ...) with
 * T = 2^TB_TILE_LOG, and stores (T + 1)^2 samples: the apron of one sample
 * puts the four corners of each of its cells in the tile, so that a cell
 * costs one page lookup. Samples past the level's last are nodata.
 *
 * Slot 0 of the pool is a void tile (all nodata) and every page that is not
 * resident points at it: a lane walking a region the frame skips reads a
 * hole, which is what it reads in one buffer there too (the level map skips
 * it). A tile the frame needs is always resident before the ray cast runs;
 * when the pool cannot hold them all the frame fails with TB_ELIMIT, saying
 * so, rather than showing holes. Least recently used tiles are evicted. */
#ifndef TB_TILEPOOL_H
#define TB_TILEPOOL_H

#include "clctx.h"
#include "pyramid.h"
#include "terrain.h"

#define TB_TILE_LOG 8
#define TB_TILE_MAX_LEVELS 32

typedef struct tb_tilepool {
    int W, H, z16;
    /* Where tiles come from: the encoded level-0 samples, row v = 0 south
     * (tb_terrain_upload_keep), owned; or a pyramid file (borrowed), whose
     * tiles are the pool's (docs/PYRAMID.md), encoded as enc says. */
    const void *src;
    tb_pyramid *pyr;
    tb_terrain enc;         /* the terrain's fields (no buffer), for encoding a pyramid's samples */
    float *raw;             /* a pyramid tile's samples, for the strided levels above its top */
    int nlevels;
    int cells_w[TB_TILE_MAX_LEVELS], cells_h[TB_TILE_MAX_LEVELS];
    int tiles_w[TB_TILE_MAX_LEVELS], tiles_h[TB_TILE_MAX_LEVELS];
    int page_off[TB_TILE_MAX_LEVELS];
    int npages, nslots;     /* slots include the void tile */
    cl_mem pool, page, plev;
    int *page_slot;         /* per page: its slot, 0 when not resident */
    int *slot_page;         /* per slot: its page, -1 when free (and for the void tile) */
    unsigned *slot_stamp;   /* per slot: the last frame that needed it */
    unsigned *page_stamp;   /* per page: the last frame that needed it */
    unsigned frame;
    void *staging;          /* one tile, encoded */
    /* The last frame's figures, for --stats. */
    unsigned needed, loaded, evicted;
    int prefetch;           /* pyramid source: read the frame's neighbour tiles ahead (prefetch_neighbours) */
    unsigned prefetched;    /* tiles hinted after the last frame */
    double load_ms;
} tb_tilepool;

/* A pool of at most pool_bytes of tiles (at least the void tile and one
 * more) over the samples src (W x H, encoded as t stores them; the pool
 * takes ownership of src, also on failure), with page tables for nlevels
 * levels (the mipmap's). */
tb_status tb_tilepool_init(tb_cl *cl, const tb_terrain *t, void *src, int nlevels, size_t pool_bytes,
                           tb_tilepool *tp, tb_error *err);

/* A pool whose tiles come from the pyramid p (borrowed: it must outlive the
 * pool; tiles of TB_TILE cells), encoded as t stores heights (t: from
 * tb_terrain_describe of p's stats; its buffer is not used). Levels above
 * the pyramid's top are its top level subsampled. Nothing of the DEM is
 * held in memory but the tiles a frame loads, one at a time. */
tb_status tb_tilepool_init_pyramid(tb_cl *cl, const tb_terrain *t, tb_pyramid *p, int nlevels, size_t pool_bytes,
                                   tb_tilepool *tp, tb_error *err);

/* Makes every tile that the split's leaves (n of (k, i, j, m), host memory)
 * read resident, loading the missing ones and updating the page table;
 * TB_ELIMIT when the pool cannot hold them all. */
tb_status tb_tilepool_frame(tb_cl *cl, tb_tilepool *tp, const cl_int4 *leaves, size_t n, tb_error *err);

/* The tiles the leaves (as tb_tilepool_frame takes them) read, each at its
 * cast level or, with level0, at level 0; whether they fit the pool is this
 * count against nslots - 1. Loads nothing. */
size_t tb_tilepool_count(const tb_tilepool *tp, const cl_int4 *leaves, size_t n, int level0);

/* Bytes of one tile and the pool's device bytes (pool, page table). */
size_t tb_tilepool_tile_bytes(const tb_tilepool *tp);
size_t tb_tilepool_device_bytes(const tb_tilepool *tp);
/* Samples in the pool's slots: one past the largest index a walk reads. */
size_t tb_tilepool_samples(const tb_tilepool *tp);
unsigned tb_tilepool_resident(const tb_tilepool *tp);

void tb_tilepool_release(tb_tilepool *tp);

#endif
