/* Oclgrind 21.10's uninitialised-value plugin on vector types (upstream
 * jrprice/Oclgrind issue 126): an int2 built from two scalars of an
 * initialised buffer and stored is reported as uninitialised (so is every
 * vector type built that way); the same through scalars is not. tests/test-oclgrind.sh runs both to see whether the
 * Oclgrind it finds has the bug. */
kernel void vector_store(global const int2 *in, global int2 *out)
{
    uint i = get_global_id(0);
    int2 v = in[i];
    out[i] = (int2)(2 * v.x + 1, 2 * v.y);
}

kernel void scalar_store(global const int *in, global int *out)
{
    uint i = get_global_id(0);
    out[2 * i] = 2 * in[2 * i] + 1;
    out[2 * i + 1] = 2 * in[2 * i + 1];
}
