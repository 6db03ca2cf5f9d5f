/* 8- and 16-bit greyscale PNG height maps through libpng. Samples are the raw
 * grey values; a tRNS grey value (transparent) is taken as nodata. */
#define _POSIX_C_SOURCE 200809L

#include "dem.h"

#include <errno.h>
#include <math.h>
#include <png.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* Everything the decoder touches lives here, outside the setjmp frame, so a
 * longjmp out of libpng leaves nothing indeterminate and cleanup is one place. */
typedef struct png_reader {
    const char *path;
    FILE *f;
    png_structp png;
    png_infop info;
    unsigned char *pixels;  /* one row, or the whole image when interlaced */
    png_bytep *rows;        /* row pointers into pixels (interlaced only) */
    char why[256];          /* libpng's message */
    int io_errno;           /* set when fread failed */
    int truncated;          /* set when the file ended early */
} png_reader;

static void png_on_error(png_structp png, png_const_charp msg)
{
    png_reader *r = png_get_error_ptr(png);
    if (!r->why[0])
        snprintf(r->why, sizeof r->why, "%s", msg);
    png_longjmp(png, 1);
}

static void png_on_warning(png_structp png, png_const_charp msg)
{
    (void)png;
    (void)msg;
}

static void png_on_read(png_structp png, png_bytep data, size_t len)
{
    png_reader *r = png_get_io_ptr(png);
    if (fread(data, 1, len, r->f) == len)
        return;
    if (ferror(r->f)) {
        r->io_errno = errno ? errno : EIO;
        png_error(png, "read error");
    }
    r->truncated = 1;
    png_error(png, "file is truncated");
}

static tb_status png_longjmp_status(const png_reader *r, tb_error *err)
{
    if (r->io_errno)
        return tb_fail(err, TB_EIO, "%s: read error: %s", r->path, strerror(r->io_errno));
    if (r->truncated)
        return tb_fail(err, TB_EFORMAT, "%s: PNG file is truncated", r->path);
    return tb_fail(err, TB_EFORMAT, "%s: corrupt PNG: %s", r->path,
                   r->why[0] ? r->why : "libpng gave no reason");
}

static void png_convert_row(const unsigned char *src, float *dst, int w, int depth16,
                            const tb_dem *dem)
{
    for (int i = 0; i < w; i++) {
        unsigned v = depth16 ? (unsigned)src[2 * i] << 8 | src[2 * i + 1] : src[i];
        dst[i] = dem->has_nodata && v == dem->nodata ? NAN : (float)v;
    }
}

static tb_status png_header(png_reader *r, tb_dem *dem, int *depth16, tb_error *err)
{
    png_uint_32 w = 0, h = 0;
    int depth = 0, ctype = 0, interlace = 0;
    png_read_info(r->png, r->info);
    png_get_IHDR(r->png, r->info, &w, &h, &depth, &ctype, &interlace, NULL, NULL);
    if (ctype != PNG_COLOR_TYPE_GRAY)
        return tb_fail(err, TB_EFORMAT, "%s: not greyscale (PNG colour type %d%s); height maps "
                       "must be 8- or 16-bit grey without alpha", r->path, ctype,
                       ctype == PNG_COLOR_TYPE_PALETTE ? ", palette"
                       : ctype & PNG_COLOR_MASK_ALPHA ? ", with alpha" : ", RGB");
    tb_status st = tb_dem_check_size(w, h, r->path, err);
    if (st != TB_OK)
        return st;
    dem->width = (int)w;
    dem->height = (int)h;
    dem->sx = dem->sy = dem->sz = 1;
    snprintf(dem->format, sizeof dem->format, "PNG");
    snprintf(dem->sample_type, sizeof dem->sample_type, "%s", depth == 16 ? "uint16" : "uint8");
    *depth16 = depth == 16;
    png_color_16p trans = NULL;
    if (png_get_tRNS(r->png, r->info, NULL, NULL, &trans) && trans) {
        dem->has_nodata = 1;
        dem->nodata = trans->gray;
    }
    return TB_OK;
}

/* Allocates the pixel buffer: a row, or the whole image for Adam7, which
 * libpng fills over seven passes. */
static tb_status png_buffers(png_reader *r, int interlaced, size_t rowbytes, int height,
                             tb_error *err)
{
    size_t nrows = interlaced ? (size_t)height : 1;
    if (rowbytes != 0 && nrows > SIZE_MAX / rowbytes)
        return tb_fail(err, TB_ELIMIT, "%s: image too large for this address space", r->path);
    r->pixels = malloc(rowbytes * nrows);
    if (interlaced && r->pixels)
        r->rows = malloc(nrows * sizeof *r->rows);
    if (!r->pixels || (interlaced && !r->rows))
        return tb_fail(err, TB_ENOMEM, "%s: cannot allocate %zu bytes of PNG rows", r->path,
                       rowbytes * nrows);
    for (size_t i = 0; interlaced && i < nrows; i++)
        r->rows[i] = r->pixels + i * rowbytes;
    return TB_OK;
}

/* The only function that calls setjmp. After a longjmp it reads nothing but
 * r and err, which it never modifies, so no local needs to be volatile. */
static tb_status png_decode(png_reader *r, tb_dem *dem, int header_only, tb_error *err)
{
    if (setjmp(png_jmpbuf(r->png)))
        return png_longjmp_status(r, err);
    png_set_read_fn(r->png, r, png_on_read);
    /* Our own limits (tb_dem_check_size) decide, not libpng's 1e6 default. */
    png_set_user_limits(r->png, 0x7fffffff, 0x7fffffff);
    int depth16 = 0;
    tb_status st = png_header(r, dem, &depth16, err);
    if (st != TB_OK || header_only)
        return st;
    png_set_packing(r->png); /* 1/2/4-bit grey: one byte per sample, values unscaled */
    int passes = png_set_interlace_handling(r->png);
    png_read_update_info(r->png, r->info);
    size_t rowbytes = png_get_rowbytes(r->png, r->info);
    if (rowbytes < (size_t)dem->width * (depth16 ? 2 : 1))
        return tb_fail(err, TB_EFORMAT, "%s: unexpected PNG row size %zu", r->path, rowbytes);
    if ((st = tb_dem_alloc(dem, dem->width, dem->height, r->path, err)) != TB_OK ||
        (st = png_buffers(r, passes > 1, rowbytes, dem->height, err)) != TB_OK)
        return st;
    if (passes > 1)
        png_read_image(r->png, r->rows);
    for (int y = 0; y < dem->height; y++) {
        const unsigned char *src = passes > 1 ? r->rows[y] : r->pixels;
        if (passes == 1)
            png_read_row(r->png, r->pixels, NULL);
        png_convert_row(src, dem->h + (size_t)y * dem->width, dem->width, depth16, dem);
    }
    png_read_end(r->png, NULL); /* checks the trailing chunks' CRCs and IEND */
    return TB_OK;
}

tb_status tb_dem_png_read(const char *path, tb_dem *dem, int header_only, tb_error *err)
{
    memset(dem, 0, sizeof *dem);
    png_reader r;
    memset(&r, 0, sizeof r);
    r.path = path;
    r.f = fopen(path, "rb");
    if (!r.f)
        return tb_fail(err, TB_EIO, "%s: cannot open: %s", path, strerror(errno));
    tb_status st = TB_OK;
    r.png = png_create_read_struct(PNG_LIBPNG_VER_STRING, &r, png_on_error, png_on_warning);
    if (r.png)
        r.info = png_create_info_struct(r.png);
    if (!r.png || !r.info)
        st = tb_fail(err, TB_ENOMEM, "%s: cannot create the PNG decoder", path);
    else
        st = png_decode(&r, dem, header_only, err);
    png_destroy_read_struct(r.png ? &r.png : NULL, r.info ? &r.info : NULL, NULL);
    free(r.rows);
    free(r.pixels);
    fclose(r.f);
    if (st != TB_OK)
        tb_dem_free(dem);
    return st;
}
