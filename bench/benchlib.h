/* What the paper benchmarks share: options, the benchmark DEM and its views,
 * timing by medians, and image error metrics. */
#ifndef TB_BENCHLIB_H
#define TB_BENCHLIB_H

#include <stdint.h>
#include <stdio.h>

#include "camera.h"
#include "dem.h"
#include "renderer.h"
#include "views.h"

typedef struct bl_opts {
    const char *dem;        /* default: derived/sierra_4096.tif in the data folder */
    double sx, sy, sz;      /* default: the paper DEM's, bench/views.txt's scale line */
    const char *view;       /* a view of bench/views.txt (default low) */
    int w, h;               /* default 1600x900 */
    int rounds, frames;     /* default 3 rounds of 3 frames */
    const char *out;        /* output prefix (CSV, PNG), default "bench/<name>" */
    const char *device;
} bl_opts;

/* Parses the common options (see bl_usage); exits 2 on a bad one. */
void bl_parse(int argc, char **argv, const char *name, bl_opts *o);

/* One benchmark's state: its options, the DEM on a device, the view. */
typedef struct bl_bench {
    bl_opts o;
    tb_dem dem;
    tb_cl cl;
    tb_renderer r;
    tb_camera cam;
} bl_bench;

/* Parses the options, loads the DEM, opens the device, builds the renderer
 * and sets the view; exits with the error on failure. */
void bl_start(int argc, char **argv, const char *name, bl_bench *b);
void bl_finish(bl_bench *b);

/* The named view of the paper DEM (bench/views.txt) at the options' size;
 * exits 2 if there is no such view. */
tb_camera bl_view(const bl_opts *o);

/* Renders `frames` frames and returns the median frame time (wall, ms);
 * *last gets the last frame's stats. Exits on error. */
double bl_time(tb_renderer *r, const tb_camera *cam, const tb_render_params *p, int frames, tb_frame_stats *last);

double bl_median(double *v, int n);

/* Error of a depth map against a reference (both distance from the eye, inf
 * on a miss): the fraction of pixels with the wrong hit/miss; the median,
 * 99th percentile and max relative depth error over pixels both hit; and
 * `bad`, the fraction with the wrong hit/miss or a relative error above
 * 1e-3, which ranks settings (pareto.c) and peers (embree.c, depthcmp.c). */
typedef struct bl_errors {
    double wrong, med_rel, p99_rel, max_rel, bad;
} bl_errors;

/* Returns 0, or -1 when out of memory. */
int bl_depth_errors(const float *depth, const float *ref, size_t n, bl_errors *e);

/* Reads the last frame back (any pointer may be NULL); exits on error. */
void bl_read(tb_renderer *r, uint8_t *rgba, float *depth, uint32_t *steps);

/* "date, device, driver" for the first lines of every report. */
void bl_header(FILE *f, const char *name, const bl_opts *o, const tb_cl *cl);

/* Opens <out>_<view>.csv for writing and puts the report header on it and
 * on stdout; exits 1 if it cannot. */
FILE *bl_open_csv(const bl_bench *b, const char *name, char *path, size_t path_n);

#endif
