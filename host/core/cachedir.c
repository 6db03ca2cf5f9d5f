#define _POSIX_C_SOURCE 200809L
#include "cachedir.h"

#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

uint64_t tb_fnv1a64(uint64_t h, const void *p, size_t n)
{
    const unsigned char *b = p;
    for (size_t i = 0; i < n; i++) h = (h ^ b[i]) * 1099511628211ull;
    return h;
}

static tb_status make_dir(const char *dir, tb_error *err)
{
    if (mkdir(dir, 0755) != 0 && errno != EEXIST)
        return tb_fail(err, TB_EIO, "%s: cannot make the cache directory: %s", dir, strerror(errno));
    return TB_OK;
}

tb_status tb_cache_dir(const char *sub, char *buf, size_t size, tb_error *err)
{
    const char *xdg = getenv("XDG_CACHE_HOME"), *home = getenv("HOME");
    int n;
    if (xdg && xdg[0] == '/') n = snprintf(buf, size, "%s", xdg);
    else if (home && home[0]) n = snprintf(buf, size, "%s/.cache", home);
    else return tb_fail(err, TB_EUSAGE, "no cache directory: neither XDG_CACHE_HOME nor HOME is set");
    if (n < 0 || (size_t)n + 10 + (sub ? strlen(sub) + 1 : 0) >= size)
        return tb_fail(err, TB_ELIMIT, "%s: the cache path is too long", buf);
    tb_status st = make_dir(buf, err);
    strcat(buf, "/terrabox");
    if (st == TB_OK) st = make_dir(buf, err);
    if (st == TB_OK && sub) {
        strcat(buf, "/");
        strcat(buf, sub);
        st = make_dir(buf, err);
    }
    return st;
}
