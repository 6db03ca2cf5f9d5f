/* Rendering a camera path frame by frame (`terrabox render --path`): numbered
 * PNGs, a y4m stream or timing only, progress on stderr, fps at the end. */
#ifndef TB_FLIGHT_H
#define TB_FLIGHT_H

#include <stdio.h>

#include "path.h"
#include "renderer.h"

typedef struct tb_flight_opts {
    const char *out_dir;  /* frames go to out_dir/frame_00000.png ...; NULL: timing only */
    int nframes;          /* frames of the whole path */
    int first, last;      /* the slice rendered: frames first..last of nframes (0 and nframes - 1: all) */
    FILE *stats;          /* one JSON line per frame and a summary line; NULL: none */
    FILE *progress;       /* a bar with an ETA when it is a terminal; otherwise plain lines
                             (every 5%) once the run has taken PROGRESS_QUIET_S; NULL: none */
    int resume;           /* skip frames whose file exists in out_dir (files are renamed
                             into place whole, so an existing one is complete) */
    FILE *pipe;           /* the frames as a y4m stream here (y4m.h), instead of files; NULL: none */
    int fps;              /* the y4m stream's frame rate */
} tb_flight_opts;

/* The rates a flight achieved: mean = frames / total time, median and max
 * from the per-frame times (max fps = the fastest frame). */
typedef struct tb_flight_summary {
    int frames;           /* rendered */
    int skipped;          /* existing frames --resume left alone */
    double mean_fps, median_fps, max_fps, min_fps;
    /* Median device time of each stage over the rendered frames (shadow 0
     * without shadows, ao 0 without AO), as single-frame --stats reports them. */
    double split_ms, raster_ms, raycast_ms, shade_ms, shadow_ms, ao_ms;
} tb_flight_summary;

/* Renders frames first..last of an nframes-frame path at cam's size with
 * params p: each frame's camera, number and file name are those of the
 * whole run, so slices rendered apart add up to it byte for byte. Creates
 * out_dir (one level) when missing. */
tb_status tb_flight_run(tb_renderer *r, const tb_path *path, const tb_camera *size, const tb_render_params *p,
                        const tb_flight_opts *fo, tb_flight_summary *sum, tb_error *err);

#endif
