/* Option values from the command line: each parser reports a bad value as a
 * usage error (TB_EUSAGE) naming the option and quoting the value. Shared by
 * terrabox (cli.c) and the benchmarks. */
#ifndef TB_ARGS_H
#define TB_ARGS_H

#include "status.h"

/* Three finite numbers "X,Y,Z". */
tb_status tb_arg_vec3(const char *opt, const char *s, double v[3], tb_error *err);

/* One finite number. */
tb_status tb_arg_double(const char *opt, const char *s, double *v, tb_error *err);

/* A decimal integer in [lo, hi]. */
tb_status tb_arg_int(const char *opt, const char *s, long lo, long hi, int *v, tb_error *err);

/* --size WxH, each side in [1, 16384]. */
tb_status tb_arg_size(const char *s, int *w, int *h, tb_error *err);

#endif
