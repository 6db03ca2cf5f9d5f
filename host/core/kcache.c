#define _POSIX_C_SOURCE 200809L
#include "kcache.h"

#include <dirent.h>
#include <fcntl.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include "cachedir.h"

/* File layout: magic, the key's second hash, the binary's size and FNV-1a
 * checksum (each 8 bytes, host order: a cache never moves between hosts),
 * then the binary. */
static const char MAGIC[8] = {'T', 'B', 'K', 'C', 'A', 'C', 'H', '1'};
enum { HEADER = 32 };

/* Everything a binary depends on besides its source, as one string. */
static void device_key(const tb_cl *cl, const char *opts, char *buf, size_t size)
{
    char pver[256] = "", dver[256] = "";
    clGetPlatformInfo(cl->platform, CL_PLATFORM_VERSION, sizeof pver, pver, NULL);
    clGetDeviceInfo(cl->device, CL_DEVICE_VERSION, sizeof dver, dver, NULL);
    snprintf(buf, size, "%s\n%s\n%s\n%s\n%s\n%s", opts, cl->platform_name, pver, cl->device_name, dver,
             cl->driver_version);
}

int tb_kcache_entry_for(const tb_cl *cl, const char *name, const char *src, const char *opts, tb_kcache_entry *e)
{
    e->path[0] = '\0';
    const char *env = getenv("TERRABOX_KERNEL_CACHE");
    char dir[PATH_MAX];
    if (env && !strcmp(env, "off")) return 0;
    if (env && env[0]) {
        if ((size_t)snprintf(dir, sizeof dir, "%s", env) >= sizeof dir) return 0;
        mkdir(dir, 0755); /* one level, as a convenience; a failure shows when the entry is written */
    } else {
        tb_error ignored = {0};
        if (tb_cache_dir("kernels", dir, sizeof dir, &ignored) != TB_OK) return 0;
    }
    char key[2048];
    device_key(cl, opts, key, sizeof key);
    size_t ns = strlen(src), nk = strlen(key) + 1;
    uint64_t h = tb_fnv1a64(tb_fnv1a64(TB_FNV64_INIT, key, nk), src, ns);
    /* The second hash starts elsewhere and reads the parts the other way
     * round, so that one collision does not make the other. */
    uint64_t c = tb_fnv1a64(tb_fnv1a64(0x9e3779b97f4a7c15ull, src, ns), key, nk);
    e->check = c;
    return (size_t)snprintf(e->path, sizeof e->path, "%s/%s-%016llx.bin", dir, name, (unsigned long long)h) <
           sizeof e->path;
}

cl_program tb_kcache_load(tb_cl *cl, const tb_kcache_entry *e, const char *opts)
{
    if (!e->path[0]) return NULL;
    FILE *f = fopen(e->path, "rb");
    if (!f) return NULL;
    unsigned char head[HEADER];
    uint64_t check, size, sum;
    unsigned char *bin = NULL;
    cl_program prog = NULL;
    if (fread(head, 1, HEADER, f) != HEADER || memcmp(head, MAGIC, 8)) goto done;
    memcpy(&check, head + 8, 8);
    memcpy(&size, head + 16, 8);
    memcpy(&sum, head + 24, 8);
    if (check != e->check || size == 0 || size > ((uint64_t)1 << 32)) goto done;
    bin = malloc(size + 1);
    /* One byte more than the header says must not be there. */
    if (!bin || fread(bin, 1, size + 1, f) != size) goto done;
    if (tb_fnv1a64(TB_FNV64_INIT, bin, size) != sum) goto done;
    const unsigned char *b = bin;
    size_t n = size;
    cl_int status = CL_SUCCESS, ce = CL_SUCCESS;
    prog = clCreateProgramWithBinary(cl->context, 1, &cl->device, &n, &b, &status, &ce);
    if (ce != CL_SUCCESS || status != CL_SUCCESS ||
        clBuildProgram(prog, 1, &cl->device, opts, NULL, NULL) != CL_SUCCESS) {
        if (prog) clReleaseProgram(prog);
        prog = NULL;
    }
    if (prog) utimensat(AT_FDCWD, e->path, NULL, 0); /* used now: the last to go (prune) */
done:
    free(bin);
    fclose(f);
    return prog;
}

static void prune(const char *keep, unsigned long long cap_bytes);

int tb_kcache_store(const tb_kcache_entry *e, cl_program prog)
{
    int stored = 0;
    if (!e->path[0]) return 0;
    size_t size = 0;
    if (clGetProgramInfo(prog, CL_PROGRAM_BINARY_SIZES, sizeof size, &size, NULL) != CL_SUCCESS || !size) return 0;
    unsigned char *bin = malloc(size);
    if (!bin) return 0;
    unsigned char *bins[1] = {bin};
    char tmp[PATH_MAX + 16];
    FILE *f = NULL;
    int fd = -1;
    if (clGetProgramInfo(prog, CL_PROGRAM_BINARIES, sizeof bins, bins, NULL) != CL_SUCCESS) goto done;
    if ((size_t)snprintf(tmp, sizeof tmp, "%s.XXXXXX", e->path) >= sizeof tmp) goto done;
    fd = mkstemp(tmp);
    if (fd < 0) goto done;
    f = fdopen(fd, "wb");
    if (!f) {
        close(fd);
        unlink(tmp);
        goto done;
    }
    unsigned char head[HEADER];
    uint64_t check = e->check, sz = size, sum = tb_fnv1a64(TB_FNV64_INIT, bin, size);
    memcpy(head, MAGIC, 8);
    memcpy(head + 8, &check, 8);
    memcpy(head + 16, &sz, 8);
    memcpy(head + 24, &sum, 8);
    int ok = fwrite(head, 1, HEADER, f) == HEADER && fwrite(bin, 1, size, f) == size;
    ok = fclose(f) == 0 && ok;
    if (ok && rename(tmp, e->path) == 0) stored = 1;
    else unlink(tmp);
done:
    free(bin);
    if (stored) {
        const char *env = getenv("TERRABOX_KERNEL_CACHE_MIB");
        char *end = NULL;
        unsigned long long mib = env && env[0] ? strtoull(env, &end, 10) : 256;
        if (end && *end) mib = 256; /* not a number: the default */
        prune(e->path, mib << 20);
    }
    return stored;
}

typedef struct kc_file {
    char name[256];
    unsigned long long size;
    time_t used;
} kc_file;

static int older_first(const void *a, const void *b)
{
    const kc_file *x = a, *y = b;
    return x->used < y->used ? -1 : x->used > y->used;
}

/* An entry is "NAME-<16 hex digits>.bin"; a temporary one has ".XXXXXX" after. */
static int entry_kind(const char *n)
{
    const char *b = strstr(n, ".bin");
    if (!b || b - n < 17 || b[-17] != '-') return 0;
    for (int i = 1; i <= 16; i++)
        if (!strchr("0123456789abcdef", b[-i])) return 0;
    if (!b[4]) return 1;
    return b[4] == '.' && strlen(b + 5) == 6 ? 2 : 0;
}

/* Bounds the directory holding entry path `keep` (which stays) to cap_bytes
 * (kcache.h). */
static void prune(const char *keep, unsigned long long cap_bytes)
{
    char dir[PATH_MAX];
    const char *slash = strrchr(keep, '/');
    if (!slash || (size_t)(slash - keep) >= sizeof dir) return;
    memcpy(dir, keep, (size_t)(slash - keep));
    dir[slash - keep] = '\0';
    DIR *d = opendir(dir);
    if (!d) return;
    kc_file *f = NULL;
    size_t n = 0, cap = 0;
    unsigned long long total = 0;
    time_t now = time(NULL);
    char path[PATH_MAX + 256];
    struct dirent *de;
    while ((de = readdir(d)) != NULL) {
        int kind = entry_kind(de->d_name);
        struct stat sb;
        if (!kind || strlen(de->d_name) >= sizeof f->name ||
            (size_t)snprintf(path, sizeof path, "%s/%s", dir, de->d_name) >= sizeof path || stat(path, &sb) ||
            !S_ISREG(sb.st_mode))
            continue;
        if (kind == 2) { /* a store that never finished, or one under way */
            if (now - sb.st_mtime > 3600) unlink(path);
            continue;
        }
        if (!strcmp(path, keep)) continue; /* just stored: stays, and counts */
        if (n == cap) {
            kc_file *g = realloc(f, (cap = cap ? 2 * cap : 64) * sizeof *f);
            if (!g) break;
            f = g;
        }
        snprintf(f[n].name, sizeof f[n].name, "%s", de->d_name);
        f[n].size = (unsigned long long)sb.st_size;
        f[n].used = sb.st_mtime;
        total += f[n].size;
        n++;
    }
    closedir(d);
    struct stat ks;
    if (stat(keep, &ks) == 0) total += (unsigned long long)ks.st_size;
    if (total > cap_bytes) {
        /* Down to three quarters, so that the next stores do not prune again. */
        qsort(f, n, sizeof *f, older_first);
        for (size_t i = 0; i < n && total > cap_bytes / 4 * 3; i++) {
            snprintf(path, sizeof path, "%s/%s", dir, f[i].name);
            if (unlink(path) == 0) total -= f[i].size;
        }
    }
    free(f);
}
