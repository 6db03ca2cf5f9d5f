#define _POSIX_C_SOURCE 200809L
#include "benchlib.h"

#include <getopt.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

static void die(const tb_error *err)
{
    fprintf(stderr, "bench: %s\n", err->msg);
    exit(tb_status_exit_code(err->status));
}

void bl_parse(int argc, char **argv, const char *name, bl_opts *o)
{
    static char out[256];
    static char dem[1024];
    const char *data = getenv("TERRABOX_DATA");
    snprintf(dem, sizeof dem, "%s/derived/sierra_4096.tif", data && *data ? data : TB_SOURCE_DIR "/../shared/data");
    snprintf(out, sizeof out, "%s/bench/%s", TB_SOURCE_DIR, name);
    *o = (bl_opts){.dem = dem, .view = "low", .w = 1600, .h = 900, .rounds = 3, .frames = 3, .out = out};
    tb_error err = {0};
    if (bl_views_scale(&o->sx, &o->sy, &o->sz, &err)) die(&err);
    double sx = o->sx, sy = o->sy, sz = o->sz;
    char names[256];
    bl_view_names("|", names, sizeof names);
    static const struct option opts[] = {{"dem", 1, 0, 'd'},    {"sx", 1, 0, 'x'},    {"sy", 1, 0, 'y'},
                                         {"sz", 1, 0, 'z'},     {"view", 1, 0, 'v'},  {"size", 1, 0, 's'},
                                         {"rounds", 1, 0, 'r'}, {"frames", 1, 0, 'f'}, {"out", 1, 0, 'o'},
                                         {"device", 1, 0, 'D'}, {"help", 0, 0, 'h'},  {0, 0, 0, 0}};
    int c, help = 0;
    while ((c = getopt_long(argc, argv, "h", opts, NULL)) != -1) {
        switch (c) {
        case 'h': help = 1; goto usage;
        case 'd': o->dem = optarg; break;
        case 'x': o->sx = atof(optarg); break;
        case 'y': o->sy = atof(optarg); break;
        case 'z': o->sz = atof(optarg); break;
        case 'v': o->view = optarg; break;
        case 's':
            if (sscanf(optarg, "%dx%d", &o->w, &o->h) != 2 || o->w < 1 || o->h < 1) goto usage;
            break;
        case 'r': o->rounds = atoi(optarg); break;
        case 'f': o->frames = atoi(optarg); break;
        case 'o': o->out = optarg; break;
        case 'D': o->device = optarg; break;
        default: goto usage;
        }
    }
    if (o->rounds < 1 || o->frames < 1 || !(o->sx > 0 && o->sy > 0 && o->sz > 0) || optind != argc) goto usage;
    tb_camera cam;
    if (bl_view_named(o->view, &cam, &err)) {
        fprintf(stderr, "%s: %s\n", name, err.msg);
        goto usage;
    }
    return;
usage:
    fprintf(help ? stdout : stderr,
            "usage: %s [--dem FILE --sx S --sy S --sz S] [--view %s] [--size WxH]\n"
            "       [--rounds R] [--frames F] [--out PREFIX] [--device N|NAME]\n"
            "Defaults: the paper DEM (derived/sierra_4096.tif in $TERRABOX_DATA or ../shared/data),\n"
            "its scales %g, %g, %g, view low, 1600x900, 3 rounds of 3 frames, out bench/%s.\n"
            "The views and scales are bench/views.txt's (compiled in).\n",
            argv[0], names, sx, sy, sz, name);
    exit(help ? 0 : 2);
}

void bl_start(int argc, char **argv, const char *name, bl_bench *b)
{
    tb_error err = {0};
    bl_parse(argc, argv, name, &b->o);
    if (tb_dem_load(b->o.dem, &b->dem, &err) || tb_cl_open(&b->cl, b->o.device, &err) ||
        tb_renderer_init(&b->r, &b->cl, &b->dem, b->o.sx, b->o.sy, b->o.sz, &err))
        die(&err);
    b->cam = bl_view(&b->o);
}

void bl_finish(bl_bench *b)
{
    tb_renderer_release(&b->r);
    tb_cl_close(&b->cl);
    tb_dem_free(&b->dem);
}

tb_camera bl_view(const bl_opts *o)
{
    tb_camera c = {.w = o->w, .h = o->h};
    tb_error err = {0};
    if (bl_view_named(o->view, &c, &err)) die(&err);
    return c;
}

static int cmp_d(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

double bl_median(double *v, int n)
{
    qsort(v, (size_t)n, sizeof *v, cmp_d);
    return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

int bl_depth_errors(const float *depth, const float *ref, size_t n, bl_errors *e)
{
    double *rel = malloc((n ? n : 1) * sizeof *rel);
    if (!rel) return -1;
    size_t wrong = 0, both = 0, bad = 0;
    for (size_t i = 0; i < n; i++) {
        int ha = isfinite(depth[i]), hb = isfinite(ref[i]);
        if (ha != hb) {
            wrong++;
            bad++;
        } else if (ha) {
            double r = fabs((double)depth[i] - ref[i]) / ref[i];
            rel[both++] = r;
            bad += r > 1e-3;
        }
    }
    qsort(rel, both, sizeof *rel, cmp_d);
    *e = (bl_errors){.wrong = n ? (double)wrong / n : 0, .bad = n ? (double)bad / n : 0,
                     .med_rel = both ? rel[both / 2] : 0, .p99_rel = both ? rel[(size_t)(0.99 * (both - 1))] : 0,
                     .max_rel = both ? rel[both - 1] : 0};
    free(rel);
    return 0;
}

double bl_time(tb_renderer *r, const tb_camera *cam, const tb_render_params *p, int frames, tb_frame_stats *last)
{
    tb_error err = {0};
    double ms[256];
    if (frames > 256) frames = 256;
    for (int f = 0; f < frames; f++) {
        if (tb_renderer_frame(r, cam, p, last, &err)) die(&err);
        ms[f] = last->frame_ms;
    }
    return bl_median(ms, frames);
}

void bl_read(tb_renderer *r, uint8_t *rgba, float *depth, uint32_t *steps)
{
    tb_error err = {0};
    if (tb_renderer_read(r, rgba, depth, steps, &err)) die(&err);
}

void bl_header(FILE *f, const char *name, const bl_opts *o, const tb_cl *cl)
{
    char date[32];
    time_t now = time(NULL);
    strftime(date, sizeof date, "%Y-%m-%d", gmtime(&now));
    fprintf(f, "# %s, %s, device %s, driver %s (%s)\n# DEM %s (sx %g sy %g sz %g), view %s, %dx%d, %d rounds x %d frames\n",
            name, date, cl->device_name, cl->driver_version, cl->platform_name, o->dem, o->sx, o->sy, o->sz,
            o->view, o->w, o->h, o->rounds, o->frames);
}

FILE *bl_open_csv(const bl_bench *b, const char *name, char *path, size_t path_n)
{
    snprintf(path, path_n, "%s_%s.csv", b->o.out, b->o.view);
    FILE *csv = fopen(path, "w");
    if (!csv) {
        perror(path);
        exit(1);
    }
    bl_header(stdout, name, &b->o, &b->cl);
    bl_header(csv, name, &b->o, &b->cl);
    return csv;
}
