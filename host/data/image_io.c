/* Image writers (PNG RGBA8, float32 TIFF) and the float TIFF reader.
 *
 * Every writer writes "<path>.tmp.XXXXXX" in the destination directory and
 * renames it over path only after the whole file was written, flushed and
 * closed without error; on any failure the temporary file is removed.
 * libtiff's global handlers are silenced as in dem_tiff.c (process-global,
 * not thread-safe); messages are captured per handle. */
#define _POSIX_C_SOURCE 200809L

#include "image_io.h"
#include "tiff_log.h"
#include "dem.h"

#include <errno.h>
#include <png.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/stat.h>
#include <tiffio.h>
#include <unistd.h>

/* ---- temporary file beside the destination ---- */

typedef struct tmp_file {
    char *name;
    int fd;
} tmp_file;

static tb_status tmp_create(const char *path, tmp_file *t, tb_error *err)
{
    static const char suffix[] = ".tmp.XXXXXX";
    t->fd = -1;
    size_t len = strlen(path);
    if (len == 0)
        return tb_fail(err, TB_EIO, "(empty path): no output file name");
    t->name = malloc(len + sizeof suffix);
    if (!t->name)
        return tb_fail(err, TB_ENOMEM, "%s: out of memory", path);
    memcpy(t->name, path, len);
    memcpy(t->name + len, suffix, sizeof suffix);
    t->fd = mkstemp(t->name);
    if (t->fd < 0) {
        int e = errno;
        free(t->name);
        t->name = NULL;
        return tb_fail(err, TB_EIO, "%s: cannot create a file in its directory: %s", path,
                       strerror(e));
    }
    /* mkstemp makes 0600; an image should be readable like any other output. */
    (void)fchmod(t->fd, 0644);
    return TB_OK;
}

static void tmp_discard(tmp_file *t)
{
    if (t->fd >= 0)
        close(t->fd);
    if (t->name) {
        unlink(t->name);
        free(t->name);
    }
    t->fd = -1;
    t->name = NULL;
}

/* fsync + close, then rename into place; t is consumed either way. */
static tb_status tmp_commit(const char *path, tmp_file *t, tb_error *err)
{
    int fd = t->fd;
    t->fd = -1;
    if (fsync(fd) != 0 && errno != EINVAL && errno != EROFS) {
        int e = errno;
        close(fd);
        tmp_discard(t);
        return tb_fail(err, TB_EIO, "%s: write error: %s", path, strerror(e));
    }
    if (close(fd) != 0) {
        int e = errno;
        tmp_discard(t);
        return tb_fail(err, TB_EIO, "%s: write error: %s", path, strerror(e));
    }
    if (rename(t->name, path) != 0) {
        int e = errno;
        tmp_discard(t);
        return tb_fail(err, TB_EIO, "%s: cannot move the finished file into place: %s", path,
                       strerror(e));
    }
    free(t->name);
    t->name = NULL;
    return TB_OK;
}

static tb_status check_image_args(const char *path, int w, int h, const void *data, tb_error *err)
{
    if (!path)
        return tb_fail(err, TB_EIO, "(null path): no output file name");
    if (w < 1 || h < 1 || !data)
        return tb_fail(err, TB_EUSAGE, "%s: invalid image %d x %d%s", path, w, h,
                       data ? "" : " (no pixels)");
    return TB_OK;
}

/* ---- PNG ---- */

typedef struct png_writer {
    int fd;
    png_structp png;
    png_infop info;
    char why[256];
    int io_errno;
} png_writer;

static void pngw_on_error(png_structp png, png_const_charp msg)
{
    png_writer *wr = png_get_error_ptr(png);
    if (!wr->why[0])
        snprintf(wr->why, sizeof wr->why, "%s", msg);
    png_longjmp(png, 1);
}

static void pngw_on_warning(png_structp png, png_const_charp msg)
{
    (void)png;
    (void)msg;
}

/* Straight write(2) on the temporary file's descriptor: no stdio buffer
 * whose late flush could fail unseen. */
static void pngw_on_write(png_structp png, png_bytep data, size_t len)
{
    png_writer *wr = png_get_io_ptr(png);
    while (len > 0) {
        ssize_t n = write(wr->fd, data, len);
        if (n < 0 && errno == EINTR)
            continue;
        if (n <= 0) {
            wr->io_errno = n < 0 ? errno : EIO;
            png_error(png, "write error");
        }
        data += n;
        len -= (size_t)n;
    }
}

static void pngw_on_flush(png_structp png)
{
    (void)png;
}

/* Calls setjmp; after a longjmp it reads only wr, which it never modifies. */
static int pngw_encode(png_writer *wr, int w, int h, const uint8_t *rgba)
{
    if (setjmp(png_jmpbuf(wr->png)))
        return 0;
    png_set_write_fn(wr->png, wr, pngw_on_write, pngw_on_flush);
    png_set_IHDR(wr->png, wr->info, (png_uint_32)w, (png_uint_32)h, 8, PNG_COLOR_TYPE_RGB_ALPHA,
                 PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
    png_write_info(wr->png, wr->info);
    for (int y = 0; y < h; y++)
        png_write_row(wr->png, rgba + (size_t)y * (size_t)w * 4);
    png_write_end(wr->png, NULL);
    return 1;
}

tb_status tb_write_png_rgba(const char *path, int w, int h, const uint8_t *rgba, tb_error *err)
{
    tb_status st = check_image_args(path, w, h, rgba, err);
    if (st != TB_OK)
        return st;
    if ((size_t)w > SIZE_MAX / 4 / (size_t)h || w > 0x7fffffff / 4)
        return tb_fail(err, TB_ELIMIT, "%s: image %d x %d is too large for PNG", path, w, h);
    tmp_file t;
    if ((st = tmp_create(path, &t, err)) != TB_OK)
        return st;
    png_writer wr;
    memset(&wr, 0, sizeof wr);
    wr.fd = t.fd;
    wr.png = png_create_write_struct(PNG_LIBPNG_VER_STRING, &wr, pngw_on_error, pngw_on_warning);
    if (wr.png)
        wr.info = png_create_info_struct(wr.png);
    if (!wr.png || !wr.info)
        st = tb_fail(err, TB_ENOMEM, "%s: cannot create the PNG encoder", path);
    else if (!pngw_encode(&wr, w, h, rgba))
        st = wr.io_errno ? tb_fail(err, TB_EIO, "%s: write error: %s", path, strerror(wr.io_errno))
                         : tb_fail(err, TB_EIO, "%s: PNG encoding failed: %s", path, wr.why);
    png_destroy_write_struct(wr.png ? &wr.png : NULL, wr.info ? &wr.info : NULL);
    if (st != TB_OK) {
        tmp_discard(&t);
        return st;
    }
    return tmp_commit(path, &t, err);
}

/* ---- float32 TIFF ---- */

/* Opens a TIFF writer on a duplicate of fd: TIFFClose closes its own
 * descriptor, and we still need ours to fsync and to see close() fail. */
static TIFF *tiffw_open(int fd, const char *name, tb_tiff_log *log)
{
    int dfd = dup(fd);
    if (dfd < 0) {
        snprintf(log->text, sizeof log->text, "%s", strerror(errno));
        return NULL;
    }
    TIFFOpenOptions *opts = tb_tiff_log_options(log);
    TIFF *tif = NULL;
    if (opts) {
        tif = TIFFFdOpenExt(dfd, name, "w", opts);
        TIFFOpenOptionsFree(opts);
    }
    if (!tif) {
        close(dfd);
        if (!log->text[0])
            snprintf(log->text, sizeof log->text, "cannot start the TIFF encoder");
    }
    return tif;
}

static int tiffw_encode(TIFF *tif, int w, int h, const float *data)
{
    int ok = TIFFSetField(tif, TIFFTAG_IMAGEWIDTH, (uint32_t)w) &&
             TIFFSetField(tif, TIFFTAG_IMAGELENGTH, (uint32_t)h) &&
             TIFFSetField(tif, TIFFTAG_SAMPLESPERPIXEL, (uint16_t)1) &&
             TIFFSetField(tif, TIFFTAG_BITSPERSAMPLE, (uint16_t)32) &&
             TIFFSetField(tif, TIFFTAG_SAMPLEFORMAT, (uint16_t)SAMPLEFORMAT_IEEEFP) &&
             TIFFSetField(tif, TIFFTAG_PHOTOMETRIC, (uint16_t)PHOTOMETRIC_MINISBLACK) &&
             TIFFSetField(tif, TIFFTAG_PLANARCONFIG, (uint16_t)PLANARCONFIG_CONTIG) &&
             TIFFSetField(tif, TIFFTAG_ORIENTATION, (uint16_t)ORIENTATION_TOPLEFT) &&
             TIFFSetField(tif, TIFFTAG_COMPRESSION, (uint16_t)COMPRESSION_ADOBE_DEFLATE) &&
             TIFFSetField(tif, TIFFTAG_ROWSPERSTRIP, TIFFDefaultStripSize(tif, 0));
    /* libtiff may encode in place: hand it a copy of each row. */
    float *row = ok ? malloc((size_t)w * sizeof *row) : NULL;
    ok = ok && row;
    for (int y = 0; ok && y < h; y++) {
        memcpy(row, data + (size_t)y * (size_t)w, (size_t)w * sizeof *row);
        ok = TIFFWriteScanline(tif, row, (uint32_t)y, 0) == 1;
    }
    free(row);
    return ok && TIFFWriteDirectory(tif);
}

int tb_is_tiff_name(const char *path)
{
    size_t n = strlen(path);
    return (n >= 4 && !strcasecmp(path + n - 4, ".tif")) || (n >= 5 && !strcasecmp(path + n - 5, ".tiff"));
}

tb_status tb_write_tiff_float(const char *path, int w, int h, const float *data, tb_error *err)
{
    tb_status st = check_image_args(path, w, h, data, err);
    if (st != TB_OK)
        return st;
    if ((size_t)w > SIZE_MAX / sizeof(float) / (size_t)h)
        return tb_fail(err, TB_ELIMIT, "%s: image %d x %d is too large", path, w, h);
    tmp_file t;
    if ((st = tmp_create(path, &t, err)) != TB_OK)
        return st;
    tb_tiff_log log = {t.name, {0}};
    TIFF *tif = tiffw_open(t.fd, t.name, &log);
    int ok = tif && tiffw_encode(tif, w, h, data);
    if (tif)
        TIFFClose(tif);
    if (!ok) {
        tmp_discard(&t);
        return tb_fail(err, TB_EIO, "%s: cannot write TIFF: %s", path,
                       tb_tiff_log_why(&log));
    }
    return tmp_commit(path, &t, err);
}

tb_status tb_read_tiff_float(const char *path, int *w, int *h, float **data, tb_error *err)
{
    *data = NULL;
    *w = *h = 0;
    /* The DEM reader already handles strips, tiles and every codec; check
     * the sample type from the header before decoding. A GDAL nodata tag, if
     * present, turns its samples into NaN. */
    tb_dem d;
    tb_status st = tb_dem_tiff_read(path, &d, 1, err);
    if (st != TB_OK)
        return st;
    if (strcmp(d.sample_type, "float32") != 0) {
        st = tb_fail(err, TB_EFORMAT, "%s: %s samples, expected float32", path, d.sample_type);
        tb_dem_free(&d);
        return st;
    }
    tb_dem_free(&d);
    if ((st = tb_dem_tiff_read(path, &d, 0, err)) != TB_OK)
        return st;
    *w = d.width;
    *h = d.height;
    *data = d.h;
    return TB_OK;
}

/* ---- checking an output path ---- */

tb_status tb_check_writable(const char *path, tb_error *err)
{
    if (!path || !*path)
        return tb_fail(err, TB_EIO, "(empty path): no output file name");
    struct stat sb;
    if (stat(path, &sb) == 0 && S_ISDIR(sb.st_mode))
        return tb_fail(err, TB_EIO, "%s: is a directory, not a file name", path);
    /* The directory part: everything up to the last '/', or "." without one. */
    const char *slash = strrchr(path, '/');
    size_t dlen = slash ? (size_t)(slash - path) : 1;
    char *dir = malloc(dlen + 2);
    if (!dir)
        return tb_fail(err, TB_ENOMEM, "%s: out of memory", path);
    if (!slash)
        strcpy(dir, ".");
    else if (dlen == 0)
        strcpy(dir, "/");
    else {
        memcpy(dir, path, dlen);
        dir[dlen] = '\0';
    }
    tb_status st = TB_OK;
    if (stat(dir, &sb) != 0)
        st = tb_fail(err, TB_EIO, "%s: directory %s: %s", path, dir, strerror(errno));
    else if (!S_ISDIR(sb.st_mode))
        st = tb_fail(err, TB_EIO, "%s: %s is not a directory", path, dir);
    free(dir);
    if (st != TB_OK)
        return st;
    /* Permission bits do not tell the whole truth (read-only mounts, ACLs,
     * root): try what the writers will do. */
    tmp_file t;
    if ((st = tmp_create(path, &t, err)) != TB_OK)
        return st;
    tmp_discard(&t);
    return TB_OK;
}
