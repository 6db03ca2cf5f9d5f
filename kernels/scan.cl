/* Exclusive prefix sum of uint, the stream compaction behind the split
 * (emulating geometry-shader stream output) and the tile binning.
 * Each work-group scans 2 * get_local_size(0) elements (Blelloch); the block
 * sums are scanned recursively by the host and added back. Elements at or
 * beyond n read as 0, so scanning n + 1 elements leaves the total in out[n]. */

kernel void scan_block(global const uint *in, global uint *out, global uint *block_sums,
                       uint n_in, uint n_out, local uint *tmp)
{
    uint lid = get_local_id(0), ls = get_local_size(0);
    uint m = 2 * ls;
    uint base = get_group_id(0) * m;
    uint a = base + lid, b = base + lid + ls;
    tmp[lid] = a < n_in ? in[a] : 0u;
    tmp[lid + ls] = b < n_in ? in[b] : 0u;

    /* Up-sweep. The trip count is uniform across the group (PoCL mishandles
     * barriers in loops whose count varies per work-item). */
    uint off = 1;
    for (uint d = ls; d > 0; d >>= 1) {
        barrier(CLK_LOCAL_MEM_FENCE);
        if (lid < d) {
            uint x = off * (2 * lid + 1) - 1, y = off * (2 * lid + 2) - 1;
            tmp[y] += tmp[x];
        }
        off <<= 1;
    }
    barrier(CLK_LOCAL_MEM_FENCE);
    if (lid == 0) {
        block_sums[get_group_id(0)] = tmp[m - 1];
        tmp[m - 1] = 0;
    }
    /* Down-sweep. */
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
    if (a < n_out) out[a] = tmp[lid];
    if (b < n_out) out[b] = tmp[lid + ls];
}

/* Adds each block's scanned offset to its elements. */
kernel void scan_add(global uint *out, global const uint *block_offsets, uint n_out)
{
    uint lid = get_local_id(0), ls = get_local_size(0);
    uint base = get_group_id(0) * 2 * ls;
    uint add = block_offsets[get_group_id(0)];
    if (base + lid < n_out) out[base + lid] += add;
    if (base + lid + ls < n_out) out[base + lid + ls] += add;
}
