#include "status.h"

#include <stdio.h>

tb_status tb_fail(tb_error *err, tb_status status, const char *fmt, ...)
{
    if (err) {
        va_list ap;
        va_start(ap, fmt);
        vsnprintf(err->msg, sizeof err->msg, fmt, ap);
        va_end(ap);
        err->status = status;
    }
    return status;
}

const char *tb_status_name(tb_status s)
{
    switch (s) {
#define TB_X(name, exit_code, msg) case name: return #name;
        TB_STATUS_TABLE(TB_X)
#undef TB_X
    }
    return "TB_UNKNOWN";
}

int tb_status_exit_code(tb_status s)
{
    switch (s) {
#define TB_X(name, exit_code, msg) case name: return exit_code;
        TB_STATUS_TABLE(TB_X)
#undef TB_X
    }
    return 1;
}
