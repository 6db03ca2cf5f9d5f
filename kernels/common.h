/* Shared by the kernels: the frame's view and the ray of a pixel, the slab
 * test and the patch quadratic's root, all in grid space (docs/DESIGN.md),
 * with z measured from the terrain's zref (host/stages/terrain.h). Inlined into each
 * kernel file at build time, so every .cl file compiles on its own with
 * -I kernels.
 *
 * The view is one constant buffer per frame (host/stages/camera.c packs it):
 *   cam    s012 eye             s3 tan(fov/2) * w/h
 *          s456 forward (world) s7 tan(fov/2)
 *          s89a right (world)   sb 1/sx
 *          scde up (world)      sf 1/sy
 *   proj   the basis dualised to grid space (split.cl)
 *   org    xyz start of the centre pixel's ray, w its distance k from the eye
 *   org_x  xyz the start's move per unit of image-plane x, w tan(fov/2) / h
 *   org_y  xyz the same for image-plane y
 *   sun    xyz unit vector towards the sun (world)                       */
#ifndef TB_KERNEL_COMMON_H
#define TB_KERNEL_COMMON_H

/* clang warns, once per call, that a 512-bit vector argument "changes the
 * ABI" on a target without AVX-512 (PoCL on AVX2: hundreds of lines on a
 * user's first render). Caller and callee are always in one program built
 * for one target, so no ABI boundary is crossed; the build options cannot
 * name the warning (PoCL 3.1 refuses -Wno-psabi as an invalid option). */
#ifdef __clang__
#pragma clang diagnostic ignored "-Wpsabi"
#endif

typedef struct tb_frame {
    float16 cam, proj;
    float4 org, org_x, org_y, sun;
} tb_frame;

/* A pixel's ray: o + t d in grid space with |d| = 1 in world space, so t is
 * world distance, measured from o; o lies t0 from the eye. */
typedef struct tb_ray {
    float3 o, d;
    float t0;
} tb_ray;

/* The ray of pixel (px, py), SCENE.md's formula. The image-plane x, y are an
 * exact integer times one scale (tan(fov/2) w/h / w = tan(fov/2) / h), and
 * the start is a small centre point plus x and y times small vectors: no
 * large number is ever formed and cancelled (host/stages/camera.c). */
tb_ray tb_pixel_ray(constant tb_frame *F, int px, int py, int w, int h)
{
    float sc = F->org_x.w;
    float x = (float)(2 * px + 1 - w) * sc, y = (float)(h - 2 * py - 1) * sc;
    float16 cam = F->cam;
    float3 v = cam.s456 + x * cam.s89a + y * cam.scde;
    /* Written out, not length(): tb_pixel_rays16 forms the same sum lane by
     * lane, so that both get bit-identical rays (the rasterizer's entry t is
     * where the ray cast starts). */
    float n = sqrt(v.x * v.x + v.y * v.y + v.z * v.z);
    float3 d = v / n;
    tb_ray r;
    r.o = F->org.xyz + x * F->org_x.xyz + y * F->org_y.xyz;
    r.d = (float3)(d.x * cam.sb, d.y * cam.sf, d.z);
    r.t0 = F->org.w * n;
    return r;
}

/* N pixel rays at once, (px0 + i, py) in lane i, one floatN per component
 * (TB_LANE_RAYS(8) and (16) below): tb_pixel_ray's operations in the same
 * order, lane by lane, so that every stage gets bit-identical rays. The
 * rasterizer's entry t is where the ray cast starts. */
constant int tb_lane_ids[16] = {0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15};

#define TB_LANE_RAYS(N)                                                                        \
    typedef struct tb_rays##N {                                                                \
        float##N ox, oy, oz, dx, dy, dz, t0;                                                   \
    } tb_rays##N;                                                                              \
                                                                                               \
    tb_rays##N tb_pixel_rays##N(constant tb_frame *F, int px0, int py, int w, int h)           \
    {                                                                                          \
        float sc = F->org_x.w;                                                                 \
        float##N x = convert_float##N(2 * (px0 + vload##N(0, tb_lane_ids)) + 1 - w) * sc;      \
        float y = (float)(h - 2 * py - 1) * sc;                                                \
        float16 cam = F->cam;                                                                  \
        float##N vx = cam.s4 + x * cam.s8 + y * cam.sc;                                        \
        float##N vy = cam.s5 + x * cam.s9 + y * cam.sd;                                        \
        float##N vz = cam.s6 + x * cam.sa + y * cam.se;                                        \
        float##N n = sqrt(vx * vx + vy * vy + vz * vz);                                        \
        float4 org = F->org, ox = F->org_x, oy = F->org_y;                                     \
        tb_rays##N r;                                                                          \
        r.ox = org.x + x * ox.x + y * oy.x;                                                    \
        r.oy = org.y + x * ox.y + y * oy.y;                                                    \
        r.oz = org.z + x * ox.z + y * oy.z;                                                    \
        r.dx = vx / n * cam.sb;                                                                \
        r.dy = vy / n * cam.sf;                                                                \
        r.dz = vz / n;                                                                         \
        r.t0 = org.w * n;                                                                      \
        return r;                                                                              \
    }                                                                                          \
                                                                                               \
    /* tb_inv_dir and one axis of tb_ray_box, lane by lane. */                                 \
    float##N tb_inv_dir##N(float##N d)                                                         \
    {                                                                                          \
        return 1.0f / select(d, copysign((float##N)(1e-30f), d), d == (float##N)(0.0f));       \
    }                                                                                          \
                                                                                               \
    /* min and max by one compare and select: fmin's NaN rule costs PoCL four                \
     * instructions a vector, and no value here is NaN (tb_inv_dir is finite). */              \
    __attribute__((always_inline)) float##N tb_min##N(float##N a, float##N b)                  \
    {                                                                                          \
        return select(b, a, a < b);                                                            \
    }                                                                                          \
    __attribute__((always_inline)) float##N tb_max##N(float##N a, float##N b)                  \
    {                                                                                          \
        return select(b, a, a > b);                                                            \
    }                                                                                          \
                                                                                               \
    /* axial: whether some lane's ray may run along the axis (tb_ray_box's                   \
     * rule); a constant 0 at a call site folds that rule away. */                             \
    __attribute__((always_inline)) void tb_slab##N(float##N o, float##N inv, float lo,         \
                                                   float hi, int axial, float##N *a,           \
                                                   float##N *b)                                \
    {                                                                                          \
        float##N t0 = (lo - o) * inv, t1 = (hi - o) * inv;                                     \
        *a = tb_min##N(t0, t1);                                                                \
        *b = tb_max##N(t0, t1);                                                                \
        if (axial) {                                                                           \
            int##N along = (fabs(inv) >= (float##N)(1e30f)) & (o >= lo) & (o <= hi);           \
            *a = select(*a, (float##N)(-INFINITY), along);                                     \
            *b = select(*b, (float##N)(INFINITY), along);                                      \
        }                                                                                      \
    }                                                                                          \
                                                                                               \
    /* tb_ray_box for N rays against one box: the entry in *tn, the exit in                    \
     * *tf, and a lane mask of the rays that meet it. axial: tb_slab's, where                  \
     * tb_axial is 0 for every box a loop tests (raster_resolve). */                           \
    __attribute__((always_inline)) int##N tb_ray_box##N(tb_rays##N r, float##N ix,             \
                                                        float##N iy, float##N iz, float3 lo,   \
                                                        float3 hi, int axial, float##N *tn,    \
                                                        float##N *tf)                          \
    {                                                                                          \
        float##N ax, bx, ay, by, az, bz;                                                       \
        tb_slab##N(r.ox, ix, lo.x, hi.x, axial, &ax, &bx);                                     \
        tb_slab##N(r.oy, iy, lo.y, hi.y, axial, &ay, &by);                                     \
        tb_slab##N(r.oz, iz, lo.z, hi.z, axial, &az, &bz);                                     \
        *tn = tb_max##N(tb_max##N(ax, ay), tb_max##N(az, (float##N)(0.0f)));                   \
        *tf = tb_min##N(tb_min##N(bx, by), bz);                                                \
        return *tn <= *tf;                                                                     \
    }                                                                                          \
                                                                                               \
    /* tb_first_root, lane by lane. */                                                         \
    __attribute__((always_inline)) float##N tb_first_root##N(float##N A, float##N B, float##N C,     \
                                                             float##N tmax, float##N fa, float##N fb) \
    {                                                                                          \
        float##N disc = fmax(B * B - 4.0f * A * C, 0.0f);                                      \
        float##N qq = -0.5f * (B + copysign(sqrt(disc), B));                                   \
        float##N r1 = select((float##N)(INFINITY), C / qq, qq != 0.0f);                        \
        float##N r2 = select((float##N)(INFINITY), qq / A, A != 0.0f);                         \
        float##N tol = 1e-5f * tmax;                                                           \
        float##N best = select((float##N)(INFINITY), r1, (r1 >= -tol) & (r1 <= tmax + tol));   \
        best = select(best, fmin(best, r2), (r2 >= -tol) & (r2 <= tmax + tol));                \
        best = select(best, fa / (fa - fb) * tmax, best == INFINITY);                          \
        return clamp(best, 0.0f, tmax);                                                        \
    }

TB_LANE_RAYS(8)
TB_LANE_RAYS(16)

#if defined(__has_builtin) && !defined(TB_NO_REDUCE) /* TB_NO_REDUCE: host/core/clctx.c */
#if __has_builtin(__builtin_reduce_or) && __has_builtin(__builtin_reduce_and)
#define TB_REDUCE
#endif
#endif
/* any() and all() of a lane mask (a lane is set where its sign bit is, as for
 * any() and all()). PoCL 3.1's own any() and all() test the lanes pair by
 * pair with a branch each (about 40 instructions for 16 lanes), and a walk
 * asks several times a step. Clang's reductions of the comparison become one
 * sign-bit mask instruction (vmovmskps) and a test; without them, the lanes
 * narrowed to one byte each and tested at once (two packs more on AVX2). */
#ifdef TB_REDUCE
__attribute__((always_inline)) int tb_any8(int8 m) { return __builtin_reduce_or(m < 0) != 0; }
__attribute__((always_inline)) int tb_any16(int16 m) { return __builtin_reduce_or(m < 0) != 0; }
__attribute__((always_inline)) int tb_all8(int8 m) { return __builtin_reduce_and(m < 0) != 0; }
__attribute__((always_inline)) int tb_all16(int16 m) { return __builtin_reduce_and(m < 0) != 0; }
#else
__attribute__((always_inline)) int tb_any8(int8 m)
{
    return as_ulong(convert_char8(m < 0)) != 0;
}
__attribute__((always_inline)) int tb_any16(int16 m)
{
    ulong2 b = as_ulong2(convert_char16(m < 0));
    return (b.x | b.y) != 0;
}
__attribute__((always_inline)) int tb_all8(int8 m)
{
    return as_ulong(convert_char8(m < 0)) == ~0UL;
}
__attribute__((always_inline)) int tb_all16(int16 m)
{
    ulong2 b = as_ulong2(convert_char16(m < 0));
    return (b.x & b.y) == ~0UL;
}
#endif

/* Whether any of 16 lanes' rays runs along an axis (tb_inv_dir's 1e30):
 * tb_ray_box16's axial. */
__attribute__((always_inline)) int tb_axial16(float16 ix, float16 iy, float16 iz)
{
    return tb_any16((fabs(ix) >= (float16)(1e30f)) | (fabs(iy) >= (float16)(1e30f)) | (fabs(iz) >= (float16)(1e30f)));
}

/* p[i] for every lane of an index vector, as a TYPEn vector. Built from
 * components, which LLVM turns into a gather instruction where the target
 * has one; through a private array it went by the stack, 1.5x slower. */
#define TB_GATHER8(type, p, i) \
    ((TB_CAT(type, 8))(p[(i).s0], p[(i).s1], p[(i).s2], p[(i).s3], p[(i).s4], p[(i).s5], p[(i).s6], p[(i).s7]))
#define TB_GATHER16(type, p, i)                                                                \
    ((TB_CAT(type, 16))(p[(i).s0], p[(i).s1], p[(i).s2], p[(i).s3], p[(i).s4], p[(i).s5], p[(i).s6], p[(i).s7], p[(i).s8], \
                p[(i).s9], p[(i).sa], p[(i).sb], p[(i).sc], p[(i).sd], p[(i).se], p[(i).sf]))
/* The device's heights (host/stages/terrain.h). With TB_Z16 a sample is a
 * short q standing for z = q * zq, and -32768 for nodata: half the bytes of
 * float, for the integer DEMs most sources are; otherwise a float z, NaN for
 * nodata. Every stage reads them through these, so that all walks see one
 * surface. tb_zdec decodes one sample, TB_ZDECN a vector of N. */
#ifdef TB_Z16
#define tb_zs short /* a macro, not a typedef: TB_GATHER pastes vector types from it */
#define TB_Z_NODATA (-32768)
__attribute__((always_inline)) float tb_zdec(short q, float zq)
{
    return q == TB_Z_NODATA ? NAN : (float)q * zq;
}
/* A max mipmap value (kernels/mipmap.cl) is stored like a height; -inf
 * (every sample below is nodata) is the nodata code there. TB_ZMAX is the
 * max of two stored values, dropping nodata. */
__attribute__((always_inline)) float tb_mipdec(short q, float zq)
{
    return q == TB_Z_NODATA ? -INFINITY : (float)q * zq;
}
#define TB_ZMAX(a, b) max(a, b) /* nodata is the smallest short */
#define TB_ZVOID ((short)TB_Z_NODATA)
#define TB_ZDECN(N, q, zq)                                               \
    select(TB_CAT(convert_float, N)(q) * (zq), (TB_CAT(float, N))(NAN), \
           TB_CAT(convert_int, N)(q) == (TB_CAT(int, N))(TB_Z_NODATA))
#else
#define tb_zs float
#define tb_zdec(q, zq) (q)
#define tb_mipdec(q, zq) (q)
#define TB_ZMAX(a, b) fmax(a, b) /* fmax returns the other operand for a NaN */
#define TB_ZVOID (-INFINITY)
#define TB_ZDECN(N, q, zq) (q)
#endif

#define TB_CAT_(a, b) a##b
#define TB_CAT(a, b) TB_CAT_(a, b)

/* Reciprocal of a ray direction for tb_ray_box. A zero component becomes a
 * huge finite value of the same sign instead of inf, so that (lo - o) * inv is
 * never 0 * inf = NaN; tb_ray_box recognises it. */
float3 tb_inv_dir(float3 d)
{
    return 1.0f / select(d, copysign((float3)(1e-30f), d), d == (float3)(0.0f));
}

/* Slab test of o + t d (inv = tb_inv_dir(d)) against [lo, hi]: returns 1 with
 * the entry (0 if o is inside) and the exit when the ray meets the box at some
 * t >= 0. Vector min/max, no branch: it runs once per box per pixel. */
int tb_ray_box(float3 o, float3 inv, float3 lo, float3 hi, float *t_enter, float *t_exit)
{
    float3 t0 = (lo - o) * inv, t1 = (hi - o) * inv;
    float3 a = fmin(t0, t1), b = fmax(t0, t1);
    /* A ray along an axis-aligned face: with inv = +-1e30 the face its sign
     * points to gives t = 0 and would end the slab there. A zero component
     * inside the slab (faces included) constrains nothing. */
    int3 along = fabs(inv) >= (float3)(1e30f) && o >= lo && o <= hi;
    a = select(a, (float3)(-INFINITY), along);
    b = select(b, (float3)(INFINITY), along);
    float tn = fmax(fmax(a.x, a.y), fmax(a.z, 0.0f));
    float tf = fmin(fmin(b.x, b.y), b.z);
    *t_enter = tn;
    *t_exit = tf;
    return tn <= tf;
}

/* Smallest root of A t^2 + B t + C in [0, tmax] given that one exists there
 * (the caller saw a sign change); the cancellation-free form needs no special
 * case for A = 0. The secant fallback covers roots lost to rounding. */
__attribute__((always_inline)) float tb_first_root(float A, float B, float C, float tmax, float fa, float fb)
{
    float disc = fmax(B * B - 4.0f * A * C, 0.0f);
    float qq = -0.5f * (B + copysign(sqrt(disc), B));
    float r1 = qq != 0.0f ? C / qq : INFINITY;
    float r2 = A != 0.0f ? qq / A : INFINITY;
    float tol = 1e-5f * tmax;
    float best = INFINITY;
    if (r1 >= -tol && r1 <= tmax + tol) best = r1;
    if (r2 >= -tol && r2 <= tmax + tol) best = fmin(best, r2);
    if (best == INFINITY) best = fa / (fa - fb) * tmax;
    return clamp(best, 0.0f, tmax);
}

/* The cell of a level with cells of 2^m texels (n of them) holding x; on a
 * boundary, the one a ray going in direction dir enters. The one-ray walks'
 * (raycast.cl's C and march, occlusion.h's); the lane walks have their own,
 * tb_start_cell_l. */
__attribute__((always_inline)) int tb_start_cell(float x, float dir, int m, int n)
{
    float cs = (float)(1 << m);
    int c = (int)floor(x / cs);
    if (dir < 0.0f && (float)c * cs == x) c--;
    return clamp(c, 0, n - 1);
}

/* The level-m cell (a, c) of a one-ray walk and how the ray leaves it: its
 * extent, the next u and v boundaries (tu, tv; inf along a zero component),
 * the exit t_out clipped to [t_in, t_end], whether that is the walk's end
 * (last), and the boundary crossed there (step_u: a u boundary, at crossed). */
typedef struct tb_exit {
    int u0, u1, v0, v1, last, step_u, crossed;
    float tu, tv, t_out;
} tb_exit;

__attribute__((always_inline)) tb_exit tb_cell_exit(int m, int a, int c, int cw0, int ch0, float3 o, float3 d,
                                                    float iu, float iv, float t_in, float t_end)
{
    tb_exit e;
    e.u0 = a << m;
    e.u1 = min((a + 1) << m, cw0);
    e.v0 = c << m;
    e.v1 = min((c + 1) << m, ch0);
    e.tu = d.x == 0.0f ? INFINITY : ((float)(d.x > 0.0f ? e.u1 : e.u0) - o.x) * iu;
    e.tv = d.y == 0.0f ? INFINITY : ((float)(d.y > 0.0f ? e.v1 : e.v0) - o.y) * iv;
    e.t_out = fmax(fmin(fmin(e.tu, e.tv), t_end), t_in);
    e.last = e.t_out >= t_end;
    e.step_u = e.tu <= e.tv;
    e.crossed = e.step_u ? (d.x > 0.0f ? e.u1 : e.u0) : (d.y > 0.0f ? e.v1 : e.v0);
    return e;
}

/* A max-mipmap walk (level *k of top) leaving the node e describes through
 * the boundary it reaches first: the point where the next node is looked up
 * (*px, *py) and, where the ray leaves the parent too, the level above,
 * where the next steps may be larger. Returns 0 where that boundary is the
 * grid's edge. The crossed coordinate is the exact boundary; the other stays
 * inside this node: rounded freely, it could fall past the node's corner and
 * send the walk back and forth between the two nodes beside it until the
 * step bound (docs/PRECISION.md, "Boundaries recomputed"). */
__attribute__((always_inline)) int tb_leave_node(tb_exit e, float3 o, float3 d, int cw0, int ch0, int top, float *px,
                                                 float *py, int *k)
{
    if (e.step_u ? (d.x > 0.0f ? e.u1 >= cw0 : e.u0 <= 0) : (d.y > 0.0f ? e.v1 >= ch0 : e.v0 <= 0)) return 0;
    *px = e.step_u ? (float)e.crossed : clamp(o.x + e.t_out * d.x, (float)e.u0, (float)e.u1);
    *py = e.step_u ? clamp(o.y + e.t_out * d.y, (float)e.v0, (float)e.v1) : (float)e.crossed;
    if (*k < top && !(e.crossed & ((2 << *k) - 1))) (*k)++;
    return 1;
}

/* The work-group (gx, gy) that this one casts, in an order that spreads
 * any run of consecutive groups across the NDRange for `spread` threads
 * (1: itself): linear position i takes the k-th group of class c (the
 * groups j = c mod spread), the classes one after another; of n = q spread
 * + r groups the first r classes hold q + 1. PoCL's pthread scheduler hands
 * a thread ceil(remaining / threads) consecutive groups at a time, half of
 * a small kernel's at its first call with two threads, so in image order
 * one thread took half the image and the kernel lasted as long as that
 * half's work (host/core/clctx.h, guided_threads). */
__attribute__((always_inline)) int2 tb_spread_group(uint spread)
{
    uint ngx = get_num_groups(0), n = ngx * get_num_groups(1), q = n / spread, r = n % spread;
    uint i = get_group_id(0) + ngx * get_group_id(1), c, k;
    if (i < r * (q + 1)) {
        c = i / (q + 1);
        k = i % (q + 1);
    } else {
        c = r + (i - r * (q + 1)) / q;
        k = (i - r * (q + 1)) % q;
    }
    uint j = k * spread + c;
    return (int2)((int)(j % ngx), (int)(j / ngx));
}

#endif
