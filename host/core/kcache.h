/* Compiled kernels on disk: a program built once is stored as the driver's
 * binary, so that a later process loads it instead of compiling it again.
 * That matters: Intel's CPU runtime compiles each program for a second or
 * more, and PoCL preprocesses every source (about 0.15 s a program) just to
 * find its own cache entry.
 *
 * An entry is named by a hash of everything the binary depends on: the
 * kernel's source, the build options and the platform, device and driver
 * names and versions. Its header repeats a second hash of that key and a
 * checksum of the binary, and anything that does not match (a torn file, a
 * collision, another driver) is ignored and rebuilt from source.
 *
 * $TERRABOX_KERNEL_CACHE names the directory (default: the cache directory's
 * kernels/), or `off` to build every program from source. The cache is only
 * a shortcut: failing to read or write it is never an error.
 *
 * Every new release, driver or option set adds entries, so the directory is
 * bounded: a load marks its entry used (its modification time), and a store
 * that takes the entries past $TERRABOX_KERNEL_CACHE_MIB (default 256) MiB
 * removes the least recently used ones until they fill three quarters of it.
 * Temporary files older than an hour (a process killed while storing) go
 * too. */
#ifndef TB_KCACHE_H
#define TB_KCACHE_H

#include <limits.h>

#include "clctx.h"

typedef struct tb_kcache_entry {
    char path[PATH_MAX];    /* "" when the cache is off */
    unsigned long long check; /* the key's second hash */
} tb_kcache_entry;

/* Names the entry of (kernel name, source, options) on cl's device; returns
 * 0 when the cache is off or has no directory. */
int tb_kcache_entry_for(const tb_cl *cl, const char *name, const char *src, const char *opts, tb_kcache_entry *e);

/* The program stored at e, created and built with opts on cl's device, or
 * NULL when there is none that loads and builds. */
cl_program tb_kcache_load(tb_cl *cl, const tb_kcache_entry *e, const char *opts);

/* Stores prog's binary at e (atomically: a temporary file renamed), then
 * bounds the directory (above); returns 1 when it stored it. */
int tb_kcache_store(const tb_kcache_entry *e, cl_program prog);

#endif
