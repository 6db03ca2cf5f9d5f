/* The independent reference of docs/DESIGN.md: plain C11, double precision
 * throughout, written from DESIGN.md and ../shared/SCENE.md alone. It shares
 * no code with host/ or kernels/ on purpose: a misreading of the design made
 * once must not show up on both sides of a comparison. Correct first, clear
 * second, fast third. */
#include "reference.h"

#include <float.h>
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

/* M_PI is not strict C11. */
#define REF_PI 3.14159265358979323846

static double dot3(const double a[3], const double b[3])
{
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

static void cross3(const double a[3], const double b[3], double c[3])
{
    c[0] = a[1] * b[2] - a[2] * b[1];
    c[1] = a[2] * b[0] - a[0] * b[2];
    c[2] = a[0] * b[1] - a[1] * b[0];
}

static void normalize3(double a[3])
{
    double n = sqrt(dot3(a, a));
    a[0] /= n;
    a[1] /= n;
    a[2] /= n;
}

static long long min_ll(long long a, long long b) { return a < b ? a : b; }

/* ------------------------------------------------------------------ mipmap */

int ref_mipmap_build(const ref_terrain *t, ref_mipmap *mm)
{
    memset(mm, 0, sizeof *mm);
    if (!t || !t->z || t->W < 2 || t->H < 2)
        return -1; /* no cells, no surface */
    const int W = t->W, H = t->H;
    const float *z = t->z;

    /* Level sizes: ceil-halving until 1 x 1. For int W, H that is at most
     * 32 levels, so the 40 slots cannot run out. */
    size_t total = 0;
    int cw = W - 1, ch = H - 1, n = 0;
    for (;;) {
        size_t cells = (size_t)cw * (size_t)ch;
        if (n >= 40 || total > SIZE_MAX / sizeof(float) - cells)
            return -1;
        mm->cw[n] = cw;
        mm->ch[n] = ch;
        mm->offset[n] = total;
        total += cells;
        n++;
        if (cw == 1 && ch == 1)
            break;
        cw = (cw + 1) / 2;
        ch = (ch + 1) / 2;
    }
    float *data = malloc(total * sizeof(float));
    if (!data)
        return -1;

    /* Level 0: max of the cell's non-NaN corners (-inf if all four are NaN),
     * so that every finite sample a node touches is under its max, even one
     * whose every cell is void (DESIGN.md). */
    float *m0 = data;
    for (int j = 0; j < H - 1; j++)
        for (int i = 0; i < W - 1; i++) {
            float c[4] = {z[(size_t)j * W + i], z[(size_t)j * W + i + 1],
                          z[(size_t)(j + 1) * W + i], z[(size_t)(j + 1) * W + i + 1]};
            float mx = -INFINITY;
            for (int q = 0; q < 4; q++)
                if (!isnan(c[q]) && c[q] > mx)
                    mx = c[q];
            m0[(size_t)j * (W - 1) + i] = mx;
        }

    /* Level k: max of the children that exist (odd edges have fewer); an
     * all-nodata child is -inf and so never wins. */
    for (int k = 1; k < n; k++) {
        const float *src = data + mm->offset[k - 1];
        float *dst = data + mm->offset[k];
        int pcw = mm->cw[k - 1], pch = mm->ch[k - 1];
        for (int j = 0; j < mm->ch[k]; j++)
            for (int i = 0; i < mm->cw[k]; i++) {
                float mx = -INFINITY;
                for (int b = 0; b < 2; b++)
                    for (int a = 0; a < 2; a++) {
                        int ci = 2 * i + a, cj = 2 * j + b;
                        if (ci < pcw && cj < pch && src[(size_t)cj * pcw + ci] > mx)
                            mx = src[(size_t)cj * pcw + ci];
                    }
                dst[(size_t)j * mm->cw[k] + i] = mx;
            }
    }

    /* zmin over every non-nodata sample, isolated ones included (DESIGN.md);
     * +inf when there is none. zmax is the top level: -inf when all void. */
    double zmin = INFINITY;
    for (size_t q = 0; q < (size_t)W * H; q++)
        if (!isnan(z[q]) && z[q] < zmin)
            zmin = z[q];

    mm->nlevels = n;
    mm->data = data;
    mm->zmin = zmin;
    mm->zmax = data[mm->offset[n - 1]];
    return 0;
}

void ref_mipmap_free(ref_mipmap *mm)
{
    if (!mm)
        return;
    free(mm->data);
    memset(mm, 0, sizeof *mm);
}

static double mip_at(const ref_mipmap *mm, int k, int i, int j)
{
    return mm->data[mm->offset[k] + (size_t)j * mm->cw[k] + i];
}

void ref_node_box(const ref_mipmap *mm, int k, int i, int j, double lo[3], double hi[3])
{
    long long s = 1LL << k;
    lo[0] = (double)(i * s);
    lo[1] = (double)(j * s);
    lo[2] = mm->zmin;
    hi[0] = (double)min_ll((i + 1) * s, mm->cw[0]);
    hi[1] = (double)min_ll((j + 1) * s, mm->ch[0]);
    hi[2] = mip_at(mm, k, i, j);
}

/* ------------------------------------------------------------------ camera */

/* The camera basis of SCENE.md, plus tx = tan(fov/2) w/h and ty = tan(fov/2),
 * the image's half extents on the plane one unit in front of the eye. */
typedef struct cam_basis {
    double e[3], f[3], r[3], u[3];
    double tx, ty;
} cam_basis;

static void cam_basis_make(const ref_camera *cam, cam_basis *b)
{
    for (int a = 0; a < 3; a++) {
        b->e[a] = cam->eye[a];
        b->f[a] = cam->at[a] - cam->eye[a];
    }
    normalize3(b->f);
    cross3(b->f, cam->up, b->r);
    normalize3(b->r);
    cross3(b->r, b->f, b->u);
    b->ty = tan(cam->fov_deg * (REF_PI / 360.0));
    b->tx = b->ty * (double)cam->w / (double)cam->h;
}

void ref_pixel_ray(const ref_camera *cam, double sx, double sy, int px, int py,
                   double o[3], double d[3])
{
    cam_basis b;
    cam_basis_make(cam, &b);
    double x = (2.0 * (px + 0.5) / cam->w - 1.0) * b.tx;
    double y = (1.0 - 2.0 * (py + 0.5) / cam->h) * b.ty;
    double w[3];
    for (int a = 0; a < 3; a++)
        w[a] = b.f[a] + x * b.r[a] + y * b.u[a];
    normalize3(w);
    /* Grid space: u, v in texels, z in world units; t stays world distance. */
    o[0] = b.e[0] / sx;
    o[1] = b.e[1] / sy;
    o[2] = b.e[2];
    d[0] = w[0] / sx;
    d[1] = w[1] / sy;
    d[2] = w[2];
}

/* ----------------------------------------------------------------- ray-box */

/* The ray's parameter interval inside the closed box, unclamped (it may start
 * at negative t). A zero direction component puts no constraint on t when the
 * origin lies in that slab (boundary included) and misses otherwise; this
 * avoids 0 * inf = NaN. A box with lo > hi (or NaN) on some axis is empty. */
static int slab_interval(const double o[3], const double d[3], const double lo[3],
                         const double hi[3], double *tn, double *tf)
{
    double t0 = -INFINITY, t1 = INFINITY;
    for (int a = 0; a < 3; a++) {
        if (!(lo[a] <= hi[a]))
            return 0;
        if (d[a] == 0.0) {
            if (o[a] < lo[a] || o[a] > hi[a])
                return 0;
            continue;
        }
        double ta = (lo[a] - o[a]) / d[a], tb = (hi[a] - o[a]) / d[a];
        if (ta > tb) {
            double s = ta;
            ta = tb;
            tb = s;
        }
        if (ta > t0)
            t0 = ta;
        if (tb < t1)
            t1 = tb;
    }
    if (!(t0 <= t1))
        return 0;
    *tn = t0;
    *tf = t1;
    return 1;
}

int ref_ray_box(const double o[3], const double d[3], const double lo[3], const double hi[3],
                double *t_enter, double *t_exit)
{
    double tn, tf;
    if (!slab_interval(o, d, lo, hi, &tn, &tf) || tf < 0.0)
        return 0; /* missed, or the box lies behind the origin */
    if (t_enter)
        *t_enter = tn > 0.0 ? tn : 0.0; /* origin inside: the entry is the origin */
    if (t_exit)
        *t_exit = tf;
    return 1;
}

/* ------------------------------------------------------------------- split */

typedef struct split_ctx {
    const ref_mipmap *mm;
    const ref_camera *cam;
    double sx, sy;
    cam_basis b;
    double n[4][3]; /* unit inward normals of the side planes through the eye */
    int ltau, no_lod;
    double thr;     /* lod_factor (no_lod: REF_EXACT_BOX_FACTOR) * tau^2 */
    ref_leaf *out[2];
    long len[2], cap[2];
    int fail;
} split_ctx;

static void split_emit(split_ctx *c, int which, int k, int i, int j, int m, double margin)
{
    if (c->len[which] == c->cap[which]) {
        long cap = c->cap[which] ? 2 * c->cap[which] : 256;
        ref_leaf *p = realloc(c->out[which], (size_t)cap * sizeof *p);
        if (!p) {
            c->fail = 1;
            return;
        }
        c->out[which] = p;
        c->cap[which] = cap;
    }
    c->out[which][c->len[which]++] = (ref_leaf){k, i, j, m, margin};
}

/* Frustum test of a box. Returns 1 (keep) or 0 (drop) and the decision's
 * margin. Per plane, r_c = (signed distance of corner c) / |P_c - E| (the sine
 * of the corner's angle to the plane); the plane drops the box iff
 * max_c r_c < 0, so |max_c r_c| is how far that plane's verdict is from
 * flipping. Keep: the minimum of that over the four planes (any one could
 * flip to drop). Drop: the maximum over the dropping planes (all of them
 * would have to flip). */
static int split_frustum(const split_ctx *c, const double lo[3], const double hi[3], double *margin)
{
    double rmax[4] = {-INFINITY, -INFINITY, -INFINITY, -INFINITY};
    for (int q = 0; q < 8; q++) {
        double p[3] = {((q & 1) ? hi[0] : lo[0]) * c->sx - c->b.e[0],
                       ((q & 2) ? hi[1] : lo[1]) * c->sy - c->b.e[1],
                       ((q & 4) ? hi[2] : lo[2]) - c->b.e[2]};
        double dist = sqrt(dot3(p, p));
        for (int pl = 0; pl < 4; pl++) {
            double sd = dot3(p, c->n[pl]);
            double r = dist > 0.0 ? sd / dist : 0.0; /* the eye itself is on every plane */
            if (r > rmax[pl])
                rmax[pl] = r;
        }
    }
    double keep_m = INFINITY, drop_m = 0.0;
    int drop = 0;
    for (int pl = 0; pl < 4; pl++) {
        if (rmax[pl] < 0.0) {
            drop = 1;
            if (-rmax[pl] > drop_m)
                drop_m = -rmax[pl];
        } else if (rmax[pl] < keep_m) {
            keep_m = rmax[pl];
        }
    }
    *margin = drop ? drop_m : keep_m;
    return !drop;
}

/* Projected pixel area of the box's bottom face (DESIGN.md split rule 2);
 * INFINITY when a corner has (P-E).f <= 1e-6 |P-E|. *eye_m gets that
 * eye-plane test's margin: |min_c cos_c - 1e-6| with cos_c = (P-E).f / |P-E|. */
static double split_area(const split_ctx *c, const double lo[3], const double hi[3], double *eye_m)
{
    const double uu[4] = {lo[0], hi[0], hi[0], lo[0]}, vv[4] = {lo[1], lo[1], hi[1], hi[1]};
    double px[4], py[4], cmin = INFINITY;
    int behind = 0;
    for (int q = 0; q < 4; q++) {
        double p[3] = {uu[q] * c->sx - c->b.e[0], vv[q] * c->sy - c->b.e[1], lo[2] - c->b.e[2]};
        double dist = sqrt(dot3(p, p)), df = dot3(p, c->b.f);
        double cs = dist > 0.0 ? df / dist : 0.0;
        if (cs < cmin)
            cmin = cs;
        if (df <= 1e-6 * dist) {
            behind = 1;
            continue;
        }
        double xn = dot3(p, c->b.r) / (df * c->b.tx), yn = dot3(p, c->b.u) / (df * c->b.ty);
        px[q] = (xn + 1.0) * c->cam->w / 2.0;
        py[q] = (1.0 - yn) * c->cam->h / 2.0;
    }
    *eye_m = fabs(cmin - 1e-6);
    if (behind)
        return INFINITY;
    /* Shoelace about corner 0 (two triangles) to keep the cancellation small. */
    double ax = px[1] - px[0], ay = py[1] - py[0];
    double bx = px[2] - px[0], by = py[2] - py[0];
    double cx = px[3] - px[0], cy = py[3] - py[0];
    return 0.5 * fabs((ax * by - ay * bx) + (bx * cy - by * cx));
}

static void split_visit(split_ctx *c, int k, int i, int j, double path_m)
{
    if (c->fail)
        return;
    double lo[3], hi[3], m;
    ref_node_box(c->mm, k, i, j, lo, hi);
    int keep = split_frustum(c, lo, hi, &m);
    double here = path_m < m ? path_m : m;
    if (!keep) {
        split_emit(c, 1, k, i, j, -1, here);
        return;
    }
    int split = 0;
    if (k > c->ltau) {
        double eye_m, area = split_area(c, lo, hi, &eye_m), area_m;
        split = area >= c->thr;
        if (isinf(area) || !(c->thr > 0.0) || isinf(c->thr))
            area_m = INFINITY; /* the comparison cannot flip */
        else
            area_m = fabs(area - c->thr) / c->thr;
        if (area_m < here)
            here = area_m;
        if (eye_m < here)
            here = eye_m;
    }
    if (!split) {
        int mlev = k - c->ltau;
        split_emit(c, 0, k, i, j, mlev > 0 && !c->no_lod ? mlev : 0, here);
        return;
    }
    int pcw = c->mm->cw[k - 1], pch = c->mm->ch[k - 1];
    for (int b = 0; b < 2; b++)
        for (int a = 0; a < 2; a++) {
            int ci = 2 * i + a, cj = 2 * j + b;
            if (ci < pcw && cj < pch && mip_at(c->mm, k - 1, ci, cj) != -INFINITY)
                split_visit(c, k - 1, ci, cj, here);
        }
}

long ref_split_ex(const ref_terrain *t, const ref_mipmap *mm, const ref_camera *cam,
                  int tau, double lod_factor, int no_lod, ref_leaf **leaves,
                  ref_leaf **dropped, long *ndropped)
{
    *leaves = NULL;
    if (dropped)
        *dropped = NULL;
    if (ndropped)
        *ndropped = 0;
    if (tau < 1 || (tau & (tau - 1)) != 0)
        return -1; /* m = k - log2(tau) needs an integer log2 */
    split_ctx c;
    memset(&c, 0, sizeof c);
    c.mm = mm;
    c.cam = cam;
    c.sx = t->sx;
    c.sy = t->sy;
    c.no_lod = no_lod;
    c.thr = (no_lod ? REF_EXACT_BOX_FACTOR : lod_factor) * (double)tau * (double)tau;
    while ((1 << c.ltau) < tau)
        c.ltau++;
    cam_basis_make(cam, &c.b);
    if (!isfinite(c.b.r[0] + c.b.r[1] + c.b.r[2] + c.b.f[0] + c.b.f[1] + c.b.f[2]))
        return -1; /* up parallel to the view, or eye == at: no image (SCENE.md) */

    /* Side planes: left contains the eye, u and f - tx r; its inward normal
     * is r + tx f. The others likewise. */
    for (int a = 0; a < 3; a++) {
        c.n[0][a] = c.b.r[a] + c.b.tx * c.b.f[a];
        c.n[1][a] = -c.b.r[a] + c.b.tx * c.b.f[a];
        c.n[2][a] = c.b.u[a] + c.b.ty * c.b.f[a];
        c.n[3][a] = -c.b.u[a] + c.b.ty * c.b.f[a];
    }
    for (int pl = 0; pl < 4; pl++)
        normalize3(c.n[pl]);

    int L = mm->nlevels - 1;
    if (L >= 0 && mip_at(mm, L, 0, 0) != -INFINITY)
        split_visit(&c, L, 0, 0, INFINITY);
    if (c.fail) {
        free(c.out[0]);
        free(c.out[1]);
        return -1;
    }
    *leaves = c.out[0];
    if (dropped) {
        *dropped = c.out[1];
        *ndropped = c.len[1];
    } else {
        free(c.out[1]);
    }
    return c.len[0];
}

long ref_split(const ref_terrain *t, const ref_mipmap *mm, const ref_camera *cam,
               int tau, double lod_factor, int no_lod, ref_leaf **leaves)
{
    return ref_split_ex(t, mm, cam, tau, lod_factor, no_lod, leaves, NULL, NULL);
}

long ref_raster_boxes(const ref_terrain *t, const ref_mipmap *mm, const ref_camera *cam, const ref_leaf *leaves,
                      long n, double gain, int first, ref_leaf **out)
{
    ref_leaf *o = malloc((size_t)(4 * n + 1) * sizeof *o);
    if (!o) return -1;
    long no = 0;
    for (long l = 0; l < n; l++) {
        ref_leaf f = leaves[l];
        double lo[3], hi[3];
        ref_node_box(mm, f.k, f.i, f.j, lo, hi);
        double top = hi[2], ct[4], drop = 0.0, need = 0.0, margin = INFINITY;
        int sub = 0;
        if (f.k >= 1 && f.k - 1 >= first) {
            for (int q = 0; q < 4; q++) {
                int ci = 2 * f.i + (q & 1), cj = 2 * f.j + (q >> 1);
                ct[q] = ci < mm->cw[f.k - 1] && cj < mm->ch[f.k - 1] ? mip_at(mm, f.k - 1, ci, cj) : -INFINITY;
                drop = fmax(drop, top - ct[q]);
            }
            double dx = 0.5 * (lo[0] + hi[0]) * t->sx - cam->eye[0], dy = 0.5 * (lo[1] + hi[1]) * t->sy - cam->eye[1];
            double slope = fabs(cam->eye[2] - top) / fmax(sqrt(dx * dx + dy * dy), DBL_MIN);
            need = gain * slope * (double)(1LL << f.m) * fmax(t->sx, t->sy);
            sub = drop > need;
            if (isfinite(drop) && need > 0.0) margin = fabs(drop - need) / need;
        }
        if (!sub) {
            f.margin = margin;
            o[no++] = f;
            continue;
        }
        for (int q = 0; q < 4; q++)
            if (ct[q] != -INFINITY)
                o[no++] = (ref_leaf){f.k - 1, 2 * f.i + (q & 1), 2 * f.j + (q >> 1), f.m, margin};
    }
    *out = o;
    return no;
}

/* -------------------------------------------------------------------- cast */

/* Mip level m's point-sampled grid (DESIGN.md "Coarse surfaces"): step s =
 * 2^m, na x nb cells, cell a spanning u in [a s, min((a+1) s, W-1)]. */
typedef struct coarse {
    const float *z;
    long long W, H, s, na, nb;
} coarse;

static double coarse_sample(const coarse *g, long long a, long long b)
{
    long long u = min_ll(a * g->s, g->W - 1), v = min_ll(b * g->s, g->H - 1);
    return g->z[(size_t)v * (size_t)g->W + (size_t)u];
}

/* One cell's bilinear patch and the ray, in the cell's local coordinates
 * s = (u - u0) / (u1 - u0), q likewise. */
typedef struct patch {
    double u0, v0, wu, wv;      /* origin and extent of the cell */
    double z00, z10, z01, z11;  /* corners at (u0,v0) (u1,v0) (u0,v1) (u1,v1) */
    double zlo, zhi;            /* min and max corner: the patch lies between */
    const double *o, *d;
} patch;

/* f(t) = ray z - patch height at the ray's (u, v), and f'(t). Evaluated from
 * t directly (not from the quadratic's coefficients) so the final root is as
 * accurate as one evaluation of the geometry allows. */
static double patch_f(const patch *p, double t, double *df)
{
    double s = (p->o[0] + t * p->d[0] - p->u0) / p->wu;
    double q = (p->o[1] + t * p->d[1] - p->v0) / p->wv;
    double z = p->o[2] + t * p->d[2];
    double h = (1.0 - q) * ((1.0 - s) * p->z00 + s * p->z10) + q * ((1.0 - s) * p->z01 + s * p->z11);
    if (df) {
        double hs = (1.0 - q) * (p->z10 - p->z00) + q * (p->z11 - p->z01);
        double hq = (1.0 - s) * (p->z01 - p->z00) + s * (p->z11 - p->z10);
        *df = p->d[2] - hs * p->d[0] / p->wu - hq * p->d[1] / p->wv;
    }
    return z - h;
}

/* The root of f in [lo, hi], where f(lo) = flo != 0 and f(hi) has the other
 * sign, f monotone in between. Starts from the cancellation-free closed form
 * (roots q/A and C/q of A t'^2 + B t' + C, t' = t - ta) and polishes with
 * Newton steps kept inside the shrinking bracket (bisection when Newton
 * would leave it). */
static double patch_root(const patch *p, double ta, double A, double B, double C,
                         double lo, double hi, double flo)
{
    double x = 0.5 * (lo + hi);
    double r[2];
    int nr = 0;
    if (A == 0.0) {
        if (B != 0.0)
            r[nr++] = -C / B;
    } else {
        double D = B * B - 4.0 * A * C;
        if (D < 0.0)
            D = 0.0; /* a bracketed root exists; D < 0 is rounding at tangency */
        double qq = -0.5 * (B + copysign(sqrt(D), B));
        r[nr++] = qq / A;
        if (qq != 0.0)
            r[nr++] = C / qq;
    }
    for (int q = 0; q < nr; q++) {
        double tr = ta + r[q];
        if (tr >= lo && tr <= hi) {
            x = tr;
            break;
        }
    }
    for (int it = 0; it < 100; it++) {
        double df, fx = patch_f(p, x, &df);
        if (fx == 0.0)
            return x;
        if ((fx < 0.0) == (flo < 0.0))
            lo = x;
        else
            hi = x;
        double xn = df != 0.0 ? x - fx / df : NAN;
        if (!(xn > lo && xn < hi))
            xn = 0.5 * (lo + hi);
        if (xn == x || xn == lo || xn == hi || hi - lo <= 4.0 * DBL_EPSILON * fabs(x))
            return xn;
        x = xn;
    }
    return x;
}

/* The first t in [ta, tb] where the ray meets the patch (two-sided: a sign
 * change or a zero of f, tangency included). f is the quadratic
 * A t'^2 + B t' + C in t' = t - ta; it is monotone on either side of its
 * vertex, so [ta, tb] is cut there and each piece checked for a sign change
 * in order. */
static int patch_hit(const patch *p, double ta, double tb, double *thit)
{
    /* Cheap reject: the patch lies within [zlo, zhi] and the ray's z is
     * linear in t. The slack keeps a touching ray from being lost to rounding. */
    double za = p->o[2] + ta * p->d[2], zb = p->o[2] + tb * p->d[2];
    double slack = 1e-12 * (fabs(za) + fabs(zb) + fabs(p->zlo) + fabs(p->zhi) + 1.0);
    if (fmin(za, zb) > p->zhi + slack || fmax(za, zb) < p->zlo - slack)
        return 0;

    double fa = patch_f(p, ta, NULL);
    if (fa == 0.0) {
        *thit = ta;
        return 1;
    }
    if (!(tb > ta))
        return 0;

    /* Coefficients at ta: with h = z00 + ea s + eb q + ec s q,
     * A = -ec ds dq, B = dz - (ea + ec q0) ds - (eb + ec s0) dq, C = f(ta). */
    double s0 = (p->o[0] + ta * p->d[0] - p->u0) / p->wu;
    double q0 = (p->o[1] + ta * p->d[1] - p->v0) / p->wv;
    double ds = p->d[0] / p->wu, dq = p->d[1] / p->wv;
    double ea = p->z10 - p->z00, eb = p->z01 - p->z00, ec = p->z00 - p->z10 - p->z01 + p->z11;
    double A = -ec * ds * dq;
    double B = p->d[2] - (ea + ec * q0) * ds - (eb + ec * s0) * dq;
    double C = fa;

    double cut[3] = {ta, tb, tb};
    int ncut = 2;
    if (A != 0.0) {
        double tv = ta - B / (2.0 * A); /* the vertex */
        if (tv > ta && tv < tb) {
            cut[1] = tv;
            ncut = 3;
        }
    }
    double flo = fa;
    for (int q = 1; q < ncut; q++) {
        double fhi = patch_f(p, cut[q], NULL);
        if (fhi == 0.0) {
            *thit = cut[q]; /* f(cut[q-1]) != 0 and f monotone: the only zero */
            return 1;
        }
        if ((fhi < 0.0) != (flo < 0.0)) {
            *thit = patch_root(p, ta, A, B, C, cut[q - 1], cut[q], flo);
            return 1;
        }
        flo = fhi;
    }
    return 0;
}

/* Fills cell (a, b)'s corner heights, their range and the ray into p (its
 * extent must be set); 0 for a void cell (a nodata corner). */
static int patch_corners(const coarse *g, long long a, long long b, const double *o, const double *d, patch *p)
{
    p->z00 = coarse_sample(g, a, b);
    p->z10 = coarse_sample(g, a + 1, b);
    p->z01 = coarse_sample(g, a, b + 1);
    p->z11 = coarse_sample(g, a + 1, b + 1);
    if (isnan(p->z00) || isnan(p->z10) || isnan(p->z01) || isnan(p->z11))
        return 0;
    p->zlo = fmin(fmin(p->z00, p->z10), fmin(p->z01, p->z11));
    p->zhi = fmax(fmax(p->z00, p->z10), fmax(p->z01, p->z11));
    p->o = o;
    p->d = d;
    return 1;
}

/* The start cell along one axis: the cell holding coordinate x, and on a
 * boundary the one the ray moves into. */
static long long start_cell(double x, double dir, long long s, long long n)
{
    double c = floor(x / (double)s); /* s is a power of two: exact */
    if (c < 0.0)
        return 0;
    if (c > (double)(n - 1))
        return n - 1;
    long long a = (long long)c;
    if (dir < 0.0 && (double)(a * s) == x && a > 0)
        a--;
    return a;
}

/* The stretch [t0, tf] of the ray, from t_start on, inside the terrain's
 * bounding box; 0 if there is none. Its z slab is widened by a hair so that
 * a hit exactly on z = zmin or zmax (a flat DEM, a ray grazing the top
 * sample) is not lost to the rounding of the slab's t; the surface lies in
 * [zmin, zmax] anyway, so this changes no hit. */
static int terrain_interval(const ref_terrain *t, const ref_mipmap *mm, const double o[3], const double d[3],
                            double t_start, double *t0, double *tf)
{
    double zpad = 1e-9 * (1.0 + fmax(fabs(mm->zmin), fabs(mm->zmax)));
    double lo[3] = {0.0, 0.0, mm->zmin - zpad};
    double hi[3] = {(double)(t->W - 1), (double)(t->H - 1), mm->zmax + zpad};
    double tn;
    if (!slab_interval(o, d, lo, hi, &tn, tf))
        return 0;
    *t0 = tn > t_start ? tn : t_start;
    return *t0 <= *tf;
}

double ref_cast(const ref_terrain *t, const ref_mipmap *mm, const double o[3], const double d[3],
                int m, double t_start, long *steps)
{
    long nsteps = 0;
    if (steps)
        *steps = 0;
    if (!t || !mm || mm->nlevels == 0 || t->W < 2 || t->H < 2)
        return INFINITY;
    if (d[0] == 0.0 && d[1] == 0.0 && d[2] == 0.0)
        return INFINITY; /* not a ray */
    if (m < 0)
        m = 0;
    if (m > 40)
        m = 40; /* 2^40 already exceeds any int extent: one cell */

    double t0, tf;
    if (!terrain_interval(t, mm, o, d, t_start, &t0, &tf))
        return INFINITY;

    coarse g = {t->z, t->W, t->H, 1LL << m, 0, 0};
    g.na = (g.W - 1 + g.s - 1) / g.s; /* ceil(CW0 / 2^m) */
    g.nb = (g.H - 1 + g.s - 1) / g.s;

    long long a = start_cell(o[0] + t0 * d[0], d[0], g.s, g.na);
    long long b = start_cell(o[1] + t0 * d[1], d[1], g.s, g.nb);
    int su = d[0] > 0.0 ? 1 : d[0] < 0.0 ? -1 : 0;
    int sv = d[1] > 0.0 ? 1 : d[1] < 0.0 ? -1 : 0;
    double tin = t0;
    double hit = INFINITY;
    for (;;) {
        patch p;
        p.u0 = (double)(a * g.s);
        p.v0 = (double)(b * g.s);
        double u1 = (double)min_ll((a + 1) * g.s, g.W - 1);
        double v1 = (double)min_ll((b + 1) * g.s, g.H - 1);
        p.wu = u1 - p.u0;
        p.wv = v1 - p.v0;

        /* Crossing t of the boundary the ray heads for, computed from the
         * boundary itself each time so no error accumulates along the walk. */
        double tu = su > 0 ? (u1 - o[0]) / d[0] : su < 0 ? (p.u0 - o[0]) / d[0] : INFINITY;
        double tv = sv > 0 ? (v1 - o[1]) / d[1] : sv < 0 ? (p.v0 - o[1]) / d[1] : INFINITY;
        double tout = fmin(fmin(tu, tv), tf);
        if (tout < tin)
            tout = tin; /* the start cell was chosen on a rounding-thin sliver */

        nsteps++;
        if (patch_corners(&g, a, b, o, d, &p)) {
            if (patch_hit(&p, tin, tout, &hit))
                break;
        }
        if (tout >= tf)
            break;
        /* Step every axis whose boundary is reached (both at a corner: the
         * two cells touched only at that point hold no earlier hit). */
        if (tu <= tout)
            a += su;
        if (tv <= tout)
            b += sv;
        if (a < 0 || a >= g.na || b < 0 || b >= g.nb)
            break;
        tin = tout;
    }
    if (steps)
        *steps = nsteps;
    return hit;
}

/* ------------------------------------------------------ level map, cast A */

int *ref_level_map(const ref_leaf *leaves, long n, int W, int H, int tau, int *bw, int *bh)
{
    long long cw0 = W - 1, ch0 = H - 1;
    *bw = (int)((cw0 + tau - 1) / tau);
    *bh = (int)((ch0 + tau - 1) / tau);
    size_t nb = (size_t)*bw * (size_t)*bh;
    int *map = malloc((nb ? nb : 1) * sizeof *map);
    if (!map)
        return NULL;
    for (size_t i = 0; i < nb; i++)
        map[i] = -1;
    for (long l = 0; l < n; l++) {
        /* The leaf's level-0 cells, then every block that holds one of them. */
        long long u0 = (long long)leaves[l].i << leaves[l].k, u1 = min_ll((long long)(leaves[l].i + 1) << leaves[l].k, cw0);
        long long v0 = (long long)leaves[l].j << leaves[l].k, v1 = min_ll((long long)(leaves[l].j + 1) << leaves[l].k, ch0);
        for (long long bj = v0 / tau; bj <= (v1 - 1) / tau; bj++)
            for (long long bi = u0 / tau; bi <= (u1 - 1) / tau; bi++)
                map[(size_t)bj * (size_t)*bw + (size_t)bi] = leaves[l].m;
    }
    return map;
}

double ref_cast_map(const ref_terrain *t, const ref_mipmap *mm, const double o[3], const double d[3],
                    const int *map, int bw, int bh, int tau, double t_start, long *steps)
{
    long nsteps = 0;
    if (steps)
        *steps = 0;
    if (!t || !mm || mm->nlevels == 0 || t->W < 2 || t->H < 2)
        return INFINITY;
    if (d[0] == 0.0 && d[1] == 0.0 && d[2] == 0.0)
        return INFINITY;
    double t0, tf;
    if (!terrain_interval(t, mm, o, d, t_start, &t0, &tf))
        return INFINITY;
    long long na = t->W - 1, nb = t->H - 1;
    long long a = start_cell(o[0] + t0 * d[0], d[0], 1, na);
    long long b = start_cell(o[1] + t0 * d[1], d[1], 1, nb);
    int su = d[0] > 0.0 ? 1 : d[0] < 0.0 ? -1 : 0;
    int sv = d[1] > 0.0 ? 1 : d[1] < 0.0 ? -1 : 0;
    double tin = t0, hit = INFINITY, fprev = 0.0;
    int have_prev = 0;
    for (;;) {
        double tu = su > 0 ? ((double)(a + 1) - o[0]) / d[0] : su < 0 ? ((double)a - o[0]) / d[0] : INFINITY;
        double tv = sv > 0 ? ((double)(b + 1) - o[1]) / d[1] : sv < 0 ? ((double)b - o[1]) / d[1] : INFINITY;
        double tout = fmin(fmin(tu, tv), tf);
        if (tout < tin)
            tout = tin;
        nsteps++;
        int m = map[(size_t)(b / tau) * (size_t)bw + (size_t)(a / tau)];
        (void)bh;
        if (m >= 0) {
            /* The level-m cell holding level-0 cell (a, b), tested only over
             * this level-0 cell's stretch of the ray. */
            coarse g = {t->z, t->W, t->H, 1LL << m, 0, 0};
            long long ca = a >> m, cb = b >> m;
            patch p;
            p.u0 = (double)(ca * g.s);
            p.v0 = (double)(cb * g.s);
            p.wu = (double)min_ll((ca + 1) * g.s, g.W - 1) - p.u0;
            p.wv = (double)min_ll((cb + 1) * g.s, g.H - 1) - p.v0;
            if (patch_corners(&g, ca, cb, o, d, &p)) {
                /* Where two regions of different levels meet, their surfaces
                 * need not: the ray passing from above one to below the other
                 * hits the wall that closes the crack, at the boundary. */
                double fa = patch_f(&p, tin, NULL);
                if (have_prev && fa != 0.0 && (fa < 0.0) != (fprev < 0.0)) {
                    hit = tin;
                    break;
                }
                if (patch_hit(&p, tin, tout, &hit))
                    break;
                fprev = patch_f(&p, tout, NULL);
                have_prev = 1;
            } else {
                have_prev = 0;
            }
        } else {
            have_prev = 0;
        }
        if (tout >= tf)
            break;
        if (tu <= tout)
            a += su;
        if (tv <= tout)
            b += sv;
        if (a < 0 || a >= na || b < 0 || b >= nb)
            break;
        tin = tout;
    }
    if (steps)
        *steps = nsteps;
    return hit;
}
