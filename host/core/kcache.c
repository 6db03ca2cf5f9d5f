#define _POSIX_C_SOURCE 200809L
#include "kcache.h"

#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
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
done:
    free(bin);
    fclose(f);
    return prog;
}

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
    return stored;
}
