/* Oclgrind 21.10's uninitialised-value plugin on a buffer the host wrote in
 * part: kernel w writes every element, including the last one the host left
 * unwritten; kernel r then reads that element, and the plugin reports it as
 * uninitialised. (A buffer the host never wrote, or wrote in full, is
 * tracked right.) tests/test-oclgrind.sh runs this under
 * `oclgrind --uninitialized` to see whether the Oclgrind it finds has the
 * bug. Prints the last element (8 + 5 = 13); exit 1 on an OpenCL error. */
#define CL_TARGET_OPENCL_VERSION 120
#include <CL/cl.h>
#include <stdio.h>

static const char *SRC =
    "kernel void w(global uint *b, uint n) { uint i = get_global_id(0); if (i < n) b[i] = i + 8u - n + 1u; }\n"
    "kernel void r(global uint *b, uint n) { uint i = get_global_id(0); if (i < n) b[i] += 5u; }\n";

int main(void)
{
    cl_platform_id p;
    cl_device_id d;
    cl_int e = clGetPlatformIDs(1, &p, NULL);
    if (!e) e = clGetDeviceIDs(p, CL_DEVICE_TYPE_ALL, 1, &d, NULL);
    if (e) return 1;
    cl_context c = clCreateContext(NULL, 1, &d, NULL, NULL, &e);
    cl_command_queue q = e ? NULL : clCreateCommandQueue(c, d, 0, &e);
    cl_program pr = e ? NULL : clCreateProgramWithSource(c, 1, &SRC, NULL, &e);
    if (!e) e = clBuildProgram(pr, 1, &d, "", NULL, NULL);
    cl_kernel kw = e ? NULL : clCreateKernel(pr, "w", &e);
    cl_kernel kr = e ? NULL : clCreateKernel(pr, "r", &e);
    cl_uint host[9] = {0}, out[10], n = 10;
    cl_mem b = e ? NULL : clCreateBuffer(c, CL_MEM_READ_WRITE, sizeof out, NULL, &e);
    size_t g = 16;
    if (!e) e = clEnqueueWriteBuffer(q, b, CL_TRUE, 0, sizeof host, host, 0, NULL, NULL);
    if (!e) e = clSetKernelArg(kw, 0, sizeof b, &b) | clSetKernelArg(kw, 1, sizeof n, &n);
    if (!e) e = clEnqueueNDRangeKernel(q, kw, 1, NULL, &g, NULL, 0, NULL, NULL);
    if (!e) e = clSetKernelArg(kr, 0, sizeof b, &b) | clSetKernelArg(kr, 1, sizeof n, &n);
    if (!e) e = clEnqueueNDRangeKernel(q, kr, 1, NULL, &g, NULL, 0, NULL, NULL);
    if (!e) e = clEnqueueReadBuffer(q, b, CL_TRUE, 0, sizeof out, out, 0, NULL, NULL);
    if (e) {
        fprintf(stderr, "partial-write: OpenCL error %d\n", e);
        return 1;
    }
    printf("last element %u\n", out[9]);
    return 0;
}
