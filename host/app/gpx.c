/* GPX track points, and the camera path that flies along them (gpx.h). */
#define _POSIX_C_SOURCE 200809L
#include "gpx.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

#define GPX_MAX_POINTS 10000000

int tb_gpx_is_gpx_name(const char *file)
{
    size_t n = strlen(file);
    return n >= 4 && strcasecmp(file + n - 4, ".gpx") == 0;
}

typedef struct scan {
    const char *text, *end, *name;
    tb_error *err;
    const char *mark; /* a place whose line is known, so that counting */
    long mark_line;   /* lines for every point stays linear in the file */
} scan;

static long line_at(scan *sc, const char *p)
{
    if (!sc->mark || p < sc->mark) {
        sc->mark = sc->text;
        sc->mark_line = 1;
    }
    for (const char *q = sc->mark; q < p; q++) sc->mark_line += *q == '\n';
    sc->mark = p;
    return sc->mark_line;
}

/* "abc" as the message shows it: at most 24 printable characters. */
static void quote(const char *s, size_t n, char *buf, size_t size)
{
    size_t i = 0;
    for (; i < n && i < 24 && i + 4 < size; i++) buf[i] = (s[i] >= 0x20 && s[i] < 0x7f) ? s[i] : '?';
    if (i < n) memcpy(buf + i, "...", 3), i += 3;
    buf[i] = '\0';
}

/* A number that fills s[0..n) exactly (blanks around it allowed). */
static int number(const char *s, size_t n, double *v)
{
    char buf[64];
    while (n && strchr(" \t\r\n", *s)) s++, n--;
    while (n && strchr(" \t\r\n", s[n - 1])) n--;
    if (n == 0 || n >= sizeof buf) return 0;
    memcpy(buf, s, n);
    buf[n] = '\0';
    char *e;
    errno = 0;
    *v = strtod(buf, &e);
    return *e == '\0' && isfinite(*v);
}

/* The value of attribute `attr` within the tag [tag, close): 1 found (val,
 * vlen set), 0 absent, -1 malformed (no quote). */
static int attribute(const char *tag, const char *close, const char *attr, const char **val, size_t *vlen)
{
    size_t an = strlen(attr);
    for (const char *p = tag; p + an < close; p++) {
        if (strncmp(p, attr, an) || !strchr(" \t\r\n", p[-1])) continue;
        const char *q = p + an;
        while (q < close && strchr(" \t\r\n", *q)) q++;
        if (q >= close || *q != '=') continue; /* latitude="..": another attribute */
        q++;
        while (q < close && strchr(" \t\r\n", *q)) q++;
        if (q >= close || (*q != '"' && *q != '\'')) return -1;
        const char *e = memchr(q + 1, *q, (size_t)(close - q - 1));
        if (!e) return -1;
        *val = q + 1;
        *vlen = (size_t)(e - q - 1);
        return 1;
    }
    return 0;
}

static tb_status coordinate(scan *sc, const char *tag, const char *close, const char *attr, double *v)
{
    const char *val;
    size_t n;
    int a = attribute(tag, close, attr, &val, &n);
    char q[40];
    if (a == 0)
        return tb_fail(sc->err, TB_EFORMAT, "%s:%ld: trkpt without a %s attribute", sc->name, line_at(sc, tag), attr);
    if (a < 0)
        return tb_fail(sc->err, TB_EFORMAT, "%s:%ld: trkpt: %s= has no quoted value", sc->name, line_at(sc, tag), attr);
    if (!number(val, n, v))
        return (quote(val, n, q, sizeof q),
                tb_fail(sc->err, TB_EFORMAT, "%s:%ld: trkpt %s: not a number: '%s'", sc->name, line_at(sc, val), attr, q));
    double lim = attr[1] == 'a' ? 90 : 360; /* lat, lon */
    if (fabs(*v) > lim)
        return tb_fail(sc->err, TB_EFORMAT, "%s:%ld: trkpt %s %g is outside [-%g, %g]", sc->name, line_at(sc, val),
                       attr, *v, lim, lim);
    return TB_OK;
}

static const char *find(const char *p, const char *end, const char *s)
{
    size_t n = strlen(s);
    for (; p + n <= end; p++)
        if (*p == *s && !memcmp(p, s, n)) return p;
    return NULL;
}

/* One <trkpt ...> at tag (just past "<trkpt"); *next is where scanning goes on. */
static tb_status point(scan *sc, const char *tag, tb_gpx_point *pt, const char **next)
{
    const char *close = memchr(tag, '>', (size_t)(sc->end - tag));
    if (!close)
        return tb_fail(sc->err, TB_EFORMAT, "%s:%ld: <trkpt tag without its '>'", sc->name, line_at(sc, tag));
    tb_status st = coordinate(sc, tag, close, "lat", &pt->lat);
    if (!st) st = coordinate(sc, tag, close, "lon", &pt->lon);
    if (st) return st;
    pt->has_ele = 0;
    pt->line = line_at(sc, tag);
    *next = close + 1;
    if (close[-1] == '/') return TB_OK; /* <trkpt .../>: no children */
    const char *stop = find(close, sc->end, "</trkpt");
    if (!stop)
        return tb_fail(sc->err, TB_EFORMAT, "%s:%ld: <trkpt> without its </trkpt>", sc->name, pt->line);
    const char *ele = find(close, stop, "<ele>");
    if (ele) {
        const char *v = ele + 5, *ve = find(v, stop, "</ele>");
        char q[40];
        if (!ve) return tb_fail(sc->err, TB_EFORMAT, "%s:%ld: <ele> without its </ele>", sc->name, line_at(sc, ele));
        if (!number(v, (size_t)(ve - v), &pt->ele))
            return (quote(v, (size_t)(ve - v), q, sizeof q),
                    tb_fail(sc->err, TB_EFORMAT, "%s:%ld: ele: not a number: '%s'", sc->name, line_at(sc, v), q));
        if (fabs(pt->ele) > 1e7)
            return tb_fail(sc->err, TB_EFORMAT, "%s:%ld: ele %g m is outside [-1e7, 1e7]", sc->name, line_at(sc, v),
                           pt->ele);
        pt->has_ele = 1;
    }
    *next = stop + 7;
    return TB_OK;
}

tb_status tb_gpx_parse(const char *text, size_t len, const char *name, tb_gpx *gpx, tb_error *err)
{
    memset(gpx, 0, sizeof *gpx);
    scan sc = {text, text + len, name ? name : "gpx", err, NULL, 0};
    const char *nul = memchr(text, '\0', len);
    if (nul) return tb_fail(err, TB_EFORMAT, "%s:%ld: NUL byte (not a text file?)", sc.name, line_at(&sc, nul));
    int cap = 0;
    tb_status st = TB_OK;
    for (const char *p = text; !st && (p = memchr(p, '<', (size_t)(sc.end - p))) != NULL;) {
        if (sc.end - p >= 4 && !memcmp(p, "<!--", 4)) { /* a commented-out point is no point */
            const char *e = find(p + 4, sc.end, "-->");
            if (!e) st = tb_fail(err, TB_EFORMAT, "%s:%ld: comment without its '-->'", sc.name, line_at(&sc, p));
            p = e ? e + 3 : sc.end;
            continue;
        }
        if (!(sc.end - p > 6 && !memcmp(p, "<trkpt", 6) && strchr(" \t\r\n/>", p[6]))) {
            p++;
            continue;
        }
        if (gpx->n == GPX_MAX_POINTS) {
            st = tb_fail(err, TB_ELIMIT, "%s:%ld: more than %d track points", sc.name, line_at(&sc, p), GPX_MAX_POINTS);
            break;
        }
        if (gpx->n == cap) {
            cap = cap ? 2 * cap : 256;
            tb_gpx_point *np = realloc(gpx->pts, (size_t)cap * sizeof *np);
            if (!np) {
                st = tb_fail(err, TB_ENOMEM, "%s: cannot allocate %d track points", sc.name, cap);
                break;
            }
            gpx->pts = np;
        }
        st = point(&sc, p + 6, &gpx->pts[gpx->n], &p);
        if (!st) gpx->n++;
    }
    if (!st && gpx->n == 0)
        st = tb_fail(err, TB_EFORMAT, "%s: no track points (expected <trkpt lat=\"...\" lon=\"...\"> elements)", sc.name);
    if (st) tb_gpx_free(gpx);
    return st;
}

tb_status tb_gpx_load(const char *file, tb_gpx *gpx, tb_error *err)
{
    char *buf;
    size_t len;
    memset(gpx, 0, sizeof *gpx);
    tb_status st = tb_path_read_text(file, &buf, &len, err);
    if (st) return st;
    st = tb_gpx_parse(buf, len, file, gpx, err);
    free(buf);
    return st;
}

void tb_gpx_free(tb_gpx *gpx)
{
    free(gpx->pts);
    gpx->pts = NULL;
    gpx->n = 0;
}

/* A place along the track: arc length s in world x, y; past the end it
 * continues along the last segment. xyz[2] is the track's own height. */
static void along(const double *xyz, const double *cum, int n, double s, double *out)
{
    int i = 0;
    if (s >= cum[n - 1]) i = n - 2;
    else {
        int lo = 0, hi = n - 1; /* cum[lo] <= s < cum[hi] */
        while (hi - lo > 1) {
            int mid = (lo + hi) / 2;
            if (cum[mid] <= s) lo = mid;
            else hi = mid;
        }
        i = lo;
    }
    const double *a = xyz + 3 * i, *b = a + 3;
    double t = (s - cum[i]) / (cum[i + 1] - cum[i]);
    out[0] = a[0] + t * (b[0] - a[0]);
    out[1] = a[1] + t * (b[1] - a[1]);
    out[2] = t > 1 ? b[2] : a[2] + t * (b[2] - a[2]);
}

tb_status tb_gpx_path(const tb_gpx *gpx, const char *name, const tb_georef *g, const tb_dem *dem, double sz,
                      const tb_gpx_camera *c, tb_path *path, tb_error *err)
{
    memset(path, 0, sizeof *path);
    path->up[2] = 1;
    double *xyz = malloc((size_t)gpx->n * 3 * sizeof *xyz), *cum = malloc((size_t)gpx->n * sizeof *cum);
    tb_status st = TB_OK;
    if (!xyz || !cum) {
        st = tb_fail(err, TB_ENOMEM, "%s: cannot allocate %d track points", name, gpx->n);
        goto done;
    }
    int n = 0; /* distinct places: a point where the last one is adds no length */
    for (int i = 0; i < gpx->n; i++) {
        const tb_gpx_point *p = &gpx->pts[i];
        double *q = xyz + 3 * n;
        tb_georef_to_world(g, p->lon, p->lat, p->has_ele ? p->ele : 0, q);
        if (!p->has_ele) q[2] = tb_dem_surface(dem, g->sx, g->sy, sz, q[0], q[1]);
        double d = n ? hypot(q[0] - q[-3], q[1] - q[-2]) : 0;
        if (n && !(d > 0)) continue;
        cum[n] = n ? cum[n - 1] + d : 0;
        n++;
    }
    if (n < 2) {
        st = tb_fail(err, TB_EFORMAT, "%s: the track has %s: a camera path along it needs two distinct places", name,
                     gpx->n == 1 ? "one point" : "all its points at one place");
        goto done;
    }
    int nkeys = n < TB_PATH_MAX_KEYS ? n : TB_PATH_MAX_KEYS;
    path->keys = malloc((size_t)nkeys * sizeof *path->keys);
    if (!path->keys) {
        st = tb_fail(err, TB_ENOMEM, "%s: cannot allocate %d keyframes", name, nkeys);
        goto done;
    }
    double length = cum[n - 1];
    for (int k = 0; k < nkeys; k++) {
        tb_path_key *key = &path->keys[k];
        double s = k == nkeys - 1 ? length : length * k / (nkeys - 1);
        along(xyz, cum, n, s, key->eye);
        key->eye[2] += c->height * g->zscale;
        along(xyz, cum, n, s + c->ahead, key->at);
        key->fov = c->fov;
        key->line = 0;
        key->lonlat = 0;
        double d[3] = {key->at[0] - key->eye[0], key->at[1] - key->eye[1], key->at[2] - key->eye[2]};
        double len = sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
        if (!(len > 1e-9 * fmax(fabs(key->eye[0]), fmax(fabs(key->eye[1]), fabs(key->eye[2])))) ||
            !(hypot(d[0], d[1]) >= TB_PATH_MIN_SINE * len)) {
            st = tb_fail(err, TB_EFORMAT, "%s: at %.6g of the track's %.6g world units the camera would look "
                         "straight down (give a larger --gpx-ahead or a smaller --gpx-height)", name, s, length);
            goto done;
        }
    }
    path->n = nkeys;
done:
    free(xyz);
    free(cum);
    if (st) tb_path_free(path);
    return st;
}
