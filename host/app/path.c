/* Camera paths: the keyframe text format, its checks, and the spline that
 * turns keyframes into one camera per frame (format and rules in path.h). */
#define _POSIX_C_SOURCE 200809L

#include "path.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* Whatever separates numbers; '\r' is here so CRLF files need no special case. */
static const char SEPARATORS[] = " \t\r\v\f,";

/* ---- small vector helpers ---- */

static double dot3(const double *a, const double *b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

static void cross3(const double *a, const double *b, double *c)
{
    c[0] = a[1] * b[2] - a[2] * b[1];
    c[1] = a[2] * b[0] - a[0] * b[2];
    c[2] = a[0] * b[1] - a[1] * b[0];
}

/* Normalises like camera.c does, so "accepted here" means "accepted there". */
static int unit3(const double *v, double *u)
{
    double n = sqrt(dot3(v, v));
    if (!(n > 0) || !isfinite(n)) return 0;
    for (int i = 0; i < 3; i++) u[i] = v[i] / n;
    return 1;
}

/* ---- the degeneracy rules, shared by the parser and the interpolation ---- */

/* Eye and look-at are apart by more than rounding noise: the view direction
 * is then well defined in double precision. Exact equality fails too. */
static int look_ok(const double *eye, const double *at)
{
    double d[3], m = 0;
    for (int i = 0; i < 3; i++) {
        d[i] = at[i] - eye[i];
        m = fmax(m, fmax(fabs(eye[i]), fabs(at[i])));
    }
    return sqrt(dot3(d, d)) > 1e-9 * m;
}

/* The view direction is not (nearly) parallel to up. */
static int sine_ok(const double *eye, const double *at, const double *up)
{
    double d[3] = {at[0] - eye[0], at[1] - eye[1], at[2] - eye[2]}, f[3], u[3], r[3];
    if (!unit3(d, f) || !unit3(up, u)) return 0;
    cross3(f, u, r);
    return sqrt(dot3(r, r)) >= TB_PATH_MIN_SINE;
}

static int view_ok(const double *eye, const double *at, const double *up)
{
    return look_ok(eye, at) && sine_ok(eye, at, up);
}

/* ---- parsing ---- */

typedef struct parser {
    const char *name; /* for messages */
    long line;        /* current line, 1-based */
    tb_path *path;
    int cap;          /* allocated keyframes */
    long up_line;     /* line of the up directive, 0 if none */
    tb_error *err;
} parser;

/* Cuts the next token out of *s (NUL-terminating it in place) and advances
 * *s past it; NULL when only separators are left. */
static char *next_token(char **s)
{
    char *t = *s + strspn(*s, SEPARATORS);
    if (*t == '\0') {
        *s = t;
        return NULL;
    }
    char *end = t + strcspn(t, SEPARATORS);
    *s = *end ? end + 1 : end;
    *end = '\0';
    return t;
}

/* A token fit for a one-line message: at most 32 characters, anything not
 * printable ASCII as '?' (a stray binary byte must not garble the terminal). */
static const char *quote(const char *tok, char *buf, size_t n)
{
    size_t i = 0;
    for (; tok[i] && i < 32 && i + 4 < n; i++)
        buf[i] = (tok[i] >= 0x20 && tok[i] < 0x7f) ? tok[i] : '?';
    if (tok[i]) {
        memcpy(buf + i, "...", 3);
        i += 3;
    }
    buf[i] = '\0';
    return buf;
}

static tb_status parse_number(parser *ps, const char *tok, double *v)
{
    char q[40], *end;
    errno = 0;
    *v = strtod(tok, &end);
    if (end == tok || *end != '\0')
        return tb_fail(ps->err, TB_EFORMAT, "%s:%ld: not a number: '%s'", ps->name, ps->line,
                       quote(tok, q, sizeof q));
    /* Overflow (1e999) comes back as inf: the same complaint as "inf" itself. */
    if (!isfinite(*v))
        return tb_fail(ps->err, TB_EFORMAT, "%s:%ld: not a finite number: '%s'", ps->name,
                       ps->line, quote(tok, q, sizeof q));
    return TB_OK;
}

/* Converts every token left in s; the first `want` land in v. Checking every
 * token before the count means "1 2 abc" reports 'abc', the real mistake. */
static tb_status parse_numbers(parser *ps, char *s, double *v, int want, long *got)
{
    *got = 0;
    for (char *tok; (tok = next_token(&s)) != NULL; ++*got) {
        double x;
        tb_status st = parse_number(ps, tok, &x);
        if (st != TB_OK) return st;
        if (*got < want) v[*got] = x;
    }
    return TB_OK;
}

static tb_status check_coord(parser *ps, double v)
{
    if (fabs(v) <= TB_PATH_MAX_COORD) return TB_OK;
    return tb_fail(ps->err, TB_EFORMAT, "%s:%ld: coordinate %g is outside [-%g, %g]", ps->name,
                   ps->line, v, TB_PATH_MAX_COORD, TB_PATH_MAX_COORD);
}

static tb_status parse_up(parser *ps, char *rest)
{
    double v[3];
    long got;
    tb_status st = parse_numbers(ps, rest, v, 3, &got);
    if (st != TB_OK) return st;
    if (got != 3)
        return tb_fail(ps->err, TB_EFORMAT, "%s:%ld: up: expected 3 numbers, got %ld", ps->name,
                       ps->line, got);
    if (ps->up_line)
        return tb_fail(ps->err, TB_EFORMAT, "%s:%ld: up given twice (first on line %ld)",
                       ps->name, ps->line, ps->up_line);
    for (int i = 0; i < 3; i++)
        if ((st = check_coord(ps, v[i])) != TB_OK) return st;
    double u[3];
    if (!unit3(v, u))
        return tb_fail(ps->err, TB_EFORMAT, "%s:%ld: up is the zero vector (or too short to normalise)",
                       ps->name, ps->line);
    memcpy(ps->path->up, v, sizeof v);
    ps->up_line = ps->line;
    return TB_OK;
}

/* The checks one keyframe passes on its own; the up test waits for the end
 * of the file, since `up` may come after the keyframes. */
static tb_status check_key(parser *ps, const tb_path_key *k)
{
    if (!(k->fov > 0 && k->fov < 180))
        return tb_fail(ps->err, TB_EFORMAT, "%s:%ld: fov %g is outside (0, 180)", ps->name,
                       ps->line, k->fov);
    for (int i = 0; i < 3; i++) {
        tb_status st = check_coord(ps, k->eye[i]);
        if (st == TB_OK) st = check_coord(ps, k->at[i]);
        if (st != TB_OK) return st;
    }
    if (k->eye[0] == k->at[0] && k->eye[1] == k->at[1] && k->eye[2] == k->at[2])
        return tb_fail(ps->err, TB_EFORMAT, "%s:%ld: eye equals look-at", ps->name, ps->line);
    if (!look_ok(k->eye, k->at))
        return tb_fail(ps->err, TB_EFORMAT,
                       "%s:%ld: look-at is too close to eye (within 1e-9 of their magnitude)",
                       ps->name, ps->line);
    return TB_OK;
}

static tb_status push_key(parser *ps, const tb_path_key *k)
{
    tb_path *p = ps->path;
    if (p->n == TB_PATH_MAX_KEYS)
        return tb_fail(ps->err, TB_ELIMIT, "%s:%ld: more than %d keyframes", ps->name, ps->line,
                       TB_PATH_MAX_KEYS);
    if (p->n == ps->cap) {
        int cap = ps->cap ? 2 * ps->cap : 16;
        if (cap > TB_PATH_MAX_KEYS) cap = TB_PATH_MAX_KEYS;
        tb_path_key *keys = realloc(p->keys, (size_t)cap * sizeof *keys);
        if (!keys)
            return tb_fail(ps->err, TB_ENOMEM, "%s:%ld: cannot allocate %d keyframes", ps->name,
                           ps->line, cap);
        p->keys = keys;
        ps->cap = cap;
    }
    p->keys[p->n++] = *k;
    return TB_OK;
}

/* lon/lat keyframes are checked for being places on Earth here, and as
 * cameras once tb_path_georef has placed them. */
static tb_status check_lonlat(parser *ps, const tb_path_key *k)
{
    if (!(k->fov > 0 && k->fov < 180))
        return tb_fail(ps->err, TB_EFORMAT, "%s:%ld: fov %g is outside (0, 180)", ps->name,
                       ps->line, k->fov);
    const double *pt[2] = {k->eye, k->at};
    for (int i = 0; i < 2; i++) {
        if (!(fabs(pt[i][0]) <= 360 && fabs(pt[i][1]) <= 90))
            return tb_fail(ps->err, TB_EFORMAT,
                           "%s:%ld: lonlat: %s longitude %g, latitude %g is not a place on Earth (|lat| <= 90, "
                           "|lon| <= 360; the order is LON LAT ALT)", ps->name, ps->line, i ? "look-at" : "eye",
                           pt[i][0], pt[i][1]);
        tb_status st = check_coord(ps, pt[i][2]);
        if (st != TB_OK) return st;
    }
    return TB_OK;
}

static tb_status parse_key(parser *ps, char *s, int lonlat)
{
    double v[7];
    long got;
    tb_status st = parse_numbers(ps, s, v, 7, &got);
    if (st != TB_OK) return st;
    if (got != 7)
        return tb_fail(ps->err, TB_EFORMAT, "%s:%ld: %sexpected 7 numbers, got %ld", ps->name,
                       ps->line, lonlat ? "lonlat: " : "", got);
    tb_path_key k = {{v[0], v[1], v[2]}, {v[3], v[4], v[5]}, v[6], ps->line, lonlat};
    if ((st = lonlat ? check_lonlat(ps, &k) : check_key(ps, &k)) != TB_OK) return st;
    ps->path->lonlat |= lonlat;
    return push_key(ps, &k);
}

/* A keyword as a whole word: "upx" or "up3" stays a (bad) number. */
static int keyword(const char *s, const char *word)
{
    size_t n = strlen(word);
    return strncmp(s, word, n) == 0 && (s[n] == '\0' || strchr(SEPARATORS, s[n]));
}

/* One line, NUL-terminated, without its '\n'. */
static tb_status parse_line(parser *ps, char *s)
{
    char *hash = strchr(s, '#');
    if (hash) *hash = '\0';
    char *rest = s + strspn(s, SEPARATORS);
    if (*rest == '\0') return TB_OK; /* blank or comment only */
    if (keyword(rest, "up")) return parse_up(ps, rest + 2);
    if (keyword(rest, "lonlat")) return parse_key(ps, rest + 6, 1);
    return parse_key(ps, rest, 0);
}

/* Every keyframe against the final up vector, each error at its own line. */
static tb_status check_views(parser *ps)
{
    const tb_path *p = ps->path;
    for (int i = 0; i < p->n; i++) {
        const tb_path_key *k = &p->keys[i];
        if (k->lonlat) continue; /* tb_path_georef checks it once placed */
        if (!sine_ok(k->eye, k->at, p->up))
            return tb_fail(ps->err, TB_EFORMAT, "%s:%ld: view direction is parallel to up (%g %g %g)",
                           ps->name, k->line, p->up[0], p->up[1], p->up[2]);
    }
    return TB_OK;
}

/* Parses buf[0..len) in place (lines are cut with NULs). A NUL byte inside
 * the text is an error rather than a silent end of file. */
static tb_status parse_buffer(char *buf, size_t len, const char *name, tb_path *path, tb_error *err)
{
    parser ps = {name ? name : "path", 0, path, 0, 0, err};
    tb_status st = TB_OK;
    for (size_t pos = 0; pos < len && st == TB_OK;) {
        char *line = buf + pos, *nl = memchr(line, '\n', len - pos);
        size_t n = nl ? (size_t)(nl - line) : len - pos;
        ps.line++;
        if (memchr(line, '\0', n))
            st = tb_fail(err, TB_EFORMAT, "%s:%ld: NUL byte (not a text file?)", ps.name, ps.line);
        else {
            line[n] = '\0'; /* replaces the '\n', or buf's spare terminator byte */
            st = parse_line(&ps, line);
        }
        pos += n + 1;
    }
    if (st == TB_OK && path->n == 0)
        st = tb_fail(err, TB_EFORMAT,
                     "%s: no keyframes (expected lines of 'eye_x eye_y eye_z at_x at_y at_z fov')",
                     ps.name);
    if (st == TB_OK) st = check_views(&ps);
    if (st != TB_OK) tb_path_free(path);
    return st;
}

static void path_init(tb_path *path)
{
    path->keys = NULL;
    path->n = 0;
    path->up[0] = path->up[1] = 0;
    path->up[2] = 1;
    path->lonlat = 0;
}

tb_status tb_path_parse(const char *text, const char *name, tb_path *path, tb_error *err)
{
    path_init(path);
    size_t len = strlen(text);
    char *buf = malloc(len + 1); /* parse_buffer cuts lines in place */
    if (!buf)
        return tb_fail(err, TB_ENOMEM, "%s: cannot allocate %zu bytes", name ? name : "path", len + 1);
    memcpy(buf, text, len + 1);
    tb_status st = parse_buffer(buf, len, name, path, err);
    free(buf);
    return st;
}

/* The whole file in a malloc'd buffer with one spare byte. A loop of fread
 * rather than ftell, so pipes and /dev/stdin work as well. */
tb_status tb_path_read_text(const char *file, char **out, size_t *out_len, tb_error *err)
{
    FILE *f = fopen(file, "rb");
    if (!f) return tb_fail(err, TB_EIO, "%s: cannot open: %s", file, strerror(errno));
    size_t cap = 1 << 16, len = 0;
    char *buf = NULL;
    tb_status st = TB_OK;
    for (;;) {
        if (!buf || len == cap) {
            /* Doubling, but never past one byte over the limit: that byte
             * is enough to tell a too-large file. */
            if (buf) cap = cap > (size_t)TB_PATH_MAX_FILE / 2 ? (size_t)TB_PATH_MAX_FILE + 1 : 2 * cap;
            char *b = realloc(buf, cap + 1);
            if (!b) {
                st = tb_fail(err, TB_ENOMEM, "%s: cannot allocate %zu bytes", file, cap + 1);
                break;
            }
            buf = b;
        }
        size_t got = fread(buf + len, 1, cap - len, f);
        len += got;
        if (len > (size_t)TB_PATH_MAX_FILE) {
            st = tb_fail(err, TB_ELIMIT, "%s: larger than the %ld MiB limit for path files", file,
                         TB_PATH_MAX_FILE >> 20);
            break;
        }
        if (got == 0) {
            if (ferror(f)) st = tb_fail(err, TB_EIO, "%s: cannot read: %s", file, strerror(errno));
            break;
        }
    }
    fclose(f);
    if (st != TB_OK) {
        free(buf);
        return st;
    }
    *out = buf;
    *out_len = len;
    return TB_OK;
}

tb_status tb_path_load(const char *file, tb_path *path, tb_error *err)
{
    path_init(path);
    char *buf = NULL;
    size_t len = 0;
    tb_status st = tb_path_read_text(file, &buf, &len, err);
    if (st != TB_OK) return st;
    st = parse_buffer(buf, len, file, path, err);
    free(buf);
    return st;
}

void tb_path_free(tb_path *path)
{
    free(path->keys);
    path_init(path);
}

tb_status tb_path_georef(tb_path *path, const tb_georef *g, const char *name, char *warn, size_t nwarn,
                         tb_error *err)
{
    if (nwarn) warn[0] = '\0';
    if (!path->lonlat) return TB_OK;
    parser ps = {name ? name : "path", 0, path, 0, 0, err};
    for (int i = 0; i < path->n; i++) {
        tb_path_key *k = &path->keys[i];
        if (!k->lonlat) continue;
        ps.line = k->line;
        if (!g)
            return tb_fail(err, TB_EUSAGE,
                           "%s:%ld: a lonlat keyframe needs a DEM with geographic (longitude/latitude) "
                           "georeferencing", ps.name, k->line);
        char what[64], w[512];
        snprintf(what, sizeof what, "%s:%ld", ps.name, k->line);
        for (int j = 0; j < 2; j++) {
            double *pt = j ? k->at : k->eye;
            tb_status st = tb_georef_check(g, pt[0], pt[1], what, w, sizeof w, err);
            if (st != TB_OK) {
                char msg[sizeof err->msg];
                snprintf(msg, sizeof msg, "%s", err->msg);
                return tb_fail(err, TB_EFORMAT, "%s", msg); /* a file's content: a format error */
            }
            if (w[0] && nwarn && !warn[0]) snprintf(warn, nwarn, "%s", w);
            tb_georef_to_world(g, pt[0], pt[1], pt[2], pt);
        }
        k->lonlat = 0;
        tb_status st = check_key(&ps, k);
        if (st == TB_OK && !sine_ok(k->eye, k->at, path->up))
            st = tb_fail(err, TB_EFORMAT, "%s:%ld: view direction is parallel to up (%g %g %g)", ps.name, k->line,
                         path->up[0], path->up[1], path->up[2]);
        if (st != TB_OK) return st;
    }
    path->lonlat = 0;
    return TB_OK;
}

/* ---- interpolation ---- */

/* Eye (which == 0) or look-at (1) of keyframe k; beyond the ends the first
 * and last segment continue straight (P[-1] = 2 P[0] - P[1]), which gives the
 * end segments the tangent of their chord, and a 2-keyframe path a straight
 * line at constant speed. Needs n >= 2. */
static void control_point(const tb_path *p, int k, int which, double *out)
{
    const tb_path_key *keys = p->keys;
    int a = k, b = k; /* out = 2 P[a] - P[b], or P[k] itself */
    if (k < 0) {
        a = 0;
        b = 1;
    } else if (k >= p->n) {
        a = p->n - 1;
        b = p->n - 2;
    }
    for (int i = 0; i < 3; i++) {
        double pa = which ? keys[a].at[i] : keys[a].eye[i];
        double pb = which ? keys[b].at[i] : keys[b].eye[i];
        out[i] = a == b ? pa : 2 * pa - pb;
    }
}

/* Uniform Catmull-Rom between P1 (u = 0) and P2 (u = 1): tangent at P_i is
 * (P[i+1] - P[i-1]) / 2, so neighbouring segments share it (C1). */
static void catmull_rom(const tb_path *p, int seg, int which, double u, double *out)
{
    double p0[3], p1[3], p2[3], p3[3];
    control_point(p, seg - 1, which, p0);
    control_point(p, seg, which, p1);
    control_point(p, seg + 1, which, p2);
    control_point(p, seg + 2, which, p3);
    for (int i = 0; i < 3; i++) {
        double a = -p0[i] + 3 * p1[i] - 3 * p2[i] + p3[i];
        double b = 2 * p0[i] - 5 * p1[i] + 4 * p2[i] - p3[i];
        double c = p2[i] - p0[i];
        out[i] = p1[i] + 0.5 * u * (c + u * (b + u * a));
    }
}

/* Linear, clamped to the two keyframes' values so rounding cannot leave
 * (0, 180). */
static double lerp_fov(double a, double b, double u)
{
    double f = a + u * (b - a);
    return fmin(fmax(f, fmin(a, b)), fmax(a, b));
}

static void set_key(const tb_path *p, const tb_path_key *k, tb_camera *cam)
{
    memcpy(cam->eye, k->eye, sizeof cam->eye);
    memcpy(cam->at, k->at, sizeof cam->at);
    memcpy(cam->up, p->up, sizeof cam->up);
    cam->fov = k->fov;
}

/* Keeps the interpolated camera valid where the spline makes it degenerate
 * (eye crossing the look-at's path, or looking straight along up): first the
 * nearest keyframe's view offset from the interpolated eye, which keeps the
 * eye on its curve; if even that fails to rounding, the keyframe itself,
 * which the parser has checked. Both are deterministic. */
static void fix_view(const tb_path_key *near, const double *up, double *eye, double *at)
{
    if (view_ok(eye, at, up)) return;
    for (int i = 0; i < 3; i++) at[i] = eye[i] + (near->at[i] - near->eye[i]);
    if (view_ok(eye, at, up)) return;
    memcpy(eye, near->eye, 3 * sizeof *eye);
    memcpy(at, near->at, 3 * sizeof *at);
}

void tb_path_camera(const tb_path *path, int frame, int nframes, tb_camera *cam)
{
    if (path->n < 1) return;
    if (nframes < 1) nframes = 1;
    if (frame < 0) frame = 0;
    if (frame > nframes - 1) frame = nframes - 1;
    if (nframes == 1 || path->n == 1) {
        set_key(path, &path->keys[0], cam);
        return;
    }
    /* Time frame/(nframes-1) in keyframe units, in integers so that a frame
     * on a keyframe is recognised exactly (and gets its exact values). */
    long long num = (long long)frame * (path->n - 1), den = nframes - 1;
    int seg = (int)(num / den);
    long long rem = num % den;
    if (rem == 0) {
        set_key(path, &path->keys[seg], cam);
        return;
    }
    double u = (double)rem / (double)den;
    const tb_path_key *k0 = &path->keys[seg], *k1 = &path->keys[seg + 1];
    catmull_rom(path, seg, 0, u, cam->eye);
    catmull_rom(path, seg, 1, u, cam->at);
    fix_view(u < 0.5 ? k0 : k1, path->up, cam->eye, cam->at);
    memcpy(cam->up, path->up, sizeof cam->up);
    cam->fov = lerp_fov(k0->fov, k1->fov, u);
}
