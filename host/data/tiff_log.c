#include "tiff_log.h"

#include <stdio.h>
#include <string.h>

static int on_error(TIFF *tif, void *user, const char *module, const char *fmt, va_list ap)
{
    (void)tif;
    (void)module;
    tb_tiff_log *log = user;
    if (log->text[0]) return 1;
    char msg[sizeof log->text];
    vsnprintf(msg, sizeof msg, fmt, ap);
    const char *m = msg;
    size_t n = log->name ? strlen(log->name) : 0;
    if (n && strncmp(m, log->name, n) == 0 && m[n] == ':') m += n + 1 + (m[n + 1] == ' ');
    snprintf(log->text, sizeof log->text, "%s", m);
    for (char *p = log->text; *p; p++)
        if (*p == '\n' || *p == '\r') *p = ' ';
    return 1; /* handled: skip the global handlers */
}

static int on_warning(TIFF *tif, void *user, const char *module, const char *fmt, va_list ap)
{
    (void)tif;
    (void)user;
    (void)module;
    (void)fmt;
    (void)ap;
    return 1;
}

TIFFOpenOptions *tb_tiff_log_options(tb_tiff_log *log)
{
    TIFFSetErrorHandler(NULL);
    TIFFSetWarningHandler(NULL);
    TIFFOpenOptions *opts = TIFFOpenOptionsAlloc();
    if (!opts) {
        snprintf(log->text, sizeof log->text, "out of memory");
        return NULL;
    }
    TIFFOpenOptionsSetErrorHandlerExtR(opts, on_error, log);
    TIFFOpenOptionsSetWarningHandlerExtR(opts, on_warning, log);
    return opts;
}

const char *tb_tiff_log_why(const tb_tiff_log *log)
{
    return log->text[0] ? log->text : "libtiff gave no reason";
}
