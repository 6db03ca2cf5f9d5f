/* Scratch folders and files for the loader tests. Needs POSIX (lstat): include after
 * defining _POSIX_C_SOURCE 200809L. */
#ifndef TB_TEST_TMPDIR_H
#define TB_TEST_TMPDIR_H

#include <dirent.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

/* Removes dir and everything below it (tests' scratch folders). */
static inline void tb_test_remove_tree(const char *dir)
{
    DIR *d = opendir(dir);
    if (!d) return;
    struct dirent *e;
    char p[4096];
    while ((e = readdir(d)) != NULL) {
        if (strcmp(e->d_name, ".") == 0 || strcmp(e->d_name, "..") == 0) continue;
        if (snprintf(p, sizeof p, "%s/%s", dir, e->d_name) >= (int)sizeof p) continue;
        struct stat sb;
        if (lstat(p, &sb) == 0 && S_ISDIR(sb.st_mode)) tb_test_remove_tree(p);
        else unlink(p);
    }
    closedir(d);
    chmod(dir, 0700); /* a test may have made it read-only */
    rmdir(dir);
}

/* The scratch folder tb_test_make_tmpdir made, for its exit handler. */
static inline char **tb_test_tmpdir_slot(void)
{
    static char *dir;
    return &dir;
}

static inline void tb_test_tmpdir_cleanup(void)
{
    if (*tb_test_tmpdir_slot()) tb_test_remove_tree(*tb_test_tmpdir_slot());
}

/* Makes /tmp/tb-test-<name>-XXXXXX in dir (n bytes), removed at exit, also
 * after a failed CHECK (exit(1)). */
static inline void tb_test_make_tmpdir(char *dir, size_t n, const char *name)
{
    snprintf(dir, n, "/tmp/tb-test-%s-XXXXXX", name);
    if (!mkdtemp(dir)) {
        fprintf(stderr, "cannot make %s\n", dir);
        exit(1);
    }
    *tb_test_tmpdir_slot() = dir;
    atexit(tb_test_tmpdir_cleanup);
}

/* Writes n bytes to path (the test fails if it cannot). */
static inline void tb_test_write_bytes(const char *path, const void *data, size_t n)
{
    FILE *f = fopen(path, "wb");
    if (!f || fwrite(data, 1, n, f) != n || fclose(f) != 0) {
        fprintf(stderr, "cannot write %s\n", path);
        exit(1);
    }
}

/* The whole file (NUL-terminated past *n); the test fails if it cannot. */
static inline unsigned char *tb_test_read_bytes(const char *path, size_t *n)
{
    FILE *f = fopen(path, "rb");
    long len = -1;
    if (f && fseek(f, 0, SEEK_END) == 0) len = ftell(f);
    unsigned char *buf = len >= 0 ? malloc((size_t)len + 1) : NULL;
    if (!f || !buf || fseek(f, 0, SEEK_SET) != 0 || fread(buf, 1, (size_t)len, f) != (size_t)len) {
        fprintf(stderr, "cannot read %s\n", path);
        exit(1);
    }
    fclose(f);
    buf[len] = '\0';
    *n = (size_t)len;
    return buf;
}

#endif
