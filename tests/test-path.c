/* Camera paths (host/app/path.c): the text format, every error with its line,
 * files on disk, the spline against hand-computed values, continuity, the
 * degenerate-view fallback, the two bench/ paths, and a small mutation fuzz
 * of the parser. Host only: no OpenCL device needed. */
#define _POSIX_C_SOURCE 200809L

#include "path.h"
#include "test.h"
#include "test_tmpdir.h"

#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* ---- helpers ---- */

static char tmpdir[64];

static void remove_tmpdir_at_exit(void) { tb_test_remove_tree(tmpdir); }

static void write_file(const char *path, const char *data, size_t n)
{
    FILE *f = fopen(path, "wb");
    CHECK(f);
    CHECK(fwrite(data, 1, n, f) == n);
    CHECK(fclose(f) == 0);
}

#define CHECK_STR_EQ(a, b) do { const char *a_ = (a), *b_ = (b); if (strcmp(a_, b_) != 0) { \
    fprintf(stderr, "%s:%d: %s == %s failed:\n  got      '%s'\n  expected '%s'\n", \
        __FILE__, __LINE__, #a, #b, a_, b_); exit(1); } } while (0)

static void check_vec(const double *v, double x, double y, double z, double tol)
{
    CHECK_NEAR(v[0], x, tol);
    CHECK_NEAR(v[1], y, tol);
    CHECK_NEAR(v[2], z, tol);
}

/* Parses text that must be good. */
static void parse_ok(const char *text, tb_path *p)
{
    tb_error err = {0};
    tb_status st = tb_path_parse(text, "t.path", p, &err);
    if (st != TB_OK) fprintf(stderr, "unexpected error: %s\n", err.msg);
    CHECK_INT_EQ(st, TB_OK);
}

/* Parses text that must fail with exactly status and message; the path is
 * left empty. */
static void parse_bad(const char *text, tb_status status, const char *msg)
{
    tb_path p;
    tb_error err = {0};
    tb_status st = tb_path_parse(text, "t.path", &p, &err);
    if (st != status) fprintf(stderr, "for %.60s: %s\n", text, err.msg);
    CHECK_INT_EQ(st, status);
    CHECK_INT_EQ(err.status, status);
    CHECK_STR_EQ(err.msg, msg);
    CHECK(p.keys == NULL && p.n == 0);
    tb_path_free(&p);
}

/* The camera must be valid by the camera module's own rules. */
static void check_camera_valid(const tb_camera *cam)
{
    tb_view view;
    tb_error err = {0};
    tb_status st = tb_camera_view(cam, &view, &err);
    if (st != TB_OK) fprintf(stderr, "invalid camera: %s\n", err.msg);
    CHECK_INT_EQ(st, TB_OK);
}

static double dist3(const double *a, const double *b)
{
    return sqrt((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) + (a[2] - b[2]) * (a[2] - b[2]));
}

/* Deterministic pseudo-random numbers (the fuzz must repeat exactly). */
static uint64_t rng = 0x9e3779b97f4a7c15ull;
static uint32_t rnd(void)
{
    rng = rng * 6364136223846793005ull + 1442695040888963407ull;
    return (uint32_t)(rng >> 33);
}
static double rnd_unit(void) { return rnd() / 2147483648.0; } /* [0, 1) */

/* ---- parsing ---- */

static void test_parse_good(void)
{
    tb_path p;
    /* Comments (whole-line and trailing), blank and whitespace-only lines,
     * commas with and without spaces, tabs, CRLF, exponents, the up
     * directive after the keyframes, no newline at the end. */
    parse_ok("# a path\r\n"
             "\r\n"
             "   \t \r\n"
             "0 0 100   10 20 30   60   # first\r\n"
             "1,2,3,4,5,6,45\r\n"
             "\t-1.5e3 , 2e+2,\t3.25  4 5 6 , 1.2E1 ,\r\n"
             "up 0,1,0   # applies to all\r\n"
             "  7 8 9 10 11 12 179.5", &p);
    CHECK_INT_EQ(p.n, 4);
    check_vec(p.keys[0].eye, 0, 0, 100, 0);
    check_vec(p.keys[0].at, 10, 20, 30, 0);
    CHECK(p.keys[0].fov == 60);
    CHECK_INT_EQ(p.keys[0].line, 4);
    check_vec(p.keys[1].eye, 1, 2, 3, 0);
    check_vec(p.keys[1].at, 4, 5, 6, 0);
    CHECK(p.keys[1].fov == 45);
    CHECK_INT_EQ(p.keys[1].line, 5);
    check_vec(p.keys[2].eye, -1500, 200, 3.25, 0);
    CHECK(p.keys[2].fov == 12);
    CHECK_INT_EQ(p.keys[2].line, 6);
    check_vec(p.keys[3].at, 10, 11, 12, 0);
    CHECK(p.keys[3].fov == 179.5);
    CHECK_INT_EQ(p.keys[3].line, 8);
    check_vec(p.up, 0, 1, 0, 0);
    tb_path_free(&p);
    tb_path_free(&p); /* safe twice */
    CHECK(p.keys == NULL && p.n == 0);

    /* Default up; a single keyframe; "up" before the keyframes; a comment
     * glued to a number; runs of commas count as one separator. */
    parse_ok("0 0 1 1 0 1 30#x", &p);
    CHECK_INT_EQ(p.n, 1);
    check_vec(p.up, 0, 0, 1, 0);
    tb_path_free(&p);
    parse_ok("up\t1 0 0\n0 0 0 0 1 0 30\n", &p);
    check_vec(p.up, 1, 0, 0, 0);
    tb_path_free(&p);
    parse_ok(",,1,,2,,3,,4,,5,,6,,7,,\n", &p);
    check_vec(p.keys[0].eye, 1, 2, 3, 0);
    CHECK(p.keys[0].fov == 7);
    tb_path_free(&p);
    /* Bare CR (old Mac) is whitespace, not a line break: one line of 7. */
    parse_ok("1 2 3\r4 5 6\r7\n", &p);
    CHECK_INT_EQ(p.n, 1);
    tb_path_free(&p);
    /* NULL name: messages say "path". */
    tb_error err = {0};
    CHECK_INT_EQ(tb_path_parse("1 2", NULL, &p, &err), TB_EFORMAT);
    CHECK_STR_EQ(err.msg, "path:1: expected 7 numbers, got 2");
}

static void test_parse_errors(void)
{
    const char *good = "0 0 10  1 1 0  60\n";
    char buf[512];

    snprintf(buf, sizeof buf, "%s1 2 3 4 5\n", good);
    parse_bad(buf, TB_EFORMAT, "t.path:2: expected 7 numbers, got 5");
    snprintf(buf, sizeof buf, "%s%s1 2 3 4 5 6 7 8\n", good, good);
    parse_bad(buf, TB_EFORMAT, "t.path:3: expected 7 numbers, got 8");
    parse_bad("# c\n\n0 0 10 1 abc 0 60\n", TB_EFORMAT, "t.path:3: not a number: 'abc'");
    /* The bad token wins over the count. */
    parse_bad("1 2 x\n", TB_EFORMAT, "t.path:1: not a number: 'x'");
    parse_bad("1 2 3 4 5 6 60deg\n", TB_EFORMAT, "t.path:1: not a number: '60deg'");
    parse_bad("1 2 3 4 5 6 6.0.0\n", TB_EFORMAT, "t.path:1: not a number: '6.0.0'");
    parse_bad("upx 1 2 3\n", TB_EFORMAT, "t.path:1: not a number: 'upx'");
    parse_bad("UP 0 0 1\n", TB_EFORMAT, "t.path:1: not a number: 'UP'");
    /* CRLF does not shift the line count. */
    parse_bad("# c\r\n\r\n1 2 3;4 5 6 60\r\n", TB_EFORMAT, "t.path:3: not a number: '3;4'");

    parse_bad("0 0 10 1 1 0 190\n", TB_EFORMAT, "t.path:1: fov 190 is outside (0, 180)");
    parse_bad("0 0 10 1 1 0 180\n", TB_EFORMAT, "t.path:1: fov 180 is outside (0, 180)");
    parse_bad("0 0 10 1 1 0 0\n", TB_EFORMAT, "t.path:1: fov 0 is outside (0, 180)");
    parse_bad("0 0 10 1 1 0 -5\n", TB_EFORMAT, "t.path:1: fov -5 is outside (0, 180)");

    snprintf(buf, sizeof buf, "%s\n# hold\n5 5 5 5 5 5 60\n", good);
    parse_bad(buf, TB_EFORMAT, "t.path:4: eye equals look-at");
    parse_bad("1e9 0 0  1e9 0 1e-3  60\n", TB_EFORMAT,
              "t.path:1: look-at is too close to eye (within 1e-9 of their magnitude)");

    parse_bad("0 0 10 1 1 nan 60\n", TB_EFORMAT, "t.path:1: not a finite number: 'nan'");
    parse_bad("0 0 10 1 1 0 inf\n", TB_EFORMAT, "t.path:1: not a finite number: 'inf'");
    parse_bad("0 0 -Infinity 1 1 0 60\n", TB_EFORMAT, "t.path:1: not a finite number: '-Infinity'");
    parse_bad("0 0 10 1 1 1e999 60\n", TB_EFORMAT, "t.path:1: not a finite number: '1e999'");
    parse_bad("2e12 0 10 1 1 0 60\n", TB_EFORMAT,
              "t.path:1: coordinate 2e+12 is outside [-1e+12, 1e+12]");
    parse_bad("0 0 10 1 -1.5e12 0 60\n", TB_EFORMAT,
              "t.path:1: coordinate -1.5e+12 is outside [-1e+12, 1e+12]");

    parse_bad("up 0 0\n0 0 10 1 1 0 60\n", TB_EFORMAT, "t.path:1: up: expected 3 numbers, got 2");
    parse_bad("up\n", TB_EFORMAT, "t.path:1: up: expected 3 numbers, got 0");
    parse_bad("up 0 0 one\n", TB_EFORMAT, "t.path:1: not a number: 'one'");
    parse_bad("up 0 0 0\n0 0 10 1 1 0 60\n", TB_EFORMAT,
              "t.path:1: up is the zero vector (or too short to normalise)");
    parse_bad("up 1e-200 0 0\n0 0 10 1 1 0 60\n", TB_EFORMAT,
              "t.path:1: up is the zero vector (or too short to normalise)");
    parse_bad("up 0 0 nan\n", TB_EFORMAT, "t.path:1: not a finite number: 'nan'");
    parse_bad("up 0 0 1\n0 0 10 1 1 0 60\n\nup 0 1 0\n", TB_EFORMAT,
              "t.path:4: up given twice (first on line 1)");
    /* Checked against the final up, so a later `up` still names the keyframe. */
    parse_bad("0 0 0 1 1 1 60\n# straight down\n0 0 10 0 0 0 60\nup 0 0 1\n", TB_EFORMAT,
              "t.path:3: view direction is parallel to up (0 0 1)");
    parse_bad("0 0 0 1 1 1 60\n0 0 0 1e-7 0 1 60\n", TB_EFORMAT,
              "t.path:2: view direction is parallel to up (0 0 1)");
    parse_bad("up 1 0 0\n0 0 0 -5 0 0 60\n", TB_EFORMAT,
              "t.path:2: view direction is parallel to up (1 0 0)");

    const char *none = "t.path: no keyframes (expected lines of 'eye_x eye_y eye_z at_x at_y at_z fov')";
    parse_bad("", TB_EFORMAT, none);
    parse_bad("\n\n  \t\n", TB_EFORMAT, none);
    parse_bad("# only a comment\n", TB_EFORMAT, none);
    parse_bad("up 0 1 0\n", TB_EFORMAT, none);

    /* Messages stay one short, printable line: long tokens cut, control
     * characters shown as '?'. */
    char longtok[200];
    memset(longtok, 'a', 150);
    longtok[150] = '\0';
    snprintf(buf, sizeof buf, "%s", longtok);
    parse_bad(buf, TB_EFORMAT, "t.path:1: not a number: 'aaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaa...'");
    parse_bad("1 2 3 4\x01" "5 6 7\n", TB_EFORMAT, "t.path:1: not a number: '4?5'");
    parse_bad("1 2 3 4 5 6 \xc3\xa9\n", TB_EFORMAT, "t.path:1: not a number: '?\?'"); /* (no trigraph) */
}

static void test_parse_limits(void)
{
    /* Exactly the limit is fine, one more is TB_ELIMIT at that line. */
    const char *line = "0 0 1 1 0 1 60\n";
    size_t len = strlen(line), n = (size_t)TB_PATH_MAX_KEYS + 1;
    char *text = malloc(n * len + 1);
    CHECK(text);
    for (size_t i = 0; i < n; i++) memcpy(text + i * len, line, len);
    text[(n - 1) * len] = '\0';
    tb_path p;
    parse_ok(text, &p);
    CHECK_INT_EQ(p.n, TB_PATH_MAX_KEYS);
    tb_path_free(&p);
    text[(n - 1) * len] = line[0];
    text[n * len] = '\0';
    char msg[128];
    snprintf(msg, sizeof msg, "t.path:%d: more than %d keyframes", TB_PATH_MAX_KEYS + 1, TB_PATH_MAX_KEYS);
    parse_bad(text, TB_ELIMIT, msg);

    /* Lines of any length: a 3 MB comment, a keyframe after 1 MB of blanks,
     * a 2 MB token. */
    size_t big = 3u << 20;
    text = realloc(text, big + (1u << 20) + 64);
    CHECK(text);
    text[0] = '#';
    memset(text + 1, 'x', big - 1);
    text[big] = '\n';
    memset(text + big + 1, ' ', 1u << 20);
    strcpy(text + big + 1 + (1u << 20), "0 0 1 1 0 1 60\n");
    parse_ok(text, &p);
    CHECK_INT_EQ(p.n, 1);
    CHECK_INT_EQ(p.keys[0].line, 2);
    tb_path_free(&p);
    memset(text, '7', 2u << 20);
    text[2u << 20] = '\0';
    tb_error err = {0};
    CHECK_INT_EQ(tb_path_parse(text, "t.path", &p, &err), TB_EFORMAT);
    /* (a valid numeral, but far beyond double's range) */
    CHECK_STR_EQ(err.msg, "t.path:1: not a finite number: '77777777777777777777777777777777...'");
    free(text);
}

static void test_load(void)
{
    char file[128], msg[256];
    tb_path p;
    tb_error err = {0};

    snprintf(file, sizeof file, "%s/good.path", tmpdir);
    const char *good = "# two keys\r\nup 0 0 1\r\n0 0 100 10 0 100 60\r\n100,0,100, 110,0,100, 40";
    write_file(file, good, strlen(good));
    CHECK_INT_EQ(tb_path_load(file, &p, &err), TB_OK);
    CHECK_INT_EQ(p.n, 2);
    CHECK_INT_EQ(p.keys[1].line, 4);
    check_vec(p.keys[1].eye, 100, 0, 100, 0);
    CHECK(p.keys[1].fov == 40);
    tb_path_free(&p);

    /* The file's name leads every message. */
    snprintf(file, sizeof file, "%s/bad.path", tmpdir);
    const char *bad = "0 0 100 10 0 100 60\n\n0 0 100 10 0 100\n";
    write_file(file, bad, strlen(bad));
    CHECK_INT_EQ(tb_path_load(file, &p, &err), TB_EFORMAT);
    snprintf(msg, sizeof msg, "%s:3: expected 7 numbers, got 6", file);
    CHECK_STR_EQ(err.msg, msg);
    CHECK(p.keys == NULL && p.n == 0);

    snprintf(file, sizeof file, "%s/nul.path", tmpdir);
    static const char nul[] = "0 0 100 10 0 100 60\n# \0 binary\n";
    write_file(file, nul, sizeof nul - 1);
    CHECK_INT_EQ(tb_path_load(file, &p, &err), TB_EFORMAT);
    snprintf(msg, sizeof msg, "%s:2: NUL byte (not a text file?)", file);
    CHECK_STR_EQ(err.msg, msg);

    snprintf(file, sizeof file, "%s/empty.path", tmpdir);
    write_file(file, "", 0);
    CHECK_INT_EQ(tb_path_load(file, &p, &err), TB_EFORMAT);
    snprintf(msg, sizeof msg, "%s: no keyframes (expected lines of 'eye_x eye_y eye_z at_x at_y at_z fov')", file);
    CHECK_STR_EQ(err.msg, msg);

    snprintf(file, sizeof file, "%s/missing.path", tmpdir);
    CHECK_INT_EQ(tb_path_load(file, &p, &err), TB_EIO);
    snprintf(msg, sizeof msg, "%s: cannot open: No such file or directory", file);
    CHECK_STR_EQ(err.msg, msg);
    CHECK(p.keys == NULL && p.n == 0);

    /* A directory opens on Linux but cannot be read. */
    CHECK_INT_EQ(tb_path_load(tmpdir, &p, &err), TB_EIO);
    snprintf(msg, sizeof msg, "%s: cannot read: Is a directory", tmpdir);
    CHECK_STR_EQ(err.msg, msg);

    /* A file that never ends stops at the size limit (no ftell needed). */
    FILE *z = fopen("/dev/zero", "rb");
    if (z) {
        fclose(z);
        CHECK_INT_EQ(tb_path_load("/dev/zero", &p, &err), TB_ELIMIT);
        CHECK_STR_EQ(err.msg, "/dev/zero: larger than the 64 MiB limit for path files");
    }

    /* A long line read from disk (larger than any internal buffer step). */
    size_t big = 5u << 20;
    char *text = malloc(big + 64);
    CHECK(text);
    memset(text, ' ', big);
    strcpy(text + big, "0 0 1 1 0 1 60 # after 5 MiB of blanks\n1 0 1 2 0 1 50");
    snprintf(file, sizeof file, "%s/long.path", tmpdir);
    write_file(file, text, strlen(text));
    free(text);
    CHECK_INT_EQ(tb_path_load(file, &p, &err), TB_OK);
    CHECK_INT_EQ(p.n, 2);
    CHECK_INT_EQ(p.keys[1].line, 2);
    tb_path_free(&p);
}

/* ---- interpolation ---- */

static void test_through_keys(void)
{
    tb_path p;
    parse_ok("0 0 100     0 50 100   60\n"
             "300 40 180  320 90 150  50\n"
             "-70 500 20  0 600 40    70\n"
             "90 -30 400  90 0 350    40\n", &p);
    tb_camera cam = {.w = 1600, .h = 900};
    /* 31 frames: keyframe k at frame 10 k, exactly (not just nearly). */
    for (int k = 0; k < 4; k++) {
        tb_path_camera(&p, 10 * k, 31, &cam);
        for (int i = 0; i < 3; i++) {
            CHECK(cam.eye[i] == p.keys[k].eye[i]);
            CHECK(cam.at[i] == p.keys[k].at[i]);
        }
        CHECK(cam.fov == p.keys[k].fov);
        check_vec(cam.up, 0, 0, 1, 0);
        CHECK_INT_EQ(cam.w, 1600);
        CHECK_INT_EQ(cam.h, 900);
    }
    /* 30 frames: keyframes 1 and 2 fall between frames, the ends still exact. */
    tb_path_camera(&p, 0, 30, &cam);
    CHECK(cam.eye[0] == 0 && cam.eye[1] == 0 && cam.eye[2] == 100 && cam.fov == 60);
    tb_path_camera(&p, 29, 30, &cam);
    CHECK(cam.eye[0] == 90 && cam.eye[1] == -30 && cam.eye[2] == 400 && cam.fov == 40);
    /* Out-of-range frames clamp to the ends. */
    tb_path_camera(&p, -5, 30, &cam);
    CHECK(cam.eye[0] == 0 && cam.at[1] == 50);
    tb_path_camera(&p, 1000, 30, &cam);
    CHECK(cam.eye[0] == 90 && cam.at[2] == 350);
    /* nframes == 1 (and nonsense counts) give the first keyframe. */
    for (int nf = -3; nf <= 1; nf++) {
        memset(&cam, 0, sizeof cam);
        cam.w = 7;
        cam.h = 5;
        tb_path_camera(&p, 0, nf, &cam);
        check_vec(cam.eye, 0, 0, 100, 0);
        check_vec(cam.at, 0, 50, 100, 0);
        check_vec(cam.up, 0, 0, 1, 0);
        CHECK(cam.fov == 60);
        CHECK(cam.w == 7 && cam.h == 5);
    }
    tb_path_free(&p);
}

/* The values a uniform Catmull-Rom must give, computed by hand. At u = 1/2
 * the basis weights are (-1, 9, 9, -1) / 16; at the ends the phantom point
 * is P[-1] = 2 P0 - P1, which gives (7 P0 + 10 P1 - P2) / 16. */
static void test_catmull_rom_values(void)
{
    tb_path p;
    tb_camera cam = {.w = 16, .h = 9};
    /* Four collinear, equally spaced points: the spline is the straight line
     * at constant speed, so frame i of 7 sits at x = 5 i (t = 0.5 of the
     * middle segment: the midpoint 15). */
    parse_ok("0 0 10  0 1 10  60\n10 0 10  10 1 10  60\n20 0 10  20 1 10  60\n30 0 10  30 1 10  60\n", &p);
    for (int f = 0; f < 7; f++) {
        tb_path_camera(&p, f, 7, &cam);
        check_vec(cam.eye, 5.0 * f, 0, 10, 1e-12);
        check_vec(cam.at, 5.0 * f, 1, 10, 1e-12);
    }
    tb_path_free(&p);

    /* A square's corners P0..P3 = (0,0) (1000,0) (1000,1000) (0,1000), 7 frames:
     * frame 3 is the middle segment's midpoint (-P0 + 9 P1 + 9 P2 - P3) / 16
     * = (1125, 500); frame 1 is (7 P0 + 10 P1 - P2) / 16 = (562.5, -62.5);
     * frame 5 is (7 P3 + 10 P2 - P1) / 16 = (562.5, 1062.5). The look-at is
     * the eye shifted by (0, 10, -50): the same spline, shifted. */
    parse_ok("0 0 200  0 10 150  60\n1000 0 200  1000 10 150  60\n"
             "1000 1000 200  1000 1010 150  60\n0 1000 200  0 1010 150  60\n", &p);
    tb_path_camera(&p, 3, 7, &cam);
    check_vec(cam.eye, 1125, 500, 200, 1e-9);
    check_vec(cam.at, 1125, 510, 150, 1e-9);
    tb_path_camera(&p, 1, 7, &cam);
    check_vec(cam.eye, 562.5, -62.5, 200, 1e-9);
    tb_path_camera(&p, 5, 7, &cam);
    check_vec(cam.eye, 562.5, 1062.5, 200, 1e-9);
    /* u = 1/4 in the middle segment (frame 5 of 13): weights
     * (-9, 111, 29, -3) / 128 -> x = (111 + 29) 1000 / 128, y = (29 - 3) 1000 / 128. */
    tb_path_camera(&p, 5, 13, &cam);
    check_vec(cam.eye, 140000.0 / 128, 26000.0 / 128, 200, 1e-9);
    tb_path_free(&p);

    /* Two keyframes: a straight line at constant speed (both phantoms
     * continue the chord), fov linear. */
    parse_ok("0 0 100  0 10 100  30\n400 -200 300  400 -190 300  90\n", &p);
    for (int f = 0; f <= 40; f++) {
        double t = f / 40.0;
        tb_path_camera(&p, f, 41, &cam);
        check_vec(cam.eye, 400 * t, -200 * t, 100 + 200 * t, 1e-9);
        check_vec(cam.at, 400 * t, 10 - 200 * t, 100 + 200 * t, 1e-9);
        CHECK_NEAR(cam.fov, 30 + 60 * t, 1e-12);
    }
    tb_path_free(&p);
}

static void test_fov_linear(void)
{
    tb_path p;
    tb_camera cam = {.w = 16, .h = 9};
    parse_ok("0 0 0 1 0 0 30\n0 5 0 1 5 0 90\n0 9 0 1 9 0 60\n", &p);
    /* 9 frames, 4 per segment: linear between neighbours, not a spline. */
    const double want[9] = {30, 45, 60, 75, 90, 82.5, 75, 67.5, 60};
    for (int f = 0; f < 9; f++) {
        tb_path_camera(&p, f, 9, &cam);
        CHECK_NEAR(cam.fov, want[f], 1e-12);
    }
    tb_path_free(&p);
}

static void test_single_keyframe(void)
{
    tb_path p;
    parse_ok("up 0 1 0\n5 6 7  8 9 10  33\n", &p);
    for (int nf = 1; nf <= 100; nf += 33)
        for (int f = 0; f < nf; f++) {
            tb_camera cam = {.w = 320, .h = 200};
            tb_path_camera(&p, f, nf, &cam);
            check_vec(cam.eye, 5, 6, 7, 0);
            check_vec(cam.at, 8, 9, 10, 0);
            check_vec(cam.up, 0, 1, 0, 0);
            CHECK(cam.fov == 33);
            CHECK(cam.w == 320 && cam.h == 200);
            check_camera_valid(&cam);
        }
    tb_path_free(&p);
}

/* For a fine frame count the camera moves in small steps, and its velocity
 * has no jump at the keyframes (C1): the second difference there is as
 * small as anywhere else. */
static void test_continuity(void)
{
    tb_path p;
    parse_ok("0 0 100  500 0 90  60\n"
             "1000 200 300  1500 400 250  50\n"
             "1200 1500 250  1000 2000 200  70\n"
             "200 1800 800  -300 1800 700  40\n"
             "-500 600 150  -500 100 140  60\n"
             "0 0 100  500 0 90  60\n", &p);
    const int nseg = 5, per = 20000, nf = nseg * per + 1;
    const double extent = 2000; /* of the keyframes, roughly */
    tb_camera prev = {.w = 16, .h = 9}, cam = prev, next = prev;
    double max_step = 0, max_fov_step = 0;
    for (int f = 1; f < nf; f++) {
        tb_path_camera(&p, f - 1, nf, &prev);
        tb_path_camera(&p, f, nf, &cam);
        max_step = fmax(max_step, fmax(dist3(cam.eye, prev.eye), dist3(cam.at, prev.at)));
        max_fov_step = fmax(max_fov_step, fabs(cam.fov - prev.fov));
    }
    /* Uniform Catmull-Rom moves at most ~1.25 chords per segment-time. */
    CHECK_LE(max_step, 1.5 * 2 * extent / per);
    CHECK_LE(max_fov_step, 30.0 / per + 1e-12);
    for (int k = 1; k < nseg; k++) {
        int f = k * per;
        tb_path_camera(&p, f - 1, nf, &prev);
        tb_path_camera(&p, f, nf, &cam);
        tb_path_camera(&p, f + 1, nf, &next);
        for (int i = 0; i < 3; i++) {
            double v_in = cam.eye[i] - prev.eye[i], v_out = next.eye[i] - cam.eye[i];
            /* Velocity ~ extent / per = 0.1; a 1% jump would be 1e-3. */
            CHECK_LE(fabs(v_out - v_in), 1e-7 * extent);
            v_in = cam.at[i] - prev.at[i];
            v_out = next.at[i] - cam.at[i];
            CHECK_LE(fabs(v_out - v_in), 1e-7 * extent);
        }
    }
    tb_path_free(&p);
}

/* Keyframes fine, interpolation degenerate: the nearest keyframe's view
 * offset is used from the interpolated eye (the next keyframe on a tie). */
static void test_degenerate_fallback(void)
{
    tb_path p;
    tb_camera cam = {.w = 16, .h = 9};
    /* Eye and look-at swap places: at t = 1/2 both are at (5, 0, 0). */
    parse_ok("0 0 0  10 0 0  60\n10 0 0  0 0 0  60\n", &p);
    tb_path_camera(&p, 1, 3, &cam);
    check_vec(cam.eye, 5, 0, 0, 1e-12);
    check_vec(cam.at, -5, 0, 0, 1e-12); /* eye + (0,0,0) - (10,0,0) */
    check_camera_valid(&cam);
    tb_path_camera(&p, 1, 3, &cam); /* deterministic */
    check_vec(cam.at, -5, 0, 0, 0);
    for (int f = 0; f < 1001; f++) {
        tb_path_camera(&p, f, 1001, &cam);
        check_camera_valid(&cam);
    }
    tb_path_free(&p);

    /* The view direction sweeps through up: at t = 1/2 it is (0, 0, 1). */
    parse_ok("0 0 0  1 0 1  60\n0 0 0  -1 0 1  60\n", &p);
    tb_path_camera(&p, 1, 3, &cam);
    check_vec(cam.eye, 0, 0, 0, 1e-12);
    check_vec(cam.at, -1, 0, 1, 1e-12);
    check_camera_valid(&cam);
    /* Just before the middle (u = 0.49999995, direction 1e-7 off up) the
     * earlier keyframe is the nearer one. */
    tb_path_camera(&p, 9999999, 20000001, &cam);
    check_vec(cam.eye, 0, 0, 0, 0);
    check_vec(cam.at, 1, 0, 1, 1e-12);
    check_camera_valid(&cam);
    tb_path_free(&p);
}

/* Random valid paths (many of them swinging eye through look-at): every
 * frame is a valid camera and its fov lies within its keyframes'. */
static void test_random_paths(void)
{
    char text[4096];
    for (int iter = 0; iter < 300; iter++) {
        int n = 1 + (int)(rnd() % 8), len = 0;
        for (int k = 0; k < n; k++) {
            double e[3], a[3];
            for (int i = 0; i < 3; i++) {
                e[i] = (int)(rnd() % 21) - 10; /* small integer grid: collisions likely */
                a[i] = (int)(rnd() % 21) - 10;
            }
            if (e[0] == a[0] && e[1] == a[1]) a[0] += 1; /* never along up */
            len += snprintf(text + len, sizeof text - len, "%g %g %g %g %g %g %g\n", e[0], e[1], e[2],
                            a[0], a[1], a[2], 1 + 178 * rnd_unit());
        }
        tb_path p;
        parse_ok(text, &p);
        int nf = 1 + (int)(rnd() % 200);
        for (int f = 0; f < nf; f++) {
            tb_camera cam = {.w = 4, .h = 3};
            tb_path_camera(&p, f, nf, &cam);
            check_camera_valid(&cam);
        }
        tb_path_free(&p);
    }
}

/* ---- the bench/ paths ---- */

static void test_bench_paths(void)
{
    char file[1024];
    tb_path p;
    tb_error err = {0};
    tb_camera cam = {.w = 1600, .h = 900};

    snprintf(file, sizeof file, "%s/bench/flythrough.path", TB_SOURCE_DIR);
    tb_status st = tb_path_load(file, &p, &err);
    if (st != TB_OK) fprintf(stderr, "%s\n", err.msg);
    CHECK_INT_EQ(st, TB_OK);
    CHECK(p.n >= 8 && p.n <= 12);
    for (int f = 0; f < 1000; f++) {
        tb_path_camera(&p, f, 1000, &cam);
        check_camera_valid(&cam);
        /* Over the DEM, low, looking 10-30 km ahead and slightly down. */
        CHECK(cam.eye[0] >= 0 && cam.eye[0] <= 300600 && cam.eye[1] >= 0 && cam.eye[1] <= 379100);
        CHECK(cam.eye[2] > 13 && cam.eye[2] < 4500);
        double ahead = hypot(cam.at[0] - cam.eye[0], cam.at[1] - cam.eye[1]);
        CHECK(ahead >= 10000 && ahead <= 30000);
        CHECK(cam.at[2] < cam.eye[2] && cam.eye[2] - cam.at[2] < 500);
    }
    tb_path_free(&p);

    snprintf(file, sizeof file, "%s/bench/overview.path", TB_SOURCE_DIR);
    st = tb_path_load(file, &p, &err);
    if (st != TB_OK) fprintf(stderr, "%s\n", err.msg);
    CHECK_INT_EQ(st, TB_OK);
    CHECK(p.n >= 5 && p.n <= 8);
    for (int f = 0; f < 1000; f++) {
        tb_path_camera(&p, f, 1000, &cam);
        check_camera_valid(&cam);
        CHECK(cam.eye[2] >= 60000 && cam.eye[2] <= 160000);
        check_vec(cam.at, 150000, 190000, 1500, 20000);
    }
    tb_path_free(&p);
}

/* ---- a small mutation fuzz: no crash, no leak, and whatever parses
 * yields valid cameras (run under ASan/UBSan to make it count) ---- */

static void test_fuzz(void)
{
    static const char seed[] = "# fuzz\r\nup 0 0 1\n0 0 100, 10 0 90, 60\n"
                               "50 50 120 60 70 100 45 # c\n\n-5e2 3 4 5 6 7 170\n";
    static const char alphabet[] = "0123456789.eE+-, \t\r\n#upnaif";
    char buf[256];
    int parsed = 0;
    for (int iter = 0; iter < 20000; iter++) {
        size_t len = sizeof seed - 1;
        memcpy(buf, seed, len);
        for (int m = 1 + (int)(rnd() % 6); m > 0; m--) {
            size_t at = rnd() % (len + 1);
            int op = (int)(rnd() % 3);
            char c = (rnd() % 8) ? alphabet[rnd() % (sizeof alphabet - 1)] : (char)(1 + rnd() % 255);
            if (op == 0 && len + 1 < sizeof buf) { /* insert */
                memmove(buf + at + 1, buf + at, len - at);
                buf[at] = c;
                len++;
            } else if (op == 1 && at < len) { /* delete */
                memmove(buf + at, buf + at + 1, len - at - 1);
                len--;
            } else if (at < len) {
                buf[at] = c;
            }
        }
        buf[len] = '\0';
        tb_path p;
        tb_error err = {0};
        tb_status st = tb_path_parse(buf, "fuzz", &p, &err);
        if (st == TB_OK) {
            parsed++;
            CHECK(p.n >= 1);
            for (int f = 0; f < 25; f++) {
                tb_camera cam = {.w = 8, .h = 8};
                tb_path_camera(&p, f, 25, &cam);
                check_camera_valid(&cam);
            }
        } else {
            CHECK(p.keys == NULL && p.n == 0);
            CHECK(strncmp(err.msg, "fuzz:", 5) == 0);
            CHECK(strchr(err.msg, '\n') == NULL);
        }
        tb_path_free(&p);
    }
    printf("fuzz: %d of 20000 mutants parsed, all their frames valid cameras\n", parsed);
}

int main(void)
{
    snprintf(tmpdir, sizeof tmpdir, "/tmp/tb-test-path-XXXXXX");
    CHECK(mkdtemp(tmpdir) != NULL);
    atexit(remove_tmpdir_at_exit); /* also after a failed CHECK (exit(1)) */

    test_parse_good();
    test_parse_errors();
    test_parse_limits();
    test_load();
    printf("parsing and loading tests passed\n");
    test_through_keys();
    test_catmull_rom_values();
    test_fov_linear();
    test_single_keyframe();
    test_continuity();
    test_degenerate_fallback();
    test_random_paths();
    printf("interpolation tests passed\n");
    test_bench_paths();
    printf("bench/flythrough.path and bench/overview.path passed\n");
    test_fuzz();
    printf("all path tests passed\n");
    return 0;
}
