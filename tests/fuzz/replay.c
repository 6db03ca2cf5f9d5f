/* Replays inputs through a fuzz target (tests/fuzz/fuzz-load.c) without
 * libFuzzer, as a regression test: the stored findings (tests/fuzz/corpus/)
 * and the same seeds scripts/fuzz.sh fuzzes from (tests/fuzz/seeds.list). A
 * crash or a sanitizer report (in the ASan build) fails it; so does replaying
 * nothing at all. Where the shared data is missing it replays the rest, then
 * prints SKIP: with the path and exits 77.
 *   usage: replay [--seeds LIST SOURCE_DIR] PATH...
 * PATH: a file, or a folder whose files (recursively, dotfiles skipped) are
 * all replayed. --seeds: also the seed folders LIST names for this target;
 * "./x" is SOURCE_DIR/x, any other folder is in $TERRABOX_DATA (default
 * TB_DEFAULT_DATA_DIR). Of a seed folder, files smaller than SEED_MAX named
 * *.path (target path), *.gpx (target gpx) or *.tif *.tiff *.hgt *.png *.tbpyr (the others) are
 * replayed whole, and those longer than
 * MAX_LEN also as their first MAX_LEN bytes, which is what libFuzzer runs
 * (scripts/fuzz.sh passes -max_len=MAX_LEN, and libFuzzer truncates longer
 * inputs). */
#define _POSIX_C_SOURCE 200809L
#include <dirent.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#ifndef TB_DEFAULT_DATA_DIR
#define TB_DEFAULT_DATA_DIR "../shared/data"
#endif

#define SEED_MAX (4L << 20) /* scripts/fuzz.sh: find -size -4194304c */
#define MAX_LEN (1L << 20)  /* scripts/fuzz.sh: -max_len=1048576 */

static const char *const NAME[] = {"", "tiff", "hgt", "png", "path", "pyramid", "gpx"};

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

typedef struct tally {
    long inputs;  /* calls of the target */
    int skip;     /* some shared-data folder was missing */
} tally;

/* Whether a file in a seed folder is a seed of this target: a camera path for
 * the path target, a DEM of any format for the loaders (a loader's error
 * paths on the other formats are worth running too). */
static int seed_name(const char *name)
{
    static const char *const ext[] = {".tif", ".tiff", ".hgt", ".png", ".tbpyr", ".path", ".gpx"};
    size_t n = strlen(name);
    size_t lo = TB_FUZZ_TARGET == 4 ? 5 : TB_FUZZ_TARGET == 6 ? 6 : 0, hi = TB_FUZZ_TARGET >= 4 && TB_FUZZ_TARGET != 5 ? lo + 1 : 5;
    for (size_t i = lo; i < hi; i++) {
        size_t e = strlen(ext[i]);
        if (n > e && strcmp(name + n - e, ext[i]) == 0)
            return 1;
    }
    return 0;
}

/* Replays one file (seed: with the seed rules above); returns inputs run. */
static long replay_file(const char *file, long size, int seed)
{
    if (seed && size >= SEED_MAX)
        return 0;
    FILE *f = fopen(file, "rb");
    if (!f) {
        fprintf(stderr, "replay: cannot open %s\n", file);
        exit(1); /* a listed input that cannot be read is a broken test */
    }
    uint8_t *buf = malloc(size > 0 ? (size_t)size : 1);
    size_t got = buf ? fread(buf, 1, (size_t)size, f) : 0;
    fclose(f);
    if (!buf || got != (size_t)size) {
        fprintf(stderr, "replay: cannot read %s\n", file);
        exit(1);
    }
    /* Named before it runs, so that a crash names its input. */
    printf("    %s (%ld bytes%s)\n", file, size, seed && size > MAX_LEN ? "; also its first MAX_LEN" : "");
    LLVMFuzzerTestOneInput(buf, got);
    long n = 1;
    if (seed && size > MAX_LEN) {
        LLVMFuzzerTestOneInput(buf, (size_t)MAX_LEN);
        n++;
    }
    free(buf);
    return n;
}

/* A file or a folder, recursively; returns the inputs run. */
static long replay_path(const char *path, int seed)
{
    struct stat st;
    if (stat(path, &st) != 0) {
        perror(path);
        exit(1);
    }
    if (!S_ISDIR(st.st_mode))
        return S_ISREG(st.st_mode) ? replay_file(path, (long)st.st_size, seed) : 0;
    DIR *d = opendir(path);
    if (!d) {
        perror(path);
        exit(1);
    }
    long n = 0;
    struct dirent *e;
    while ((e = readdir(d)) != NULL) {
        if (e->d_name[0] == '.')
            continue;
        char sub[4096];
        snprintf(sub, sizeof sub, "%s/%s", path, e->d_name);
        if (seed && stat(sub, &st) == 0 && !S_ISDIR(st.st_mode) && !seed_name(e->d_name))
            continue;
        n += replay_path(sub, seed);
    }
    closedir(d);
    return n;
}

/* The seed folders of this target in the list file. */
static void replay_seeds(const char *list, const char *srcdir, tally *t)
{
    const char *data = getenv("TERRABOX_DATA");
    if (!data || !*data)
        data = TB_DEFAULT_DATA_DIR;
    FILE *f = fopen(list, "r");
    if (!f) {
        perror(list);
        exit(1);
    }
    char line[4096];
    int listed = 0;
    while (fgets(line, sizeof line, f)) {
        char *tok = strtok(line, " \t\r\n");
        if (!tok || tok[0] == '#' || strcmp(tok, NAME[TB_FUZZ_TARGET]) != 0)
            continue;
        listed = 1;
        while ((tok = strtok(NULL, " \t\r\n")) != NULL) {
            char dir[4096];
            int ours = strncmp(tok, "./", 2) == 0;
            snprintf(dir, sizeof dir, "%s/%s", ours ? srcdir : data, ours ? tok + 2 : tok);
            struct stat st;
            if (!ours && stat(dir, &st) != 0) {
                printf("SKIP: %s not found (set TERRABOX_DATA to the shared data folder)\n", dir);
                t->skip = 1;
                continue;
            }
            long n = replay_path(dir, 1);
            printf("  seeds %s: %ld inputs\n", dir, n);
            t->inputs += n;
        }
    }
    fclose(f);
    if (!listed) {
        fprintf(stderr, "replay: %s has no line for target %s\n", list, NAME[TB_FUZZ_TARGET]);
        exit(1);
    }
}

int main(int argc, char **argv)
{
    tally t = {0, 0};
    int a = 1;
    setvbuf(stdout, NULL, _IOLBF, 0); /* lines out before a crash */
    if (a + 2 < argc && strcmp(argv[a], "--seeds") == 0) {
        replay_seeds(argv[a + 1], argv[a + 2], &t);
        a += 3;
    }
    if (a >= argc) {
        fprintf(stderr, "usage: %s [--seeds LIST SOURCE_DIR] PATH...\n", argv[0]);
        return 2;
    }
    for (; a < argc; a++) {
        long n = replay_path(argv[a], 0);
        printf("  %s: %ld inputs\n", argv[a], n);
        t.inputs += n;
    }
    printf("fuzz-%s: %ld inputs replayed\n", NAME[TB_FUZZ_TARGET], t.inputs);
    if (t.inputs == 0) {
        fprintf(stderr, "fuzz-%s: FAIL: no input replayed\n", NAME[TB_FUZZ_TARGET]);
        return 1;
    }
    return t.skip ? 77 : 0;
}
