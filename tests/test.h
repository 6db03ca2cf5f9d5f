/* Minimal test harness: asserts print both values and the line, then the
 * process exits 1; each test is its own ctest process with a timeout.
 * Exit status 77 means "skipped" (ctest SKIP_RETURN_CODE). */
#ifndef TB_TEST_H
#define TB_TEST_H

#include <math.h>
#include <stdio.h>
#include <stdlib.h>

#define TB_SKIP_CODE 77

#define CHECK(cond) do { if (!(cond)) { \
    fprintf(stderr, "%s:%d: CHECK failed: %s\n", __FILE__, __LINE__, #cond); exit(1); } } while (0)

#define CHECK_INT_EQ(a, b) do { long long a_ = (long long)(a), b_ = (long long)(b); \
    if (a_ != b_) { fprintf(stderr, "%s:%d: %s == %s failed: %lld vs %lld\n", \
        __FILE__, __LINE__, #a, #b, a_, b_); exit(1); } } while (0)

#define CHECK_NEAR(a, b, tol) do { double a_ = (double)(a), b_ = (double)(b); \
    if (!(fabs(a_ - b_) <= (tol))) { fprintf(stderr, "%s:%d: |%s - %s| <= %g failed: %.9g vs %.9g\n", \
        __FILE__, __LINE__, #a, #b, (double)(tol), a_, b_); exit(1); } } while (0)

#define CHECK_GE(a, b) do { double a_ = (double)(a), b_ = (double)(b); \
    if (!(a_ >= b_)) { fprintf(stderr, "%s:%d: %s >= %s failed: %.9g vs %.9g\n", \
        __FILE__, __LINE__, #a, #b, a_, b_); exit(1); } } while (0)

#define CHECK_LE(a, b) CHECK_GE(b, a)

/* The shared real-data folder: $TERRABOX_DATA, else ../shared/data beside
 * the source tree. */
static inline const char *tb_test_data_dir(void)
{
    const char *d = getenv("TERRABOX_DATA");
    return d && *d ? d : TB_DEFAULT_DATA_DIR;
}

/* Builds "<data dir>/<rel>" into buf; returns buf, or NULL (after printing a
 * visible SKIP line) when the file is absent. */
static inline const char *tb_test_data_file(char *buf, size_t n, const char *rel)
{
    snprintf(buf, n, "%s/%s", tb_test_data_dir(), rel);
    FILE *f = fopen(buf, "rb");
    if (!f) {
        printf("SKIP: %s not found (set TERRABOX_DATA to the shared data folder)\n", buf);
        return NULL;
    }
    fclose(f);
    return buf;
}

#endif
