#define _POSIX_C_SOURCE 200809L
#include "ramp.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

/* Built-in ramps, in the file format so that they go through the one
 * parser. terrain is the shade stage's fixed ramp as fractions of 255
 * (kernels/shade.cl tb_ramp), so it looks like the default image. */
static const struct {
    const char *name, *text;
} BUILTIN[] = {
    {"terrain", "0% 58.65 96.9 43.35\n40% 122.4 107.1 71.4\n75% 140.25 135.15 127.5\n100% 242.25 242.25 247.35\n"},
    {"gray", "0% 0 0 0\n100% 255 255 255\n"},
    /* Hypsometric tints (greens, yellow, browns, grey, snow) over the range. */
    {"elevation", "0% 0 97 71\n10% 16 122 47\n25% 232 215 125\n50% 161 67 0\n75% 130 30 30\n"
                  "90% 110 110 110\n100% 255 255 255\n"},
    /* In metres: sea floor in blues to a shore at 0, then land; for DEMs
     * with bathymetry (heights below 0). */
    {"bathy", "-6000 8 29 88\n-2000 37 52 148\n-200 65 182 196\n0 170 220 230\n0 60 130 60\n"
              "1000 180 160 100\n3000 150 120 90\n5000 255 255 255\n"},
};
enum { NBUILTIN = sizeof BUILTIN / sizeof BUILTIN[0] };

/* GDAL's colour names (gcore's GDALFindNamedColor, the GRASS table gdaldem
 * color-relief reads; matched without regard to case), its fractions times
 * 255 truncated as GDAL does (0.75 -> 191, 0.5 -> 127, 0.25 -> 63). Fuchsia,
 * which GDAL lacks, is CSS's name for magenta. */
static const struct {
    const char *name;
    unsigned char rgb[3];
} COLOURS[] = {
    {"white", {255, 255, 255}}, {"black", {0, 0, 0}},       {"red", {255, 0, 0}},        {"green", {0, 255, 0}},
    {"blue", {0, 0, 255}},      {"yellow", {255, 255, 0}},  {"magenta", {255, 0, 255}},  {"cyan", {0, 255, 255}},
    {"aqua", {0, 191, 191}},    {"grey", {191, 191, 191}},  {"gray", {191, 191, 191}},   {"orange", {255, 127, 0}},
    {"brown", {191, 127, 63}},  {"purple", {127, 0, 255}},  {"violet", {127, 0, 255}},   {"indigo", {0, 127, 255}},
    {"fuchsia", {255, 0, 255}},
};

const char *tb_ramp_colour_names(void)
{
    return "white, black, red, green, blue, yellow, magenta, cyan, aqua, grey, gray, orange, brown, purple, violet, "
           "indigo, fuchsia";
}

int tb_ramp_colour_lookup(const char *name, double rgb[3])
{
    for (size_t i = 0; i < sizeof COLOURS / sizeof COLOURS[0]; i++)
        if (!strcasecmp(name, COLOURS[i].name)) {
            for (int k = 0; k < 3; k++) rgb[k] = COLOURS[i].rgb[k];
            return 1;
        }
    rgb[0] = rgb[1] = rgb[2] = 0;
    return 0;
}

tb_status tb_ramp_mode_parse(const char *name, tb_ramp_mode *mode, tb_error *err)
{
    static const char *const NAMES[] = {"interpolate", "exact", "nearest"};
    for (int i = 0; i < 3; i++)
        if (!strcmp(name, NAMES[i])) {
            *mode = (tb_ramp_mode)i;
            return TB_OK;
        }
    return tb_fail(err, TB_EUSAGE, "--color-mode: '%s' is not interpolate, exact or nearest", name);
}

const char *tb_ramp_builtin_names(void)
{
    return "terrain, gray, elevation, bathy";
}

/* A number filling all of tok (a trailing '%' when pct is not NULL). */
static int parse_number(const char *tok, double *v, int *pct)
{
    char *end;
    errno = 0;
    *v = strtod(tok, &end);
    if (end == tok || errno == ERANGE || !isfinite(*v)) return 0;
    if (pct) *pct = *end == '%';
    if (pct && *pct) end++;
    return *end == '\0';
}

/* One line into r (a blank or comment line adds nothing); the reason it is
 * malformed in why (a static string, or for an unknown colour name the text
 * put in whybuf). */
static int parse_line(char *line, tb_ramp *r, const char **why, char *whybuf, size_t nwhy)
{
    char *hash = strchr(line, '#');
    if (hash) *hash = '\0';
    char *tok[5];
    int nt = 0;
    /* ':' as gdaldem takes it, for GRASS's R:G:B. */
    for (char *save = NULL, *t = strtok_r(line, " \t\r\n,:", &save); t; t = strtok_r(NULL, " \t\r\n,:", &save)) {
        if (nt == 5) return *why = "more than 5 fields (elevation R G B [A])", 0;
        tok[nt++] = t;
    }
    if (nt == 0) return 1;
    double rgba[4], v;
    int named = nt >= 2 && nt <= 3 && !parse_number(tok[1], &v, NULL);
    if (named && !tb_ramp_colour_lookup(tok[1], rgba)) {
        snprintf(whybuf, nwhy, "unknown colour name '%.64s' (known: %s)", tok[1], tb_ramp_colour_names());
        return *why = whybuf, 0;
    }
    if (!named && nt < 4) return *why = "fewer than 4 fields (elevation R G B [A], or elevation NAME [A])", 0;
    for (int k = named ? 2 : 1; k < nt; k++) {
        double *c = &rgba[named ? 3 : k - 1]; /* after a name, only alpha */
        if (!parse_number(tok[k], c, NULL) || *c < 0 || *c > 255)
            return *why = "a colour component is not a number in [0, 255]", 0;
    }
    if (!strcmp(tok[0], "nv")) {
        r->has_nv = 1;
        memcpy(r->nv, rgba, sizeof r->nv);
        return 1;
    }
    tb_ramp_entry e = {0};
    if (!parse_number(tok[0], &e.z, &e.percent)) return *why = "the elevation is not a number, N% or nv", 0;
    if (!(fabs(e.z) <= 1e12)) return *why = "the elevation is outside [-1e12, 1e12] (world heights' bound)", 0;
    if (r->n == TB_RAMP_MAX) return *why = "more than 256 entries", 0;
    memcpy(e.rgb, rgba, sizeof e.rgb); /* alpha is read and not used: the image is opaque */
    r->e[r->n++] = e;
    return 1;
}

/* Parses a whole ramp text; name is what errors call it. */
static tb_status parse_stream(FILE *f, const char *name, tb_ramp *r, tb_error *err)
{
    memset(r, 0, sizeof *r);
    char *line = NULL;
    size_t cap = 0;
    long lineno = 0;
    tb_status s = TB_OK;
    ssize_t len;
    while (!s && (len = getline(&line, &cap, f)) != -1) {
        lineno++;
        const char *why = NULL;
        char whybuf[512];
        if ((size_t)len != strlen(line)) why = "a NUL byte: not a text file";
        else if (len > 4096) why = "longer than 4096 characters";
        else parse_line(line, r, &why, whybuf, sizeof whybuf);
        if (why) s = tb_fail(err, TB_EFORMAT, "%s:%ld: %s", name, lineno, why);
    }
    free(line);
    if (!s && ferror(f)) s = tb_fail(err, TB_EIO, "%s: read error: %s", name, strerror(errno));
    if (!s && r->n == 0) s = tb_fail(err, TB_EFORMAT, "%s: no colour entries (elevation R G B [A])", name);
    return s;
}

tb_status tb_ramp_read(const char *path, tb_ramp *r, tb_error *err)
{
    FILE *f = fopen(path, "r");
    if (!f) return tb_fail(err, TB_EIO, "%s: cannot open colour ramp: %s", path, strerror(errno));
    tb_status s = parse_stream(f, path, r, err);
    fclose(f);
    return s;
}

tb_status tb_ramp_load(const char *spec, tb_ramp *r, tb_error *err)
{
    for (int i = 0; i < NBUILTIN; i++)
        if (!strcmp(spec, BUILTIN[i].name)) {
            FILE *f = fmemopen((void *)BUILTIN[i].text, strlen(BUILTIN[i].text), "r");
            if (!f) return tb_fail(err, TB_ENOMEM, "--color-ramp %s: cannot open the built-in ramp", spec);
            tb_status s = parse_stream(f, spec, r, err);
            fclose(f);
            return s;
        }
    FILE *f = fopen(spec, "r");
    if (!f && !strpbrk(spec, "/.") && errno == ENOENT)
        return tb_fail(err, TB_EUSAGE, "--color-ramp: '%s' is neither a file nor a built-in ramp (%s)", spec,
                       tb_ramp_builtin_names());
    if (f) fclose(f);
    return tb_ramp_read(spec, r, err);
}

void tb_ramp_resolve(const tb_ramp *r, double zmin, double zmax, double *z, double (*rgb)[3])
{
    /* Insertion sort: stable, and n is small. */
    for (int i = 0; i < r->n; i++) {
        const tb_ramp_entry *e = &r->e[i];
        double zi = e->percent ? zmin + e->z / 100 * (zmax - zmin) : e->z;
        int j = i;
        for (; j > 0 && z[j - 1] > zi; j--) {
            z[j] = z[j - 1];
            memcpy(rgb[j], rgb[j - 1], sizeof rgb[j]);
        }
        z[j] = zi;
        for (int k = 0; k < 3; k++) rgb[j][k] = e->rgb[k] / 255;
    }
}
