/* The quadtree splitting loop, one level per pass (the paper's geometry
 * shader with stream output). split_classify decides every node of the pass;
 * a device prefix sum over its counts gives each output its slot;
 * split_scatter writes children to the next pass and leaves as boxes.
 *
 * The view is common.h's tb_frame. Its proj holds the camera
 * basis dualised to grid space, so that dot(P - E, proj.s012) equals the world
 * dot product with the forward vector for grid-space points P, E:
 *   s012 forward * (sx, sy, 1)   s3 tan(fov/2) * w/h
 *   s456 right   * (sx, sy, 1)   s7 tan(fov/2)
 *   s89a up      * (sx, sy, 1)   sb sx, sf sy                         */
#include "common.h"
#include "group_scan.h"

#define TB_FLAG_LEAF 16u

/* World length of a grid-space vector. */
float tb_world_len(float3 g, float16 proj)
{
    return length((float3)(g.x * proj.sb, g.y * proj.sf, g.z));
}

/* Grid-space box of node (k, i, j), top at its max. */
void tb_node_box(int k, int i, int j, int cw0, int ch0, float zmin, float zmax,
                 float3 *lo, float3 *hi)
{
    *lo = (float3)((float)(i << k), (float)(j << k), zmin);
    *hi = (float3)((float)min((i + 1) << k, cw0), (float)min((j + 1) << k, ch0), zmax);
}

/* 1 when all eight corners lie strictly outside one of the four side planes
 * of the view frustum (planes through the eye and the image edges). Per
 * plane only the corner farthest along its normal is tested: its dot product
 * is the largest of the eight, and stays so after rounding (each term and
 * each sum rounds monotonically), so the answer is the eight corners' one.
 * Testing all eight made this most of an exact frame's split. */
__attribute__((always_inline)) int tb_outside_plane(float3 lo, float3 hi, float3 eye, float3 n)
{
    float3 P = (float3)(n.x > 0.0f ? hi.x : lo.x, n.y > 0.0f ? hi.y : lo.y, n.z > 0.0f ? hi.z : lo.z);
    return !(dot(P - eye, n) >= 0.0f);
}

int tb_outside_frustum(float3 lo, float3 hi, float16 cam, float16 proj)
{
    float3 e = cam.s012;
    return tb_outside_plane(lo, hi, e, proj.s3 * proj.s012 + proj.s456) ||
           tb_outside_plane(lo, hi, e, proj.s3 * proj.s012 - proj.s456) ||
           tb_outside_plane(lo, hi, e, proj.s7 * proj.s012 + proj.s89a) ||
           tb_outside_plane(lo, hi, e, proj.s7 * proj.s012 - proj.s89a);
}

/* Area in pixels of the projected bottom face; infinite when a corner is at
 * or behind the eye plane (the face then covers the screen edge to edge). */
float tb_bottom_area(float3 lo, float3 hi, float16 cam, float16 proj, int w, int h)
{
    float2 q[4];
    float3 P[4] = {(float3)(lo.x, lo.y, lo.z), (float3)(hi.x, lo.y, lo.z),
                   (float3)(hi.x, hi.y, lo.z), (float3)(lo.x, hi.y, lo.z)};
    for (int c = 0; c < 4; c++) {
        float3 D = P[c] - cam.s012;
        float depth = dot(D, proj.s012);
        if (depth <= 1e-6f * tb_world_len(D, proj)) return INFINITY;
        float xn = dot(D, proj.s456) / (depth * proj.s3);
        float yn = dot(D, proj.s89a) / (depth * proj.s7);
        q[c] = (float2)((xn + 1.0f) * 0.5f * (float)w, (1.0f - yn) * 0.5f * (float)h);
    }
    float a = 0.0f;
    for (int c = 0; c < 4; c++) {
        float2 p0 = q[c], p1 = q[(c + 1) & 3];
        a += p0.x * p1.y - p1.x * p0.y;
    }
    return 0.5f * fabs(a);
}

/* A node's decision: its flag (bit c for child c that exists,
 * TB_FLAG_LEAF for a leaf, 0 when dropped), its children in *nchild. */
uint tb_classify(int2 nd, int k, global const tb_zs *mip, float zq, uint off_k, int cwk, uint off_c, int cwc,
                 int chc, int cw0, int ch0, float zmin, constant tb_frame *frame, int w, int h, float split_area,
                 int ltau, uint *nchild)
{
    float zmax = tb_mipdec(mip[off_k + (size_t)nd.y * cwk + nd.x], zq);
    float3 lo, hi;
    tb_node_box(k, nd.x, nd.y, cw0, ch0, zmin, zmax, &lo, &hi);

    float16 cam = frame->cam, proj = frame->proj;
    uint flag = 0;
    *nchild = 0;
    if (zmax != -INFINITY && !tb_outside_frustum(lo, hi, cam, proj)) {
        int split = k > ltau && tb_bottom_area(lo, hi, cam, proj, w, h) >= split_area;
        if (split) {
            for (int c = 0; c < 4; c++) {
                int ci = 2 * nd.x + (c & 1), cj = 2 * nd.y + (c >> 1);
                if (ci < cwc && cj < chc && mip[off_c + (size_t)cj * cwc + ci] != TB_ZVOID) {
                    flag |= 1u << c;
                    (*nchild)++;
                }
            }
        } else {
            flag = TB_FLAG_LEAF;
        }
    }
    return flag;
}

/* A node's outputs: a leaf (k, i, j, m) and its box (lo.xyz, m, hi.xyz, k)
 * at leaf slot `slot`, or its children at next[slot] on. */
void tb_scatter_node(int2 nd, uint flag, uint slot, int k, global const tb_zs *mip, float zq, uint off_k, int cwk,
                     int cw0, int ch0, float zmin, int ltau, int no_lod, global int2 *next, global int4 *leaves,
                     global float8 *boxes)
{
    if (flag == TB_FLAG_LEAF) {
        int m = no_lod ? 0 : max(0, k - ltau); /* an exact frame casts every leaf at level 0 */
        float3 lo, hi;
        tb_node_box(k, nd.x, nd.y, cw0, ch0, zmin, tb_mipdec(mip[off_k + (size_t)nd.y * cwk + nd.x], zq), &lo, &hi);
        leaves[slot] = (int4)(k, nd.x, nd.y, m);
        boxes[slot] = (float8)(lo, (float)m, hi, (float)k);
    } else if (flag) {
        for (int c = 0; c < 4; c++)
            if (flag & (1u << c)) next[slot++] = (int2)(2 * nd.x + (c & 1), 2 * nd.y + (c >> 1));
    }
}

/* Decides each node of level k. counts[idx] = children written if it splits,
 * counts[n + idx] = 1 if it is a leaf; flags[idx]: tb_classify's flag. */
kernel void split_classify(global const int2 *nodes, uint n, int k,
                           global const tb_zs *mip, float zq, uint off_k, int cwk,
                           uint off_c, int cwc, int chc,
                           int cw0, int ch0, float zmin,
                           constant tb_frame *frame, int w, int h,
                           float split_area, int ltau,
                           global uint *counts, global uchar *flags)
{
    uint idx = get_global_id(0);
    if (idx >= n) return;
    uint nchild;
    uint flag = tb_classify(nodes[idx], k, mip, zq, off_k, cwk, off_c, cwc, chc, cw0, ch0, zmin, frame, w, h,
                            split_area, ltau, &nchild);
    counts[idx] = nchild;
    counts[n + idx] = flag == TB_FLAG_LEAF;
    flags[idx] = (uchar)flag;
}

/* Writes the outputs at the slots the scan gave: children to next, leaves to
 * leaves and boxes from leaf_base on. */
kernel void split_scatter(global const int2 *nodes, uint n, int k,
                          global const uchar *flags, global const uint *scan,
                          global const tb_zs *mip, float zq, uint off_k, int cwk,
                          int cw0, int ch0, float zmin, int ltau, int no_lod,
                          global int2 *next, global int4 *leaves, global float8 *boxes,
                          uint leaf_base)
{
    uint idx = get_global_id(0);
    if (idx >= n) return;
    uint flag = flags[idx];
    uint slot = flag == TB_FLAG_LEAF ? leaf_base + scan[n + idx] - scan[n] : scan[idx];
    tb_scatter_node(nodes[idx], flag, slot, k, mip, zq, off_k, cwk, cw0, ch0, zmin, ltau, no_lod, next, leaves,
                    boxes);
}

/* A whole pass in one work-group: classify, the group's prefix sum in local
 * memory, scatter, over its nodes in chunks of the group's size (the same
 * outputs as the kernels above, in the same order). Its node count and
 * first leaf slot are on the device, info[2p] and info[2p + 1], and it
 * writes the next pass's there, so that a frame's passes need no read-back
 * (split.c). Each node's child count (at most 4) and leaf flag are scanned
 * as one uint, the flag in the high 16 bits (the group has at most 4096
 * work-items). */
kernel void split_pass(global const int2 *nodes, global uint *info, int p, int k,
                       global const tb_zs *mip, float zq, uint off_k, int cwk,
                       uint off_c, int cwc, int chc,
                       int cw0, int ch0, float zmin,
                       constant tb_frame *frame, int w, int h,
                       float split_area, int ltau, int no_lod,
                       global int2 *next, global int4 *leaves, global float8 *boxes, local uint *tmp)
{
    uint lid = get_local_id(0), ls = get_local_size(0);
    uint n = info[2 * p], leaf_base = info[2 * p + 1], child_base = 0;
    /* the trip counts are uniform across the group (barriers inside) */
    for (uint c0 = 0; c0 < n; c0 += ls) {
        uint idx = c0 + lid;
        int2 nd = (int2)(0, 0);
        uint flag = 0, nchild = 0;
        if (idx < n) {
            nd = nodes[idx];
            flag = tb_classify(nd, k, mip, zq, off_k, cwk, off_c, cwc, chc, cw0, ch0, zmin, frame, w, h,
                               split_area, ltau, &nchild);
        }
        barrier(CLK_LOCAL_MEM_FENCE); /* the chunk before has read tmp */
        tmp[lid] = nchild + ((flag == TB_FLAG_LEAF) << 16);
        uint total = tb_group_scan(tmp, ls, lid); /* ls a power of two */
        uint before = tmp[lid];
        uint slot = flag == TB_FLAG_LEAF ? leaf_base + (before >> 16) : child_base + (before & 0xffffu);
        if (idx < n)
            tb_scatter_node(nd, flag, slot, k, mip, zq, off_k, cwk, cw0, ch0, zmin, ltau, no_lod, next, leaves,
                            boxes);
        child_base += total & 0xffffu;
        leaf_base += total >> 16;
    }
    if (lid == 0) {
        info[2 * p + 2] = child_base;
        info[2 * p + 3] = leaf_base;
    }
}

/* The frame's level map: for every block of 2^ltau x 2^ltau level-0 cells,
 * the cast level m of the leaf covering it (the host fills it with -1 first:
 * no leaf, nothing to hit). Leaves are disjoint, so writes never collide. */
kernel void split_levelmap(global const int4 *leaves, uint n, int ltau, int cw0, int ch0, int bw,
                           global int *map)
{
    uint l = get_global_id(0);
    if (l >= n) return;
    int4 f = leaves[l];
    int k = f.x, u0 = f.y << k, v0 = f.z << k;
    int u1 = min((f.y + 1) << k, cw0), v1 = min((f.z + 1) << k, ch0);
    for (int bj = v0 >> ltau; bj <= (v1 - 1) >> ltau; bj++)
        for (int bi = u0 >> ltau; bi <= (u1 - 1) >> ltau; bi++)
            map[bj * bw + bi] = f.w;
}

/* The rasterizer's boxes (the paper's occlusion-culling pass casts the
 * leaves' boxes): four slots per leaf, holding the leaf's own box or, where
 * that pays, its four children's, each with its own max as its top. A ray
 * entering the leaf's box at its top would cross `drop / slope` of horizontal
 * distance before it could reach the lowest child's top: where that is more
 * than `gain` cells of the leaf's cast level, the children start such rays
 * nearer the surface and save the walk those cells. The rays' slope is the
 * one from the eye to the leaf's top at its centre, so grazing views gain
 * and steep ones, whose rays cross few cells anyway, keep the leaf's box and
 * the rasterizer its smaller lists. A void child (top -inf) always pays:
 * nothing lies there. Children are a level finer than the leaf, so its
 * cells (2^m texels, m <= k - ltau) stay whole in them, and the LOD surface,
 * made of samples under each child's max, under its top. Unused slots get
 * an empty box (top -inf), which the rasterizer skips. Children only of
 * level min_level or coarser (TB_SUBBOX_MIN_LEVEL, host/stages/split.h).
 * counter: the boxes written that are not empty. levels: (offset, cw, ch, 0)
 * per mipmap level, offset 0xffffffff for one not stored. */
kernel void split_raster_boxes(global const int4 *leaves, global const float8 *leaf_boxes, uint n,
                               global const tb_zs *mip, float zq, global const uint4 *levels, int cw0, int ch0,
                               float zmin, constant tb_frame *frame, float gain, int min_level,
                               global float8 *boxes, global uint *counter)
{
    uint l = get_global_id(0);
    if (l >= n) return;
    int4 f = leaves[l];
    int k = f.x, m = f.w;
    float8 leaf = leaf_boxes[l]; /* split_scatter's (lo, m, hi, k) */
    float3 lo = leaf.s012, hi = leaf.s456;
    float top = hi.z;
    float ct[4];
    int sub = 0;
    if (k - 1 >= min_level && levels[k - 1].x != 0xffffffffu) {
        uint4 lc = levels[k - 1];
        float drop = 0.0f;
        for (int q = 0; q < 4; q++) {
            int ci = 2 * f.y + (q & 1), cj = 2 * f.z + (q >> 1);
            ct[q] = ci < (int)lc.y && cj < (int)lc.z ? tb_mipdec(mip[lc.x + (size_t)cj * lc.y + ci], zq) : -INFINITY;
            drop = fmax(drop, top - ct[q]);
        }
        float16 cam = frame->cam, proj = frame->proj; /* proj.sb, proj.sf: sx, sy */
        float2 c = 0.5f * (lo.xy + hi.xy);
        float dist = length((float2)((c.x - cam.s0) * proj.sb, (c.y - cam.s1) * proj.sf));
        float slope = fabs(cam.s2 - top) / fmax(dist, FLT_MIN);
        sub = drop > gain * slope * (float)(1 << m) * fmax(proj.sb, proj.sf);
    }
    float8 empty = (float8)(lo, (float)m, lo.xy, -INFINITY, (float)k);
    global float8 *out = boxes + 4 * (size_t)l;
    uint written = 0;
    if (!sub) {
        out[0] = leaf;
        written = 1;
    } else {
        for (int q = 0; q < 4; q++) {
            if (ct[q] == -INFINITY) continue;
            float3 clo, chi;
            tb_node_box(k - 1, 2 * f.y + (q & 1), 2 * f.z + (q >> 1), cw0, ch0, zmin, ct[q], &clo, &chi);
            out[written++] = (float8)(clo, (float)m, chi, (float)(k - 1));
        }
    }
    for (uint q = written; q < 4; q++) out[q] = empty;
    atomic_add(counter, written);
}
