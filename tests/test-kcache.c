/* The on-disk kernel cache (host/core/kcache.h): a program built once is
 * loaded by the next context instead of compiled; an entry that is torn,
 * grown, altered or another program's is never handed to the driver but
 * rebuilt from source; `off` and a directory that cannot be written leave
 * everything as without a cache. Every program's work is checked against the
 * host reference: the max mipmap of integer hills, stored as 16-bit and as
 * float heights (two builds of one kernel file that differ in their options
 * only, so that an entry keyed without them gives wrong levels). The
 * directory stays bounded: a store removes the least recently used entries
 * (a load counts as a use) and stale temporary files, nothing else. */
#define _POSIX_C_SOURCE 200809L
#include <dirent.h>
#include <fcntl.h>
#include <math.h>
#include <sys/stat.h>
#include <time.h>
#include <stdlib.h>
#include <string.h>

#include "test.h"
#include "test_tmpdir.h"
#include "testlib.h"

/* Builds the mipmap of dem as `heights` stores it; 1 when every level equals
 * the reference's. */
static int mip_ok(tb_cl *cl, const tb_dem *dem, tb_heights heights)
{
    tb_error err = {0};
    tb_terrain t;
    tb_mipmap mm;
    double ms = 0;
    if (tb_terrain_upload(cl, dem, 1, 1, 1, heights, &t, &err) || tb_mipmap_build(cl, &t, 1, &mm, &ms, &err)) {
        fprintf(stderr, "mipmap: %s\n", err.msg);
        exit(1);
    }
    CHECK_INT_EQ(t.z16, heights == TB_HEIGHTS_AUTO);
    float *grid = tl_device_grid(dem, &t);
    ref_terrain rt = {dem->width, dem->height, grid, 1, 1};
    ref_mipmap rm;
    CHECK(ref_mipmap_build(&rt, &rm) == 0);
    int ok = mm.nlevels == rm.nlevels;
    for (int k = 0; ok && k < mm.nlevels; k++) {
        size_t n = (size_t)mm.cw[k] * mm.ch[k];
        float *lv = malloc(n * sizeof *lv);
        CHECK(lv != NULL);
        CHECK(tb_mipmap_read(cl, &mm, k, lv, &err) == TB_OK);
        for (size_t i = 0; ok && i < n; i++) ok = lv[i] == rm.data[rm.offset[k] + i];
        free(lv);
    }
    ref_mipmap_free(&rm);
    free(grid);
    tb_mipmap_release(&mm);
    tb_terrain_release(&t);
    return ok;
}

typedef struct counts { int loaded, stored; } counts;

/* Both builds on a fresh context; requires correct levels. */
static counts both(const tb_dem *dem, const char *what)
{
    tb_cl cl;
    tl_open_device(&cl);
    int z16 = mip_ok(&cl, dem, TB_HEIGHTS_AUTO), f32 = mip_ok(&cl, dem, TB_HEIGHTS_FLOAT);
    counts c = {cl.kcache_loaded, cl.kcache_stored};
    tb_cl_close(&cl);
    printf("%-44s loaded %d, stored %d, levels %s / %s\n", what, c.loaded, c.stored, z16 ? "ok" : "WRONG",
           f32 ? "ok" : "WRONG");
    if (!z16 || !f32) {
        fprintf(stderr, "%s: the mipmap differs from the reference\n", what);
        exit(1);
    }
    return c;
}

/* The entries in dir, at most 8; returns how many. */
static int entries(const char *dir, char names[8][512])
{
    DIR *d = opendir(dir);
    CHECK(d != NULL);
    int n = 0;
    struct dirent *e;
    while ((e = readdir(d)) != NULL)
        if (e->d_name[0] != '.') {
            CHECK(n < 8);
            snprintf(names[n++], 512, "%s/%s", dir, e->d_name);
        }
    closedir(d);
    return n;
}

static long file_size(const char *p)
{
    struct stat sb;
    CHECK(stat(p, &sb) == 0);
    return (long)sb.st_size;
}

static void truncate_to(const char *p, long n)
{
    FILE *f = fopen(p, "rb");
    CHECK(f != NULL);
    char *b = malloc((size_t)n + 1);
    CHECK(b != NULL);
    CHECK(fread(b, 1, (size_t)n, f) == (size_t)n);
    fclose(f);
    f = fopen(p, "wb");
    CHECK(f != NULL && fwrite(b, 1, (size_t)n, f) == (size_t)n);
    fclose(f);
    free(b);
}

static void append_byte(const char *p)
{
    FILE *f = fopen(p, "ab");
    CHECK(f != NULL && fputc(0, f) == 0);
    fclose(f);
}

/* Flips a bit of the byte at offset off (from the end when off < 0). */
static void flip(const char *p, long off)
{
    FILE *f = fopen(p, "r+b");
    CHECK(f != NULL);
    CHECK(fseek(f, off, off < 0 ? SEEK_END : SEEK_SET) == 0);
    long at = ftell(f);
    int c = fgetc(f);
    CHECK(c != EOF);
    CHECK(fseek(f, at, SEEK_SET) == 0);
    fputc(c ^ 0x10, f);
    fclose(f);
}

static void swap_files(const char *a, const char *b)
{
    char t[600];
    snprintf(t, sizeof t, "%s.swap", a);
    CHECK(rename(a, t) == 0 && rename(b, a) == 0 && rename(t, b) == 0);
}

static void set_age(const char *p, long seconds)
{
    struct timespec t[2];
    t[0].tv_sec = t[1].tv_sec = time(NULL) - seconds;
    t[0].tv_nsec = t[1].tv_nsec = 0;
    CHECK(utimensat(AT_FDCWD, p, t, 0) == 0);
}

static void write_file(const char *p, long size, long age)
{
    FILE *f = fopen(p, "wb");
    CHECK(f != NULL);
    CHECK(fseek(f, size - 1, SEEK_SET) == 0 && fputc(0, f) == 0);
    fclose(f);
    set_age(p, age);
}

static int exists(const char *p)
{
    struct stat sb;
    return stat(p, &sb) == 0;
}

/* The entries' bytes in dir (files ending in .bin). */
static long entry_bytes(const char *dir)
{
    char names[8][512];
    int n = entries(dir, names);
    long total = 0;
    for (int i = 0; i < n; i++) {
        size_t l = strlen(names[i]);
        if (l > 4 && !strcmp(names[i] + l - 4, ".bin")) total += file_size(names[i]);
    }
    return total;
}

/* The real entries (not ours) in dir, into real; returns how many. */
static int real_entries(const char *dir, char real[8][512])
{
    char names[8][512];
    int n = entries(dir, names), k = 0;
    for (int i = 0; i < n; i++) {
        size_t l = strlen(names[i]);
        if (l > 4 && !strcmp(names[i] + l - 4, ".bin") && !strstr(names[i], "/fake"))
            snprintf(real[k++], 512, "%s", names[i]);
    }
    return k;
}

/* The bound, with entries real_bytes large when built. */
static void check_prune(const tb_dem *dem, long real_bytes)
{
    char dir[] = "/tmp/tb-kcache-bound-XXXXXX";
    CHECK(mkdtemp(dir) != NULL);
    setenv("TERRABOX_KERNEL_CACHE", dir, 1);
    long mib = real_bytes / (1L << 20) + 2, cap = mib << 20;
    char v[32];
    snprintf(v, sizeof v, "%ld", mib);
    setenv("TERRABOX_KERNEL_CACHE_MIB", v, 1);
    /* Entries of other programs, cap / 3 bytes each, 4 to 1 days unused;
     * temporary files of 2 hours and of a minute; a file of another kind. */
    char fake[4][600], tmp_old[600], tmp_new[600], other[600];
    for (int i = 0; i < 4; i++) {
        snprintf(fake[i], sizeof fake[i], "%s/fake%d-%016x.bin", dir, i, i);
        write_file(fake[i], cap / 3, (4 - i) * 86400L);
    }
    snprintf(tmp_old, sizeof tmp_old, "%s/fake-0123456789abcdef.bin.AbCdEf", dir);
    snprintf(tmp_new, sizeof tmp_new, "%s/fake-0123456789abcdef.bin.GhIjKl", dir);
    snprintf(other, sizeof other, "%s/notes.txt", dir);
    write_file(tmp_old, 100, 7200);
    write_file(tmp_new, 100, 60);
    write_file(other, cap, 864000);

    /* Two stores: the least recently used fakes go, each prune down to 3/4 of
     * the bound. */
    counts c = both(dem, "bounded cache: two stores");
    CHECK_INT_EQ(c.stored, 2);
    char real[8][512];
    CHECK_INT_EQ(real_entries(dir, real), 2);
    CHECK(entry_bytes(dir) <= cap); /* 3/4 after the store that pruned, then one more */
    CHECK(!exists(fake[0]));
    for (int i = 1; i < 4; i++)
        if (!exists(fake[i])) CHECK(!exists(fake[i - 1])); /* oldest first */
    CHECK(!exists(tmp_old));
    CHECK(exists(tmp_new) && exists(other));

    /* A load is a use: an entry unused for 10 days, loaded, outlives a fake
     * of 5 days when the next store prunes. both() builds the 16-bit
     * program first: which entry is whose comes from building each alone. */
    CHECK(unlink(real[0]) == 0 && unlink(real[1]) == 0);
    tb_cl cl;
    tl_open_device(&cl);
    CHECK(mip_ok(&cl, dem, TB_HEIGHTS_AUTO));
    tb_cl_close(&cl);
    CHECK_INT_EQ(real_entries(dir, real), 1); /* real[0]: the 16-bit one */
    set_age(real[0], 864000);
    char z16[512];
    snprintf(z16, sizeof z16, "%s", real[0]);
    char big[600];
    snprintf(big, sizeof big, "%s/fake9-%016x.bin", dir, 9);
    write_file(big, cap, 5 * 86400L);
    c = both(dem, "bounded cache: one load, one store");
    CHECK_INT_EQ(c.loaded, 1);
    CHECK_INT_EQ(c.stored, 1);
    CHECK(exists(z16));
    CHECK_INT_EQ(real_entries(dir, real), 2);
    CHECK(!exists(big));
    CHECK(entry_bytes(dir) <= cap / 4 * 3);
    unsetenv("TERRABOX_KERNEL_CACHE_MIB");
    tb_test_remove_tree(dir);
}

int main(void)
{
    char dir[] = "/tmp/tb-kcache-XXXXXX";
    CHECK(mkdtemp(dir) != NULL);
    setenv("TERRABOX_KERNEL_CACHE", dir, 1);
    tb_dem dem;
    tl_dem_hills(&dem, 67, 45, 900, 0, 11);
    for (size_t k = 0; k < (size_t)dem.width * dem.height; k++) dem.h[k] = rintf(dem.h[k]);

    /* Empty: both programs built from source and stored, one entry each. */
    counts c = both(&dem, "empty cache");
    CHECK_INT_EQ(c.loaded, 0);
    CHECK_INT_EQ(c.stored, 2);
    char names[8][512];
    CHECK_INT_EQ(entries(dir, names), 2);
    /* Filled: both loaded, nothing stored. */
    c = both(&dem, "filled cache");
    CHECK_INT_EQ(c.loaded, 2);
    CHECK_INT_EQ(c.stored, 0);
    CHECK_INT_EQ(entries(dir, names), 2);

    /* Damaged entries, each kind on both: rejected, rebuilt, stored again
     * whole (the next context loads them). */
    static const char *const kinds[] = {"entry one byte short", "entry one byte long", "binary's last byte altered",
                                        "binary's first byte altered", "header's key hash altered", "empty entry",
                                        "entries swapped"};
    for (int kind = 0; kind < 7; kind++) {
        CHECK_INT_EQ(entries(dir, names), 2);
        for (int i = 0; i < 2; i++) {
            long n = file_size(names[i]);
            switch (kind) {
            case 0: truncate_to(names[i], n - 1); break;
            case 1: append_byte(names[i]); break;
            case 2: flip(names[i], -1); break;
            case 3: flip(names[i], 32); break;
            case 4: flip(names[i], 8); break;
            case 5: truncate_to(names[i], 0); break;
            case 6: if (i == 0) swap_files(names[0], names[1]); break;
            }
        }
        c = both(&dem, kinds[kind]);
        CHECK_INT_EQ(c.loaded, 0);
        CHECK_INT_EQ(c.stored, 2);
        c = both(&dem, "  then");
        CHECK_INT_EQ(c.loaded, 2);
        CHECK_INT_EQ(c.stored, 0);
    }

    CHECK_INT_EQ(entries(dir, names), 2);
    check_prune(&dem, file_size(names[0]) + file_size(names[1]));

    /* Off: neither read nor written. */
    setenv("TERRABOX_KERNEL_CACHE", "off", 1);
    c = both(&dem, "TERRABOX_KERNEL_CACHE=off");
    CHECK_INT_EQ(c.loaded + c.stored, 0);
    /* A directory that cannot be made (below a regular file): built, not stored. */
    char bad[600];
    snprintf(bad, sizeof bad, "%s/not-a-dir", names[0]);
    setenv("TERRABOX_KERNEL_CACHE", bad, 1);
    c = both(&dem, "cache directory not writable");
    CHECK_INT_EQ(c.loaded + c.stored, 0);
    CHECK_INT_EQ(entries(dir, names), 2);

    tb_dem_free(&dem);
    tb_test_remove_tree(dir);
    return 0;
}
