/* libtiff's messages, captured per TIFF handle (libtiff 4.5 open options)
 * so that an error reaches the user as one line in tb_error, never on stderr. */
#ifndef TB_TIFF_LOG_H
#define TB_TIFF_LOG_H

#include <tiffio.h>

typedef struct tb_tiff_log {
    const char *name;  /* the file's name, stripped from the front of messages */
    char text[400];    /* the first error libtiff reported, one line */
} tb_tiff_log;

/* Open options whose handlers record the first error into log and drop
 * warnings (unknown GeoTIFF tags would otherwise print junk). Also clears
 * libtiff's process-global handlers, which are not thread-safe: terrabox
 * opens TIFF files from one thread. NULL when out of memory (log says so);
 * free with TIFFOpenOptionsFree. */
TIFFOpenOptions *tb_tiff_log_options(tb_tiff_log *log);

/* The recorded reason, or a placeholder when libtiff gave none. */
const char *tb_tiff_log_why(const tb_tiff_log *log);

#endif
