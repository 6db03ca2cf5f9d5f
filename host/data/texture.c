#define _POSIX_C_SOURCE 200809L
#include "texture.h"

#include <errno.h>
#include <png.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <tiffio.h>

#include "dem.h"
#include "tiff_log.h"

#define TEX_MAX_SIDE 65536 /* and w*h*4 within size_t: far beyond any DEM */

static tb_status read_png(const char *path, tb_texture *tex, tb_error *err)
{
    /* libpng's simplified API converts every colour type and depth to RGB8. */
    png_image img;
    memset(&img, 0, sizeof img);
    img.version = PNG_IMAGE_VERSION;
    if (!png_image_begin_read_from_file(&img, path))
        return tb_fail(err, TB_EFORMAT, "%s: cannot read the texture PNG: %s", path, img.message);
    if (img.width < 1 || img.height < 1 || img.width > TEX_MAX_SIDE || img.height > TEX_MAX_SIDE) {
        png_image_free(&img);
        return tb_fail(err, TB_ELIMIT, "%s: texture of %ux%u pixels is outside 1..%d per side", path, img.width,
                       img.height, TEX_MAX_SIDE);
    }
    if (img.format & PNG_FORMAT_FLAG_LINEAR) {
        /* The simplified API takes 16-bit data for linear light and would
         * gamma-encode it: the colours would not be the file's. */
        png_image_free(&img);
        return tb_fail(err, TB_EFORMAT, "%s: a 16-bit PNG texture is not read: give an 8-bit one", path);
    }
    /* Read as RGBA, alpha then dropped: into RGB libpng would composite
     * the colours over black by their alpha. */
    img.format = PNG_FORMAT_RGBA;
    tex->w = (int)img.width;
    tex->h = (int)img.height;
    size_t n = (size_t)tex->w * tex->h;
    uint8_t *rgba = malloc(PNG_IMAGE_SIZE(img));
    tex->rgb = malloc(n * 3);
    if (!rgba || !tex->rgb) {
        free(rgba);
        png_image_free(&img);
        return tb_fail(err, TB_ENOMEM, "%s: cannot allocate a %dx%d texture", path, tex->w, tex->h);
    }
    if (!png_image_finish_read(&img, NULL, rgba, 0, NULL)) {
        free(rgba);
        return tb_fail(err, TB_EFORMAT, "%s: cannot read the texture PNG: %s", path, img.message);
    }
    for (size_t i = 0; i < n; i++) memcpy(tex->rgb + 3 * i, rgba + 4 * i, 3);
    free(rgba);
    return TB_OK;
}

static tb_status read_tiff(const char *path, tb_texture *tex, tb_error *err)
{
    tb_tiff_log log = {.name = path};
    TIFFOpenOptions *opts = tb_tiff_log_options(&log);
    TIFF *tif = opts ? TIFFOpenExt(path, "r", opts) : NULL;
    TIFFOpenOptionsFree(opts);
    if (!tif) return tb_fail(err, TB_EFORMAT, "%s: cannot open the texture TIFF: %s", path, tb_tiff_log_why(&log));
    uint32_t w = 0, h = 0;
    TIFFGetField(tif, TIFFTAG_IMAGEWIDTH, &w);
    TIFFGetField(tif, TIFFTAG_IMAGELENGTH, &h);
    tb_status s = TB_OK;
    uint32_t *px = NULL;
    char why[1024];
    if (w < 1 || h < 1 || w > TEX_MAX_SIDE || h > TEX_MAX_SIDE)
        s = tb_fail(err, TB_ELIMIT, "%s: texture of %ux%u pixels is outside 1..%d per side", path, w, h, TEX_MAX_SIDE);
    else if (!TIFFRGBAImageOK(tif, why))
        s = tb_fail(err, TB_EFORMAT, "%s: not an RGB texture libtiff can read: %s", path, why);
    else if (!(px = malloc((size_t)w * h * 4)) || !(tex->rgb = malloc((size_t)w * h * 3)))
        s = tb_fail(err, TB_ENOMEM, "%s: cannot allocate a %ux%u texture", path, w, h);
    else if (!TIFFReadRGBAImageOriented(tif, w, h, px, ORIENTATION_TOPLEFT, 0))
        s = tb_fail(err, TB_EFORMAT, "%s: cannot read the texture TIFF: %s", path, tb_tiff_log_why(&log));
    if (!s) {
        tex->w = (int)w;
        tex->h = (int)h;
        for (size_t i = 0; i < (size_t)w * h; i++) {
            tex->rgb[3 * i] = (uint8_t)TIFFGetR(px[i]);
            tex->rgb[3 * i + 1] = (uint8_t)TIFFGetG(px[i]);
            tex->rgb[3 * i + 2] = (uint8_t)TIFFGetB(px[i]);
        }
    }
    free(px);
    TIFFClose(tif);
    tb_dem geo;
    if (!s && !(s = tb_dem_tiff_georef(path, &geo, err)) && geo.has_origin) {
        tex->has_origin = 1;
        tex->geographic = geo.geographic;
        tex->epsg = geo.epsg;
        tex->x0 = geo.x0;
        tex->y0 = geo.y0;
        tex->dx = geo.dx;
        tex->dy = geo.dy;
    }
    return s;
}

tb_status tb_texture_read(const char *path, tb_texture *tex, tb_error *err)
{
    memset(tex, 0, sizeof *tex);
    FILE *f = fopen(path, "rb");
    if (!f) return tb_fail(err, TB_EIO, "%s: cannot open the texture: %s", path, strerror(errno));
    unsigned char sig[8] = {0};
    size_t n = fread(sig, 1, sizeof sig, f);
    fclose(f);
    tb_status s;
    if (n == 8 && !png_sig_cmp(sig, 0, 8))
        s = read_png(path, tex, err);
    else if (n >= 4 && ((sig[0] == 'I' && sig[1] == 'I') || (sig[0] == 'M' && sig[1] == 'M')))
        s = read_tiff(path, tex, err);
    else
        s = tb_fail(err, TB_EFORMAT, "%s: a texture is a PNG or TIFF image, and this is neither", path);
    if (s) tb_texture_free(tex);
    return s;
}

tb_status tb_texture_fit(tb_texture *tex, const char *path, int W, int H, tb_error *err)
{
    if (tex->w == W && tex->h == H) {
        tex->cells = 0;
        return TB_OK;
    }
    if (tex->w == W - 1 && tex->h == H - 1 && W > 1 && H > 1) {
        tex->cells = 1;
        return TB_OK;
    }
    return tb_fail(err, TB_EFORMAT,
                   "%s: texture is %dx%d pixels, the DEM %dx%d samples: it needs %dx%d (a texel per sample) or "
                   "%dx%d (a texel per cell)",
                   path, tex->w, tex->h, W, H, W, H, W - 1, H - 1);
}

void tb_texture_free(tb_texture *tex)
{
    free(tex->rgb);
    memset(tex, 0, sizeof *tex);
}
