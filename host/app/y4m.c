/* RGB to BT.601 full-range Y'CbCr 4:4:4, written as y4m (y4m.h). */
#include "y4m.h"

#include <errno.h>
#include <math.h>
#include <string.h>

static tb_status write_failed(const char *name, tb_error *err)
{
    return tb_fail(err, TB_EIO, "%s: cannot write the y4m stream: %s", name, strerror(errno));
}

tb_status tb_y4m_header(FILE *out, const char *name, int w, int h, int fps, tb_error *err)
{
    if (fprintf(out, "YUV4MPEG2 W%d H%d F%d:1 Ip A1:1 C444 XCOLORRANGE=FULL\n", w, h, fps) < 0)
        return write_failed(name, err);
    return TB_OK;
}

static uint8_t clamp_byte(double v)
{
    v = floor(v + 0.5);
    return (uint8_t)(v < 0 ? 0 : v > 255 ? 255 : v);
}

tb_status tb_y4m_frame(FILE *out, const char *name, int w, int h, const uint8_t *rgba, uint8_t *planes,
                       tb_error *err)
{
    size_t n = (size_t)w * h;
    uint8_t *y = planes, *cb = planes + n, *cr = planes + 2 * n;
    for (size_t i = 0; i < n; i++) {
        double r = rgba[4 * i], g = rgba[4 * i + 1], b = rgba[4 * i + 2];
        y[i] = clamp_byte(0.299 * r + 0.587 * g + 0.114 * b);
        cb[i] = clamp_byte(128 - 0.168736 * r - 0.331264 * g + 0.5 * b);
        cr[i] = clamp_byte(128 + 0.5 * r - 0.418688 * g - 0.081312 * b);
    }
    if (fputs("FRAME\n", out) < 0 || fwrite(planes, 1, 3 * n, out) != 3 * n || fflush(out) != 0)
        return write_failed(name, err);
    return TB_OK;
}
