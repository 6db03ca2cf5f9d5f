/* Status codes and the error record every stage fills in.
 * One X-macro table generates the enum, the names and the exit statuses. */
#ifndef TB_STATUS_H
#define TB_STATUS_H

#include <stdarg.h>

/*        name          exit  meaning */
#define TB_STATUS_TABLE(X)                                         \
    X(TB_OK,            0, "success")                              \
    X(TB_EUSAGE,        2, "usage error")                          \
    X(TB_EIO,           1, "cannot read or write file")            \
    X(TB_EFORMAT,       1, "malformed or unsupported file")        \
    X(TB_ELIMIT,        1, "size exceeds a limit")                 \
    X(TB_ENOMEM,        1, "out of host memory")                   \
    X(TB_ECL,           1, "OpenCL failure")                       \
    X(TB_ECAMERA,       2, "invalid camera")

typedef enum {
#define TB_X(name, exit_code, msg) name,
    TB_STATUS_TABLE(TB_X)
#undef TB_X
} tb_status;

/* The error a failed call leaves behind: a status and one line for the user
 * (it names the file, the stage or the OpenCL call). */
typedef struct tb_error {
    tb_status status;
    char msg[1024];
} tb_error;

/* Fills err (if not NULL) and returns status, so callers can write
 * `return tb_fail(err, TB_EIO, "%s: cannot open", path);`. */
tb_status tb_fail(tb_error *err, tb_status status, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));

const char *tb_status_name(tb_status s);
/* Process exit status for s: 2 for usage errors, 1 for other failures. */
int tb_status_exit_code(tb_status s);

#endif
