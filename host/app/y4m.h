/* Frames as a YUV4MPEG2 (y4m) stream, for `terrabox render --path --pipe`
 * into ffmpeg. Format: the header
 *   "YUV4MPEG2 W<w> H<h> F<fps>:1 Ip A1:1 C444 XCOLORRANGE=FULL\n"
 * once, then per frame "FRAME\n" and three full-size planes, Y, then Cb
 * (U), then Cr (V), one byte per pixel, rows top to bottom. The colours are
 * BT.601 full range (JPEG's), from the 8-bit sRGB values as they are:
 *   Y  =       0.299    R + 0.587    G + 0.114    B
 *   Cb = 128 - 0.168736 R - 0.331264 G + 0.5      B
 *   Cr = 128 + 0.5      R - 0.418688 G - 0.081312 B
 * each rounded to the nearest integer and clamped to 0..255. 4:4:4 keeps
 * every pixel's colour; ffmpeg subsamples when it encodes. */
#ifndef TB_Y4M_H
#define TB_Y4M_H

#include <stdint.h>
#include <stdio.h>

#include "status.h"

/* Writes the stream header; TB_EIO naming "stdout" style `name` on failure. */
tb_status tb_y4m_header(FILE *out, const char *name, int w, int h, int fps, tb_error *err);

/* One frame from w x h RGBA pixels (alpha ignored); planes is scratch of
 * 3 w h bytes. */
tb_status tb_y4m_frame(FILE *out, const char *name, int w, int h, const uint8_t *rgba, uint8_t *planes,
                       tb_error *err);

#endif
