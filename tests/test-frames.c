/* A path's frames through the command line: the --pipe y4m stream (header,
 * FRAME markers, every Y/Cb/Cr byte) against the PNG frames of the same
 * path converted here by y4m.h's BT.601 full-range formula in double;
 * --resume renders exactly the missing frames and leaves existing files
 * alone; -q leaves stderr empty. Runs the terrabox binary ($TERRABOX) on
 * the built-in terrain, so it needs an OpenCL device. */
#define _POSIX_C_SOURCE 200809L

#include "test.h"
#include "test_tmpdir.h"

#include <math.h>
#include <png.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

static char tmpdir[64];
static const char *tb;
static const int W = 67, H = 37, N = 3; /* odd sizes: no plane is a multiple of anything */

/* Runs terrabox with args (a shell fragment); stdout and stderr to files. */
static int run(const char *args, const char *out, const char *errf)
{
    char cmd[4096];
    snprintf(cmd, sizeof cmd, "'%s' %s >'%s' 2>'%s'", tb, args, out, errf);
    int rc = system(cmd);
    return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

static uint8_t *read_png_rgba(const char *path)
{
    png_image img;
    memset(&img, 0, sizeof img);
    img.version = PNG_IMAGE_VERSION;
    CHECK(png_image_begin_read_from_file(&img, path));
    CHECK_INT_EQ(img.width, W);
    CHECK_INT_EQ(img.height, H);
    img.format = PNG_FORMAT_RGBA;
    uint8_t *buf = malloc(PNG_IMAGE_SIZE(img));
    CHECK(buf && png_image_finish_read(&img, NULL, buf, 0, NULL));
    return buf;
}

static uint8_t to_byte(double v)
{
    v = floor(v + 0.5);
    return (uint8_t)(v < 0 ? 0 : v > 255 ? 255 : v);
}

static void check_y4m(const char *y4m, const char *frames)
{
    size_t n;
    unsigned char *s = tb_test_read_bytes(y4m, &n);
    char head[128];
    snprintf(head, sizeof head, "YUV4MPEG2 W%d H%d F25:1 Ip A1:1 C444 XCOLORRANGE=FULL\n", W, H);
    size_t hl = strlen(head), plane = (size_t)W * H, fl = 6 + 3 * plane;
    CHECK(n >= hl && memcmp(s, head, hl) == 0);
    CHECK_INT_EQ(n, hl + N * fl);
    for (int f = 0; f < N; f++) {
        const unsigned char *fr = s + hl + f * fl;
        CHECK(memcmp(fr, "FRAME\n", 6) == 0);
        char png[512];
        snprintf(png, sizeof png, "%s/frame_%05d.png", frames, f);
        uint8_t *rgba = read_png_rgba(png);
        size_t differ = 0;
        for (size_t i = 0; i < plane; i++) {
            double r = rgba[4 * i], g = rgba[4 * i + 1], b = rgba[4 * i + 2];
            uint8_t y = to_byte(0.299 * r + 0.587 * g + 0.114 * b);
            uint8_t cb = to_byte(128 - 0.168736 * r - 0.331264 * g + 0.5 * b);
            uint8_t cr = to_byte(128 + 0.5 * r - 0.418688 * g - 0.081312 * b);
            if (fr[6 + i] != y || fr[6 + plane + i] != cb || fr[6 + 2 * plane + i] != cr) {
                if (!differ++)
                    fprintf(stderr, "frame %d pixel %zu: RGB %g %g %g: want YCbCr %u %u %u, got %u %u %u\n", f, i, r, g,
                            b, y, cb, cr, fr[6 + i], fr[6 + plane + i], fr[6 + 2 * plane + i]);
            }
        }
        CHECK_INT_EQ(differ, 0);
        free(rgba);
    }
    free(s);
    printf("ok: y4m header and %d frames' Y, Cb, Cr bytes against the PNG frames\n", N);
}

static int count_lines(const char *file, const char *sub)
{
    size_t n;
    char *s = (char *)tb_test_read_bytes(file, &n);
    int c = 0;
    for (char *p = s; (p = strstr(p, sub)) != NULL; p++) c++;
    free(s);
    return c;
}

int main(void)
{
    tb = getenv("TERRABOX");
    CHECK(tb && *tb);
    tb_test_make_tmpdir(tmpdir, sizeof tmpdir, "frames");
    char path[256], frames[256], y4m[256], out[256], errf[256], args[2048];
    snprintf(path, sizeof path, "%s/fly.path", tmpdir);
    snprintf(frames, sizeof frames, "%s/frames", tmpdir);
    snprintf(y4m, sizeof y4m, "%s/fly.y4m", tmpdir);
    snprintf(out, sizeof out, "%s/stdout", tmpdir);
    snprintf(errf, sizeof errf, "%s/stderr", tmpdir);
    const char *keys = "15000,-20000,9000  15000,15000,500  45\n20000,-15000,8000, 15000,15000,500, 40\n";
    tb_test_write_bytes(path, keys, strlen(keys));

    snprintf(args, sizeof args, "render --path '%s' --frames %d --size %dx%d -o '%s' -q", path, N, W, H, frames);
    CHECK_INT_EQ(run(args, out, errf), 0);
    size_t n;
    free(tb_test_read_bytes(errf, &n));
    CHECK_INT_EQ(n, 0); /* -q: nothing on stderr */
    snprintf(args, sizeof args, "render --path '%s' --frames %d --size %dx%d --pipe --fps 25", path, N, W, H);
    CHECK_INT_EQ(run(args, y4m, errf), 0);
    CHECK_GE(count_lines(errf, "frames (boxes"), 1); /* the summary, without -q */
    check_y4m(y4m, frames);

    /* --resume: frame 1 missing, frame 2 a stand-in that must stay. */
    char f0[512], f1[512], f2[512];
    snprintf(f0, sizeof f0, "%s/frame_00000.png", frames);
    snprintf(f1, sizeof f1, "%s/frame_00001.png", frames);
    snprintf(f2, sizeof f2, "%s/frame_00002.png", frames);
    size_t n1;
    unsigned char *orig1 = tb_test_read_bytes(f1, &n1);
    struct stat st0, st0b;
    CHECK(stat(f0, &st0) == 0);
    CHECK(unlink(f1) == 0);
    tb_test_write_bytes(f2, "keep", 4);
    snprintf(args, sizeof args, "render --path '%s' --frames %d --size %dx%d -o '%s' --resume --stats", path, N, W, H,
             frames);
    CHECK_INT_EQ(run(args, out, errf), 0);
    CHECK_INT_EQ(count_lines(out, "{\"frame\": "), 1);   /* one frame rendered ... */
    CHECK_INT_EQ(count_lines(out, "{\"frame\": 1,"), 1); /* ... the missing one */
    CHECK_INT_EQ(count_lines(errf, "--resume: 2 of 3 frames exist"), 1);
    size_t nb;
    unsigned char *again = tb_test_read_bytes(f1, &nb);
    CHECK(nb == n1 && memcmp(again, orig1, n1) == 0); /* the same frame as the whole run's */
    free(again);
    free(orig1);
    unsigned char *kept = tb_test_read_bytes(f2, &nb);
    CHECK(nb == 4 && memcmp(kept, "keep", 4) == 0);
    free(kept);
    CHECK(stat(f0, &st0b) == 0);
    CHECK(st0.st_mtim.tv_sec == st0b.st_mtim.tv_sec && st0.st_mtim.tv_nsec == st0b.st_mtim.tv_nsec);
    /* Everything there: nothing rendered. */
    CHECK_INT_EQ(run(args, out, errf), 0);
    CHECK_INT_EQ(count_lines(out, "{\"frame\": "), 0);
    CHECK_INT_EQ(count_lines(errf, "--resume: 3 of 3 frames exist"), 1);
    /* Without --resume every frame is rendered again. */
    snprintf(args, sizeof args, "render --path '%s' --frames %d --size %dx%d -o '%s' --stats", path, N, W, H, frames);
    CHECK_INT_EQ(run(args, out, errf), 0);
    CHECK_INT_EQ(count_lines(out, "{\"frame\": "), 3);
    printf("ok: --resume rendered exactly the missing frame and kept the others\n");
    return 0;
}
