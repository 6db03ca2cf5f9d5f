#define _POSIX_C_SOURCE 200809L
#include "clctx.h"

#include "kcache.h"

#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

const char *tb_cl_error_name(cl_int e)
{
    switch (e) {
#define N(x) case x: return #x;
        N(CL_SUCCESS) N(CL_DEVICE_NOT_FOUND) N(CL_DEVICE_NOT_AVAILABLE) N(CL_COMPILER_NOT_AVAILABLE)
        N(CL_MEM_OBJECT_ALLOCATION_FAILURE) N(CL_OUT_OF_RESOURCES) N(CL_OUT_OF_HOST_MEMORY)
        N(CL_PROFILING_INFO_NOT_AVAILABLE) N(CL_MEM_COPY_OVERLAP) N(CL_IMAGE_FORMAT_MISMATCH)
        N(CL_IMAGE_FORMAT_NOT_SUPPORTED) N(CL_BUILD_PROGRAM_FAILURE) N(CL_MAP_FAILURE)
        N(CL_MISALIGNED_SUB_BUFFER_OFFSET) N(CL_EXEC_STATUS_ERROR_FOR_EVENTS_IN_WAIT_LIST)
        N(CL_COMPILE_PROGRAM_FAILURE) N(CL_LINKER_NOT_AVAILABLE) N(CL_LINK_PROGRAM_FAILURE)
        N(CL_DEVICE_PARTITION_FAILED) N(CL_KERNEL_ARG_INFO_NOT_AVAILABLE)
        N(CL_INVALID_VALUE) N(CL_INVALID_DEVICE_TYPE) N(CL_INVALID_PLATFORM) N(CL_INVALID_DEVICE)
        N(CL_INVALID_CONTEXT) N(CL_INVALID_QUEUE_PROPERTIES) N(CL_INVALID_COMMAND_QUEUE)
        N(CL_INVALID_HOST_PTR) N(CL_INVALID_MEM_OBJECT) N(CL_INVALID_IMAGE_FORMAT_DESCRIPTOR)
        N(CL_INVALID_IMAGE_SIZE) N(CL_INVALID_SAMPLER) N(CL_INVALID_BINARY) N(CL_INVALID_BUILD_OPTIONS)
        N(CL_INVALID_PROGRAM) N(CL_INVALID_PROGRAM_EXECUTABLE) N(CL_INVALID_KERNEL_NAME)
        N(CL_INVALID_KERNEL_DEFINITION) N(CL_INVALID_KERNEL) N(CL_INVALID_ARG_INDEX)
        N(CL_INVALID_ARG_VALUE) N(CL_INVALID_ARG_SIZE) N(CL_INVALID_KERNEL_ARGS)
        N(CL_INVALID_WORK_DIMENSION) N(CL_INVALID_WORK_GROUP_SIZE) N(CL_INVALID_WORK_ITEM_SIZE)
        N(CL_INVALID_GLOBAL_OFFSET) N(CL_INVALID_EVENT_WAIT_LIST) N(CL_INVALID_EVENT)
        N(CL_INVALID_OPERATION) N(CL_INVALID_GL_OBJECT) N(CL_INVALID_BUFFER_SIZE)
        N(CL_INVALID_MIP_LEVEL) N(CL_INVALID_GLOBAL_WORK_SIZE) N(CL_INVALID_PROPERTY)
        N(CL_INVALID_IMAGE_DESCRIPTOR) N(CL_INVALID_COMPILER_OPTIONS) N(CL_INVALID_LINKER_OPTIONS)
        N(CL_INVALID_DEVICE_PARTITION_COUNT)
#undef N
    }
    return e == -1001 ? "CL_PLATFORM_NOT_FOUND_KHR (no OpenCL platform installed)" : "unknown OpenCL error";
}

/* Every device of every platform, in listing order. */
typedef struct device_list {
    cl_platform_id platform[64];
    cl_device_id device[64];
    int n;
} device_list;

/* PoCL's default work-group method (loopvec) tries to vectorize each
 * work-group's loop over work-items; terrabox's heavy kernels carry their
 * lanes themselves (float16 rays), and the plain loops method compiles them
 * 13% to 20% faster (bench/RESULTS.md, 2026-12-16). Set before PoCL builds
 * anything; a value the user chose is kept. Other implementations ignore it. */
static void prefer_pocl_loops(void)
{
    setenv("POCL_WORK_GROUP_METHOD", "loops", 0);
}

static tb_status list_devices(device_list *dl, tb_error *err)
{
    prefer_pocl_loops();
    cl_platform_id plats[16];
    cl_uint np = 0;
    dl->n = 0;
    cl_int e = clGetPlatformIDs(16, plats, &np);
    if (e != CL_SUCCESS || np == 0)
        return tb_fail(err, TB_ECL, "devices: clGetPlatformIDs failed: %s (is an OpenCL ICD such as "
                       "pocl-opencl-icd installed?)", e == CL_SUCCESS ? "no platform" : tb_cl_error_name(e));
    for (cl_uint p = 0; p < np && p < 16; p++) {
        cl_device_id devs[32];
        cl_uint nd = 0;
        if (clGetDeviceIDs(plats[p], CL_DEVICE_TYPE_ALL, 32, devs, &nd) != CL_SUCCESS) continue;
        for (cl_uint d = 0; d < nd && d < 32 && dl->n < 64; d++) {
            dl->platform[dl->n] = plats[p];
            dl->device[dl->n++] = devs[d];
        }
    }
    if (dl->n == 0) return tb_fail(err, TB_ECL, "devices: no OpenCL device found");
    return TB_OK;
}

static const char *device_type_name(cl_device_type t)
{
    if (t & CL_DEVICE_TYPE_GPU) return "GPU";
    if (t & CL_DEVICE_TYPE_CPU) return "CPU";
    if (t & CL_DEVICE_TYPE_ACCELERATOR) return "accelerator";
    return "other";
}

int tb_cl_device_count(void)
{
    device_list dl;
    return list_devices(&dl, NULL) == TB_OK ? dl.n : 0;
}

tb_status tb_cl_list(FILE *out, tb_error *err)
{
    device_list dl;
    tb_status s = list_devices(&dl, err);
    if (s) return s;
    for (int i = 0; i < dl.n; i++) {
        char name[256] = "", pname[256] = "", ver[128] = "", cver[128] = "";
        cl_device_type type = 0;
        cl_uint cu = 0;
        size_t wg = 0;
        cl_ulong gmem = 0, lmem = 0, amax = 0;
        cl_bool img = 0;
        cl_command_queue_properties qp = 0;
        clGetPlatformInfo(dl.platform[i], CL_PLATFORM_NAME, sizeof pname, pname, NULL);
        clGetDeviceInfo(dl.device[i], CL_DEVICE_NAME, sizeof name, name, NULL);
        clGetDeviceInfo(dl.device[i], CL_DEVICE_TYPE, sizeof type, &type, NULL);
        clGetDeviceInfo(dl.device[i], CL_DEVICE_MAX_COMPUTE_UNITS, sizeof cu, &cu, NULL);
        clGetDeviceInfo(dl.device[i], CL_DEVICE_MAX_WORK_GROUP_SIZE, sizeof wg, &wg, NULL);
        clGetDeviceInfo(dl.device[i], CL_DEVICE_GLOBAL_MEM_SIZE, sizeof gmem, &gmem, NULL);
        clGetDeviceInfo(dl.device[i], CL_DEVICE_LOCAL_MEM_SIZE, sizeof lmem, &lmem, NULL);
        clGetDeviceInfo(dl.device[i], CL_DEVICE_MAX_MEM_ALLOC_SIZE, sizeof amax, &amax, NULL);
        clGetDeviceInfo(dl.device[i], CL_DEVICE_IMAGE_SUPPORT, sizeof img, &img, NULL);
        clGetDeviceInfo(dl.device[i], CL_DEVICE_QUEUE_PROPERTIES, sizeof qp, &qp, NULL);
        clGetDeviceInfo(dl.device[i], CL_DEVICE_VERSION, sizeof ver, ver, NULL);
        clGetDeviceInfo(dl.device[i], CL_DEVICE_OPENCL_C_VERSION, sizeof cver, cver, NULL);
        fprintf(out, "%d: %s [%s] on %s\n", i, name, device_type_name(type), pname);
        fprintf(out, "   %s, %s\n", ver, cver);
        fprintf(out, "   compute units %u, max work-group %zu, local mem %llu KiB\n", cu, wg,
                (unsigned long long)(lmem >> 10));
        fprintf(out, "   global mem %llu MiB, max allocation %llu MiB, images %s, profiling %s\n",
                (unsigned long long)(gmem >> 20), (unsigned long long)(amax >> 20), img ? "yes" : "no",
                (qp & CL_QUEUE_PROFILING_ENABLE) ? "yes" : "no");
    }
    return TB_OK;
}

tb_status tb_cl_open(tb_cl *cl, const char *sel, tb_error *err)
{
    memset(cl, 0, sizeof *cl);
    device_list dl;
    tb_status s = list_devices(&dl, err);
    if (s) return s;
    int pick = -1;
    if (!sel || !*sel) {
        pick = 0;
    } else {
        char *end;
        long v = strtol(sel, &end, 10);
        if (*end == '\0') {
            if (v < 0 || v >= dl.n)
                return tb_fail(err, TB_EUSAGE, "--device %s: no such device (there are %d; see `terrabox devices`)",
                               sel, dl.n);
            pick = (int)v;
        } else {
            /* Platform names first: PoCL names a CPU device after the CPU
             * ("pthread-...-Intel(R) Xeon(R) ..."), so "Intel" must find the
             * platform "Intel(R) OpenCL" before PoCL's device on an Intel CPU. */
            for (int i = 0; i < dl.n && pick < 0; i++) {
                char name[256] = "";
                clGetPlatformInfo(dl.platform[i], CL_PLATFORM_NAME, sizeof name, name, NULL);
                if (strstr(name, sel)) pick = i;
            }
            for (int i = 0; i < dl.n && pick < 0; i++) {
                char name[256] = "";
                clGetDeviceInfo(dl.device[i], CL_DEVICE_NAME, sizeof name, name, NULL);
                if (strstr(name, sel)) pick = i;
            }
            if (pick < 0)
                return tb_fail(err, TB_EUSAGE,
                               "--device %s: no platform or device name contains it (see `terrabox devices`)", sel);
        }
    }
    cl->platform = dl.platform[pick];
    cl->device = dl.device[pick];
    clGetDeviceInfo(cl->device, CL_DEVICE_NAME, sizeof cl->device_name, cl->device_name, NULL);
    clGetPlatformInfo(cl->platform, CL_PLATFORM_NAME, sizeof cl->platform_name, cl->platform_name, NULL);
    clGetDeviceInfo(cl->device, CL_DRIVER_VERSION, sizeof cl->driver_version, cl->driver_version, NULL);
    clGetDeviceInfo(cl->device, CL_DEVICE_GLOBAL_MEM_SIZE, sizeof cl->global_mem, &cl->global_mem, NULL);
    clGetDeviceInfo(cl->device, CL_DEVICE_MAX_MEM_ALLOC_SIZE, sizeof cl->max_alloc, &cl->max_alloc, NULL);
    clGetDeviceInfo(cl->device, CL_DEVICE_LOCAL_MEM_SIZE, sizeof cl->local_mem, &cl->local_mem, NULL);
    clGetDeviceInfo(cl->device, CL_DEVICE_MAX_WORK_GROUP_SIZE, sizeof cl->max_wg, &cl->max_wg, NULL);
    cl_device_type type = 0;
    clGetDeviceInfo(cl->device, CL_DEVICE_TYPE, sizeof type, &type, NULL);
    cl->cpu = (type & CL_DEVICE_TYPE_CPU) != 0;
    cl_uint units = 0;
    clGetDeviceInfo(cl->device, CL_DEVICE_MAX_COMPUTE_UNITS, sizeof units, &units, NULL);
    cl->guided_threads = cl->cpu && strstr(cl->platform_name, "Portable Computing Language") && units > 0 ? units : 1;
    cl_uint width = 0; /* unknown: the narrower choice */
    clGetDeviceInfo(cl->device, CL_DEVICE_NATIVE_VECTOR_WIDTH_FLOAT, sizeof width, &width, NULL);
    cl->lanes = width >= 16 ? 16 : 8;
    /* Oclgrind 21.10 compiles clang's vector reductions (common.h's lane
     * any() and all()) to LLVM intrinsics its interpreter lacks. */
    cl->device_opts = strstr(cl->platform_name, "Oclgrind") ? " -DTB_NO_REDUCE" : "";

    const char *fault = getenv("TERRABOX_FAULT");
    if (fault && *fault) {
        static const char *const kinds[] = {"", "alloc", "enqueue", "build", "finish"};
        char kind[16] = "";
        long at = 0;
        if (sscanf(fault, "%15[a-z]:%ld", kind, &at) == 2 && at > 0)
            for (int k = 1; k < 5; k++)
                if (!strcmp(kind, kinds[k])) cl->fault = (tb_fault)k;
        if (!cl->fault)
            return tb_fail(err, TB_EUSAGE, "TERRABOX_FAULT=%s: expected alloc|enqueue|build|finish:N", fault);
        cl->fault_at = at;
    }
    cl_int e;
    cl->context = clCreateContext(NULL, 1, &cl->device, NULL, NULL, &e);
    TB_CL_TRY(e, "device", err);
    cl->queue = clCreateCommandQueue(cl->context, cl->device, CL_QUEUE_PROFILING_ENABLE, &e);
    TB_CL_TRY(e, "device", err);
    return TB_OK;
fail:
    tb_cl_close(cl);
    return TB_ECL;
}

cl_int tb_cl_fault(tb_cl *cl, tb_fault kind)
{
    static const cl_int injected[] = {CL_SUCCESS, CL_MEM_OBJECT_ALLOCATION_FAILURE, CL_OUT_OF_RESOURCES,
                                      CL_BUILD_PROGRAM_FAILURE, CL_DEVICE_NOT_AVAILABLE};
    if (kind != cl->fault || !cl->fault_at) return CL_SUCCESS;
    return ++cl->fault_calls == cl->fault_at ? injected[kind] : CL_SUCCESS;
}

tb_status tb_cl_buffer(tb_cl *cl, cl_mem_flags flags, size_t bytes, void *host, cl_mem *buf, const char *stage,
                       tb_error *err)
{
    cl_int e = tb_cl_fault(cl, TB_FAULT_ALLOC);
    *buf = NULL;
    if (e == CL_SUCCESS) *buf = clCreateBuffer(cl->context, flags, bytes, host, &e);
    if (e != CL_SUCCESS) {
        *buf = NULL;
        return tb_fail(err, TB_ECL, "%s: clCreateBuffer(%zu bytes) failed: %s", stage, bytes, tb_cl_error_name(e));
    }
    return TB_OK;
}

void tb_cl_close(tb_cl *cl)
{
    for (int i = 0; i < cl->nbuilt; i++) clReleaseProgram(cl->built[i].prog);
    cl->nbuilt = 0;
    for (int i = 0; i < cl->npending; i++) clReleaseEvent(cl->pending[i].ev);
    cl->npending = 0;
    if (cl->queue) clReleaseCommandQueue(cl->queue);
    if (cl->context) clReleaseContext(cl->context);
    cl->queue = NULL;
    cl->context = NULL;
}

tb_status tb_cl_build(tb_cl *cl, const char *name, const char *options, cl_program *prog, tb_error *err)
{
    const char *src = tb_kernel_source(name);
    *prog = NULL;
    if (!src) return tb_fail(err, TB_ECL, "%s: no embedded kernel source of that name", name);
    /* Kernels are written for OpenCL C 1.2 and nothing newer. */
    char opts[1024], key[sizeof cl->built[0].key];
    snprintf(opts, sizeof opts, "-cl-std=CL1.2%s %s", cl->device_opts ? cl->device_opts : "", options ? options : "");
    int keyed = snprintf(key, sizeof key, "%s %s", name, opts) < (int)sizeof key;
    /* The fault hook sees every build request, cached or not, so that
     * TERRABOX_FAULT=build:N counts the same whatever was built before. */
    cl_int e = tb_cl_fault(cl, TB_FAULT_BUILD);
    for (int i = 0; keyed && e == CL_SUCCESS && i < cl->nbuilt; i++)
        if (!strcmp(cl->built[i].key, key)) {
            clRetainProgram(cl->built[i].prog);
            *prog = cl->built[i].prog;
            return TB_OK;
        }
    tb_kcache_entry entry;
    int cached = e == CL_SUCCESS && tb_kcache_entry_for(cl, name, src, opts, &entry);
    if (cached && (*prog = tb_kcache_load(cl, &entry, opts))) {
        cl->kcache_loaded++;
        goto built;
    }
    cl_int ce;
    *prog = clCreateProgramWithSource(cl->context, 1, &src, NULL, &ce);
    if (ce != CL_SUCCESS)
        return tb_fail(err, TB_ECL, "%s: clCreateProgramWithSource failed: %s", name, tb_cl_error_name(ce));
    if (e == CL_SUCCESS) e = clBuildProgram(*prog, 1, &cl->device, opts, NULL, NULL);
    if (e != CL_SUCCESS) {
        size_t n = 0;
        clGetProgramBuildInfo(*prog, cl->device, CL_PROGRAM_BUILD_LOG, 0, NULL, &n);
        char *log = malloc(n + 1);
        if (log) {
            log[0] = '\0';
            clGetProgramBuildInfo(*prog, cl->device, CL_PROGRAM_BUILD_LOG, n, log, NULL);
            log[n] = '\0';
        }
        tb_fail(err, TB_ECL, "kernels/%s.cl: clBuildProgram failed: %s (options: %s)\n%s", name,
                tb_cl_error_name(e), opts, log && log[0] ? log : "(the build log is empty)");
        free(log);
        clReleaseProgram(*prog);
        *prog = NULL;
        return TB_ECL;
    }
    if (cached) cl->kcache_stored += tb_kcache_store(&entry, *prog);
built:
    if (keyed && cl->nbuilt < TB_CL_MAX_PROGRAMS) {
        memcpy(cl->built[cl->nbuilt].key, key, sizeof key);
        cl->built[cl->nbuilt++].prog = *prog;
        clRetainProgram(*prog);
    }
    return TB_OK;
}

tb_status tb_cl_kernel(cl_program prog, const char *name, const char *stage, cl_kernel *k, tb_error *err)
{
    cl_int e;
    *k = clCreateKernel(prog, name, &e);
    if (e != CL_SUCCESS)
        return tb_fail(err, TB_ECL, "%s: clCreateKernel(%s) failed: %s", stage, name, tb_cl_error_name(e));
    return TB_OK;
}

/* A first allocation is exact (per-pixel buffers and the mipmap keep their
 * size); a buffer that has to grow (`again`) grows by half again, so that a
 * slowly growing list (boxes, tile lists) does not reallocate every frame. */
static tb_status reserve(tb_cl *cl, cl_mem *buf, size_t *cap, size_t bytes, int again, const char *stage,
                         tb_error *err)
{
    if (bytes == 0) bytes = 16; /* keep a valid buffer to bind even when empty */
    if (*buf && *cap >= bytes) return TB_OK;
    if (bytes > cl->max_alloc)
        return tb_fail(err, TB_ELIMIT, "%s: needs a buffer of %zu bytes, the device's max allocation is %llu bytes",
                       stage, bytes, (unsigned long long)cl->max_alloc);
    size_t want = again ? bytes + bytes / 2 : bytes;
    if (want > cl->max_alloc || want < bytes) want = bytes;
    if (*buf) clReleaseMemObject(*buf);
    *buf = NULL;
    *cap = 0;
    tb_status s = tb_cl_buffer(cl, CL_MEM_READ_WRITE, want, NULL, buf, stage, err);
    if (s) return s;
    *cap = want;
    return TB_OK;
}

tb_status tb_cl_reserve(tb_cl *cl, cl_mem *buf, size_t *cap, size_t bytes, const char *stage, tb_error *err)
{
    return reserve(cl, buf, cap, bytes, *buf != NULL, stage, err);
}

tb_status tb_cl_grow(tb_cl *cl, cl_mem *buf, size_t *cap, size_t bytes, size_t keep, const char *stage,
                     tb_error *err)
{
    if (*buf && *cap >= bytes) return TB_OK;
    cl_mem old = *buf;
    size_t old_cap = *cap;
    *buf = NULL;
    *cap = 0;
    tb_status s = reserve(cl, buf, cap, bytes, old != NULL, stage, err);
    if (!s && old && keep > 0) {
        cl_int e = clEnqueueCopyBuffer(cl->queue, old, *buf, 0, 0, keep < old_cap ? keep : old_cap, 0, NULL, NULL);
        if (e != CL_SUCCESS) s = tb_fail(err, TB_ECL, "%s: clEnqueueCopyBuffer failed: %s", stage, tb_cl_error_name(e));
    }
    if (old) clReleaseMemObject(old);
    return s;
}

static tb_status args_from(cl_kernel k, const char *stage, tb_error *err, int first, int n, va_list ap)
{
    for (int i = first; i < first + n; i++) {
        size_t size = va_arg(ap, size_t);
        const void *ptr = va_arg(ap, const void *);
        cl_int e = clSetKernelArg(k, (cl_uint)i, size, ptr);
        if (e != CL_SUCCESS) {
            char kname[128] = "?";
            clGetKernelInfo(k, CL_KERNEL_FUNCTION_NAME, sizeof kname, kname, NULL);
            return tb_fail(err, TB_ECL, "%s: clSetKernelArg(%s, %d) failed: %s", stage, kname, i, tb_cl_error_name(e));
        }
    }
    return TB_OK;
}

tb_status tb_cl_args(cl_kernel k, const char *stage, tb_error *err, int n, ...)
{
    va_list ap;
    va_start(ap, n);
    tb_status s = args_from(k, stage, err, 0, n, ap);
    va_end(ap);
    return s;
}

tb_status tb_cl_args_at(cl_kernel k, const char *stage, tb_error *err, int first, int n, ...)
{
    va_list ap;
    va_start(ap, n);
    tb_status s = args_from(k, stage, err, first, n, ap);
    va_end(ap);
    return s;
}

static size_t kernel_wg_limit(tb_cl *cl, cl_kernel k)
{
    size_t lim = 0;
    if (clGetKernelWorkGroupInfo(k, cl->device, CL_KERNEL_WORK_GROUP_SIZE, sizeof lim, &lim, NULL) != CL_SUCCESS ||
        lim == 0)
        lim = 1;
    return lim < cl->max_wg ? lim : cl->max_wg;
}

size_t tb_cl_local_1d(tb_cl *cl, cl_kernel k, size_t want)
{
    size_t lim = kernel_wg_limit(cl, k), l = 1;
    if (want == 0) want = 64;
    while (l * 2 <= want && l * 2 <= lim) l *= 2;
    return l;
}

tb_status tb_cl_finish(tb_cl *cl, const char *stage, tb_error *err)
{
    cl_int e = tb_cl_fault(cl, TB_FAULT_FINISH);
    if (e == CL_SUCCESS) e = clFinish(cl->queue);
    tb_status s = TB_OK;
    if (e != CL_SUCCESS) s = tb_fail(err, TB_ECL, "%s: clFinish failed: %s", stage, tb_cl_error_name(e));
    for (int i = 0; i < cl->npending; i++) {
        cl_ulong t0 = 0, t1 = 0;
        if (s == TB_OK &&
            clGetEventProfilingInfo(cl->pending[i].ev, CL_PROFILING_COMMAND_START, sizeof t0, &t0, NULL) == CL_SUCCESS &&
            clGetEventProfilingInfo(cl->pending[i].ev, CL_PROFILING_COMMAND_END, sizeof t1, &t1, NULL) == CL_SUCCESS)
            *cl->pending[i].ms += (double)(t1 - t0) * 1e-6;
        clReleaseEvent(cl->pending[i].ev);
    }
    cl->npending = 0;
    return s;
}

tb_status tb_cl_run(tb_cl *cl, cl_kernel k, int dims, const size_t *global, const size_t *want,
                    double *ms, const char *stage, tb_error *err)
{
    size_t local[3] = {1, 1, 1}, padded[3];
    size_t lim = kernel_wg_limit(cl, k);
    if (dims == 1) {
        local[0] = tb_cl_local_1d(cl, k, want ? want[0] : 64);
    } else {
        /* 2D: square-ish tiles of up to 8x8 (or the wish), within the limit. */
        size_t wx = want ? want[0] : 8, wy = want ? want[1] : 8;
        while (wx * wy > lim && (wx > 1 || wy > 1)) {
            if (wx >= wy) wx /= 2; else wy /= 2;
        }
        local[0] = wx;
        local[1] = wy;
    }
    for (int d = 0; d < dims; d++) {
        if (global[d] == 0) return TB_OK; /* nothing to do */
        padded[d] = (global[d] + local[d] - 1) / local[d] * local[d];
    }
    if (ms && cl->npending == (int)(sizeof cl->pending / sizeof cl->pending[0])) {
        tb_status s = tb_cl_finish(cl, stage, err);
        if (s) return s;
    }
    cl_event ev = NULL;
    cl_int e = tb_cl_fault(cl, TB_FAULT_ENQUEUE);
    if (e == CL_SUCCESS)
        e = clEnqueueNDRangeKernel(cl->queue, k, (cl_uint)dims, NULL, padded, local, 0, NULL, ms ? &ev : NULL);
    if (e != CL_SUCCESS) {
        char kname[128] = "?";
        clGetKernelInfo(k, CL_KERNEL_FUNCTION_NAME, sizeof kname, kname, NULL);
        return tb_fail(err, TB_ECL, "%s: clEnqueueNDRangeKernel(%s) failed: %s", stage, kname, tb_cl_error_name(e));
    }
    if (ms) {
        cl->pending[cl->npending].ev = ev;
        cl->pending[cl->npending].ms = ms;
        cl->npending++;
    }
    return TB_OK;
}

/* LeakSanitizer defaults for the sanitizer builds (unused otherwise; the
 * environment's LSAN_OPTIONS still overrides). The OpenCL runtime dlopens
 * PoCL, whose compiler (libclang-cpp, libLLVM) has dynamic TLS that glibc
 * mallocs on a thread's first access. GCC 12's LSan guesses each block's
 * extent with a glibc 2.19 heuristic: a block at page offset 16, which
 * ASan's allocator hands out for one malloc(8) in 128, is read as having a
 * 16-byte header, and the bogus range crashes the leak check at exit
 * (google/sanitizers#1322; clang 14 and 15 too). Without the tracking,
 * LSan still scans those blocks: everything the dynamic linker allocates is
 * in its root set (probe: tests/lsan/dtls-page-offset.c). */
const char *__lsan_default_options(void);
const char *__lsan_default_options(void)
{
    return "intercept_tls_get_addr=0";
}
