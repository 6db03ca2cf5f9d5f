/* The lane walks' vocabulary (kernels/raycast.cl's A and B, occlusion.h's
 * any-hit walk): TB_LANES neighbouring rays a work-item, every value a vector
 * of the lanes' values, branches select() masks. PoCL runs a per-ray loop
 * scalar (POCL.md: LLVM vectorizes innermost loops only), so the lanes are
 * explicit. Include after common.h. */
#ifndef TB_LANES
#define TB_LANES 8
#endif
/* No sample a walk reads can be nodata: a DEM without voids. The nodata
 * decode and the hole tests are left out (some 30 instructions a step in
 * PoCL's build of the exact walk). */
#ifdef TB_NO_VOIDS
#define TB_WALK_SOLID
#endif
#define lfloat TB_CAT(float, TB_LANES)
#define lint TB_CAT(int, TB_LANES)
#define lto_float TB_CAT(convert_float, TB_LANES)
#define lto_int TB_CAT(convert_int, TB_LANES)
#define lto_uint TB_CAT(convert_uint, TB_LANES)
#define lload TB_CAT(vload, TB_LANES)
#define lstore TB_CAT(vstore, TB_LANES)
#define lrays TB_CAT(tb_rays, TB_LANES)
#define lpixel_rays TB_CAT(tb_pixel_rays, TB_LANES)
#define linv_dir TB_CAT(tb_inv_dir, TB_LANES)
#define lray_box TB_CAT(tb_ray_box, TB_LANES)
#define lany TB_CAT(tb_any, TB_LANES)
#define lall TB_CAT(tb_all, TB_LANES)
/* Lane masks (a comparison's lanes are -1 or 0) are combined with &, | and ~,
 * not &&, || and !: clang lowers the logical operators through vectors of
 * 1-bit lanes, which LLVM holds as 16-bit lanes on AVX2, a pack and an
 * extract an operand. The bitwise ones left the ray cast 12% fewer
 * instructions on PoCL (callgrind, bench/RESULTS.md). */
/* common.h's compare-and-select min and max: where the walk uses them no value
 * a walking lane keeps is NaN (void corners are masked as holes, a zero
 * direction gives inf), so the result is fmin's and fmax's. */
#define lmin TB_CAT(tb_min, TB_LANES)
#define lmax TB_CAT(tb_max, TB_LANES)

/* The index of sample (u, v) of each lane in a W-wide grid; 0 for a lane
 * outside `live`, whose cell may lie off the grid. TB_INDEX32 (the host's,
 * where the grid has fewer than 2^32 samples): in 32 bits, which the loads
 * extend for free, instead of two 64-bit halves a vector. */
#ifdef TB_INDEX32
#define lidx TB_CAT(uint, TB_LANES)
__attribute__((always_inline)) lidx tb_index_l(int W, lint u, lint v, lint live)
{
    return TB_CAT(convert_uint, TB_LANES)(select((lint)(0), v, live)) * (uint)W +
           TB_CAT(convert_uint, TB_LANES)(select((lint)(0), u, live));
}
#else
#define lidx TB_CAT(long, TB_LANES)
__attribute__((always_inline)) lidx tb_index_l(int W, lint u, lint v, lint live)
{
    return TB_CAT(convert_long, TB_LANES)(select((lint)(0), v, live)) * W +
           TB_CAT(convert_long, TB_LANES)(select((lint)(0), u, live));
}
#endif

/* The AVX-512 gather, where the kernel compiler targets it (PoCL's CPU
 * device builds for the host's ISA and defines its feature macros): LLVM
 * does not fuse TB_GATHER's per-lane loads and inserts into one, and they
 * were 30% of the ray cast's samples (perf). One `vpgatherdd` for 16 lanes
 * took 3% to 9% off the ray cast on an AVX-512 Xeon; AVX2's 8-lane gather
 * measured no gain on Zen 3, so 8 lanes keep the portable code
 * (bench/RESULTS.md, nineteenth and seventh blocks). The instruction
 * sign-extends its 32-bit indices: an index i < 2^32 is given as i - 2^31
 * from a base 2^31 elements on. TB_X86_GATHER32: the 32 bits at
 * (char *)base + size * i for each lane. */
#if defined(__x86_64__) && defined(__AVX512F__) && defined(TB_INDEX32) && TB_LANES == 16
#define TB_X86_GATHER
#define TB_X86_GATHER32(base, i, size)                                                                 \
    __builtin_ia32_gathersiv16si((int16)(0), (const void *)((ulong)(base) + ((ulong)(size) << 31)), \
                                 as_int16((i) ^ 0x80000000u), (ushort)0xffff, size)
#endif

/* Sample (u, v) of each lane; a lane outside `live` reads sample 0. */
__attribute__((always_inline)) lfloat tb_gather_z(global const tb_zs *z, float zq, int W, lint u, lint v, lint live)
{
    lidx i = tb_index_l(W, u, v, live);
#if defined(TB_X86_GATHER) && !defined(TB_Z16)
    return TB_CAT(as_float, TB_LANES)(TB_X86_GATHER32(z, i, 4));
#elif defined(TB_WALK_SOLID) && defined(TB_Z16)
    return lto_float(TB_CAT(TB_GATHER, TB_LANES)(tb_zs, z, i)) * zq;
#else
    return TB_ZDECN(TB_LANES, TB_CAT(TB_GATHER, TB_LANES)(tb_zs, z, i), zq);
#endif
}

#ifdef TB_Z16
/* Samples i and i + 1 of each lane, both from one 32-bit load a lane: a
 * cell's four corners in two gathers instead of four where its corners are
 * neighbours in a row (level 0 in one buffer, every level in a tile pool). The
 * gathers are most of a step's instructions where PoCL builds them lane by
 * lane (without TB_X86_GATHER). */
__attribute__((always_inline)) void tb_gather_pairs(global const short *z, float zq, lidx i,
                                                    lfloat *h0, lfloat *h1)
{
#define TB_P(k) as_int(vload2(0, z + i.s##k))
#ifdef TB_X86_GATHER
    lint w = TB_X86_GATHER32(z, i, 2);
#elif TB_LANES == 16
    lint w = (lint)(TB_P(0), TB_P(1), TB_P(2), TB_P(3), TB_P(4), TB_P(5), TB_P(6), TB_P(7), TB_P(8), TB_P(9), TB_P(a),
                    TB_P(b), TB_P(c), TB_P(d), TB_P(e), TB_P(f));
#else
    lint w = (lint)(TB_P(0), TB_P(1), TB_P(2), TB_P(3), TB_P(4), TB_P(5), TB_P(6), TB_P(7));
#endif
#undef TB_P
#ifdef __ENDIAN_LITTLE__
    lint q0 = (w << 16) >> 16, q1 = w >> 16; /* the sample at the lower address is the low half */
#else
    lint q0 = w >> 16, q1 = (w << 16) >> 16;
#endif
    /* TB_ZDECN of the sign-extended samples: the same floats */
#ifdef TB_WALK_SOLID
    *h0 = lto_float(q0) * zq;
    *h1 = lto_float(q1) * zq;
#else
    *h0 = select(lto_float(q0) * zq, (lfloat)(NAN), q0 == TB_Z_NODATA);
    *h1 = select(lto_float(q1) * zq, (lfloat)(NAN), q1 == TB_Z_NODATA);
#endif
}
#endif

/* tb_start_cell, lane by lane. */
__attribute__((always_inline)) lint tb_start_cell_l(lfloat x, lfloat dir, lint m, lint n)
{
    lfloat cs = lto_float((lint)(1) << m);
    /* x / cs as x * 2^-m: the same real number, so the same rounding */
    lfloat y = x * TB_CAT(as_float, TB_LANES)((127 - m) << 23);
    /* floor(y) by truncation and a correction below zero: floor's own range
     * checks cost PoCL 13 instructions, and |y| < 2^31 here */
    lint c = lto_int(y);
    c = select(c, c - 1, lto_float(c) > y);
    c = select(c, c - 1, (dir < 0.0f) & (lto_float(c) * cs == x));
    return clamp(c, (lint)(0), n - 1);
}

/* tb_cell_exit lane by lane, for the cell [u0, u1] x [v0, v1] of each lane:
 * the next u and v boundaries' t (inf along a zero component; iu, iv the
 * direction's reciprocals), the exit t_out clipped to [t_in, t_end], whether
 * that is the walk's end (last), and the boundary crossed there (step_u: a u
 * boundary, at crossed). */
typedef struct tb_exit_l {
    lfloat tu, tv, t_out;
    lint last, step_u, crossed;
} tb_exit_l;

__attribute__((always_inline)) tb_exit_l tb_cell_exit_l(lint u0, lint u1, lint v0, lint v1, lfloat ox, lfloat oy,
                                                        lfloat dx, lfloat dy, lfloat iu, lfloat iv, lfloat t_in,
                                                        lfloat t_end)
{
    tb_exit_l e;
    e.tu = select((lto_float(select(u0, u1, dx > 0.0f)) - ox) * iu, (lfloat)(INFINITY), dx == 0.0f);
    e.tv = select((lto_float(select(v0, v1, dy > 0.0f)) - oy) * iv, (lfloat)(INFINITY), dy == 0.0f);
    e.t_out = lmax(lmin(lmin(e.tu, e.tv), t_end), t_in);
    e.last = e.t_out >= t_end;
    e.step_u = e.tu <= e.tv;
    e.crossed = select(select(v0, v1, dy > 0.0f), select(u0, u1, dx > 0.0f), e.step_u);
    return e;
}

/* A cell's bilinear patch h00 + bb s + cc q + ee s q (s, q the cell's unit
 * coordinates) and the height of a lane's ray above it, C + B t + A t^2, t
 * from the ray's point (s0, q0) at height qz in the cell, ds, dq, dz its
 * motion per unit of t: the one definition of the surface that the ray cast
 * and the occlusion walk test (tb_cell_test's, lane by lane). */
typedef struct tb_patch_l {
    lfloat bb, cc, ee, A, B, C;
} tb_patch_l;

__attribute__((always_inline)) tb_patch_l tb_patch_at_l(lfloat h00, lfloat h10, lfloat h01, lfloat h11, lfloat s0,
                                                        lfloat q0, lfloat qz, lfloat ds, lfloat dq, lfloat dz)
{
    tb_patch_l p;
    p.bb = h10 - h00;
    p.cc = h01 - h00;
    p.ee = h00 - h10 - h01 + h11;
    p.C = qz - (h00 + p.bb * s0 + p.cc * q0 + p.ee * s0 * q0);
    p.B = dz - (p.bb * ds + p.cc * dq + p.ee * (s0 * dq + q0 * ds));
    p.A = -p.ee * ds * dq;
    return p;
}
