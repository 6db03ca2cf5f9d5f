/* Multi-resolution tile pyramids of a DEM, cached on disk (docs/PYRAMID.md):
 * level m is the DEM subsampled at stride 2^m, cut into tiles of T x T cells
 * ((T+1) x (T+1) samples: neighbours share their edge row and column), each
 * with the max and min of its samples, and the DEM's max mipmap from level
 * TB_PYRAMID_MIP_FIRST up. The builder streams its source in bands of tile
 * rows; the reader maps the file read-only and checks it before handing out
 * a tile. The renderer loads level 0 from it, or pages its tiles into a
 * device pool (host/stages/tilepool.c) without ever holding the DEM.
 *
 * Everything is in grid order, as the device holds it (docs/DESIGN.md):
 * row 0 is the DEM's south row (its last), column 0 its west column. Level
 * sides: n_0 = n (the DEM's), n_m = ceil((n - 1) / 2^m) + 1. Grid sample x
 * of level m is the grid's sample min(x * 2^m, n - 1) (rows likewise): every
 * level keeps the DEM's east column and north row, whose cells are narrower
 * where n - 1 is not a multiple of 2^m: the ray cast's level-m cells exactly.
 * Levels go on until one tile covers the level. */
#ifndef TB_PYRAMID_H
#define TB_PYRAMID_H

#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

#include "dem.h"
#include "dem_mosaic.h"

#define TB_PYRAMID_VERSION 3
/* The finest max mipmap level a pyramid stores: a split at tau >= 4 reads no finer one. */
#define TB_PYRAMID_MIP_FIRST 2
#define TB_PYRAMID_TILE_DEFAULT 256
#define TB_PYRAMID_TILE_MAX 4096
#define TB_PYRAMID_MAX_LEVELS 32
/* The file's first 8 bytes (a PNG-like signature: text-mode mangling shows). */
extern const unsigned char tb_pyramid_magic[8];

/* A file a pyramid was built from: what tells a stale cache. */
typedef struct tb_pyramid_file {
    char *path;          /* absolute; owned */
    uint64_t size;       /* bytes */
    int64_t mtime_ns;    /* modification time, ns since 1970 */
} tb_pyramid_file;

/* What the builder reads: the raster's size and metadata, and a window
 * reader. Built by one of the tb_pyramid_source_* calls; freed by
 * tb_pyramid_source_free. */
typedef struct tb_pyramid_source {
    const char *name;    /* for messages (borrowed from the mosaic, or dem_name) */
    int width, height;
    tb_dem meta;         /* scales, format, nodata, origin (h always NULL) */
    /* Fills out (w*h floats, row 0 north) with columns x0..x0+w-1, rows
     * y0..y0+h-1 (inside the raster). */
    tb_status (*read)(const struct tb_pyramid_source *s, int x0, int y0, int w, int h, float *out, tb_error *err);
    const tb_mosaic *mosaic;  /* borrowed */
    const tb_dem *dem;        /* borrowed (a DEM source) */
    tb_dem *loaded;           /* a non-TIFF file source's DEM, loaded at the first read; owned */
    tb_dem_window *window;    /* a TIFF file source's open file (tb_dem_tiff_window_open); owned */
    tb_pyramid_file *files;   /* the files it reads, owned; NULL for a DEM in memory */
    int nfiles;
    char dem_name[1024];
} tb_pyramid_source;

/* A mosaic (which must outlive src), read through tb_mosaic_read_window:
 * memory is the builder's buffers and one mosaic tile at a time. Its tiles'
 * absolute paths, sizes and times are recorded. */
tb_status tb_pyramid_source_mosaic(tb_pyramid_source *src, const tb_mosaic *m, tb_error *err);
/* One DEM file: its header now. A TIFF is opened now and read by windows
 * (tb_dem_tiff_window_read): memory is one row of its tiles or strips, never
 * the raster. Any other format is loaded whole at the build's first window
 * (tb_dem_load, whose limits apply). */
tb_status tb_pyramid_source_file(tb_pyramid_source *src, const char *path, tb_error *err);
/* A DEM already in memory (borrowed; must outlive src); no files, so a
 * pyramid built from it is never stale. name: for messages. */
tb_status tb_pyramid_source_dem(tb_pyramid_source *src, const tb_dem *dem, const char *name, tb_error *err);
void tb_pyramid_source_free(tb_pyramid_source *src);

/* What a build did. */
typedef struct tb_pyramid_build_stats {
    int levels;
    uint64_t tiles;
    uint64_t file_bytes;
    uint64_t samples;      /* level 0's, width * height */
    double seconds;        /* wall time of the build */
    size_t buffer_bytes;   /* the builder's band buffers (its high-water mark:
                              allocated once), not counting what the source
                              reader holds (for a mosaic: one of its tiles) */
} tb_pyramid_build_stats;

/* Builds the pyramid of src with tiles of tile_size cells (0: the default,
 * 256; at most TB_PYRAMID_TILE_MAX) into out_path, through a temporary file
 * beside it renamed at the end: on failure nothing is left. Memory: one band
 * of tile_size + 1 rows per level (at most 2 (T+1) W floats in all) and,
 * with more than 3 levels, a buffer of (levels - 2) T source rows, so at
 * most (T+1) W levels floats in all, never the whole raster. progress: a line per tenth of the rows, or NULL. stats
 * may be NULL. */
tb_status tb_pyramid_build(const tb_pyramid_source *src, const char *out_path, int tile_size, FILE *progress,
                           tb_pyramid_build_stats *stats, tb_error *err);

typedef struct tb_pyramid_level {
    int width, height;   /* samples */
    int tiles_x, tiles_y;
    uint64_t first_tile; /* index of tile (0, 0) in the directory */
} tb_pyramid_level;

/* An open pyramid file: everything in it was checked by tb_pyramid_open but
 * the tiles' samples, checked by tile on first use (tb_pyramid_tile_check). */
typedef struct tb_pyramid {
    char *path;          /* owned */
    const unsigned char *map; /* the whole file, mapped read-only */
    size_t map_bytes;
    int width, height, tile_size, nlevels;
    tb_pyramid_level levels[TB_PYRAMID_MAX_LEVELS];
    uint64_t ntiles;
    tb_dem meta;         /* scales, format, nodata, origin, level 0's min, max
                            and nodata_count (h NULL) */
    tb_pyramid_file *files; /* the recorded sources, owned */
    int nfiles;
    const unsigned char *dir; /* tile directory: ntiles u64 offsets */
    unsigned char *checked;   /* per tile: 1 once its checksum matched */
    double median;       /* of the raw samples tb_dem_median_stride picks (terrain.h's zref) */
    int integral;        /* every non-NaN sample is an integer */
    float lip_u, lip_v;  /* level 0's largest difference of neighbours in a row, in a column
                            (raw; NaN where it has voids) */
    /* The max mipmap, as tb_mipmap's levels (kernels/mipmap.cl): level k's
     * node (i, j) is the max of level-0 samples columns i 2^k .. min((i+1)
     * 2^k, W-1), rows likewise (grid order), -inf when all are NaN. Levels
     * mip_first .. mip_levels - 1 are stored; none for a DEM without cells. */
    int mip_first, mip_levels;
    int mip_cw[TB_PYRAMID_MAX_LEVELS], mip_ch[TB_PYRAMID_MAX_LEVELS];
    uint64_t mip_off[TB_PYRAMID_MAX_LEVELS];
    const unsigned char *mip;  /* the mipmap's section in the mapping */
    unsigned char mip_checked[TB_PYRAMID_MAX_LEVELS];
    size_t mip_slice; /* TB_PYRAMID_MIP_SLICE; a test sets it lower (at least 1) */
} tb_pyramid;

/* Maps path and validates it (magic, version, header and directory checksum,
 * sizes, every tile offset inside the file). A short, corrupt or foreign file
 * is TB_EFORMAT naming it; an unreadable one TB_EIO. On failure p is zeroed. */
tb_status tb_pyramid_open(const char *path, tb_pyramid *p, tb_error *err);

/* 1 when a recorded source is missing or its size or mtime changed (err,
 * which may be NULL, says which), else 0. */
int tb_pyramid_stale(const tb_pyramid *p, tb_error *err);
/* 1 when p was built from exactly src's files (same paths, in order, with
 * their current sizes and mtimes) and has tile size tile_size (0: the default). */
int tb_pyramid_matches(const tb_pyramid *p, const tb_pyramid_source *src, int tile_size);

typedef struct tb_pyramid_tile {
    const float *h;      /* (T+1) x (T+1) samples, row-major; NaN beyond the level
                            and at nodata; in the mapping (valid until close) */
    int width, height;   /* samples of the tile inside the level */
    float min, max;      /* over its non-NaN samples; +inf, -inf if none */
} tb_pyramid_tile;

/* Tile (tx, ty) of level: its samples start at level sample (tx T, ty T), grid order.
 * Out of range is TB_EUSAGE; a tile whose checksum fails is TB_EFORMAT. */
tb_status tb_pyramid_tile_get(tb_pyramid *p, int level, int tx, int ty, tb_pyramid_tile *t, tb_error *err);

/* Level k of the max mipmap (mip_cw[k] x mip_ch[k] raw maxima, grid order),
 * in the mapping; checked whole on first use (TB_EFORMAT if corrupt). A
 * level not stored is TB_EUSAGE. */
tb_status tb_pyramid_mip_get(tb_pyramid *p, int k, const float **values, tb_error *err);

/* Lets the kernel drop the pages of a tile just copied out, so that paging
 * through a large pyramid does not grow the process's resident memory. */
void tb_pyramid_tile_drop(tb_pyramid *p, int level, int tx, int ty);

/* Asks the kernel to read a tile's pages ahead (MADV_WILLNEED) without
 * waiting: a tile a later frame may need comes from the page cache then.
 * 1 when the hint was given. */
int tb_pyramid_tile_prefetch(tb_pyramid *p, int level, int tx, int ty);

/* The same for max mipmap level k, once it is copied out; and for its
 * values at .. at + n - 1 (the pages wholly inside them), as a copy goes. */
void tb_pyramid_mip_drop(tb_pyramid *p, int k);
void tb_pyramid_mip_drop_range(tb_pyramid *p, int k, size_t at, size_t n);
/* The values a level is checked, and copied, in at a time: 64 MiB of them. */
#define TB_PYRAMID_MIP_SLICE ((size_t)1 << 24)

/* Fills out (w*h floats) with level's samples in columns x0..x0+w-1, rows
 * y0..y0+h-1, which must lie inside the level (else TB_EUSAGE). */
tb_status tb_pyramid_read_window(tb_pyramid *p, int level, int x0, int y0, int w, int h, float *out,
                                 tb_error *err);

/* Level 0 as an in-core DEM (row 0 north, as loaders give it; tb_dem_alloc's limits apply), with the
 * source's scales, nodata and origin; format "terrabox pyramid". */
tb_status tb_pyramid_load_level0(tb_pyramid *p, tb_dem *dem, tb_error *err);

/* Unmaps and frees; p zeroed (a zeroed p is fine). */
void tb_pyramid_close(tb_pyramid *p);

/* The default cache file of src's pyramid with tiles of tile_size (0: the
 * default): $XDG_CACHE_HOME/terrabox/ or ~/.cache/terrabox/, named by a hash
 * of the sources' absolute paths and the tile size; makes the directory.
 * A source without files (a DEM in memory) has none: TB_EUSAGE. */
tb_status tb_pyramid_cache_path(const tb_pyramid_source *src, int tile_size, char *buf, size_t size,
                                tb_error *err);

/* tb_dem_load's reader for pyramid files (dem.c picks it by the magic):
 * the header only, or level 0. */
tb_status tb_dem_pyramid_read(const char *path, tb_dem *dem, int header_only, tb_error *err);

#endif
