/* The ray-cast kernel's depth against the double-precision reference cast
 * from the terrain box's entry (for methods A and C each region at the level
 * of its leaf, for B every cell at level 0): relative error <= 1e-4 on
 * >= 99.9% of hit pixels, identical hit/miss on >= 99.9%. The reference never
 * starts at the device rasterizer's entry, so a pixel the raster drops or
 * enters late shows as a miss or a wrong depth. Method A's level map must
 * equal the one the reference builds from the same leaves, and its first box
 * per pixel (which box, and the entry distance) the one a brute-force search
 * finds over the reference's own split. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "test.h"
#include "testlib.h"

/* Leaves sorted by node, to find a device leaf among the reference's. */
typedef struct node_key {
    int k, i, j;
    long idx;
} node_key;

static int cmp_key(const void *a, const void *b)
{
    const node_key *x = a, *y = b;
    if (x->k != y->k) return x->k - y->k;
    if (x->j != y->j) return x->j - y->j;
    return x->i - y->i;
}

/* The reference's boxes for the frame's rasterizer (its own split of its own
 * mipmap, and ref_raster_boxes where the device rasterized children: first,
 * the finest mipmap level the device stores), and for each device box the
 * reference box of the same node (-1: none, or an empty slot: k < 0). The
 * boxes in one set only (test-split accepts leaves only at a decision within
 * 1e-4 of a threshold; the children's rule is a float comparison too) go to
 * diff_lo, diff_hi. */
typedef struct ref_boxes {
    long n, ndiff;
    double (*lo)[3], (*hi)[3], (*diff_lo)[3], (*diff_hi)[3];
    long *dev2ref;
} ref_boxes;

static void node_box_checked(const ref_mipmap *rm, int k, int i, int j, double lo[3], double hi[3])
{
    CHECK(k >= 0 && k < rm->nlevels && i >= 0 && i < rm->cw[k] && j >= 0 && j < rm->ch[k]);
    ref_node_box(rm, k, i, j, lo, hi);
}

static ref_boxes ref_boxes_make(const ref_terrain *rt, const ref_mipmap *rm, const ref_camera *rc,
                                const tb_render_params *p, const cl_int4 *dev, long nd, int subboxes, int first)
{
    ref_leaf *rl = NULL;
    long nr = ref_split(rt, rm, rc, p->tau, p->lod_factor, p->no_lod, &rl);
    CHECK(nr >= 0);
    if (subboxes) {
        ref_leaf *rb = NULL;
        nr = ref_raster_boxes(rt, rm, rc, rl, nr, TB_SUBBOX_GAIN, first, &rb);
        CHECK(nr >= 0);
        free(rl);
        rl = rb;
    }
    ref_boxes B = {nr, 0, NULL, NULL, NULL, NULL, NULL};
    size_t cap = (size_t)(nr + nd + 1);
    B.lo = malloc(cap * sizeof *B.lo);
    B.hi = malloc(cap * sizeof *B.hi);
    B.diff_lo = malloc(cap * sizeof *B.diff_lo);
    B.diff_hi = malloc(cap * sizeof *B.diff_hi);
    B.dev2ref = malloc((size_t)(nd + 1) * sizeof *B.dev2ref);
    node_key *keys = malloc(cap * sizeof *keys);
    char *matched = calloc(cap, 1);
    CHECK(B.lo && B.hi && B.diff_lo && B.diff_hi && B.dev2ref && keys && matched);
    for (long l = 0; l < nr; l++) {
        ref_node_box(rm, rl[l].k, rl[l].i, rl[l].j, B.lo[l], B.hi[l]);
        keys[l] = (node_key){rl[l].k, rl[l].i, rl[l].j, l};
    }
    qsort(keys, (size_t)nr, sizeof *keys, cmp_key);
    for (long l = 0; l < nd; l++) {
        node_key q = {dev[l].s[0], dev[l].s[1], dev[l].s[2], -1};
        if (q.k < 0) { /* an empty slot */
            B.dev2ref[l] = -1;
            continue;
        }
        const node_key *hit = bsearch(&q, keys, (size_t)nr, sizeof *keys, cmp_key);
        B.dev2ref[l] = hit ? hit->idx : -1;
        if (hit) {
            matched[hit->idx] = 1;
        } else {
            node_box_checked(rm, q.k, q.i, q.j, B.diff_lo[B.ndiff], B.diff_hi[B.ndiff]);
            B.ndiff++;
        }
    }
    for (long l = 0; l < nr; l++)
        if (!matched[l]) {
            memcpy(B.diff_lo[B.ndiff], B.lo[l], sizeof B.lo[l]);
            memcpy(B.diff_hi[B.ndiff], B.hi[l], sizeof B.hi[l]);
            B.ndiff++;
        }
    free(keys);
    free(matched);
    free(rl);
    return B;
}

static void ref_boxes_free(ref_boxes *B)
{
    free(B->lo);
    free(B->hi);
    free(B->diff_lo);
    free(B->diff_hi);
    free(B->dev2ref);
}

/* Method A's first box per pixel (eb, et: the device's, et from the ray's
 * start; nodes: its rasterizer's boxes as nodes) against a brute-force search
 * over the reference's boxes, within
 * float32 (tl_entry_slack). A pixel whose ray comes within that slack of a
 * leaf the two splits do not share is not judged; there may be at most 0.1%
 * of them. Returns 1 on pass. */
static int check_first_boxes(tb_renderer *r, const ref_terrain *rt, const ref_mipmap *rm, const tb_camera *cam,
                             const tb_render_params *p, const cl_int4 *nodes, long nd, const cl_int *eb,
                             const cl_float *et, const char *what)
{
    ref_camera rc = tl_to_ref_camera(cam);
    tb_frame_consts fc = tl_read_view(r);
    int finest = r->mip.first > TB_SUBBOX_MIN_LEVEL ? r->mip.first : TB_SUBBOX_MIN_LEVEL;
    ref_boxes B = ref_boxes_make(rt, rm, &rc, p, nodes, nd, r->split.nrboxes > 0, finest);
    const double tlo[3] = {0, 0, rm->zmin}, thi[3] = {rt->W - 1, rt->H - 1, rm->zmax};
    tl_entry_slack slack = tl_entry_slack_for(&rc, rt->sx, rt->sy, tlo, thi);
    long npix = (long)cam->w * cam->h, covered = 0, bad = 0, unjudged = 0;
    for (int py = 0; py < cam->h; py++)
        for (int px = 0; px < cam->w; px++) {
            long i = (long)py * cam->w + px;
            double o[3], d[3];
            ref_pixel_ray(&rc, rt->sx, rt->sy, px, py, o, d);
            tl_first_entry e =
                tl_first_entry_find(o, d, (const double (*)[3])B.lo, (const double (*)[3])B.hi, B.n, &slack);
            long b = eb[i], rb = b >= 0 && b < nd ? B.dev2ref[b] : -1;
            double t = et[i] + tl_ray_start(&fc, cam, px, py);
            covered += b >= 0;
            tl_entry_verdict v = b < -1 || b >= nd || (b >= 0 && rb < 0)
                                     ? TL_ENTRY_WRONG
                                     : tl_entry_judge(&e, o, d, rb >= 0 ? B.lo[rb] : NULL, rb >= 0 ? B.hi[rb] : NULL,
                                                      t, &slack);
            if (v == TL_ENTRY_OK) continue;
            if (B.ndiff) {
                tl_first_entry de = tl_first_entry_find(o, d, (const double (*)[3])B.diff_lo,
                                                        (const double (*)[3])B.diff_hi, B.ndiff, &slack);
                if (isfinite(de.t_grown)) {
                    unjudged++;
                    continue;
                }
            }
            if (bad++ < 5)
                fprintf(stderr, "  pixel (%d,%d): device box %ld t %.9g, reference first box t %.9g "
                        "(grown %.9g shrunk %.9g): %s\n", px, py, b, t, e.t, e.t_grown, e.t_shrunk,
                        tl_entry_verdict_name(v));
        }
    printf("%-44s first box: reference boxes %ld, not shared %ld; covered %ld, wrong %ld, not judged %ld\n", what,
           B.n, B.ndiff, covered, bad, unjudged);
    ref_boxes_free(&B);
    return bad == 0 && unjudged <= npix / 1000;
}

/* The device rasterizer's boxes as nodes (k, i, j, m), k = -1 for an empty
 * slot: the leaves' own with no children rasterized, else split.rboxes,
 * each of which must be a leaf's node or one of its children, with the
 * node's extent, its leaf's cast level and the reference mipmap's max as its
 * top (the device's heights are the reference's less zref, to float
 * rounding). Clears *ok on a box that is not. */
static cl_int4 *raster_nodes(tb_renderer *r, const ref_mipmap *rm, const cl_int4 *leaves, long nl, long *nn,
                             const char *what, int *ok)
{
    long ns = r->split.nrboxes;
    if (ns == 0) {
        cl_int4 *n = malloc((size_t)(nl ? nl : 1) * sizeof *n);
        CHECK(n != NULL);
        memcpy(n, leaves, (size_t)nl * sizeof *n);
        *nn = nl;
        return n;
    }
    CHECK(ns == 4 * nl);
    cl_float8 *b = malloc((size_t)ns * sizeof *b);
    cl_int4 *n = malloc((size_t)ns * sizeof *n);
    CHECK(b && n);
    CHECK(clEnqueueReadBuffer(r->cl->queue, r->split.rboxes, CL_TRUE, 0, (size_t)ns * sizeof *b, b, 0, NULL, NULL) ==
          CL_SUCCESS);
    long bad = 0, used = 0;
    for (long s = 0; s < ns; s++) {
        const cl_int4 f = leaves[s / 4];
        const float *x = b[s].s;
        if (!(x[6] >= x[2])) { /* empty */
            n[s] = (cl_int4){{-1, 0, 0, 0}};
            continue;
        }
        used++;
        int k = (int)x[7], i = k >= 0 && k < 31 ? (int)x[0] >> k : -1, j = k >= 0 && k < 31 ? (int)x[1] >> k : -1;
        n[s] = (cl_int4){{k, i, j, (int)x[3]}};
        int is_leaf = k == f.s[0] && i == f.s[1] && j == f.s[2];
        int is_child = k == f.s[0] - 1 && i >> 1 == f.s[1] && j >> 1 == f.s[2];
        double lo[3], hi[3];
        int fits = (is_leaf || is_child) && i < rm->cw[k] && j < rm->ch[k];
        if (fits) {
            ref_node_box(rm, k, i, j, lo, hi);
            double top = (double)x[6] + r->terrain.zref;
            fits = x[0] == lo[0] && x[1] == lo[1] && x[4] == hi[0] && x[5] == hi[1] && (int)x[3] == f.s[3] &&
                   fabs(top - hi[2]) <= 1e-6 * (fabs(hi[2]) + fabs(r->terrain.zref)) + 1e-6;
        }
        if (!fits && bad++ < 5)
            fprintf(stderr, "  raster box %ld (leaf %d,%d,%d m %d): node %d,%d,%d m %d, top %.9g: not the leaf or a "
                    "child with its extent, level and max\n", s, f.s[0], f.s[1], f.s[2], f.s[3], k, i, j, (int)x[3],
                    (double)x[6]);
    }
    /* A leaf rasterized as children: all of them that are not void. */
    for (long l = 0; l < nl; l++) {
        int seen = 0, kids = 0;
        for (int q = 0; q < 4; q++) {
            const cl_int4 *x = &n[4 * l + q];
            if (x->s[0] == leaves[l].s[0] - 1) seen |= 1 << ((x->s[1] & 1) + 2 * (x->s[2] & 1));
        }
        if (!seen) continue;
        int k = leaves[l].s[0] - 1;
        for (int q = 0; q < 4; q++) {
            int ci = 2 * leaves[l].s[1] + (q & 1), cj = 2 * leaves[l].s[2] + (q >> 1);
            if (ci < rm->cw[k] && cj < rm->ch[k] && rm->data[rm->offset[k] + (size_t)cj * rm->cw[k] + ci] != -INFINITY)
                kids |= 1 << q;
        }
        if (seen != kids && bad++ < 5)
            fprintf(stderr, "  leaf %d,%d,%d: children rasterized %#x, not void %#x\n", leaves[l].s[0], leaves[l].s[1],
                    leaves[l].s[2], seen, kids);
    }
    if (used != (long)r->split.raster_boxes) {
        fprintf(stderr, "  %ld raster boxes used, the split counted %u\n", used, r->split.raster_boxes);
        bad++;
    }
    if (bad) {
        printf("%-44s raster boxes: %ld wrong\n", what, bad);
        *ok = 0;
    }
    free(b);
    *nn = ns;
    return n;
}

static int check_case(tb_renderer *r, const tb_dem *dem, const tb_camera *cam, const tb_render_params *p,
                      const char *what)
{
    tb_error err = {0};
    tb_frame_stats st;
    if (tb_renderer_frame(r, cam, p, &st, &err)) {
        fprintf(stderr, "%s: %s\n", what, err.msg);
        exit(1);
    }
    long npix = (long)cam->w * cam->h, nb = r->split.nboxes;
    float *depth = malloc((size_t)npix * sizeof *depth);
    cl_int *eb = malloc((size_t)npix * sizeof *eb);
    cl_float *et = malloc((size_t)npix * sizeof *et);
    cl_int4 *leaves = malloc((size_t)(nb ? nb : 1) * sizeof *leaves);
    ref_leaf *rl = malloc((size_t)(nb ? nb : 1) * sizeof *rl);
    double *ref = malloc((size_t)npix * sizeof *ref);
    CHECK(depth && eb && et && leaves && rl && ref);
    CHECK(tb_renderer_read(r, NULL, depth, NULL, &err) == TB_OK);
    int boxes_method = p->method == TB_METHOD_BOXES;
    int uses_map = boxes_method || p->method == TB_METHOD_MAXMIP; /* C has A's LOD: the same level map */
    if (uses_map && nb)
        CHECK(clEnqueueReadBuffer(r->cl->queue, r->split.leaves, CL_TRUE, 0, (size_t)nb * sizeof *leaves, leaves, 0, 0,
                                  0) == 0);
    if (boxes_method) {
        cl_command_queue q = r->cl->queue;
        CHECK(clEnqueueReadBuffer(q, r->raster.entry_box, CL_TRUE, 0, (size_t)npix * sizeof *eb, eb, 0, 0, 0) == 0);
        CHECK(clEnqueueReadBuffer(q, r->raster.entry_t, CL_TRUE, 0, (size_t)npix * sizeof *et, et, 0, 0, 0) == 0);
    }
    int bw = 0, bh = 0, *map = NULL;
    if (uses_map) {
        for (long l = 0; l < nb; l++)
            rl[l] = (ref_leaf){leaves[l].s[0], leaves[l].s[1], leaves[l].s[2], leaves[l].s[3], 0};
        map = ref_level_map(rl, nb, dem->width, dem->height, p->tau, &bw, &bh);
        CHECK(map != NULL);
        CHECK_INT_EQ(bw, r->split.map_w);
        CHECK_INT_EQ(bh, r->split.map_h);
        int *dmap = malloc((size_t)bw * bh * sizeof *dmap + 1);
        CHECK(dmap != NULL);
        CHECK(clEnqueueReadBuffer(r->cl->queue, r->split.levelmap, CL_TRUE, 0, (size_t)bw * bh * sizeof *dmap, dmap, 0,
                                  0, 0) == 0);
        for (long i = 0; i < (long)bw * bh; i++) CHECK_INT_EQ(dmap[i], map[i]);
        free(dmap);
    }
    float *grid = tl_grid(dem, r->terrain.sz, 0);
    ref_terrain rt = {dem->width, dem->height, grid, r->terrain.sx, r->terrain.sy};
    ref_mipmap rm;
    CHECK(ref_mipmap_build(&rt, &rm) == 0);
    ref_camera rc = tl_to_ref_camera(cam);
    char line[160];
    snprintf(line, sizeof line, "%s [%s%s%s]", what, tb_method_name(p->method), p->no_lod ? " no-lod" : "",
             p->no_subboxes ? " no-subboxes" : "");
    int ok = 1;
    if (boxes_method) {
        long nn;
        cl_int4 *nodes = raster_nodes(r, &rm, leaves, nb, &nn, line, &ok);
        ok &= check_first_boxes(r, &rt, &rm, cam, p, nodes, nn, eb, et, line);
        free(nodes);
    }
    double lo[3] = {0, 0, rm.zmin}, hi[3] = {dem->width - 1, dem->height - 1, rm.zmax};
    for (int py = 0; py < cam->h; py++)
        for (int px = 0; px < cam->w; px++) {
            long i = (long)py * cam->w + px;
            double o[3], d[3], tn, tf;
            ref_pixel_ray(&rc, r->terrain.sx, r->terrain.sy, px, py, o, d);
            ref[i] = INFINITY;
            if (!ref_ray_box(o, d, lo, hi, &tn, &tf)) continue;
            /* A's surface holds nothing outside its boxes, so casting it from
             * the terrain box finds what the first box's entry should. */
            if (uses_map) {
                ref[i] = ref_cast_map(&rt, &rm, o, d, map, bw, bh, p->tau, tn, NULL);
            } else {
                ref[i] = ref_cast(&rt, &rm, o, d, 0, tn, NULL);
            }
        }
    if (getenv("TB_DEBUG_PIX")) {
        int shown = 0;
        for (long i = 0; i < npix && shown < 6; i++)
            if (isfinite(ref[i]) && fabs(depth[i] - ref[i]) > 1e-3 * ref[i]) {
                shown++;
                double o[3], d[3];
                ref_pixel_ray(&rc, r->terrain.sx, r->terrain.sy, (int)(i % cam->w), (int)(i / cam->w), o, d);
                double tt = fmin(depth[i], ref[i]);
                printf("pix %ld dev %.6g ref %.6g  entry %.6g  at min: u %.3f v %.3f z %.3f  d %.3g %.3g %.3g\n", i,
                       depth[i], ref[i], boxes_method ? et[i] : 0, o[0] + tt * d[0], o[1] + tt * d[1],
                       o[2] + tt * d[2], d[0], d[1], d[2]);
            }
    }
    tl_depth_cmp c = tl_compare_depth(depth, ref, npix, 1e-4);
    ok &= tl_depth_ok(line, &c, 1e-4);
    free(depth);
    free(eb);
    free(et);
    free(leaves);
    free(rl);
    free(map);
    free(ref);
    free(grid);
    ref_mipmap_free(&rm);
    return ok;
}

/* A frame nobody reads the colour of (no_colour: no shade, shadow or AO
 * stage) allocates no surface buffer, 12 bytes a pixel; a colour frame then
 * does, and both give the same depth to the bit. */
static void check_surf_on_demand(tb_cl *cl)
{
    tb_dem dem;
    tl_dem_hills(&dem, 129, 129, 20, 0, 3);
    tb_renderer r;
    tb_error err = {0};
    CHECK(tb_renderer_init(&r, cl, &dem, 1, 1, 1, &err) == TB_OK);
    tb_camera cam = tl_camera_orbit(&dem, 1, 1, 1, 0, 25, 0.9, 160, 90);
    tb_render_params p = {.method = TB_METHOD_BOXES, .tau = 16, .lod_factor = 4, .sun = {0, 0, 1}, .no_colour = 1};
    tb_frame_stats st;
    size_t n = (size_t)cam.w * cam.h, per_dem, depth_frame, colour_frame;
    float *d0 = malloc(n * sizeof *d0), *d1 = malloc(n * sizeof *d1);
    CHECK(d0 && d1);
    CHECK(tb_renderer_frame(&r, &cam, &p, &st, &err) == TB_OK && tb_renderer_read(&r, NULL, d0, NULL, &err) == TB_OK);
    CHECK(r.raycast.surf == NULL);
    tb_renderer_device_bytes(&r, &per_dem, &depth_frame);
    p.no_colour = 0;
    CHECK(tb_renderer_frame(&r, &cam, &p, &st, &err) == TB_OK && tb_renderer_read(&r, NULL, d1, NULL, &err) == TB_OK);
    CHECK(r.raycast.surf != NULL);
    tb_renderer_device_bytes(&r, &per_dem, &colour_frame);
    CHECK_GE((double)(colour_frame - depth_frame), (double)(3 * n * sizeof(float))); /* surf, and the colour */
    CHECK(memcmp(d0, d1, n * sizeof *d0) == 0);
    free(d0);
    free(d1);
    tb_renderer_release(&r);
    tb_dem_free(&dem);
}

/* The column reach (raycast.h) of camera cam over r's terrain, from the
 * reference's pixel rays in double: the share of the pairs of vertically
 * neighbouring pixels, every 8th column and row, whose upper ray climbs
 * faster per horizontal world unit than the surface can change across
 * their lateral gap (docs/DESIGN.md, "The column bound"). */
static double ref_reach(const tb_renderer *r, const tb_camera *cam)
{
    ref_camera rc = tl_to_ref_camera(cam);
    const tb_terrain *t = &r->terrain;
    long ok = 0, n = 0;
    for (int py = 0; py + 1 < cam->h; py += 8)
        for (int px = 0; px < cam->w; px += 8) {
            double o[3], lo[3], hi[3];
            ref_pixel_ray(&rc, t->sx, t->sy, px, py + 1, o, lo);
            ref_pixel_ray(&rc, t->sx, t->sy, px, py, o, hi);
            double h1 = hypot(lo[0] * t->sx, lo[1] * t->sy), h2 = hypot(hi[0] * t->sx, hi[1] * t->sy);
            n++;
            if (h1 > 0 && h2 > 0)
                ok += hi[2] / h2 - lo[2] / h1 >
                      t->lip_u * fabs(hi[0] / h2 - lo[0] / h1) + t->lip_v * fabs(hi[1] / h2 - lo[1] / h1);
        }
    return (double)ok / n;
}

/* The terrain's neighbour differences against the decoded device grid; the
 * column reach against ref_reach, high for a level camera and low for one
 * looking steeply down, 0 with voids; and the choice of a level-0 cast,
 * whose cut doubles where the reach is full (renderer.h). */
static void check_column_reach(tb_cl *cl)
{
    tb_error err = {0};
    for (int voids = 0; voids < 2; voids++) {
        tb_dem dem;
        tl_dem_hills(&dem, 257, 257, 25, voids ? 13 : 0, 21);
        tb_renderer r;
        CHECK(tb_renderer_init(&r, cl, &dem, 1, 1, 1, &err) == TB_OK);
        if (voids) {
            CHECK(!isfinite(r.terrain.lip_u) && !isfinite(r.terrain.lip_v));
        } else {
            float *g = tl_device_grid(&dem, &r.terrain);
            double du = 0, dv = 0;
            for (int j = 0; j < dem.height; j++)
                for (int i = 0; i < dem.width; i++) {
                    double z = g[(size_t)j * dem.width + i];
                    if (i + 1 < dem.width) du = fmax(du, fabs(g[(size_t)j * dem.width + i + 1] - z));
                    if (j + 1 < dem.height) dv = fmax(dv, fabs(g[(size_t)(j + 1) * dem.width + i] - z));
                }
            free(g);
            CHECK(du > 0 && dv > 0);
            CHECK(r.terrain.lip_u >= du && r.terrain.lip_u <= du * (1 + 1e-5));
            CHECK(r.terrain.lip_v >= dv && r.terrain.lip_v <= dv * (1 + 1e-5));
        }
        double views[2][3] = {{35, 1, 0.5}, {250, 60, 0.4}};
        for (int v = 0; v < 2; v++) {
            tb_camera cam = tl_camera_orbit(&dem, 1, 1, 1, views[v][0], views[v][1], views[v][2], 240, 135);
            tb_view tv;
            CHECK(tb_camera_view(&cam, &tv, &err) == TB_OK);
            double reach = tb_raycast_column_reach(tv.f, tv.r, tv.u, tv.tany, cam.w, cam.h, &r.terrain);
            double want = voids ? 0 : ref_reach(&r, &cam);
            printf("column reach, %s, %s camera: %.4f (reference %.4f)\n", voids ? "voids" : "no voids",
                   v ? "steep" : "level", reach, want);
            CHECK(fabs(reach - want) <= 0.01);
            if (!voids) CHECK(v ? reach < TB_LOD_EXACT_REACH : reach >= TB_LOD_EXACT_REACH);
            /* The frame's own: at a cut of 0.6 times its coarse share, cast
             * at level 0 exactly where the reach doubles the cut, and the
             * reach measured; at a cut far below the share or above it, the
             * share decides alone and the reach is not measured. */
            tb_render_params p = {.method = TB_METHOD_BOXES, .tau = 16, .lod_factor = 4, .lod_exact_below = 1e-9,
                                  .march_step = 1, .sun = {0, 0, 1}};
            tb_frame_stats st;
            CHECK(tb_renderer_frame(&r, &cam, &p, &st, &err) == TB_OK);
            CHECK(st.coarse_share > 0 && st.coarse_share < 1);
            CHECK(st.column_reach == -1 && !st.level0_cast);
            double share = st.coarse_share;
            p.lod_exact_below = 0.6 * share;
            CHECK(tb_renderer_frame(&r, &cam, &p, &st, &err) == TB_OK);
            CHECK(st.coarse_share == share && st.column_reach == reach);
            CHECK_INT_EQ(st.level0_cast, st.column_reach >= TB_LOD_EXACT_REACH);
            p.lod_exact_below = fmin(1.5 * share, 1);
            CHECK(tb_renderer_frame(&r, &cam, &p, &st, &err) == TB_OK);
            CHECK(st.column_reach == -1 && st.level0_cast);
        }
        tb_renderer_release(&r);
        tb_dem_free(&dem);
    }
    CHECK(tb_renderer_level0_cast(0.1, 0.13, 0) && tb_renderer_level0_cast(0.2, 0.13, 1));
    CHECK(!tb_renderer_level0_cast(0.2, 0.13, 0.9) && !tb_renderer_level0_cast(0.3, 0.13, 1));
    CHECK(tb_renderer_level0_cast(0.99, 1, 1) && !tb_renderer_level0_cast(1, 1, 1) && !tb_renderer_level0_cast(1, 0.6, 1));
    /* the reach decides only between the cut and the doubled cut */
    CHECK(!tb_renderer_needs_reach(0.1, 0.13) && tb_renderer_needs_reach(0.13, 0.13) &&
          tb_renderer_needs_reach(0.2, 0.13) && !tb_renderer_needs_reach(0.26, 0.13));
    CHECK(tb_renderer_needs_reach(0.7, 0.6) && !tb_renderer_needs_reach(1, 0.6) && !tb_renderer_needs_reach(0.99, 1));
}

int main(void)
{
    tb_cl cl;
    tl_open_device(&cl);
    tb_error err = {0};
    int ok = 1;
    check_column_reach(&cl);
    struct { int w, h, voids; double amp, sx, sy, sz; const char *name; } dems[] = {
        {257, 257, 0, 25, 1, 1, 1, "hills 257^2"},
        {400, 233, 13, 20, 3, 2, 1.5, "hills 400x233 voids, anisotropic scale"},
        {131, 389, 0, 60, 1, 1, 1, "hills 131x389, steep"}};
    for (size_t k = 0; k < sizeof dems / sizeof dems[0]; k++) {
        tb_dem dem;
        tl_dem_hills(&dem, dems[k].w, dems[k].h, dems[k].amp, dems[k].voids, (unsigned)k + 10);
        tb_renderer r;
        CHECK(tb_renderer_init(&r, &cl, &dem, dems[k].sx, dems[k].sy, dems[k].sz, &err) == TB_OK);
        double views[][3] = {{0, 25, 0.9}, {35, 5, 0.5}, {250, 60, 0.4}, {120, 1, 0.1}};
        for (size_t v = 0; v < 4; v++) {
            tb_camera cam = tl_camera_orbit(&dem, dems[k].sx, dems[k].sy, dems[k].sz, views[v][0], views[v][1],
                                            views[v][2], 240, 135);
            char what[128];
            snprintf(what, sizeof what, "%s view %zu", dems[k].name, v);
            tb_render_params p = {.method = TB_METHOD_BOXES, .tau = 16, .lod_factor = 4, .sun = {0, 0, 1}};
            ok &= check_case(&r, &dem, &cam, &p, what);
            if (v == 1) { /* the leaves' own boxes only (--no-subboxes) */
                p.no_subboxes = 1;
                ok &= check_case(&r, &dem, &cam, &p, what);
                p.no_subboxes = 0;
            }
            p.no_lod = 1;
            ok &= check_case(&r, &dem, &cam, &p, what);
            p.method = TB_METHOD_PLAIN;
            ok &= check_case(&r, &dem, &cam, &p, what);
            p.method = TB_METHOD_MAXMIP;
            ok &= check_case(&r, &dem, &cam, &p, what);
            p.no_lod = 0;
            ok &= check_case(&r, &dem, &cam, &p, what);
            /* tau 1: the split reads mipmap level 0, which the renderer builds
             * for it on demand (C here; test-split checks A's leaves at tau 1:
             * A's first-box brute force over tau-1 leaves is too slow under the
             * sanitizers). */
            if (k == 0 && v == 1) {
                p.tau = 1;
                ok &= check_case(&r, &dem, &cam, &p, what);
            }
        }
        tb_renderer_release(&r);
        tb_dem_free(&dem);
    }
    check_surf_on_demand(&cl);
    tb_cl_close(&cl);
    CHECK(ok);
    return 0;
}
