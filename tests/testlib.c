#define _DEFAULT_SOURCE
#include "testlib.h"

#include <float.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "test.h"

int tl_intel_refuses_cpu(char *why, size_t n)
{
    /* Intel's CPU runtime is built for x86-64 with SSE4.2 and finds no
     * device on a CPU without it; every other absence is an install fault. */
    FILE *f = fopen("/proc/cpuinfo", "r");
    if (!f) return 0;
    char line[4096], model[256] = "this CPU";
    int sse42 = 0, x86 = 0;
    while (fgets(line, sizeof line, f)) {
        if (!strncmp(line, "model name", 10) && strchr(line, ':')) {
            snprintf(model, sizeof model, "%s", strchr(line, ':') + 2);
            model[strcspn(model, "\n")] = 0;
        }
        if (!strncmp(line, "flags", 5)) {
            x86 = 1;
            if (strstr(line, " sse4_2")) sse42 = 1;
        }
    }
    fclose(f);
    if (!x86 || sse42) return 0;
    snprintf(why, n, "Intel(R) OpenCL needs an x86-64 CPU with SSE4.2, and %s has none", model);
    return 1;
}

void tl_open_device(tb_cl *cl)
{
    tb_error err = {0};
    const char *sel = getenv("TERRABOX_DEVICE");
    if (tb_cl_open(cl, sel, &err)) {
        char why[512];
        if (sel && strstr(sel, "Intel") && tl_intel_refuses_cpu(why, sizeof why)) {
            printf("SKIP: %s\n", why);
            exit(TB_SKIP_CODE);
        }
        fprintf(stderr, "no OpenCL device: %s\n", err.msg);
        if (sel && strstr(sel, "Intel"))
            fprintf(stderr, "Intel's OpenCL runtime: scripts/install-deps.sh installs it, and the tests find it "
                            "through OCL_ICD_VENDORS (now %s)\n",
                    getenv("OCL_ICD_VENDORS") ? getenv("OCL_ICD_VENDORS") : "unset");
        exit(1);
    }
    printf("device: %s (%s) on %s\n", cl->device_name, cl->driver_version, cl->platform_name);
}

static double hash01(unsigned x)
{
    x ^= x >> 16;
    x *= 0x7feb352dU;
    x ^= x >> 15;
    x *= 0x846ca68bU;
    x ^= x >> 16;
    return (x & 0xffffff) / (double)0x1000000;
}

void tl_dem_hills(tb_dem *dem, int w, int h, double amp, int void_every, unsigned seed)
{
    tb_error err;
    memset(dem, 0, sizeof *dem);
    CHECK(tb_dem_alloc(dem, w, h, "hills", &err) == TB_OK);
    double p[8];
    for (int i = 0; i < 8; i++) p[i] = hash01(seed * 31 + i) * 6.283;
    for (int r = 0; r < h; r++)
        for (int c = 0; c < w; c++) {
            double x = c * 0.07, y = r * 0.05;
            double v = sin(x + p[0]) * cos(y * 1.3 + p[1]) + 0.5 * sin(2.7 * x + 1.9 * y + p[2]) +
                       0.25 * fabs(sin(5.1 * x - 3.7 * y + p[3])) + 0.15 * (hash01(seed ^ (unsigned)(r * w + c)) - 0.5);
            float hv = (float)(amp * (1.5 + v));
            if (void_every > 0 && (unsigned)(r * 7919 + c * 104729 + seed) % (unsigned)void_every == 0) hv = NAN;
            dem->h[(size_t)r * w + c] = hv;
        }
    dem->sx = dem->sy = dem->sz = 1;
    tb_dem_update_stats(dem);
}

int tl_dem_shared(tb_dem *dem, const char *rel)
{
    char path[1024];
    if (!tb_test_data_file(path, sizeof path, rel)) return 0;
    tb_error err = {0};
    if (tb_dem_load(path, dem, &err)) {
        fprintf(stderr, "%s\n", err.msg);
        exit(1);
    }
    return 1;
}

float *tl_grid(const tb_dem *dem, double sz, double zref)
{
    size_t n = (size_t)dem->width * dem->height;
    float *g = malloc(n * sizeof *g);
    CHECK(g != NULL);
    for (int r = 0; r < dem->height; r++)
        for (int c = 0; c < dem->width; c++) {
            float v = dem->h[(size_t)r * dem->width + c];
            g[(size_t)(dem->height - 1 - r) * dem->width + c] = isnan(v) ? NAN : (float)(v * sz - zref);
        }
    return g;
}

float *tl_device_grid(const tb_dem *dem, const tb_terrain *t)
{
    if (!t->z16) return tl_grid(dem, t->sz, t->zref);
    double base = rint(t->zref / t->sz);
    float zq = (float)t->sz;
    float *g = tl_grid(dem, 1, base);
    for (size_t i = 0; i < (size_t)dem->width * dem->height; i++) g[i] = g[i] * zq; /* NaN stays NaN */
    return g;
}

void tl_scene_open(tl_scene *s, tb_cl *cl, const tb_dem *dem, double sx, double sy, double sz, const char *name)
{
    tb_error err = {0};
    memset(s, 0, sizeof *s);
    if (tb_renderer_init(&s->r, cl, dem, sx, sy, sz, &err)) {
        fprintf(stderr, "%s: %s\n", name, err.msg);
        exit(1);
    }
    s->grid = tl_grid(dem, sz, 0);
    s->dem = dem;
    s->sx = sx;
    s->sy = sy;
    s->sz = sz;
    s->rt = (ref_terrain){dem->width, dem->height, s->grid, sx, sy};
    s->has_cells = ref_mipmap_build(&s->rt, &s->rm) == 0;
}

void tl_scene_check_paged(tl_scene *s, const tb_camera *cam, const tb_render_params *p, const float *depth,
                          const char *name)
{
    if (p->method != TB_METHOD_BOXES || s->dem->width < 2 || s->dem->height < 2) return;
    tb_error err = {0};
    if (!s->paged_open) {
        /* Flat: the pool's frames shade flat; depth does not depend on it. */
        static const tb_shade_opts flat = {.shading = TB_SHADING_FLAT};
        tb_renderer_opts o = {.shade = &flat, .pool_bytes = (size_t)256 << 20};
        if (tb_renderer_init_with(&s->paged, s->r.cl, s->dem, s->sx, s->sy, s->sz, &o, &err)) {
            fprintf(stderr, "%s: paged: %s\n", name, err.msg);
            exit(1);
        }
        s->paged_open = 1;
    }
    size_t n = (size_t)cam->w * cam->h;
    float *d = malloc(n * sizeof *d);
    CHECK(d != NULL);
    tb_frame_stats st;
    if (tb_renderer_frame(&s->paged, cam, p, &st, &err) || tb_renderer_read(&s->paged, NULL, d, NULL, &err)) {
        fprintf(stderr, "%s: paged: %s\n", name, err.msg);
        exit(1);
    }
    size_t bad = 0, first = 0;
    for (size_t i = 0; i < n; i++)
        if (memcmp(&d[i], &depth[i], sizeof *d) != 0 && bad++ == 0) first = i;
    if (bad) {
        fprintf(stderr, "%s: through the tile pool %zu of %zu pixels differ from in-core, first (%zu, %zu): %.9g, in-core %.9g\n",
                name, bad, n, first % (size_t)cam->w, first / (size_t)cam->w, d[first], depth[first]);
        exit(1);
    }
    s->paged_frames++;
    free(d);
}

/* Renders cam, p on r into depth and steps (n pixels); exits 1 on failure. */
static void render_into(tb_renderer *r, const tb_camera *cam, const tb_render_params *p, float *depth,
                        uint32_t *steps, const char *name)
{
    tb_error err = {0};
    tb_frame_stats st;
    if (tb_renderer_frame(r, cam, p, &st, &err) || tb_renderer_read(r, NULL, depth, steps, &err)) {
        fprintf(stderr, "%s: %s\n", name, err.msg);
        exit(1);
    }
}

void tl_scene_check_cellwalk(tl_scene *s, const tb_camera *cam, const tb_render_params *p, const float *depth,
                             const char *name)
{
    if (p->method != TB_METHOD_BOXES) return;
    size_t n = (size_t)cam->w * cam->h;
    float *d[2] = {malloc(n * sizeof(float)), malloc(n * sizeof(float))};
    uint32_t *st[2] = {malloc(n * sizeof(uint32_t)), malloc(n * sizeof(uint32_t))};
    CHECK(d[0] && d[1] && st[0] && st[1]);
    tb_render_params pc = *p;
    pc.no_flyover = 1;
    render_into(&s->r, cam, p, d[0], st[0], name);
    render_into(&s->r, cam, &pc, d[1], st[1], name);
    for (int k = 0; k < 2; k++) {
        size_t bad = 0, first = 0;
        for (size_t i = 0; i < n; i++)
            if (memcmp(&d[k][i], &depth[i], sizeof(float)) != 0 && bad++ == 0) first = i;
        if (bad) {
            fprintf(stderr, "%s: %s, %zu of %zu pixels differ from the frame checked, first (%zu, %zu): %.9g against %.9g\n",
                    name, k ? "by the cell walk (no fly-over)" : "rendered again", bad, n, first % (size_t)cam->w,
                    first / (size_t)cam->w, d[k][first], depth[first]);
            exit(1);
        }
    }
    for (size_t i = 0; i < n; i++) {
        s->fly_steps += st[0][i];
        s->cells_steps += st[1][i];
    }
    s->cells_frames++;
    for (int k = 0; k < 2; k++) {
        free(d[k]);
        free(st[k]);
    }
}

void tl_scene_close(tl_scene *s)
{
    if (s->has_cells) ref_mipmap_free(&s->rm);
    free(s->grid);
    if (s->paged_frames) printf("  %ld frame%s of method A also through a tile pool: the same depth bit for bit\n",
                                s->paged_frames, s->paged_frames == 1 ? "" : "s");
    if (s->paged_open) tb_renderer_release(&s->paged);
    if (s->cells_frames)
        printf("  %ld frame%s of method A also by the cell walk (no fly-over): the same depth bit for bit, "
               "%.0f steps with the fly-over against %.0f\n",
               s->cells_frames, s->cells_frames == 1 ? "" : "s", s->fly_steps, s->cells_steps);
    tb_renderer_release(&s->r);
    memset(s, 0, sizeof *s);
}

tb_camera tl_camera_orbit(const tb_dem *dem, double sx, double sy, double sz, double az_deg, double el_deg,
                          double dist_factor, int w, int h)
{
    double X = (dem->width - 1) * sx, Y = (dem->height - 1) * sy;
    double zmid = isnan(dem->max) ? 0 : 0.5 * (dem->min + dem->max) * sz;
    double diag = sqrt(X * X + Y * Y), az = az_deg * M_PI / 180, el = el_deg * M_PI / 180;
    tb_camera c = {.fov = 45, .w = w, .h = h, .up = {0, 0, 1}};
    c.at[0] = 0.5 * X;
    c.at[1] = 0.5 * Y;
    c.at[2] = zmid;
    c.eye[0] = c.at[0] + dist_factor * diag * cos(el) * sin(az);
    c.eye[1] = c.at[1] - dist_factor * diag * cos(el) * cos(az);
    c.eye[2] = c.at[2] + dist_factor * diag * sin(el);
    return c;
}

ref_camera tl_to_ref_camera(const tb_camera *c)
{
    ref_camera r;
    memcpy(r.eye, c->eye, sizeof r.eye);
    memcpy(r.at, c->at, sizeof r.at);
    memcpy(r.up, c->up, sizeof r.up);
    r.fov_deg = c->fov;
    r.w = c->w;
    r.h = c->h;
    return r;
}

void tl_split(tb_renderer *r, const tb_camera *cam, int tau, double lod_factor, int no_lod, tb_split_params *out)
{
    tb_error err = {0};
    static const double sun[3] = {0, 0, 1};
    CHECK(tb_renderer_view(r, cam, sun, &err) == TB_OK);
    CHECK(tb_renderer_mipmap_for(r, tau, &err) == TB_OK);
    tb_split_params sp = {.frame = r->frame, .w = cam->w, .h = cam->h, .tau = tau, .lod_factor = lod_factor,
                          .no_lod = no_lod};
    double ms = 0;
    if (tb_split_run(r->cl, &r->split, &r->scan, &r->terrain, &r->mip, &sp, &ms, &err) ||
        tb_cl_finish(r->cl, "split", &err)) {
        fprintf(stderr, "split: %s\n", err.msg);
        exit(1);
    }
    if (out) *out = sp;
}

tb_frame_consts tl_read_view(tb_renderer *r)
{
    tb_frame_consts fc;
    CHECK(clEnqueueReadBuffer(r->cl->queue, r->frame, CL_TRUE, 0, sizeof fc, &fc, 0, NULL, NULL) == CL_SUCCESS);
    return fc;
}

float *tl_read_surf(tb_renderer *r)
{
    size_t n = 3 * (size_t)r->w * r->h;
    float *surf = malloc(n * sizeof *surf);
    CHECK(surf && r->raycast.surf);
    CHECK(clEnqueueReadBuffer(r->cl->queue, r->raycast.surf, CL_TRUE, 0, n * sizeof *surf, surf, 0, NULL, NULL) ==
          CL_SUCCESS);
    return surf;
}

double tl_ray_start(const tb_frame_consts *fc, const tb_camera *cam, int px, int py)
{
    double sc = fc->org_x.s[3], x = (2.0 * px + 1 - cam->w) * sc, y = (cam->h - 2.0 * py - 1) * sc;
    return fc->org.s[3] * sqrt(1 + x * x + y * y);
}

static int cmp_d(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

tl_depth_cmp tl_compare_depth(const float *a, const double *b, long n, double rel_tol)
{
    tl_depth_cmp c = {0};
    double *rel = malloc((size_t)n * sizeof *rel);
    CHECK(rel != NULL);
    c.pixels = n;
    for (long i = 0; i < n; i++) {
        CHECK(!isnan(a[i]));
        int ha = isfinite(a[i]), hb = isfinite(b[i]);
        c.hits_a += ha;
        c.hits_b += hb;
        if (ha != hb) {
            c.hitmiss_diff++;
            continue;
        }
        if (!ha) continue;
        double e = fabs(a[i] - b[i]) / fmax(b[i], 1e-30);
        rel[c.both_hit++] = e;
        if (e > rel_tol) c.rel_bad++;
        if (e > c.rel_max) c.rel_max = e;
    }
    if (c.both_hit) {
        qsort(rel, (size_t)c.both_hit, sizeof *rel, cmp_d);
        c.rel_p999 = rel[(size_t)floor(0.999 * (c.both_hit - 1))];
    }
    free(rel);
    return c;
}

int tl_depth_ok(const char *what, const tl_depth_cmp *c, double rel_tol)
{
    double hm = c->pixels ? (double)c->hitmiss_diff / c->pixels : 0;
    double bad = c->both_hit ? (double)c->rel_bad / c->both_hit : 0;
    printf("%-44s pixels %ld hits %ld/%ld hit/miss differ %ld (%.4f%%) rel>%g %ld (%.4f%%) p99.9 %.2e max %.2e\n", what,
           c->pixels, c->hits_a, c->hits_b, c->hitmiss_diff, 100 * hm, rel_tol, c->rel_bad, 100 * bad, c->rel_p999,
           c->rel_max);
    return hm <= 0.001 && bad <= 0.001;
}

tl_entry_slack tl_entry_slack_for(const ref_camera *cam, double sx, double sy, const double lo[3],
                                  const double hi[3])
{
    const double eye[3] = {cam->eye[0] / sx, cam->eye[1] / sy, cam->eye[2]}, scale[3] = {sx, sy, 1};
    /* far: world distance from the eye to the farthest terrain corner. */
    double far = 0;
    for (int c = 0; c < 8; c++) {
        double dx = ((c & 1) ? hi[0] : lo[0]) * sx - cam->eye[0];
        double dy = ((c & 2) ? hi[1] : lo[1]) * sy - cam->eye[1];
        double dz = ((c & 4) ? hi[2] : lo[2]) - cam->eye[2];
        far = fmax(far, sqrt(dx * dx + dy * dy + dz * dz));
    }
    tl_entry_slack s;
    for (int a = 0; a < 3; a++) {
        /* Coordinates along axis a, and the direction's rounding (relative to
         * its world length 1) carried over the distance travelled. */
        double mag = fmax(fmax(fabs(lo[a]), fabs(hi[a])), fabs(eye[a]));
        s.delta[a] = 32 * FLT_EPSILON * (mag + far / scale[a]);
    }
    s.t_tol = 32 * FLT_EPSILON * far;
    return s;
}

/* Box [lo, hi] grown by sign * delta on every side (sign -1 shrinks). */
static void slack_box(const double lo[3], const double hi[3], const double delta[3], double sign, double glo[3],
                      double ghi[3])
{
    for (int a = 0; a < 3; a++) {
        glo[a] = lo[a] - sign * delta[a];
        ghi[a] = hi[a] + sign * delta[a];
    }
}

tl_first_entry tl_first_entry_find(const double o[3], const double d[3], const double (*lo)[3],
                                   const double (*hi)[3], long n, const tl_entry_slack *s)
{
    tl_first_entry e = {INFINITY, INFINITY, INFINITY};
    for (long b = 0; b < n; b++) {
        double glo[3], ghi[3], tn, tf;
        slack_box(lo[b], hi[b], s->delta, 1, glo, ghi);
        /* A ray that misses the grown box misses the box and the shrunk box. */
        if (!ref_ray_box(o, d, glo, ghi, &tn, &tf)) continue;
        e.t_grown = fmin(e.t_grown, tn);
        if (ref_ray_box(o, d, lo[b], hi[b], &tn, &tf)) e.t = fmin(e.t, tn);
        slack_box(lo[b], hi[b], s->delta, -1, glo, ghi);
        if (ref_ray_box(o, d, glo, ghi, &tn, &tf)) e.t_shrunk = fmin(e.t_shrunk, tn);
    }
    return e;
}

tl_entry_verdict tl_entry_judge(const tl_first_entry *e, const double o[3], const double d[3], const double *blo,
                                const double *bhi, double t, const tl_entry_slack *s)
{
    if (!blo) return isinf(e->t_shrunk) ? TL_ENTRY_OK : TL_ENTRY_LOST;
    if (isinf(e->t_grown)) return TL_ENTRY_SPURIOUS;
    /* The device's box must be entered at t: between its grown box's entry
     * and its shrunk box's (its grown box's exit when the shrunk one is
     * missed: the ray grazes it). */
    double glo[3], ghi[3], tn, tf, earliest, latest;
    slack_box(blo, bhi, s->delta, 1, glo, ghi);
    if (!ref_ray_box(o, d, glo, ghi, &earliest, &tf)) return TL_ENTRY_WRONG;
    slack_box(blo, bhi, s->delta, -1, glo, ghi);
    latest = ref_ray_box(o, d, glo, ghi, &tn, NULL) ? tn : tf;
    if (t < earliest - s->t_tol || t > latest + s->t_tol) return TL_ENTRY_WRONG;
    /* And no box may be entered, beyond rounding, before it. */
    if (t > e->t_shrunk + s->t_tol) return TL_ENTRY_LATE;
    return TL_ENTRY_OK;
}

const char *tl_entry_verdict_name(tl_entry_verdict v)
{
    static const char *names[] = {"ok", "lost (no box, but one is entered)", "spurious (a box, but none is near)",
                                  "wrong (its box is not entered there)", "late (another box is entered first)"};
    return names[v];
}

int tl_lod_patch(const ref_terrain *t, const int *lv, int bw, int tau, int unleafed, long a, long b, double ext[4],
                 double cz[4])
{
    int m = lv[(b / tau) * bw + a / tau];
    if (m < 0) m = unleafed;
    if (m < 0) return 0;
    long st = 1L << m, W = t->W, H = t->H;
    long ua = (a / st) * st, va = (b / st) * st;
    long ub = ua + st < W - 1 ? ua + st : W - 1, vb = va + st < H - 1 ? va + st : H - 1;
    ext[0] = (double)ua, ext[1] = (double)ub, ext[2] = (double)va, ext[3] = (double)vb;
    cz[0] = t->z[va * W + ua], cz[1] = t->z[va * W + ub], cz[2] = t->z[vb * W + ua], cz[3] = t->z[vb * W + ub];
    return !(isnan(cz[0]) || isnan(cz[1]) || isnan(cz[2]) || isnan(cz[3]));
}

double tl_patch_height(const double ext[4], const double cz[4], double u, double v)
{
    double sl = (u - ext[0]) / (ext[1] - ext[0]), ql = (v - ext[2]) / (ext[3] - ext[2]);
    return (1 - ql) * ((1 - sl) * cz[0] + sl * cz[1]) + ql * ((1 - sl) * cz[2] + sl * cz[3]);
}
