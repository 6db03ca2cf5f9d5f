/* Mosaics of DEM tiles: SRTM .hgt tiles placed by their names, or GeoTIFF
 * tiles by their georeferencing, read as one raster. Opening reads headers
 * only; windows of the mosaic are read tile by tile, so a caller that never
 * asks for the whole raster never holds it (the first step of DEMs larger
 * than memory).
 *
 * Placement: every tile sits at a whole sample offset of one grid. Where
 * tiles overlap (SRTM neighbours share their edge row and column) the tile
 * to the north gives the sample, and of tiles equally far north the one to
 * the west: tiles[] is sorted in that order and the first tile holding a
 * value at a sample gives it (a void in that tile takes the next one's
 * value). Samples no tile covers are voids (NaN). */
#ifndef TB_DEM_MOSAIC_H
#define TB_DEM_MOSAIC_H

#include <stdint.h>

#include "dem.h"

typedef struct tb_mosaic_tile {
    char *path;          /* owned */
    int x0, y0;          /* mosaic column and row of the tile's sample (0, 0) */
    int width, height;   /* the tile's samples */
} tb_mosaic_tile;

typedef struct tb_mosaic {
    char *name;          /* for messages: the directory, or the first file and a
                            count of the others; owned */
    tb_mosaic_tile *tiles; /* count tiles, north first, then west; owned */
    int count;
    int width, height;   /* the mosaic's samples */
    double sx, sy, sz;   /* world units per column, per row, per raw unit */
    char format[32];     /* "SRTM hgt mosaic" or "GeoTIFF mosaic" */
    char sample_type[16];/* the tiles' sample type, "mixed" when they differ */
    int has_nodata;      /* every tile declares the same nodata value */
    double nodata;       /* that value (raw units) */
    int geographic;      /* map units are degrees (longitude, latitude) */
    int epsg;            /* the first tile's EPSG code (dem.h), 0 unknown */
    double west, north;  /* map coordinates of sample (0, 0)'s centre */
    double east, south;  /* and of sample (width-1, height-1)'s */
    double dx, dy;       /* map units per column (east) and per row (south) */
    int squares;         /* SRTM: degree squares of the bounding rectangle (of
                            which count have a tile); 0 for GeoTIFF */
    uint64_t void_samples; /* samples no tile covers */
} tb_mosaic;

/* Places count tiles (paths: .hgt or GeoTIFF files, one format) from their
 * headers (tb_dem_info_read); no samples are read. Errors name the file:
 * its loader's message for an unreadable tile, TB_EFORMAT for a tile of
 * another size (SRTM) or pixel size (GeoTIFF), off the others' grid, without
 * a placement (an .hgt name without its square, a TIFF without
 * georeferencing), of another format, or two files for one place; TB_ELIMIT
 * for a mosaic side beyond TB_DEM_MAX_SIDE. On failure m is left zeroed. */
tb_status tb_mosaic_open(const char *const *paths, int count, tb_mosaic *m, tb_error *err);

/* tb_mosaic_open over every *.hgt, *.tif and *.tiff file (any case) of dir,
 * in name order (strcmp); none is TB_EIO naming dir. */
tb_status tb_mosaic_open_dir(const char *dir, tb_mosaic *m, tb_error *err);

/* Fills out (w*h floats, row 0 north) with the mosaic's samples in columns
 * x0..x0+w-1, rows y0..y0+h-1, which must lie inside it (else TB_EUSAGE).
 * Reads only the tiles that overlap the window, one at a time (memory: out
 * and one tile). Errors name the tile, as its loader says. */
tb_status tb_mosaic_read_window(const tb_mosaic *m, int x0, int y0, int w, int h, float *out, tb_error *err);

/* The mosaic's header as a DEM's: size, scales, format, sample type,
 * nodata and origin; h, the statistics and the note are left alone. */
void tb_mosaic_describe(const tb_mosaic *m, tb_dem *dem);

/* The whole mosaic as one DEM (tb_dem_alloc's limits apply): samples,
 * scales, format, statistics; the tiles' loader notes, each with its file,
 * in dem->note. On failure dem is left zeroed. */
tb_status tb_mosaic_load(const tb_mosaic *m, tb_dem *dem, tb_error *err);

/* Frees what m owns and zeroes it (a zeroed m is fine). */
void tb_mosaic_close(tb_mosaic *m);

#endif
