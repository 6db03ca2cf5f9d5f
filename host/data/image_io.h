/* Writing rendered images. Every writer goes through a temporary file in the
 * destination's directory and renames it into place only when complete, so a
 * failure never leaves a partial file behind. */
#ifndef TB_IMAGE_IO_H
#define TB_IMAGE_IO_H

#include <stdint.h>

#include "status.h"

/* 8-bit RGBA, row 0 at the top, w*h*4 bytes. */
tb_status tb_write_png_rgba(const char *path, int w, int h, const uint8_t *rgba, tb_error *err);

/* float32, one sample per pixel, row 0 at the top (depth maps, SCENE.md). */
tb_status tb_write_tiff_float(const char *path, int w, int h, const float *data, tb_error *err);

/* Whether a file name ends in .tif or .tiff (any case): the writers' choice
 * of format where an output may be either (render --steps). */
int tb_is_tiff_name(const char *path);

/* Reads back a float32 single-sample TIFF (tests and tools). *data is malloc'd. */
tb_status tb_read_tiff_float(const char *path, int *w, int *h, float **data, tb_error *err);

/* Checks that path can be created (directory exists and is writable) before
 * any rendering starts, so a bad -o fails fast. */
tb_status tb_check_writable(const char *path, tb_error *err);

#endif
