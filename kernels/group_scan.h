/* A work-group's exclusive prefix sum of m uints in local memory (Blelloch:
 * an up-sweep of partial sums, then a down-sweep), by all ls work-items of
 * the group together, m a power of two at most 2 ls. Returns the total, to
 * every work-item. The trip counts are uniform across the group (PoCL
 * mishandles barriers in loops whose count varies per work-item); the
 * caller's writes to tmp must precede it, and its reads follow it, with no
 * barrier of their own. */
uint tb_group_scan(local uint *tmp, uint m, uint lid)
{
    uint off = 1;
    for (uint d = m >> 1; d > 0; d >>= 1) {
        barrier(CLK_LOCAL_MEM_FENCE);
        if (lid < d) {
            uint x = off * (2 * lid + 1) - 1, y = off * (2 * lid + 2) - 1;
            tmp[y] += tmp[x];
        }
        off <<= 1;
    }
    barrier(CLK_LOCAL_MEM_FENCE);
    uint total = tmp[m - 1];
    barrier(CLK_LOCAL_MEM_FENCE);
    if (lid == 0) tmp[m - 1] = 0;
    for (uint d = 1; d < m; d <<= 1) {
        off >>= 1;
        barrier(CLK_LOCAL_MEM_FENCE);
        if (lid < d) {
            uint x = off * (2 * lid + 1) - 1, y = off * (2 * lid + 2) - 1;
            uint t = tmp[x];
            tmp[x] = tmp[y];
            tmp[y] += t;
        }
    }
    barrier(CLK_LOCAL_MEM_FENCE);
    return total;
}
