/* Image writers: exact round trips, atomic replacement, no partial files on
 * failure, and the early writability check. */
#define _POSIX_C_SOURCE 200809L

#include "image_io.h"
#include "texture.h"
#include "test.h"
#include "test_tmpdir.h"

#include <dirent.h>
#include <math.h>
#include <png.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <tiffio.h>
#include <unistd.h>

static char tmpdir[64];

static const char *tmp_path(char *buf, size_t n, const char *name)
{
    snprintf(buf, n, "%s/%s", tmpdir, name);
    return buf;
}

/* Entries in dir other than . and .. */
static int count_entries(const char *dir)
{
    DIR *d = opendir(dir);
    CHECK(d);
    int n = 0;
    struct dirent *e;
    while ((e = readdir(d)) != NULL)
        if (strcmp(e->d_name, ".") != 0 && strcmp(e->d_name, "..") != 0)
            n++;
    closedir(d);
    return n;
}

static int exists(const char *path)
{
    struct stat sb;
    return stat(path, &sb) == 0;
}

/* ---- PNG ---- */

static uint8_t *make_rgba(int w, int h)
{
    uint8_t *p = malloc((size_t)w * h * 4);
    CHECK(p);
    for (int i = 0; i < w * h * 4; i++)
        p[i] = (uint8_t)(i * 37 + i / 7);
    return p;
}

static void test_png_roundtrip(int w, int h)
{
    char path[512];
    tmp_path(path, sizeof path, "out.png");
    uint8_t *rgba = make_rgba(w, h);
    tb_error err = {0};
    CHECK_INT_EQ(tb_write_png_rgba(path, w, h, rgba, &err), TB_OK);

    png_image img;
    memset(&img, 0, sizeof img);
    img.version = PNG_IMAGE_VERSION;
    CHECK(png_image_begin_read_from_file(&img, path));
    CHECK_INT_EQ(img.width, w);
    CHECK_INT_EQ(img.height, h);
    CHECK(img.format == PNG_FORMAT_RGBA); /* stored as 8-bit RGBA, no conversion */
    uint8_t *back = malloc(PNG_IMAGE_SIZE(img));
    CHECK(back);
    CHECK(png_image_finish_read(&img, NULL, back, 0, NULL));
    CHECK(memcmp(back, rgba, (size_t)w * h * 4) == 0); /* row 0 at the top */
    free(back);
    free(rgba);

    struct stat sb;
    CHECK(stat(path, &sb) == 0);
    CHECK_INT_EQ(sb.st_mode & 0777, 0644);
    CHECK_INT_EQ(count_entries(tmpdir), 1); /* no temporary left beside it */
    unlink(path);
}

/* ---- float TIFF ---- */

static float *make_depth(int w, int h)
{
    float *d = malloc(sizeof *d * w * h);
    CHECK(d);
    for (int i = 0; i < w * h; i++)
        d[i] = (float)i * 0.37f - 12.0f;
    d[0] = INFINITY; /* a miss */
    d[1] = -INFINITY;
    d[2] = NAN;
    d[3] = -0.0f;
    d[4] = 1e-42f; /* subnormal */
    d[5] = 3.4028235e38f;
    d[w * h - 1] = INFINITY;
    return d;
}

static void test_tiff_roundtrip(int w, int h)
{
    char path[512];
    tmp_path(path, sizeof path, "depth.tif");
    float *d = make_depth(w, h);
    tb_error err = {0};
    tb_status st = tb_write_tiff_float(path, w, h, d, &err);
    if (st != TB_OK)
        fprintf(stderr, "%s\n", err.msg);
    CHECK_INT_EQ(st, TB_OK);

    /* Our reader: bit for bit (NaN payload included, -0 stays -0). */
    int rw = 0, rh = 0;
    float *back = NULL;
    CHECK_INT_EQ(tb_read_tiff_float(path, &rw, &rh, &back, &err), TB_OK);
    CHECK_INT_EQ(rw, w);
    CHECK_INT_EQ(rh, h);
    CHECK(memcmp(back, d, sizeof *d * w * h) == 0);
    CHECK(isinf(back[0]) && back[0] > 0);
    free(back);

    /* Plain libtiff: the tags SCENE.md asks for, row 0 first. */
    TIFF *tif = TIFFOpen(path, "r");
    CHECK(tif);
    uint32_t tw = 0, th = 0;
    uint16_t bps = 0, spp = 0, fmt = 0, photo = 0, comp = 0;
    CHECK(TIFFGetField(tif, TIFFTAG_IMAGEWIDTH, &tw) && tw == (uint32_t)w);
    CHECK(TIFFGetField(tif, TIFFTAG_IMAGELENGTH, &th) && th == (uint32_t)h);
    CHECK(TIFFGetField(tif, TIFFTAG_BITSPERSAMPLE, &bps) && bps == 32);
    CHECK(TIFFGetFieldDefaulted(tif, TIFFTAG_SAMPLESPERPIXEL, &spp) && spp == 1);
    CHECK(TIFFGetField(tif, TIFFTAG_SAMPLEFORMAT, &fmt) && fmt == SAMPLEFORMAT_IEEEFP);
    CHECK(TIFFGetField(tif, TIFFTAG_PHOTOMETRIC, &photo) && photo == PHOTOMETRIC_MINISBLACK);
    CHECK(TIFFGetField(tif, TIFFTAG_COMPRESSION, &comp));
    CHECK(comp == COMPRESSION_NONE || comp == COMPRESSION_ADOBE_DEFLATE);
    CHECK(!TIFFIsTiled(tif));
    float *row = malloc(TIFFScanlineSize(tif));
    CHECK(row);
    for (uint32_t r = 0; r < th; r++) {
        CHECK(TIFFReadScanline(tif, row, r, 0) == 1);
        CHECK(memcmp(row, d + (size_t)r * w, sizeof *d * w) == 0);
    }
    free(row);
    TIFFClose(tif);
    free(d);
    CHECK_INT_EQ(count_entries(tmpdir), 1);
    unlink(path);
}

/* A second write replaces the first as a whole. */
static void test_replace(void)
{
    char path[512];
    tmp_path(path, sizeof path, "again.tif");
    tb_error err = {0};
    float a[4] = {1, 2, 3, 4}, b[6] = {9, 8, 7, 6, 5, 4};
    CHECK_INT_EQ(tb_write_tiff_float(path, 2, 2, a, &err), TB_OK);
    CHECK_INT_EQ(tb_write_tiff_float(path, 3, 2, b, &err), TB_OK);
    int w, h;
    float *back;
    CHECK_INT_EQ(tb_read_tiff_float(path, &w, &h, &back, &err), TB_OK);
    CHECK(w == 3 && h == 2 && memcmp(back, b, sizeof b) == 0);
    free(back);
    unlink(path);
}

/* ---- failures leave nothing behind ---- */

static void expect_write_failure(const char *path, const char *dir_to_check, int before)
{
    uint8_t rgba[16] = {0};
    float depth[4] = {0};
    tb_error err = {0};
    CHECK_INT_EQ(tb_write_png_rgba(path, 2, 2, rgba, &err), TB_EIO);
    CHECK(strstr(err.msg, path) == err.msg); /* "<path>: ..." */
    CHECK(strchr(err.msg, '\n') == NULL);
    if (getenv("TB_TEST_VERBOSE"))
        printf("  %s\n", err.msg);
    CHECK_INT_EQ(tb_write_tiff_float(path, 2, 2, depth, &err), TB_EIO);
    CHECK(strstr(err.msg, path) == err.msg);
    if (getenv("TB_TEST_VERBOSE"))
        printf("  %s\n", err.msg);
    if (dir_to_check)
        CHECK_INT_EQ(count_entries(dir_to_check), before);
}

static void test_write_failures(void)
{
    char path[600], sub[512];
    /* Missing directory: fails, and creates nothing. */
    tmp_path(path, sizeof path, "no/such/dir/out.png");
    expect_write_failure(path, tmpdir, count_entries(tmpdir));
    CHECK(!exists(path));
    tb_error err = {0};
    CHECK_INT_EQ(tb_check_writable(path, &err), TB_EIO);
    CHECK(strstr(err.msg, path) == err.msg);

    /* The destination is a directory: the temporary file is written, the
     * rename fails, and the temporary file must be gone again. */
    tmp_path(sub, sizeof sub, "a_directory");
    CHECK(mkdir(sub, 0755) == 0);
    expect_write_failure(sub, tmpdir, count_entries(tmpdir));
    CHECK_INT_EQ(tb_check_writable(sub, &err), TB_EIO);
    CHECK(strstr(err.msg, sub) == err.msg);
    rmdir(sub);

    /* A path whose "directory" is a regular file. */
    tmp_path(sub, sizeof sub, "plain_file");
    FILE *f = fopen(sub, "w");
    CHECK(f);
    fclose(f);
    snprintf(path, sizeof path, "%s/out.png", sub);
    expect_write_failure(path, tmpdir, count_entries(tmpdir));
    CHECK_INT_EQ(tb_check_writable(path, &err), TB_EIO);
    CHECK(strstr(err.msg, path) == err.msg);
    unlink(sub);

    /* Read-only directory (permission bits do not stop root). */
    if (geteuid() != 0) {
        tmp_path(sub, sizeof sub, "readonly");
        CHECK(mkdir(sub, 0555) == 0);
        snprintf(path, sizeof path, "%s/out.tif", sub);
        expect_write_failure(path, sub, 0);
        CHECK_INT_EQ(tb_check_writable(path, &err), TB_EIO);
        chmod(sub, 0755);
        rmdir(sub);
    } else if (exists("/proc/self/status")) {
        /* Permission bits do not stop root, but procfs refuses new files
         * to everyone: the same failure, a directory that cannot take one. */
        snprintf(path, sizeof path, "/proc/self/terrabox-out.tif");
        expect_write_failure(path, NULL, 0);
        CHECK(!exists(path));
        CHECK_INT_EQ(tb_check_writable(path, &err), TB_EIO);
        CHECK(strstr(err.msg, path) == err.msg);
    } else {
        printf("SKIP: read-only directory check (running as root, and no /proc)\n");
    }

    /* Bad arguments are refused before any file is made. */
    int before = count_entries(tmpdir);
    tmp_path(path, sizeof path, "bad.png");
    uint8_t px[4] = {0};
    CHECK(tb_write_png_rgba(path, 0, 1, px, &err) != TB_OK);
    CHECK(tb_write_tiff_float(path, 1, -1, (const float *)px, &err) != TB_OK);
    CHECK(tb_write_png_rgba(path, 1, 1, NULL, &err) != TB_OK);
    CHECK(strstr(err.msg, path) == err.msg);
    CHECK_INT_EQ(count_entries(tmpdir), before);
}

/* ---- the float reader refuses what is not a float32 depth map ---- */

static void test_read_failures(void)
{
    char path[512];
    tb_error err = {0};
    int w = 7, h = 7;
    float *data = (float *)&w; /* must be reset to NULL */

    tmp_path(path, sizeof path, "missing.tif");
    CHECK_INT_EQ(tb_read_tiff_float(path, &w, &h, &data, &err), TB_EIO);
    CHECK(data == NULL && w == 0 && h == 0);
    CHECK(strstr(err.msg, path) == err.msg);

    /* A uint16 TIFF. */
    tmp_path(path, sizeof path, "u16.tif");
    TIFF *tif = TIFFOpen(path, "w");
    CHECK(tif);
    TIFFSetField(tif, TIFFTAG_IMAGEWIDTH, 2);
    TIFFSetField(tif, TIFFTAG_IMAGELENGTH, 1);
    TIFFSetField(tif, TIFFTAG_BITSPERSAMPLE, 16);
    TIFFSetField(tif, TIFFTAG_SAMPLESPERPIXEL, 1);
    TIFFSetField(tif, TIFFTAG_PHOTOMETRIC, PHOTOMETRIC_MINISBLACK);
    uint16_t px[2] = {1, 2};
    CHECK(TIFFWriteScanline(tif, px, 0, 0) == 1);
    TIFFClose(tif);
    CHECK_INT_EQ(tb_read_tiff_float(path, &w, &h, &data, &err), TB_EFORMAT);
    CHECK(data == NULL);
    CHECK(strstr(err.msg, path) == err.msg && strstr(err.msg, "float32"));

    /* A PNG is not a TIFF. */
    tmp_path(path, sizeof path, "img.png");
    uint8_t rgba[4] = {1, 2, 3, 4};
    CHECK_INT_EQ(tb_write_png_rgba(path, 1, 1, rgba, &err), TB_OK);
    CHECK_INT_EQ(tb_read_tiff_float(path, &w, &h, &data, &err), TB_EFORMAT);
    CHECK(data == NULL);
    CHECK(strstr(err.msg, path) == err.msg);

    /* A truncated float TIFF. */
    tmp_path(path, sizeof path, "cut.tif");
    float *d = make_depth(64, 64);
    CHECK_INT_EQ(tb_write_tiff_float(path, 64, 64, d, &err), TB_OK);
    free(d);
    CHECK(truncate(path, 300) == 0);
    CHECK_INT_EQ(tb_read_tiff_float(path, &w, &h, &data, &err), TB_EFORMAT);
    CHECK(data == NULL);
    unlink(path);
}

/* ---- tb_check_writable ---- */

static void test_check_writable(void)
{
    char path[512];
    tb_error err = {0};
    int before = count_entries(tmpdir);
    tmp_path(path, sizeof path, "will_write.png");
    CHECK_INT_EQ(tb_check_writable(path, &err), TB_OK);
    CHECK(!exists(path));
    CHECK_INT_EQ(count_entries(tmpdir), before); /* its probe file is gone */

    /* An existing file may be replaced. */
    FILE *f = fopen(path, "w");
    CHECK(f);
    fclose(f);
    CHECK_INT_EQ(tb_check_writable(path, &err), TB_OK);
    unlink(path);

    /* A bare name is relative to the working directory. */
    char cwd[512];
    CHECK(getcwd(cwd, sizeof cwd));
    CHECK(chdir(tmpdir) == 0);
    CHECK_INT_EQ(tb_check_writable("bare.png", &err), TB_OK);
    CHECK_INT_EQ(tb_check_writable("missing_dir/bare.png", &err), TB_EIO);
    CHECK(strstr(err.msg, "missing_dir/bare.png") == err.msg);
    CHECK(chdir(cwd) == 0);
    CHECK_INT_EQ(count_entries(tmpdir), before);

    CHECK_INT_EQ(tb_check_writable("/tmp", &err), TB_EIO); /* a directory */
    CHECK_INT_EQ(tb_check_writable("", &err), TB_EIO);
    if (getenv("TB_TEST_VERBOSE"))
        printf("  %s\n", err.msg);
}

/* ---- RGB textures (--texture) ---- */

/* A hand-made 5x4 RGB texture in PNG (8-bit RGBA, alpha dropped) and in TIFF
 * (8-bit RGB, written here with libtiff) reads back texel for texel, rows
 * north (top) first; tb_texture_fit takes the DEM's size or one less each
 * way and names both sizes otherwise. */
static void test_texture(void)
{
    enum { W = 5, H = 4 };
    uint8_t rgba[W * H * 4], rgb[W * H * 3];
    for (int i = 0; i < W * H; i++)
        for (int k = 0; k < 4; k++) {
            uint8_t v = (uint8_t)(i * 41 + k * 97 + 3);
            rgba[4 * i + k] = k == 3 ? (uint8_t)(i * 13) : v;
            if (k < 3) rgb[3 * i + k] = v;
        }
    char png[512], tif[512], deep[512], none[512];
    tmp_path(png, sizeof png, "tex.png");
    tmp_path(tif, sizeof tif, "tex.tif");
    tmp_path(deep, sizeof deep, "tex16.png");
    tmp_path(none, sizeof none, "none.png");
    tb_error err = {0};
    CHECK_INT_EQ(tb_write_png_rgba(png, W, H, rgba, &err), TB_OK);
    TIFF *t = TIFFOpen(tif, "w");
    CHECK(t);
    TIFFSetField(t, TIFFTAG_IMAGEWIDTH, W);
    TIFFSetField(t, TIFFTAG_IMAGELENGTH, H);
    TIFFSetField(t, TIFFTAG_SAMPLESPERPIXEL, 3);
    TIFFSetField(t, TIFFTAG_BITSPERSAMPLE, 8);
    TIFFSetField(t, TIFFTAG_PHOTOMETRIC, PHOTOMETRIC_RGB);
    TIFFSetField(t, TIFFTAG_PLANARCONFIG, PLANARCONFIG_CONTIG);
    TIFFSetField(t, TIFFTAG_ROWSPERSTRIP, 1);
    for (int r = 0; r < H; r++) CHECK(TIFFWriteScanline(t, rgb + 3 * W * r, (uint32_t)r, 0) == 1);
    TIFFClose(t);
    const char *files[] = {png, tif};
    for (int f = 0; f < 2; f++) {
        tb_texture tx;
        CHECK_INT_EQ(tb_texture_read(files[f], &tx, &err), TB_OK);
        CHECK_INT_EQ(tx.w, W);
        CHECK_INT_EQ(tx.h, H);
        CHECK(memcmp(tx.rgb, rgb, sizeof rgb) == 0);
        CHECK_INT_EQ(tb_texture_fit(&tx, files[f], W, H, &err), TB_OK);
        CHECK_INT_EQ(tx.cells, 0);
        CHECK_INT_EQ(tb_texture_fit(&tx, files[f], W + 1, H + 1, &err), TB_OK);
        CHECK_INT_EQ(tx.cells, 1);
        CHECK_INT_EQ(tb_texture_fit(&tx, files[f], W + 1, H, &err), TB_EFORMAT); /* one way less only */
        CHECK_INT_EQ(tb_texture_fit(&tx, files[f], W, H + 1, &err), TB_EFORMAT);
        char want[1024];
        snprintf(want, sizeof want, "%s: texture is 5x4 pixels, the DEM 5x5 samples: it needs 5x5 (a texel per sample) "
                 "or 4x4 (a texel per cell)", files[f]);
        CHECK(strcmp(err.msg, want) == 0);
        tb_texture_free(&tx);
    }
    /* 16-bit PNG: refused, naming the file. */
    png_image img;
    memset(&img, 0, sizeof img);
    img.version = PNG_IMAGE_VERSION;
    img.width = W;
    img.height = H;
    img.format = PNG_FORMAT_LINEAR_RGB;
    uint16_t px16[W * H * 3] = {0};
    CHECK(png_image_write_to_file(&img, deep, 0, px16, 0, NULL));
    tb_texture tx;
    CHECK_INT_EQ(tb_texture_read(deep, &tx, &err), TB_EFORMAT);
    CHECK(strstr(err.msg, deep) && strstr(err.msg, "16-bit"));
    CHECK(tx.rgb == NULL);
    CHECK_INT_EQ(tb_texture_read(none, &tx, &err), TB_EIO);
    CHECK(strstr(err.msg, none) != NULL);
    unlink(png);
    unlink(tif);
    unlink(deep);
    printf("textures: PNG and TIFF read back, sizes fitted to the DEM\n");
}

int main(void)
{
    tb_test_make_tmpdir(tmpdir, sizeof tmpdir, "image-io");
    test_png_roundtrip(7, 5);
    test_png_roundtrip(1600, 900);
    test_tiff_roundtrip(7, 5);
    test_tiff_roundtrip(1600, 900);
    test_replace();
    test_write_failures();
    test_read_failures();
    test_check_writable();
    test_texture();
    printf("image I/O tests passed\n");
    return 0;
}
