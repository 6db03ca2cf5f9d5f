/* One DEM on one device, rendered frame after frame: owns the stages and
 * runs the ones a method needs (A: split, raster, ray cast; C: split for the
 * LOD level map, ray cast; B and march: ray cast alone). */
#ifndef TB_RENDERER_H
#define TB_RENDERER_H

#include <stdint.h>

#include "ao.h"
#include "camera.h"
#include "clctx.h"
#include "dem.h"
#include "mipmap.h"
#include "raster.h"
#include "raycast.h"
#include "scan.h"
#include "shade.h"
#include "shadow.h"
#include "split.h"
#include "terrain.h"
#include "tilepool.h"

/* A: subdivided bounding boxes (the paper). B: plain per-texel ray casting.
 * C: per-ray maximum-mipmap traversal with A's LOD rule. march: fixed steps.
 * With shadows (tb_shade_opts.shadows) every method runs the shadow stage
 * after the ray cast, and with ambient occlusion (ao_rays) the AO stage. */
typedef enum { TB_METHOD_BOXES = 0, TB_METHOD_PLAIN, TB_METHOD_MAXMIP, TB_METHOD_MARCH, TB_METHOD_COUNT } tb_method;

/* Method names as the command line spells them ("boxes", "plain", "maxmip",
 * "march"), and back (TB_METHOD_COUNT for an unknown name). */
const char *tb_method_name(tb_method m);
tb_method tb_method_from_name(const char *name);

/* The command line's --lod-exact-below: a LOD frame in which fewer than
 * this share of the pixels that enter a box enter one cast at a coarse
 * level is cast at level 0, exactly (tb_render_params.lod_exact_below).
 * On sierra_4096 (bench/lodcut.py), with the column bound that level-0
 * casts get, the level-0 cast was faster at every share up to 0.125 and
 * slower at the next, 0.138 (bench/RESULTS.md). */
#define TB_LOD_EXACT_BELOW 0.13
/* Where the column bound reaches nearly all of a frame (a column reach,
 * tb_raycast_column_reach, of at least this), its level-0 cast takes about
 * half the steps, and the cut doubles (to 1 at most): on bench/lodcut.py's views with a
 * reach of 1 the level-0 cast was faster up to a share of 0.469 but one
 * (bench/RESULTS.md). */
#define TB_LOD_EXACT_REACH 0.95

/* Whether a LOD frame of coarse share `share` (tb_frame_stats) is cast at
 * level 0 under lod_exact_below `below` and the frame's column reach. */
int tb_renderer_level0_cast(double share, double below, double reach);
/* Whether that choice depends on the reach: a share below `below` is cast at
 * level 0 and one at or above the doubled cut keeps its LOD whatever it is. */
int tb_renderer_needs_reach(double share, double below);

typedef struct tb_render_params {
    tb_method method;
    int tau;              /* power of two */
    double lod_factor;
    int no_lod;
    /* Method boxes with LOD: where fewer than this share of the pixels that
     * enter a box enter one cast at a coarse level, the frame is cast at level
     * 0 with its boxes (the exact image), which there costs less than the
     * walk that re-levels saves; 0 never (TB_LOD_EXACT_BELOW: the command
     * line's default). */
    double lod_exact_below;
    double march_step;    /* texels between samples of method march */
    double sun[3];        /* unit vector towards the sun (world) */
    tb_shade_opts shade;  /* colour ramp, water, shadows: compiled into the shade stage by
                             tb_renderer_init_with, not read per frame */
    tb_heights heights;   /* how the heights are stored (tb_terrain_upload): read by
                             tb_renderer_init_with, not per frame */
    size_t pool_bytes;    /* > 0: a tile pool of this many bytes (tb_renderer_opts) */
    int no_colour;        /* nobody reads the colour image: the frame skips the shade stage
                             (depth, steps, shadow and AO maps are unchanged) */
    int no_flyover;       /* method boxes walks every cell of a box it passes above (the
                             same image, slower: for comparisons) */
    int no_column;        /* method boxes casts every ray of a one-level frame from its box,
                             never from the bound the ray below it gives (the same image
                             up to rounding, slower: for comparisons; raycast.h) */
    int no_subboxes;      /* method boxes rasterizes every leaf's own box, never its
                             children's (the same surface, slower on grazing views: for
                             comparisons; split.h) */
    int lanes;            /* rays per work-item of methods boxes and plain, 8 or 16 (the
                             same image); 0: the device's choice (raycast.h) */
    int index64;          /* 64-bit sample indices in the walks of A and B wherever (the
                             same image; for the tests, raycast.h) */
    int spread;           /* the order of a one-level frame's work-groups (raycast.h);
                             0: the device's (the same image; for the tests) */
} tb_render_params;

/* Timings of one frame: wall time from the first enqueue to the finished
 * image in device memory, and device time of each stage's kernels. */
typedef struct tb_frame_stats {
    double frame_ms, split_ms, raster_ms, raycast_ms, shade_ms;
    double shadow_ms;     /* 0 without shadows */
    double ao_ms;         /* 0 without ambient occlusion */
    unsigned boxes, binned;
    unsigned raster_boxes; /* method boxes: the boxes rasterized (leaves' or their children's) */
    int split_passes;
    unsigned tiles_needed, tiles_loaded; /* with a tile pool: tiles the frame read, and loaded */
    double tile_load_ms;                 /* host time of those loads */
    unsigned tiles_prefetched;           /* paged from a pyramid: neighbour tiles read ahead after it */
    /* Method boxes with LOD and lod_exact_below: the share of the pixels that
     * enter a box whose first box is cast at a coarse level (-1 where not
     * measured), and whether the frame was therefore cast at level 0. */
    double coarse_share;
    int level0_cast;
    /* tb_raycast_column_reach of the frame, measured only where it decides
     * the cast (tb_renderer_needs_reach); -1: not measured */
    double column_reach;
    int column; /* method boxes: the ray cast ran under the column bound (raycast.h) */
} tb_frame_stats;

typedef struct tb_renderer {
    tb_cl *cl;
    tb_terrain terrain;
    tb_mipmap mip;
    tb_scan scan;
    tb_split split;
    tb_raster raster;
    tb_raycast raycast;
    tb_shade shade;
    tb_tilepool tiles;    /* with pool_bytes: the heights (tilepool.h); terrain.z is then NULL */
    int paged;
    tb_shadow shadow;     /* built (k set) only with shade.shadows */
    tb_ao ao;             /* built (k set) only with shade.ao_rays > 0 */
    cl_mem frame;         /* the view's tb_frame_consts, set by tb_renderer_view */
    double mipmap_ms;     /* device time of the mipmap build (once per DEM) */
    int w, h;             /* size of the last frame */
} tb_renderer;

/* Uploads dem with scales sx, sy, sz, builds the mipmap and every program;
 * the shade stage with the default colours, the heights stored as
 * TB_HEIGHTS_AUTO chooses (tb_terrain_upload). */
tb_status tb_renderer_init(tb_renderer *r, tb_cl *cl, const tb_dem *dem, double sx, double sy, double sz,
                           tb_error *err);
/* What tb_renderer_init_with sets up once per DEM. */
typedef struct tb_renderer_opts {
    const tb_shade_opts *shade; /* the shade stage's options; NULL: the default colours */
    tb_heights heights;         /* how the heights are stored (tb_terrain_upload) */
    size_t pool_bytes;          /* > 0: the heights in a tile pool of at most this many bytes
                                   (tilepool.h; method boxes only), else in one buffer */
} tb_renderer_opts;

/* tb_renderer_init with the options o (NULL: tb_renderer_init's). */
tb_status tb_renderer_init_with(tb_renderer *r, tb_cl *cl, const tb_dem *dem, double sx, double sy, double sz,
                                const tb_renderer_opts *o, tb_error *err);

/* The options a render's parameters ask for (their shade, heights, pool). */
tb_renderer_opts tb_renderer_opts_of(const tb_render_params *p);

/* tb_renderer_init_with for a DEM that is never held whole: the heights
 * come tile by tile from the pyramid p (borrowed: it must outlive r; tiles
 * of 256 cells) through a tile pool of o->pool_bytes (required), and the
 * max mipmap from its stored levels (tau >= 4). The terrain's encoding is
 * the one tb_terrain_upload gives the same samples, so every frame is the
 * in-core pool's. Scales: as for tb_renderer_init_with. */
tb_status tb_renderer_init_pyramid(tb_renderer *r, tb_cl *cl, tb_pyramid *p, double sx, double sy, double sz,
                                   const tb_renderer_opts *o, tb_error *err);

/* Validates cam, packs the view for this terrain (with the sun for shading)
 * and uploads it for the next stages to run; tb_renderer_frame calls it. */
tb_status tb_renderer_view(tb_renderer *r, const tb_camera *cam, const double sun[3], tb_error *err);

/* Makes the mipmap hold the levels a split at tau reads: level 0, as large
 * as the DEM, is built (once) only for tau = 1. tb_renderer_frame calls it;
 * callers that run tb_split_run themselves call it first. */
tb_status tb_renderer_mipmap_for(tb_renderer *r, int tau, tb_error *err);

/* Renders one frame into device memory. */
tb_status tb_renderer_frame(tb_renderer *r, const tb_camera *cam, const tb_render_params *p, tb_frame_stats *st,
                            tb_error *err);

/* Copies the last frame's colour (RGBA8), depth (float) and steps (uint32)
 * to host memory; any pointer may be NULL. */
tb_status tb_renderer_read(tb_renderer *r, uint8_t *rgba, float *depth, uint32_t *steps, tb_error *err);

/* Copies the last frame's shadow mask (float: 1 lit, 0 in shadow, NaN where
 * the ray missed) to host memory; TB_EUSAGE when built without shadows. */
tb_status tb_renderer_read_shadow(tb_renderer *r, float *mask, tb_error *err);

/* Copies the last frame's ambient occlusion (float: the unblocked fraction
 * in [0, 1], NaN where the ray missed) to host memory; TB_EUSAGE when built
 * without it. */
tb_status tb_renderer_read_ao(tb_renderer *r, float *ao, tb_error *err);

/* Device memory held: for the DEM (heights, max mipmap) and for frames of
 * the sizes rendered so far (boxes, tile lists, per-pixel buffers). */
void tb_renderer_device_bytes(const tb_renderer *r, size_t *per_dem, size_t *per_frame);

void tb_renderer_release(tb_renderer *r);

#endif
