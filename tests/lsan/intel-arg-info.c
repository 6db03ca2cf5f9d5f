/* Probe for tests/lsan.supp: Intel's OpenCL CPU runtime (2026.2.0) leaks the
 * name and type strings of every kernel argument it reads from a program's IR,
 * even when the program, its kernels and the context are all released. Built
 * with -fsanitize=address and run with Intel's runtime as the first platform
 * whose name starts with "Intel", it builds two kernels with four arguments in
 * all, releases everything and exits: LeakSanitizer reports 8 allocations, all
 * from DeviceProgram::initializeAllKernelArgsInfoFromIRData.
 *   cc -fsanitize=address -g intel-arg-info.c -lOpenCL &&
 *   OCL_ICD_VENDORS=$(scripts/intel-opencl.sh vendors) ./a.out */
#define CL_TARGET_OPENCL_VERSION 120
#include <CL/cl.h>
#include <stdio.h>
#include <string.h>

int main(void)
{
    cl_platform_id p[8], plat = NULL;
    cl_uint np = 0;
    clGetPlatformIDs(8, p, &np);
    for (cl_uint i = 0; i < np && !plat; i++) {
        char n[128] = "";
        clGetPlatformInfo(p[i], CL_PLATFORM_NAME, sizeof n, n, NULL);
        if (!strncmp(n, "Intel", 5)) plat = p[i];
    }
    cl_device_id d;
    if (!plat || clGetDeviceIDs(plat, CL_DEVICE_TYPE_ALL, 1, &d, NULL) != CL_SUCCESS) {
        fprintf(stderr, "no Intel(R) OpenCL device\n");
        return 1;
    }
    cl_int e;
    cl_context c = clCreateContext(NULL, 1, &d, NULL, NULL, &e);
    const char *src = "kernel void k(global float *aa, int bb, float cc) { aa[0] = bb + cc; }\n"
                      "kernel void k2(global int *x) { x[0] = 1; }\n";
    cl_program pr = clCreateProgramWithSource(c, 1, &src, NULL, &e);
    e = clBuildProgram(pr, 1, &d, "", NULL, NULL);
    printf("build: %d\n", e);
    cl_kernel k = clCreateKernel(pr, "k", &e);
    clReleaseKernel(k);
    clReleaseProgram(pr);
    clReleaseContext(c);
    return 0;
}
