/* Oclgrind 21.10's uninitialised-value plugin crashes (SIGSEGV in a memcpy
 * in Uninitialized::instructionExecuted) on float3 arithmetic with a value
 * known only at run time: this kernel is enough. Every stage from the split
 * on computes in float3. tests/test-oclgrind.sh runs it to see whether the
 * Oclgrind it finds has the bug. */
kernel void float3_scale(global const float *in, global float *out)
{
    float3 v = vload3(0, in) * in[3];
    out[get_global_id(0)] = v.x + v.z;
}
