/* Where terrabox keeps what it can always rebuild (pyramid files, compiled
 * kernels): $XDG_CACHE_HOME/terrabox or ~/.cache/terrabox, and the hash that
 * names the entries. Deleting the directory at any time is safe. */
#ifndef TB_CACHEDIR_H
#define TB_CACHEDIR_H

#include <stddef.h>
#include <stdint.h>

#include "status.h"

#define TB_FNV64_INIT 14695981039346656037ull

/* FNV-1a over n bytes, continuing from h (TB_FNV64_INIT to start). */
uint64_t tb_fnv1a64(uint64_t h, const void *p, size_t n);

/* Writes the cache directory, with "/sub" appended when sub is not NULL,
 * into buf and makes it (and its parents below the cache root) if missing. */
tb_status tb_cache_dir(const char *sub, char *buf, size_t size, tb_error *err);

#endif
