/* The OpenCL context terrabox runs on: one device, one in-order profiling
 * queue, program building with embedded sources, and error reporting by name. */
#ifndef TB_CLCTX_H
#define TB_CLCTX_H

#include <stdio.h>

#ifdef __APPLE__
#include <OpenCL/cl.h>
#else
#include <CL/cl.h>
#endif

#include "status.h"

/* Calls the fault-injection hook can make fail (tests; see tb_cl_open). */
typedef enum { TB_FAULT_NONE = 0, TB_FAULT_ALLOC, TB_FAULT_ENQUEUE, TB_FAULT_BUILD, TB_FAULT_FINISH } tb_fault;

#define TB_CL_MAX_PROGRAMS 32

typedef struct tb_cl {
    cl_platform_id platform;
    cl_device_id device;
    cl_context context;
    cl_command_queue queue;
    char device_name[256];
    char platform_name[256];
    char driver_version[128];
    cl_ulong global_mem, max_alloc, local_mem;
    size_t max_wg;
    int cpu; /* CL_DEVICE_TYPE_CPU: work-groups run one after another on a core */
    /* PoCL's CPU device: its compute units, the threads that its scheduler
     * hands runs of consecutive work-groups, ceil(remaining / threads) at a
     * time (up to 32 times the threads), for the spread order of the
     * kernels with few groups (kernels/common.h, tb_spread_group); 1
     * elsewhere: Intel's runtime, which splits the range itself, ran 1% to
     * 6% slower spread. */
    unsigned guided_threads;
    /* Rays a work-item of the lane walks (kernels/lanes.h) casts: 16 where
     * the device's native float vectors are 16 wide or more, else 8. */
    int lanes;
    /* Build options every program on this device gets, for what its
     * implementation cannot run ("" for most; tb_cl_open). */
    const char *device_opts;
    /* Kernels whose device time is still to be added to a stage's counter
     * (read from profiling events when the queue drains, not per launch). */
    struct { cl_event ev; double *ms; } pending[256];
    int npending;
    /* Programs built on this context, by kernel file and options: every
     * renderer opened on it reuses them, since a compile costs far more than
     * a frame on some implementations (seconds on Intel's CPU runtime). */
    struct { char key[96]; cl_program prog; } built[TB_CL_MAX_PROGRAMS];
    int nbuilt;
    /* Programs loaded from the on-disk kernel cache, and stored into it
     * (host/core/kcache.h). */
    int kcache_loaded, kcache_stored;
    /* Fault injection: the fault_at-th call of kind fault fails (0: never). */
    tb_fault fault;
    long fault_at, fault_calls;
} tb_cl;

/* Records the failed call, the stage and the error name in err, then jumps
 * to the enclosing function's `fail` label, which releases what was made. */
#define TB_CL_TRY(call, stage, err) do { cl_int e_ = (call); if (e_ != CL_SUCCESS) { \
    tb_fail((err), TB_ECL, "%s: %s failed: %s", (stage), #call, tb_cl_error_name(e_)); \
    goto fail; } } while (0)

/* Name of an OpenCL error code ("CL_OUT_OF_RESOURCES"). */
const char *tb_cl_error_name(cl_int e);

/* Opens the device chosen by sel: NULL or "" for the first device, a decimal
 * index in the order `terrabox devices` lists, or a substring of a device name.
 * For tests, $TERRABOX_FAULT = KIND:N makes the N-th call of one kind fail as
 * a real device would: alloc (buffer creation: CL_MEM_OBJECT_ALLOCATION_FAILURE),
 * enqueue (a kernel launch: CL_OUT_OF_RESOURCES), build (a program build:
 * CL_BUILD_PROGRAM_FAILURE), finish (waiting for the queue, a lost device:
 * CL_DEVICE_NOT_AVAILABLE). */
tb_status tb_cl_open(tb_cl *cl, const char *sel, tb_error *err);
void tb_cl_close(tb_cl *cl);

/* How many devices `terrabox devices` lists (0 when there is no platform). */
int tb_cl_device_count(void);

/* Prints every platform and device with the figures that matter to terrabox. */
tb_status tb_cl_list(FILE *out, tb_error *err);

/* Builds the embedded kernel file `name` with options, or returns the
 * program already built with them on this context; the caller owns one
 * reference (clReleaseProgram). On failure err holds the options used and the
 * build log. */
tb_status tb_cl_build(tb_cl *cl, const char *name, const char *options, cl_program *prog, tb_error *err);

/* Creates kernel `name` of prog; err names the stage. */
tb_status tb_cl_kernel(cl_program prog, const char *name, const char *stage, cl_kernel *k, tb_error *err);

/* The fault hook: returns the injected error when this call of `kind` is the
 * one to fail, else CL_SUCCESS. Every wrapped call asks it first. */
cl_int tb_cl_fault(tb_cl *cl, tb_fault kind);

/* clCreateBuffer through the fault hook; err names the stage. */
tb_status tb_cl_buffer(tb_cl *cl, cl_mem_flags flags, size_t bytes, void *host, cl_mem *buf, const char *stage,
                       tb_error *err);

/* Grow-only device buffer: (re)allocates *buf when *cap < bytes, exactly the
 * first time and with half again as much room after that. */
tb_status tb_cl_reserve(tb_cl *cl, cl_mem *buf, size_t *cap, size_t bytes, const char *stage, tb_error *err);

/* Like tb_cl_reserve, but a reallocation keeps the first `keep` bytes. */
tb_status tb_cl_grow(tb_cl *cl, cl_mem *buf, size_t *cap, size_t bytes, size_t keep, const char *stage,
                     tb_error *err);

/* Sets kernel arguments from (size, pointer) pairs; stops at the first failure. */
tb_status tb_cl_args(cl_kernel k, const char *stage, tb_error *err, int n, ...);

/* tb_cl_args for arguments first to first + n - 1. */
tb_status tb_cl_args_at(cl_kernel k, const char *stage, tb_error *err, int first, int n, ...);

/* Enqueues k over global (padded up to a multiple of the local size, chosen
 * from the kernel's and device's work-group limits: want[] is a wish, NULL to
 * let terrabox choose). When ms is not NULL the kernel's device time is added
 * to *ms by the next tb_cl_finish. */
tb_status tb_cl_run(tb_cl *cl, cl_kernel k, int dims, const size_t *global, const size_t *want,
                    double *ms, const char *stage, tb_error *err);

/* Waits for the queue and adds the device time of every pending kernel. */
tb_status tb_cl_finish(tb_cl *cl, const char *stage, tb_error *err);

/* The local size tb_cl_run would use for a 1D launch of k wanting `want`. */
size_t tb_cl_local_1d(tb_cl *cl, cl_kernel k, size_t want);

/* The embedded source of kernel file `name` (generated at build time). */
const char *tb_kernel_source(const char *name);

#endif
