/* Oclgrind 21.10's uninitialised-value plugin crashes (SIGSEGV in a memcpy
 * in Uninitialized::instructionExecuted) on the sum of two lanes of a
 * vector: this kernel is enough (float3 or float4 arithmetic with a run-time
 * value crashes it the same way). Every stage from the split on computes in
 * vectors. tests/test-oclgrind.sh runs it to see whether the Oclgrind it
 * finds has the bug. */
kernel void vector_lanes(global const float *in, global float *out)
{
    float2 v = vload2(0, in);
    out[get_global_id(0)] = v.x + v.y;
}
