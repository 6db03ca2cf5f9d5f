#include "args.h"

#include <errno.h>
#include <math.h>
#include <stdlib.h>

tb_status tb_arg_vec3(const char *opt, const char *s, double v[3], tb_error *err)
{
    char *end;
    const char *p = s;
    for (int i = 0; i < 3; i++) {
        errno = 0;
        v[i] = strtod(p, &end);
        if (end == p || errno == ERANGE || !isfinite(v[i]) || (i < 2 && *end != ',') || (i == 2 && *end != '\0'))
            return tb_fail(err, TB_EUSAGE, "%s: '%s' is not three finite numbers X,Y,Z", opt, s);
        p = end + 1;
    }
    return TB_OK;
}

tb_status tb_arg_double(const char *opt, const char *s, double *v, tb_error *err)
{
    char *end;
    errno = 0;
    *v = strtod(s, &end);
    if (end == s || *end != '\0' || errno == ERANGE || !isfinite(*v))
        return tb_fail(err, TB_EUSAGE, "%s: '%s' is not a finite number", opt, s);
    return TB_OK;
}

tb_status tb_arg_int(const char *opt, const char *s, long lo, long hi, int *v, tb_error *err)
{
    char *end;
    errno = 0;
    long x = strtol(s, &end, 10);
    if (end == s || *end != '\0' || errno == ERANGE || x < lo || x > hi)
        return tb_fail(err, TB_EUSAGE, "%s: '%s' is not an integer in [%ld, %ld]", opt, s, lo, hi);
    *v = (int)x;
    return TB_OK;
}

tb_status tb_arg_size(const char *s, int *w, int *h, tb_error *err)
{
    char *end;
    errno = 0;
    long a = strtol(s, &end, 10);
    if (end == s || (*end != 'x' && *end != 'X')) goto bad;
    const char *p = end + 1;
    long b = strtol(p, &end, 10);
    if (end == p || *end != '\0' || errno == ERANGE) goto bad;
    /* 16384 per side keeps every per-pixel buffer (w*h*4 bytes) far from overflow. */
    if (a < 1 || b < 1 || a > 16384 || b > 16384)
        return tb_fail(err, TB_EUSAGE, "--size: %s is outside 1x1 .. 16384x16384", s);
    *w = (int)a;
    *h = (int)b;
    return TB_OK;
bad:
    return tb_fail(err, TB_EUSAGE, "--size: '%s' is not WxH", s);
}
