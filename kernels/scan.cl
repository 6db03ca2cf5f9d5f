/* Exclusive prefix sum of uint, the stream compaction behind the split
 * (emulating geometry-shader stream output) and the tile binning.
 * Each work-group scans 2 * get_local_size(0) elements (Blelloch); the block
 * sums are scanned recursively by the host and added back. Elements at or
 * beyond n read as 0, so scanning n + 1 elements leaves the total in out[n]. */
#include "group_scan.h"

kernel void scan_block(global const uint *in, global uint *out, global uint *block_sums,
                       uint n_in, uint n_out, local uint *tmp)
{
    uint lid = get_local_id(0), ls = get_local_size(0);
    uint m = 2 * ls;
    uint base = get_group_id(0) * m;
    uint a = base + lid, b = base + lid + ls;
    tmp[lid] = a < n_in ? in[a] : 0u;
    tmp[lid + ls] = b < n_in ? in[b] : 0u;

    uint total = tb_group_scan(tmp, m, lid);
    if (lid == 0) block_sums[get_group_id(0)] = total;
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
