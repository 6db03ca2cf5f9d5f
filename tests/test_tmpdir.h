/* Scratch folders for the loader tests. Needs POSIX (lstat): include after
 * defining _POSIX_C_SOURCE 200809L. */
#ifndef TB_TEST_TMPDIR_H
#define TB_TEST_TMPDIR_H

#include <dirent.h>
#include <stdio.h>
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

#endif
