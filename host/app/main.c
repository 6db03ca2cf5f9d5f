/* terrabox: the command line. render, info, devices. */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <unistd.h>

#include "cli.h"
#include "crossdev.h"
#include "clctx.h"
#include "dem.h"
#include "dem_fill.h"
#include "dem_scale.h"
#include "dem_mosaic.h"
#include "flight.h"
#include "georef.h"
#include "sunpos.h"
#include "gpx.h"
#include "heatmap.h"
#include "image_io.h"
#include "pyramid.h"
#include "renderer.h"
#include "texture_georef.h"

static void usage(FILE *out)
{
    fputs("usage: terrabox COMMAND [args]\n"
          "\n"
          "  render [DEM...|DIR] [options]\n"
          "                          ray cast a DEM, a mosaic of tiles (several DEMs or a\n"
          "                          directory) or the built-in terrain to an image\n"
          "  info DEM...|DIR         print a DEM's or a mosaic's size, type, scale and nodata, read\n"
          "                          from the headers\n"
          "  pyramid [-o FILE] DEM...|DIR\n"
          "                          build (or reuse) the tiled multi-resolution pyramid of a\n"
          "                          DEM or a mosaic, cached on disk; render FILE.tbpyr reads it\n"
          "  devices                 list the OpenCL platforms and devices\n"
          "  version                 print terrabox's version and what this build reads\n"
          "\n"
          "`terrabox COMMAND --help` describes each command.\n",
          out);
}

/* The process's peak resident set so far, in MiB (on a CPU device the
 * device buffers are host memory too). */
static double peak_rss_mib(void)
{
    struct rusage ru;
    return getrusage(RUSAGE_SELF, &ru) == 0 ? ru.ru_maxrss / 1024.0 : 0.0; /* Linux: KiB */
}

static int fail(const tb_error *err)
{
    fprintf(stderr, "terrabox: %s\n", err->msg);
    return tb_status_exit_code(err->status);
}

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

static double median(double *v, int n)
{
    qsort(v, (size_t)n, sizeof *v, cmp_double);
    return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

static void json_string(FILE *out, const char *s)
{
    fputc('"', out);
    for (; *s; s++) {
        if (*s == '"' || *s == '\\') fprintf(out, "\\%c", *s);
        else if ((unsigned char)*s < 0x20) fprintf(out, "\\u%04x", *s);
        else fputc(*s, out);
    }
    fputc('"', out);
}

/* Several DEMs, or one directory of tiles, are a mosaic. */
static int is_mosaic(char *const *dems, int n)
{
    struct stat sb;
    return n > 1 || (n == 1 && stat(dems[0], &sb) == 0 && S_ISDIR(sb.st_mode));
}

static tb_status open_mosaic(char *const *dems, int n, tb_mosaic *m, tb_error *err)
{
    return n == 1 ? tb_mosaic_open_dir(dems[0], m, err) : tb_mosaic_open((const char *const *)dems, n, m, err);
}

/* The mosaic's samples in dem; name receives the mosaic's name for messages. */
static tb_status load_mosaic(char *const *dems, int n, tb_dem *dem, char *name, size_t name_len, tb_error *err)
{
    tb_mosaic m;
    tb_status s = open_mosaic(dems, n, &m, err);
    if (s) return s;
    snprintf(name, name_len, "%s", m.name);
    s = tb_mosaic_load(&m, dem, err);
    tb_mosaic_close(&m);
    return s;
}

/* --device all: the frame on every device, compared with device 0's; the
 * outputs are device 0's. Returns the exit status (1 if any disagrees). */
static int render_all_devices(const tb_render_opts *o, const tb_dem *dem, double sx, double sy, double sz,
                              tb_error *err)
{
    size_t npix = (size_t)o->cam.w * o->cam.h;
    float *depth = malloc(npix * sizeof *depth);
    uint8_t *rgba = malloc(npix * 4);
    int agree = 0, rc;
    tb_status s = !depth || !rgba ? tb_fail(err, TB_ENOMEM, "render: cannot allocate a %dx%d image", o->cam.w, o->cam.h)
                                  : tb_crossdev_run(dem, sx, sy, sz, &o->cam, &o->params, stdout, depth, rgba, &agree, err);
    if (!s && o->out) s = tb_write_png_rgba(o->out, o->cam.w, o->cam.h, rgba, err);
    if (!s && o->depth) s = tb_write_tiff_float(o->depth, o->cam.w, o->cam.h, depth, err);
    if (s) rc = fail(err);
    else if (!agree) rc = (fprintf(stderr, "terrabox: devices disagree (see above)\n"), 1);
    else rc = 0;
    free(depth);
    free(rgba);
    return rc;
}

/* World heights beyond 1e12 units are refused, as scales beyond 1e12 are:
 * the device frame holds heights from their median in float32, and the host
 * places the camera in double, whose 16 digits must still resolve a cell
 * beside such a height (3.4e38 swallows any offset a camera needs). */
static tb_status check_heights(const tb_dem *dem, const char *name, double sz, tb_error *err)
{
    const double limit = 1e12;
    if (!(fabs(dem->min * sz) > limit || fabs(dem->max * sz) > limit)) return TB_OK; /* NaN: all nodata */
    if (!dem->h) /* a header only (a DEM read tile by tile) */
        return tb_fail(err, TB_EFORMAT, "%s: its heights reach %g to %g world units with sz %g: heights beyond +-1e12 "
                       "world units are more than the renderer resolves (give a smaller --sz)", name, dem->min * sz,
                       dem->max * sz, sz);
    size_t n = (size_t)dem->width * dem->height;
    for (size_t i = 0; i < n; i++) { /* the first sample beyond, for the message */
        double z = (double)dem->h[i] * sz;
        if (fabs(z) > limit) /* NaN (nodata) compares false */
            return tb_fail(err, TB_EFORMAT,
                           "%s: the sample at column %zu, row %zu is %g, %g world units with sz %g: heights "
                           "beyond +-1e12 world units are more than the renderer resolves (give a smaller --sz)",
                           name, i % (size_t)dem->width, i / (size_t)dem->width, (double)dem->h[i], z, sz);
    }
    return TB_OK;
}

/* Everything given in lon/lat, in world coordinates through the DEM's
 * georeferencing (georef.h): --eye-lonlat, --at-lonlat, a path's lonlat
 * keyframes, a GPX track (which becomes the path). Warnings for points far
 * outside the DEM go to stderr unless -q. */
static tb_status place_lonlat(tb_render_opts *o, const tb_dem *dem, const char *name, double sx, double sy, double sz,
                              tb_path *path, const tb_gpx *gpx, int is_gpx, tb_error *err)
{
    if (!o->eye_lonlat && !o->at_lonlat && !path->lonlat && !is_gpx) return TB_OK;
    const char *what = o->eye_lonlat ? "--eye-lonlat" : o->at_lonlat ? "--at-lonlat" : o->path;
    tb_georef g;
    tb_error gerr = {0};
    int have_g = tb_georef_from_dem(dem, name, what, sx, sy, o->exaggeration, &g, &gerr) == TB_OK;
    char warn[512];
    tb_status s = TB_OK;
    if (!have_g && (o->eye_lonlat || o->at_lonlat || is_gpx)) {
        *err = gerr;
        return err->status;
    }
    for (int i = 0; i < 2 && !s; i++) {
        if (!(i ? o->at_lonlat : o->eye_lonlat)) continue;
        double *p = i ? o->cam.at : o->cam.eye;
        s = tb_georef_check(&g, p[0], p[1], i ? "--at-lonlat" : "--eye-lonlat", warn, sizeof warn, err);
        if (!s && warn[0] && !o->quiet) fprintf(stderr, "terrabox: warning: %s\n", warn);
        if (!s) tb_georef_to_world(&g, p[0], p[1], p[2], p);
    }
    if (!s && path->lonlat) {
        s = tb_path_georef(path, have_g ? &g : NULL, o->path, warn, sizeof warn, err);
        if (!s && warn[0] && !o->quiet) fprintf(stderr, "terrabox: warning: %s\n", warn);
    }
    if (!s && is_gpx) {
        tb_gpx_camera c = {o->gpx_height, o->gpx_ahead, o->cam.fov};
        s = tb_gpx_path(gpx, o->path, &g, dem, sz, &c, path, err);
    }
    return s;
}

/* --sun-time: the sun's azimuth and altitude at that moment over the DEM's
 * centre (its georeferencing, georef.h), replacing the defaults; said on
 * stderr unless -q. */
static tb_status place_sun(tb_render_opts *o, const tb_dem *dem, const char *name, double sx, double sy, tb_error *err)
{
    if (!dem->has_origin || !dem->geographic)
        return tb_fail(err, TB_EUSAGE, "--sun-time: %s has no geographic (longitude/latitude) georeferencing%s, so "
                       "no place for the sun; give --sun-azimuth/--sun-altitude", name,
                       dem->has_origin ? " (its map units are projected, not degrees)" : "");
    tb_georef g;
    tb_status s = tb_georef_from_dem(dem, name, "--sun-time", sx, sy, 1, &g, err);
    if (s) return s;
    double lon, lat;
    tb_georef_to_lonlat(&g, (dem->width - 1) * sx / 2, (dem->height - 1) * sy / 2, &lon, &lat);
    tb_sunpos_horizontal(o->sun_jd, lon, lat, &o->sun_azimuth, &o->sun_altitude);
    tb_sun_direction(o->sun_azimuth, o->sun_altitude, o->params.sun);
    if (!o->quiet)
        fprintf(stderr, "terrabox: --sun-time %s over longitude %.4f, latitude %.4f (the DEM's centre): sun azimuth "
                "%.2f, altitude %.2f degrees%s\n", o->sun_time, lon, lat, o->sun_azimuth, o->sun_altitude,
                o->sun_altitude <= 0 ? " (at or below the horizon: ambient light only)" : "");
    return TB_OK;
}

/* --color-ramp's ramp, on the heap (it holds TB_RAMP_MAX entries). */
static tb_status load_ramp(const char *spec, tb_ramp **out, tb_error *err)
{
    tb_ramp *r = malloc(sizeof *r);
    tb_status s = r ? tb_ramp_load(spec, r, err) : tb_fail(err, TB_ENOMEM, "--color-ramp %s: out of memory", spec);
    if (s) free(r);
    *out = s ? NULL : r;
    return s;
}

static tb_status pyramid_of(char *const *dems, int n, const char *out, int tile, int force, FILE *progress,
                            tb_pyramid *p, char *path, size_t path_len, int *reused, tb_pyramid_build_stats *bs,
                            tb_error *err);

/* A file that starts with the pyramid's magic bytes. */
static int is_pyramid_file(const char *path)
{
    unsigned char m[8];
    FILE *f = fopen(path, "rb");
    int yes = f && fread(m, 1, 8, f) == 8 && !memcmp(m, tb_pyramid_magic, 8);
    if (f) fclose(f);
    return yes;
}

/* With --tile-pool, a pyramid file, or a mosaic through its cached pyramid,
 * is read tile by tile (tb_renderer_init_pyramid): the DEM is never held.
 * dem receives its header (no samples). */
static tb_status open_paged(const tb_render_opts *o, tb_pyramid *p, tb_dem *dem, char *name, size_t name_len,
                            tb_error *err)
{
    if (o->band) return tb_fail(err, TB_EUSAGE, "--band %d: %s is read tile by tile, with one band", o->band, o->dem);
    if (o->loader != TB_LOADER_AUTO)
        return tb_fail(err, TB_EUSAGE, "--loader: %s is read tile by tile through a pyramid", o->dem);
    if (o->fill_voids)
        return tb_fail(err, TB_EUSAGE, "--fill-voids fills a DEM in memory, and %s is read tile by tile with "
                       "--tile-pool: fill it first, or leave out --tile-pool", o->dem);
    tb_status s;
    if (is_pyramid_file(o->dem)) {
        s = tb_pyramid_open(o->dem, p, err);
        tb_error why = {0};
        if (!s && !o->quiet && tb_pyramid_stale(p, &why)) fprintf(stderr, "terrabox: note: stale: %s\n", why.msg);
    } else {
        char path[4096];
        int reused = 0;
        tb_pyramid_build_stats bs = {0};
        s = pyramid_of(o->dems, o->ndem, NULL, 0, 0, o->quiet ? NULL : stderr, p, path, sizeof path, &reused, &bs, err);
        if (!s && !o->quiet)
            fprintf(stderr, "terrabox: %s: tiles from the pyramid %s (%s)\n", o->dem, path, reused ? "reused" : "built");
    }
    if (s) return s;
    *dem = p->meta;
    dem->h = NULL;
    snprintf(name, name_len, "%s", o->dem);
    return TB_OK;
}

static int cmd_render(int argc, char **argv)
{
    tb_error err = {0};
    tb_render_opts o;
    if (tb_cli_parse_render(argc, argv, &o, &err)) return fail(&err);
    if (o.help) {
        tb_cli_render_help(stdout);
        return 0;
    }
    /* Outputs are checked before any work, so a bad path fails fast (a
     * --path output directory is made when the frames start). */
    const char *outs[5] = {o.path ? NULL : o.out, o.depth, o.steps, o.shadow, o.ao_out};
    for (int i = 0; i < 5; i++)
        if (outs[i] && tb_check_writable(outs[i], &err)) return fail(&err);
    tb_ramp *ramp = NULL;
    if (o.color_ramp && load_ramp(o.color_ramp, &ramp, &err)) return fail(&err);
    o.params.shade.ramp = ramp;
    tb_path path = {0};
    tb_gpx gpx = {0};
    int is_gpx = o.path && tb_gpx_is_gpx_name(o.path);
    if (o.path && (is_gpx ? tb_gpx_load(o.path, &gpx, &err) : tb_path_load(o.path, &path, &err))) {
        free(ramp);
        return fail(&err);
    }
    if (o.pipe && isatty(fileno(stdout))) {
        tb_fail(&err, TB_EUSAGE, "--pipe writes a y4m video to stdout, which is a terminal: pipe it into ffmpeg");
        tb_path_free(&path);
        tb_gpx_free(&gpx);
        free(ramp);
        return fail(&err);
    }

    tb_dem dem = {0};
    tb_texture texture = {0};
    tb_cl cl = {0};
    tb_renderer r = {0};
    int have_cl = 0, have_r = 0, rc = 0;
    double *ms = NULL;
    uint8_t *rgba = NULL;
    float *depth = NULL;
    uint32_t *steps = NULL;
    char name[1024];
    snprintf(name, sizeof name, "%s", o.dem ? o.dem : "procedural");
    tb_status s;
    tb_pyramid pyr = {0};
    int paged = o.dem && o.params.pool_bytes && (is_mosaic(o.dems, o.ndem) || is_pyramid_file(o.dem));
    if (paged)
        s = open_paged(&o, &pyr, &dem, name, sizeof name, &err);
    else if (o.dem && is_mosaic(o.dems, o.ndem))
        s = o.band ? tb_fail(&err, TB_EUSAGE, "--band %d: %s is a mosaic, which takes single-band tiles", o.band, o.dem)
            : o.loader != TB_LOADER_AUTO ? tb_fail(&err, TB_EUSAGE, "--loader: %s is a mosaic, whose tiles the built-in readers read", o.dem)
            : load_mosaic(o.dems, o.ndem, &dem, name, sizeof name, &err);
    else
        s = o.dem ? tb_dem_load_with(o.dem, o.band, o.loader, &dem, &err) : tb_dem_procedural(1025, 1025, 1, &dem, &err);
    if (!s && !o.dem && o.band > 1) s = tb_fail(&err, TB_EUSAGE, "--band %d: the built-in terrain has one band", o.band);
    if (s) goto done;
    if (dem.note[0] && !o.quiet) fprintf(stderr, "terrabox: %s: %s\n", name, dem.note);
    /* Filled on the host, so the terrain upload and the mipmap see no difference
     * between a filled sample and a read one. */
    tb_fill_report fill = {0};
    if (o.fill_voids) {
        if ((s = tb_dem_fill_voids(&dem, o.fill_radius, o.fill_smooth, &fill, &err))) goto done;
        if (!o.quiet)
            fprintf(stderr, "terrabox: %s: --fill-voids filled %zu of %zu void samples in %.1f ms (%zu left: %zu reach the "
                "DEM's border, %zu are over %d samples from any valid one)\n", name, fill.filled, fill.voids, fill.ms,
                fill.edge + fill.far, fill.edge, fill.far, o.fill_radius);
    }
    double sx = o.has_sx ? o.sx : dem.sx, sy = o.has_sy ? o.sy : dem.sy;
    double sz_file = o.has_sz ? o.sz : dem.sz;
    if (!o.has_sz && o.dem && !dem.scale_from_file) {
        /* No georeferencing: one unit per raw height step would make a needle. */
        sz_file = tb_dem_scale_relief_sz(&dem, sx, sy);
        if (!o.quiet) fprintf(stderr, "terrabox: %s: no georeferencing: scales sx %.6g, sy %.6g, sz %.6g (the relief %g of the "
                "larger horizontal extent; --sx --sy --sz override)\n", name, sx, sy, sz_file, TB_SCALE_RELIEF_FRACTION);
    }
    double sz = sz_file * o.exaggeration;
    /* The file's scales get the bounds the options have: outside them 1/s
     * overflows float32 in the kernels. */
    const double scale[3] = {sx, sy, sz};
    for (int i = 0; i < 3 && !s; i++)
        if (!(scale[i] >= 1e-9 && scale[i] <= 1e12))
            s = tb_fail(&err, TB_EFORMAT, "%s: its %s scale %g is outside [1e-9, 1e12]; give --%s",
                        name, i == 0 ? "x" : i == 1 ? "y" : "z", scale[i],
                        i == 0 ? "sx" : i == 1 ? "sy" : "sz");
    if (s) goto done;
    if ((s = check_heights(&dem, name, sz, &err))) goto done;
    if ((s = place_lonlat(&o, &dem, name, sx, sy, sz, &path, &gpx, is_gpx, &err))) goto done;
    if (o.sun_time && (s = place_sun(&o, &dem, name, sx, sy, &err))) goto done;
    if (o.texture) {
        int resampled = 0;
        if ((s = tb_texture_read(o.texture, &texture, &err))) goto done;
        int tw = texture.w, th = texture.h;
        if ((s = tb_texture_georef_fit(&texture, o.texture, &dem, name, &resampled, &err))) goto done;
        if (resampled && !o.quiet)
            fprintf(stderr, "terrabox: %s: resampled from %dx%d texels onto the DEM's %dx%d samples through both "
                    "georeferencings\n", o.texture, tw, th, dem.width, dem.height);
        o.params.shade.texture = &texture;
    }
    if (!o.has_eye && o.path) {
        tb_path_camera(&path, 0, 1, &o.cam);
    } else if (!o.has_eye) {
        double zmin = isnan(dem.min) ? 0 : dem.min * sz, zmax = isnan(dem.max) ? 0 : dem.max * sz;
        tb_camera_default(&o.cam, (dem.width - 1) * sx, (dem.height - 1) * sy, zmin, zmax);
    }
    tb_view view;
    if ((s = tb_camera_view(&o.cam, &view, &err))) goto done;
    if (o.params.shade.shadows && !(o.params.sun[2] > 0))
        fprintf(stderr, "terrabox: note: the sun is at or below the horizon (altitude %g): everything is in shadow\n",
                o.sun_altitude);
    if (o.device && !strcmp(o.device, "all") && paged) {
        s = tb_fail(&err, TB_EUSAGE, "--device all compares devices on a DEM in memory; leave out --tile-pool");
        goto done;
    }
    if (o.device && !strcmp(o.device, "all")) {
        rc = render_all_devices(&o, &dem, sx, sy, sz, &err);
        goto done;
    }
    if ((s = tb_cl_open(&cl, o.device, &err))) goto done;
    have_cl = 1;
    tb_renderer_opts ropts = tb_renderer_opts_of(&o.params);
    if ((s = paged ? tb_renderer_init_pyramid(&r, &cl, &pyr, sx, sy, sz, &ropts, &err)
                   : tb_renderer_init_with(&r, &cl, &dem, sx, sy, sz, &ropts, &err)))
        goto done;
    have_r = 1;
    if (o.path) {
        tb_flight_opts fo = {.out_dir = o.no_output || o.pipe ? NULL : o.out, .nframes = o.frames, .first = o.first,
                             .last = o.last, .stats = o.stats ? stdout : NULL, .progress = o.quiet ? NULL : stderr,
                             .resume = o.resume, .pipe = o.pipe ? stdout : NULL, .fps = o.fps};
        tb_flight_summary sum;
        if ((s = tb_flight_run(&r, &path, &o.cam, &o.params, &fo, &sum, &err))) goto done;
        if (!o.quiet) fprintf(stderr, "terrabox: %d frames (%s, %s): mean %.2f fps, median %.2f fps, max %.2f fps, min %.2f fps\n",
                sum.frames, tb_method_name(o.params.method), cl.device_name, sum.mean_fps, sum.median_fps,
                sum.max_fps, sum.min_fps);
        if (o.stats) {
            printf("{\"summary\": true, \"device\": ");
            json_string(stdout, cl.device_name);
            printf(", \"method\": \"%s\", \"tau\": %d, \"size\": \"%dx%d\", \"frames\": %d, \"mean_fps\": %.3f, "
                   "\"median_fps\": %.3f, \"max_fps\": %.3f, \"min_fps\": %.3f, \"split_ms\": %.3f, \"raster_ms\": %.3f, "
                   "\"raycast_ms\": %.3f, \"shade_ms\": %.3f, \"shadow_ms\": %.3f, \"ao_ms\": %.3f, \"mipmap_ms\": %.3f, \"peak_rss_mib\": %.1f}\n",
                   tb_method_name(o.params.method), o.params.tau, o.cam.w, o.cam.h, sum.frames, sum.mean_fps,
                   sum.median_fps, sum.max_fps, sum.min_fps, sum.split_ms, sum.raster_ms, sum.raycast_ms,
                   sum.shade_ms, sum.shadow_ms, sum.ao_ms, r.mipmap_ms, peak_rss_mib());
        }
        goto done;
    }

    size_t npix = (size_t)o.cam.w * o.cam.h;
    ms = calloc((size_t)o.frames * 7, sizeof *ms);
    rgba = malloc(npix * 4);
    depth = malloc(npix * sizeof *depth);
    steps = malloc(npix * sizeof *steps);
    if (!ms || !rgba || !depth || !steps) {
        s = tb_fail(&err, TB_ENOMEM, "render: cannot allocate %zu bytes for a %dx%d image", npix * 13, o.cam.w,
                    o.cam.h);
        goto done;
    }
    tb_frame_stats st = {0};
    unsigned tiles_loaded = 0; /* over all frames: the first one loads the most */
    for (int f = 0; f < o.frames && !s; f++) {
        s = tb_renderer_frame(&r, &o.cam, &o.params, &st, &err);
        tiles_loaded += st.tiles_loaded;
        ms[f] = st.frame_ms;
        ms[o.frames + f] = st.split_ms;
        ms[2 * o.frames + f] = st.raster_ms;
        ms[3 * o.frames + f] = st.raycast_ms;
        ms[4 * o.frames + f] = st.shade_ms;
        ms[5 * o.frames + f] = st.shadow_ms;
        ms[6 * o.frames + f] = st.ao_ms;
    }
    if (s || (s = tb_renderer_read(&r, o.out ? rgba : NULL, depth, steps, &err))) goto done;

    if (o.out && (s = tb_write_png_rgba(o.out, o.cam.w, o.cam.h, rgba, &err))) goto done;
    if (o.depth && (s = tb_write_tiff_float(o.depth, o.cam.w, o.cam.h, depth, &err))) goto done;
    if (o.shadow) {
        float *mask = malloc(npix * sizeof *mask);
        s = !mask ? tb_fail(&err, TB_ENOMEM, "render: cannot allocate a %dx%d shadow mask", o.cam.w, o.cam.h)
                  : tb_renderer_read_shadow(&r, mask, &err);
        if (!s) s = tb_write_tiff_float(o.shadow, o.cam.w, o.cam.h, mask, &err);
        free(mask);
        if (s) goto done;
    }
    if (o.ao_out) {
        float *ao = malloc(npix * sizeof *ao);
        s = !ao ? tb_fail(&err, TB_ENOMEM, "render: cannot allocate a %dx%d AO map", o.cam.w, o.cam.h)
                : tb_renderer_read_ao(&r, ao, &err);
        if (!s) s = tb_write_tiff_float(o.ao_out, o.cam.w, o.cam.h, ao, &err);
        free(ao);
        if (s) goto done;
    }
    if (o.steps && tb_is_tiff_name(o.steps)) { /* the counts themselves, for tools (bench/steps.c) */
        float *counts = malloc(npix * sizeof *counts);
        s = !counts ? tb_fail(&err, TB_ENOMEM, "render: cannot allocate a %dx%d steps map", o.cam.w, o.cam.h)
                    : TB_OK;
        for (size_t i = 0; !s && i < npix; i++) counts[i] = (float)steps[i]; /* exact below 2^24 */
        if (!s) s = tb_write_tiff_float(o.steps, o.cam.w, o.cam.h, counts, &err);
        free(counts);
        if (s) goto done;
    } else if (o.steps) {
        tb_heatmap_steps(steps, npix, rgba);
        if ((s = tb_write_png_rgba(o.steps, o.cam.w, o.cam.h, rgba, &err))) goto done;
    }
    if (o.frames > 1 && !o.stats && !o.quiet) {
        /* medians sort their input: take the frame times last */
        double med = median(ms, o.frames);
        fprintf(stderr, "terrabox: %d frames, median %.2f ms per frame (%s, %s)\n", o.frames, med,
                tb_method_name(o.params.method), cl.device_name);
    }
    if (o.stats) {
        double sum = 0;
        uint32_t smax = 0;
        size_t hits = 0;
        for (size_t i = 0; i < npix; i++) {
            sum += steps[i];
            if (steps[i] > smax) smax = steps[i];
            hits += isfinite(depth[i]) != 0;
        }
        size_t dem_bytes, frame_bytes;
        tb_renderer_device_bytes(&r, &dem_bytes, &frame_bytes);
        printf("{\"device\": ");
        json_string(stdout, cl.device_name);
        printf(", \"driver\": ");
        json_string(stdout, cl.driver_version);
        printf(", \"dem\": ");
        json_string(stdout, name);
        printf(", \"dem_size\": \"%dx%d\", \"method\": \"%s\", \"tau\": %d, \"lod_factor\": %g, \"no_lod\": %s, "
               "\"lanes\": %d, \"march_step\": %g, \"size\": \"%dx%d\", \"frames\": %d, \"boxes\": %u, \"raster_boxes\": %u, \"binned\": %u, \"split_passes\": %d, "
               "\"hit_fraction\": %.6f, \"steps_mean\": %.3f, \"steps_max\": %u, \"frame_ms\": %.3f, "
               "\"split_ms\": %.3f, \"raster_ms\": %.3f, \"raycast_ms\": %.3f, \"shade_ms\": %.3f, \"shadow_ms\": %.3f, \"ao_ms\": %.3f, \"ao_rays\": %d, \"mipmap_ms\": %.3f, "
               "\"dem_mib\": %.1f, \"frame_mib\": %.1f, \"heights\": \"%s\", \"peak_rss_mib\": %.1f, \"voids_filled\": %zu, \"voids_left\": %zu, "
               "\"fill_ms\": %.3f, \"tile_pool\": %s, \"tiles_needed\": %u, \"tiles_resident\": %u, \"tiles_loaded\": %u, "
               "\"tiles_loaded_last\": %u, \"tile_load_ms_last\": %.3f, \"tiles_prefetched_last\": %u, "
               "\"lod_exact_below\": %g, \"coarse_share\": %.6f, \"column_reach\": %.6f, \"level0_cast\": %s, \"column\": %s, "
               "\"lip_u\": %.6g, \"lip_v\": %.6g}\n",
               dem.width, dem.height, tb_method_name(o.params.method), o.params.tau, o.params.lod_factor,
               o.params.no_lod ? "true" : "false",
               tb_raycast_lanes(r.cl, o.params.lanes), o.params.march_step, o.cam.w, o.cam.h, o.frames, st.boxes, st.raster_boxes, st.binned, st.split_passes,
               (double)hits / npix, sum / npix, smax, median(ms, o.frames), median(ms + o.frames, o.frames),
               median(ms + 2 * o.frames, o.frames), median(ms + 3 * o.frames, o.frames),
               median(ms + 4 * o.frames, o.frames), median(ms + 5 * o.frames, o.frames),
               median(ms + 6 * o.frames, o.frames), o.params.shade.ao_rays, r.mipmap_ms,
               dem_bytes / 1048576.0, frame_bytes / 1048576.0,
               tb_terrain_format(&r.terrain), peak_rss_mib(), fill.filled, dem.nodata_count, fill.ms,
               r.paged ? "true" : "false", st.tiles_needed, tb_tilepool_resident(&r.tiles), tiles_loaded, st.tiles_loaded,
               st.tile_load_ms, st.tiles_prefetched, o.params.lod_exact_below, st.coarse_share, st.column_reach,
               st.level0_cast ? "true" : "false", st.column ? "true" : "false",
               isfinite(r.terrain.lip_u) ? r.terrain.lip_u : -1.0, isfinite(r.terrain.lip_v) ? r.terrain.lip_v : -1.0);
    }
done:
    if (s) rc = fail(&err);
    /* rc may already hold render_all_devices' status */
    free(ms);
    free(rgba);
    free(depth);
    free(steps);
    if (have_r) tb_renderer_release(&r);
    if (have_cl) tb_cl_close(&cl);
    tb_pyramid_close(&pyr); /* after the renderer, which borrows it */
    tb_dem_free(&dem);
    tb_texture_free(&texture);
    tb_path_free(&path);
    tb_gpx_free(&gpx);
    free(ramp);
    return rc;
}

/* The world box (SCENE.md: x east, y north, sample (0, H-1) at the origin)
 * and, for a geographic DEM, its corners in lon/lat through the mapping
 * --eye-lonlat uses; a projected one's in map units. */
static void print_world_box(const tb_dem *d)
{
    double xe = (d->width - 1) * d->sx, yn = (d->height - 1) * d->sy;
    printf("world box: x 0 to %.10g, y 0 to %.10g (world units at the file's scales; sample row 0 is y %.10g)\n", xe,
           yn, yn);
    if (!d->has_origin) return;
    if (d->geographic) {
        tb_georef g;
        tb_error err = {0};
        tb_georef_from_dem(d, "", "info", d->sx, d->sy, 1, &g, &err);
        double lon[4], lat[4];
        const double cx[4] = {0, xe, 0, xe}, cy[4] = {0, 0, yn, yn};
        for (int i = 0; i < 4; i++) tb_georef_to_lonlat(&g, cx[i], cy[i], &lon[i], &lat[i]);
        printf("world box in lon/lat: (x 0, y 0) = lon %.10g, lat %.10g (south-west); (%.10g, %.10g) = lon %.10g, "
               "lat %.10g (north-east); sample centres, degrees\n", lon[0], lat[0], xe, yn, lon[3], lat[3]);
    } else {
        printf("world box in map units: (x 0, y 0) = %.10g, %.10g (south-west); (%.10g, %.10g) = %.10g, %.10g "
               "(north-east); sample centres\n", d->x0, d->y0 - (d->height - 1) * d->dy, xe, yn,
               d->x0 + (d->width - 1) * d->dx, d->y0);
    }
}

/* info on several DEMs or a directory: the mosaic's placement, from the headers. */
static int info_mosaic(char *const *dems, int n)
{
    tb_error err = {0};
    tb_mosaic m;
    if (open_mosaic(dems, n, &m, &err)) return fail(&err);
    int wlo = m.tiles[0].width, whi = wlo, hlo = m.tiles[0].height, hhi = hlo;
    for (int i = 1; i < m.count; i++) {
        const tb_mosaic_tile *t = &m.tiles[i];
        if (t->width < wlo) wlo = t->width;
        if (t->width > whi) whi = t->width;
        if (t->height < hlo) hlo = t->height;
        if (t->height > hhi) hhi = t->height;
    }
    printf("mosaic: %s\nformat: %s\n", m.name, m.format);
    if (wlo == whi && hlo == hhi) printf("tiles: %d, %d x %d samples each\n", m.count, wlo, hlo);
    else printf("tiles: %d, %d..%d x %d..%d samples\n", m.count, wlo, whi, hlo, hhi);
    printf("size: %d x %d\nsamples: %s\n", m.width, m.height, m.sample_type);
    if (m.geographic)
        printf("extent: longitude %.10g to %.10g, latitude %.10g to %.10g (degrees, outer sample centres)\n",
               m.west, m.east, m.south, m.north);
    else
        printf("extent: x %.10g to %.10g, y %.10g to %.10g (map units, outer sample centres)\n", m.west, m.east,
               m.south, m.north);
    if (m.squares) printf("missing tiles: %d of %d squares\n", m.squares - m.count, m.squares);
    printf("voids: %llu samples no tile covers\n", (unsigned long long)m.void_samples);
    printf("scale: sx %.6g, sy %.6g, sz %.6g (from the tiles%s)\n", m.sx, m.sy, m.sz,
           m.geographic ? ", east-west at the centre latitude" : "");
    tb_dem head = {0};
    tb_mosaic_describe(&m, &head);
    print_world_box(&head);
    if (m.has_nodata) printf("nodata: %g\n", m.nodata);
    else printf("nodata: none\n");
    tb_mosaic_close(&m);
    return 0;
}

static int cmd_info(int argc, char **argv)
{
    if (argc == 2 && (!strcmp(argv[1], "--help") || !strcmp(argv[1], "-h"))) {
        puts("usage: terrabox info [--loader auto|builtin|gdal] DEM\n       terrabox info DEM... | DIR\n\n"
             "Prints the DEM's size, sample type, scale and nodata value from its header,\n"
             "without decoding the samples (--loader as for render), and its world box\n"
             "(SCENE.md) with the box's corners in lon/lat (geographic DEMs, the mapping\n"
             "render --eye-lonlat uses) or map units (projected ones). Several DEMs, or a\n"
             "directory (its *.hgt, *.tif and *.tiff files), are described as the mosaic\n"
             "`render` makes of them: the tile count and size, the mosaic's size in samples,\n"
             "its extent, missing tiles and voids, scale.");
        return 0;
    }
    tb_error err = {0};
    tb_dem_loader loader = TB_LOADER_AUTO;
    if (argc >= 3 && !strcmp(argv[1], "--loader")) {
        if (tb_dem_loader_parse(argv[2], &loader, &err)) return fail(&err);
        argv += 2;
        argc -= 2;
    }
    if (argc < 2) {
        tb_fail(&err, TB_EUSAGE, "info takes a DEM, several DEMs or a directory (see terrabox info --help)");
        return fail(&err);
    }
    for (int i = 1; i < argc; i++)
        if (argv[i][0] == '-') {
            tb_fail(&err, TB_EUSAGE, "info: unknown option '%s' (see terrabox info --help)", argv[i]);
            return fail(&err);
        }
    if (is_mosaic(argv + 1, argc - 1)) {
        if (loader != TB_LOADER_AUTO) {
            tb_fail(&err, TB_EUSAGE, "--loader: a mosaic's tiles are read by the built-in readers");
            return fail(&err);
        }
        return info_mosaic(argv + 1, argc - 1);
    }
    tb_dem_info info = {0};
    if (tb_dem_info_with(argv[1], loader, &info, &err)) return fail(&err);
    printf("file: %s\nformat: %s\nsize: %d x %d\nsamples: %s\n", argv[1], info.format, info.width, info.height,
           info.sample_type);
    printf("scale: sx %.6g, sy %.6g, sz %.6g (%s)\n", info.sx, info.sy, info.sz,
           info.scale_from_file ? "from the file"
           : "none in the file: render takes sx = sy = 1 and an sz from the relief, or --sx --sy --sz");
    print_world_box(&info);
    if (info.bands > 1) printf("bands: %d (render one with --band N)\n", info.bands);
    if (info.has_nodata) printf("nodata: %g\n", info.nodata);
    else printf("nodata: none\n");
    tb_dem_free(&info);
    return 0;
}

/* The pyramid of a DEM or a mosaic, open in *p: the file out (NULL: the
 * cache's, into path) reused when it matches its sources and tile size and
 * force is not set, else built (progress to progress, or NULL). path
 * receives the file's name; *reused and *bs say what happened. */
static tb_status pyramid_of(char *const *dems, int n, const char *out, int tile, int force, FILE *progress,
                            tb_pyramid *p, char *path, size_t path_len, int *reused, tb_pyramid_build_stats *bs,
                            tb_error *err)
{
    tb_mosaic m = {0};
    tb_pyramid_source src = {0};
    tb_status s;
    *reused = 0;
    memset(p, 0, sizeof *p);
    if (is_mosaic(dems, n)) {
        s = open_mosaic(dems, n, &m, err);
        if (!s) s = tb_pyramid_source_mosaic(&src, &m, err);
    } else {
        s = tb_pyramid_source_file(&src, dems[0], err);
    }
    int have_src = !s;
    if (!s && !out && !(s = tb_pyramid_cache_path(&src, tile, path, path_len, err))) out = path;
    if (!s && out != path) snprintf(path, path_len, "%s", out);
    if (!s && !force && access(out, F_OK) == 0) {
        tb_error why = {0};
        if (tb_pyramid_open(out, p, &why) == TB_OK && tb_pyramid_matches(p, &src, tile)) *reused = 1;
        else if (progress) fprintf(progress, "terrabox: %s: %s; rebuilding\n", out,
                                   why.msg[0] ? why.msg : "built from other or changed sources, or another tile size");
        if (!*reused) tb_pyramid_close(p);
    }
    if (!s && !*reused) {
        if (!(s = tb_check_writable(out, err))) s = tb_pyramid_build(&src, out, tile, progress, bs, err);
        if (!s) s = tb_pyramid_open(out, p, err);
    }
    if (have_src) tb_pyramid_source_free(&src);
    tb_mosaic_close(&m);
    return s;
}

static void pyramid_help(FILE *out)
{
    fputs("usage: terrabox pyramid [-o FILE] [--tile T] [--force] DEM... | DIR\n"
          "\n"
          "Builds the tiled multi-resolution pyramid (docs/PYRAMID.md) of a DEM, or of\n"
          "the mosaic of several DEMs or of a directory (as render makes it), and prints\n"
          "its path, size, levels, tiles, build time and throughput. A mosaic is read a\n"
          "band of tile rows at a time (one DEM file is read whole). An existing file\n"
          "built from the same files, unchanged since (sizes and modification times),\n"
          "with the same tile size, is reused. `terrabox render FILE` renders its level 0.\n"
          "  -o FILE      the pyramid file (default: $XDG_CACHE_HOME/terrabox/ or\n"
          "               ~/.cache/terrabox/, named by a hash of the sources' paths)\n"
          "  --tile T     cells per tile side, 1..4096 (default 256)\n"
          "  --force      build even when an up-to-date file exists\n",
          out);
}

static int cmd_pyramid(int argc, char **argv)
{
    tb_error err = {0};
    const char *out = NULL;
    int tile = 0, force = 0, n = 0;
    char **dems = calloc((size_t)argc, sizeof *dems);
    if (!dems) return fail((tb_fail(&err, TB_ENOMEM, "pyramid: cannot allocate"), &err));
    tb_status s = TB_OK;
    for (int i = 1; i < argc && !s; i++) {
        const char *a = argv[i];
        if (!strcmp(a, "--help") || !strcmp(a, "-h")) {
            pyramid_help(stdout);
            free(dems);
            return 0;
        } else if (!strcmp(a, "-o") || !strcmp(a, "--tile")) {
            if (i + 1 >= argc) s = tb_fail(&err, TB_EUSAGE, "%s needs a value", a);
            else if (a[1] == 'o') out = argv[++i];
            else {
                char *end;
                long v = strtol(argv[++i], &end, 10);
                if (*end || end == argv[i] || v < 1 || v > TB_PYRAMID_TILE_MAX)
                    s = tb_fail(&err, TB_EUSAGE, "--tile: '%s' is not an integer in 1..%d", argv[i], TB_PYRAMID_TILE_MAX);
                tile = (int)v;
            }
        } else if (!strcmp(a, "--force")) {
            force = 1;
        } else if (a[0] == '-') {
            s = tb_fail(&err, TB_EUSAGE, "pyramid: unknown option '%s' (see terrabox pyramid --help)", a);
        } else {
            dems[n++] = argv[i];
        }
    }
    if (!s && n == 0) s = tb_fail(&err, TB_EUSAGE, "pyramid takes a DEM, several DEMs or a directory (see terrabox pyramid --help)");
    if (s) {
        free(dems);
        return fail(&err);
    }
    tb_pyramid p = {0};
    char cache[4096];
    int reused = 0;
    tb_pyramid_build_stats bs = {0};
    if (!s) s = pyramid_of(dems, n, out, tile, force, stderr, &p, cache, sizeof cache, &reused, &bs, &err);
    if (!s) out = cache;
    if (!s) {
        const tb_pyramid_level *top = &p.levels[p.nlevels - 1];
        printf("pyramid: %s\n", out);
        if (reused) printf("reused: up to date with its %d source file%s\n", p.nfiles, p.nfiles == 1 ? "" : "s");
        else printf("built: %.2f s, %.1f M samples/s (%llu samples)\n", bs.seconds,
                    bs.seconds > 0 ? bs.samples / bs.seconds / 1e6 : 0, (unsigned long long)bs.samples);
        printf("size: %zu bytes (%.1f MiB)\nlevels: %d (%d x %d to %d x %d)\ntiles: %llu (%d x %d cells each)\n",
               p.map_bytes, p.map_bytes / 1048576.0, p.nlevels, p.width, p.height, top->width, top->height,
               (unsigned long long)p.ntiles, p.tile_size, p.tile_size);
    }
    tb_pyramid_close(&p);
    free(dems);
    return s ? fail(&err) : 0;
}

static int cmd_devices(int argc, char **argv)
{
    if (argc >= 2 && (!strcmp(argv[1], "--help") || !strcmp(argv[1], "-h"))) {
        puts("usage: terrabox devices\n\nLists every OpenCL platform and device; `render --device N` takes the index.");
        return 0;
    }
    tb_error err = {0};
    if (argc != 1) {
        tb_fail(&err, TB_EUSAGE, "devices takes no arguments");
        return fail(&err);
    }
    if (tb_cl_list(stdout, &err)) return fail(&err);
    return 0;
}

int main(int argc, char **argv)
{
    if (argc < 2) {
        usage(stderr);
        return 2;
    }
    const char *cmd = argv[1];
    if (!strcmp(cmd, "render")) return cmd_render(argc - 1, argv + 1);
    if (!strcmp(cmd, "info")) return cmd_info(argc - 1, argv + 1);
    if (!strcmp(cmd, "devices")) return cmd_devices(argc - 1, argv + 1);
    if (!strcmp(cmd, "pyramid")) return cmd_pyramid(argc - 1, argv + 1);
    if (!strcmp(cmd, "version") || !strcmp(cmd, "--version")) {
        const char *gdal = tb_dem_gdal_version();
        printf("terrabox %s\nloaders: TIFF, PNG, SRTM .hgt; GDAL %s\n", TERRABOX_VERSION,
               gdal ? gdal : "not built (install libgdal-dev and rebuild)");
        return 0;
    }
    if (!strcmp(cmd, "--help") || !strcmp(cmd, "-h") || !strcmp(cmd, "help")) {
        usage(stdout);
        return 0;
    }
    fprintf(stderr, "terrabox: unknown command '%s'\n", cmd);
    usage(stderr);
    return 2;
}
