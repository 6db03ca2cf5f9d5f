/* The lane masks' any() and all() of kernels/common.h (tb_any8, tb_all8,
 * tb_any16, tb_all16), which every lane walk branches on several times a
 * step: on every mask of 8 and of 16 lanes against the host's answer (a lane
 * is set where its value's sign bit is, whatever the value). Both versions:
 * clang's vector reductions (TB_REDUCE, taken where the device's compiler
 * has them) and the byte-narrowing fallback that -DTB_NO_REDUCE forces, as
 * host/core/clctx.c does for Oclgrind and as a compiler without the
 * reductions gets. The kernels are common.h itself, read from the source
 * tree, and a small kernel here. */
#include <limits.h>
#include <stdlib.h>
#include <string.h>

#include "test.h"
#include "testlib.h"

static const char kernels[] =
    "kernel void masks8(global const int *m, int n, global int *out)\n"
    "{\n"
    "    int i = get_global_id(0);\n"
    "    if (i >= n) return;\n"
    "    int8 v = vload8(i, m);\n"
    "    out[2 * i] = tb_any8(v) != 0;\n"
    "    out[2 * i + 1] = tb_all8(v) != 0;\n"
    "}\n"
    "kernel void masks16(global const int *m, int n, global int *out)\n"
    "{\n"
    "    int i = get_global_id(0);\n"
    "    if (i >= n) return;\n"
    "    int16 v = vload16(i, m);\n"
    "    out[2 * i] = tb_any16(v) != 0;\n"
    "    out[2 * i + 1] = tb_all16(v) != 0;\n"
    "}\n"
    "kernel void reduced(global int *out)\n"
    "{\n"
    "#ifdef TB_REDUCE\n"
    "    out[0] = 1;\n"
    "#else\n"
    "    out[0] = 0;\n"
    "#endif\n"
    "}\n";

static char *read_text(const char *path)
{
    FILE *f = fopen(path, "rb");
    if (!f) {
        fprintf(stderr, "%s: cannot open\n", path);
        exit(1);
    }
    fseek(f, 0, SEEK_END);
    long n = ftell(f);
    fseek(f, 0, SEEK_SET);
    char *s = malloc((size_t)n + 1);
    CHECK(s && fread(s, 1, (size_t)n, f) == (size_t)n);
    s[n] = 0;
    fclose(f);
    return s;
}

/* Lane l of mask number k: set (a negative value) where bit l of k is, else
 * not; the values vary with k and l so that only the sign bit decides. */
static int lane_value(unsigned k, int l)
{
    static const int set[4] = {-1, INT_MIN, -12345, -2};
    static const int unset[4] = {0, 1, INT_MAX, 777};
    unsigned pick = (k * 7u + (unsigned)l * 3u) & 3u;
    return (k >> l) & 1u ? set[pick] : unset[pick];
}

/* Runs masksN over every mask of N lanes; returns the disagreements. */
static long check_width(tb_cl *cl, cl_program prog, int lanes)
{
    unsigned n = 1u << lanes;
    int *m = malloc((size_t)n * lanes * sizeof *m), *out = malloc((size_t)n * 2 * sizeof *out);
    CHECK(m && out);
    for (unsigned k = 0; k < n; k++)
        for (int l = 0; l < lanes; l++) m[(size_t)k * lanes + l] = lane_value(k, l);
    cl_int e;
    cl_kernel kr = clCreateKernel(prog, lanes == 8 ? "masks8" : "masks16", &e);
    CHECK(e == CL_SUCCESS);
    cl_mem bm = clCreateBuffer(cl->context, CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR, (size_t)n * lanes * sizeof *m, m, &e);
    CHECK(e == CL_SUCCESS);
    cl_mem bo = clCreateBuffer(cl->context, CL_MEM_WRITE_ONLY, (size_t)n * 2 * sizeof *out, NULL, &e);
    CHECK(e == CL_SUCCESS);
    int ni = (int)n;
    CHECK(clSetKernelArg(kr, 0, sizeof bm, &bm) == CL_SUCCESS);
    CHECK(clSetKernelArg(kr, 1, sizeof ni, &ni) == CL_SUCCESS);
    CHECK(clSetKernelArg(kr, 2, sizeof bo, &bo) == CL_SUCCESS);
    size_t global = n;
    CHECK(clEnqueueNDRangeKernel(cl->queue, kr, 1, NULL, &global, NULL, 0, NULL, NULL) == CL_SUCCESS);
    CHECK(clEnqueueReadBuffer(cl->queue, bo, CL_TRUE, 0, (size_t)n * 2 * sizeof *out, out, 0, NULL, NULL) ==
          CL_SUCCESS);
    long bad = 0;
    for (unsigned k = 0; k < n; k++) {
        int any = k != 0, all = k == n - 1;
        if (out[2 * k] != any || out[2 * k + 1] != all) {
            if (bad++ < 5)
                printf("  %d lanes, mask %#x: any %d all %d, want %d %d\n", lanes, k, out[2 * k], out[2 * k + 1], any,
                       all);
        }
    }
    clReleaseMemObject(bm);
    clReleaseMemObject(bo);
    clReleaseKernel(kr);
    free(m);
    free(out);
    return bad;
}

/* Builds common.h and the kernels above with options; checks both widths and
 * returns whether the build took the reductions. */
static int check_build(tb_cl *cl, const char *common, const char *options)
{
    size_t len = strlen(common) + sizeof kernels + 1;
    char *src = malloc(len);
    CHECK(src);
    snprintf(src, len, "%s\n%s", common, kernels);
    const char *srcs[1] = {src};
    cl_int e;
    cl_program prog = clCreateProgramWithSource(cl->context, 1, srcs, NULL, &e);
    CHECK(e == CL_SUCCESS);
    e = clBuildProgram(prog, 1, &cl->device, options, NULL, NULL);
    if (e != CL_SUCCESS) {
        char log[8192] = "";
        clGetProgramBuildInfo(prog, cl->device, CL_PROGRAM_BUILD_LOG, sizeof log - 1, log, NULL);
        printf("build with \"%s\" failed: %s\n%s\n", options, tb_cl_error_name(e), log);
        exit(1);
    }
    cl_kernel kr = clCreateKernel(prog, "reduced", &e);
    CHECK(e == CL_SUCCESS);
    cl_mem bo = clCreateBuffer(cl->context, CL_MEM_WRITE_ONLY, sizeof(int), NULL, &e);
    CHECK(e == CL_SUCCESS);
    CHECK(clSetKernelArg(kr, 0, sizeof bo, &bo) == CL_SUCCESS);
    size_t one = 1;
    int reduced = -1;
    CHECK(clEnqueueNDRangeKernel(cl->queue, kr, 1, NULL, &one, NULL, 0, NULL, NULL) == CL_SUCCESS);
    CHECK(clEnqueueReadBuffer(cl->queue, bo, CL_TRUE, 0, sizeof reduced, &reduced, 0, NULL, NULL) == CL_SUCCESS);
    long bad8 = check_width(cl, prog, 8), bad16 = check_width(cl, prog, 16);
    printf("options \"%s\": %s; every mask of 8 lanes (256) and of 16 (65536): %ld and %ld wrong\n", options,
           reduced ? "clang's reductions" : "the byte-narrowing fallback", bad8, bad16);
    CHECK_INT_EQ(bad8, 0);
    CHECK_INT_EQ(bad16, 0);
    clReleaseMemObject(bo);
    clReleaseKernel(kr);
    clReleaseProgram(prog);
    free(src);
    return reduced;
}

int main(void)
{
    tb_cl cl;
    tl_open_device(&cl);
    char *common = read_text(TB_SOURCE_DIR "/kernels/common.h");
    int reduced = check_build(&cl, common, "-cl-std=CL1.2");
    int fallback = check_build(&cl, common, "-cl-std=CL1.2 -DTB_NO_REDUCE");
    CHECK_INT_EQ(fallback, 0); /* TB_NO_REDUCE takes the fallback wherever */
    /* PoCL's clang has the reductions: there the default build is the other
     * path, so that both are checked (on Intel's compiler whichever it has). */
    if (strstr(cl.platform_name, "Portable Computing Language")) CHECK_INT_EQ(reduced, 1);
    free(common);
    tb_cl_close(&cl);
    printf("ok\n");
    return 0;
}
