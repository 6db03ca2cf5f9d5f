/* Parsing the command line of `terrabox render` (no side effects). */
#ifndef TB_CLI_H
#define TB_CLI_H

#include <stdio.h>

#include "camera.h"
#include "dem.h"
#include "renderer.h"

typedef struct tb_render_opts {
    const char *dem;                 /* the first DEM argument; NULL: the built-in procedural terrain */
    char *const *dems;               /* every DEM argument (ndem of them, in argv): several
                                        files or one directory make a mosaic */
    int ndem;
    const char *out, *depth, *steps; /* output files, NULL when not asked for */
    const char *shadow;              /* --shadow FILE.tif (sets params.shade.shadows) */
    const char *ao_out;              /* --ao-out FILE.tif (sets params.shade.ao_rays if not given) */
    int has_ao, has_ao_radius;       /* --ao N, --ao-radius R given */
    tb_render_params params;
    tb_camera cam;                   /* eye/at valid only when has_eye/has_at */
    int has_eye, has_at;             /* either form: --eye or --eye-lonlat */
    int eye_lonlat, at_lonlat;       /* cam.eye / cam.at hold lon, lat, alt (metres) until placed */
    double sx, sy, sz;               /* overrides, when has_s* */
    double exaggeration;             /* -z: heights times this (default 1) */
    double sun_azimuth, sun_altitude;/* degrees, gdaldem's convention (default 315, 45) */
    const char *sun_time;            /* --sun-time ISO8601 (UTC), NULL when not given: the
                                        caller sets the sun from it over the DEM's centre */
    double sun_jd;                   /* its Julian day (UT) */
    int has_sx, has_sy, has_sz;
    const char *device;
    const char *color_ramp;          /* --color-ramp FILE|NAME, loaded by the caller into
                                        params.shade.ramp; NULL: the default colours */
    const char *texture;             /* --texture FILE, loaded by the caller into
                                        params.shade.texture; NULL: none */
    const char *path;                /* --path FILE: render a camera path */
    int no_output;                   /* --no-output: time the path only */
    int resume;                      /* --resume: skip frames that exist */
    int pipe;                        /* --pipe: the frames as y4m on stdout */
    int fps;                         /* --fps of the y4m stream (default 30) */
    double gpx_height, gpx_ahead;    /* --gpx-height (metres), --gpx-ahead (world units) */
    int has_gpx_opts;
    int quiet;                       /* -q: no progress, notes or summary on stderr */
    int frames, has_frames;
    int first, last, has_range;      /* --frame-range A:B of a --path (inclusive) */
    int band;                        /* --band N of a multi-band TIFF; 0 when not given */
    tb_dem_loader loader;            /* --loader auto|builtin|gdal */
    int fill_voids;                  /* --fill-voids[=RADIUS]: fill interior voids first */
    int fill_radius;                 /* its radius in samples (default 100, gdal_fillnodata's -md) */
    int fill_smooth, has_fill_smooth;/* --fill-smooth N: 3x3 passes over filled samples (default 0) */
    int stats;
    int help;
} tb_render_opts;

/* Fills o from argv (argv[0] = "render"); TB_EUSAGE with a message on error. */
tb_status tb_cli_parse_render(int argc, char **argv, tb_render_opts *o, tb_error *err);

void tb_cli_render_help(FILE *out);

#endif
