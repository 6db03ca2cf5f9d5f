/* The device split loop yields the same leaf set as the reference's
 * recursive traversal with the same rule, for several cameras, tau and LOD
 * settings. A mismatch is accepted only where the reference saw a decision
 * within 1e-4 (relative) of its threshold, where float and double may
 * legitimately differ. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "test.h"
#include "testlib.h"

typedef struct leaf { int k, i, j, m; double margin; } leaf;

static int cmp_leaf(const void *a, const void *b)
{
    const leaf *x = a, *y = b;
    if (x->k != y->k) return x->k - y->k;
    if (x->j != y->j) return x->j - y->j;
    return x->i - y->i;
}

static int overlaps(const leaf *a, const leaf *b)
{
    long a0 = (long)a->i << a->k, a1 = (long)(a->i + 1) << a->k, b0 = (long)b->i << b->k, b1 = (long)(b->i + 1) << b->k;
    long c0 = (long)a->j << a->k, c1 = (long)(a->j + 1) << a->k, d0 = (long)b->j << b->k, d1 = (long)(b->j + 1) << b->k;
    return a0 < b1 && b0 < a1 && c0 < d1 && d0 < c1;
}

static void check_case(tb_renderer *r, const tb_dem *dem, const tb_camera *cam, int tau, double lodf, int no_lod,
                       const char *what)
{
    tl_split(r, cam, tau, lodf, no_lod, NULL);
    long nd = r->split.nboxes;
    cl_int4 *dl = malloc((size_t)(nd ? nd : 1) * sizeof *dl);
    CHECK(dl != NULL);
    if (nd)
        CHECK(clEnqueueReadBuffer(r->cl->queue, r->split.leaves, CL_TRUE, 0, (size_t)nd * sizeof *dl, dl, 0, NULL,
                                  NULL) == CL_SUCCESS);
    leaf *D = malloc((size_t)(nd ? nd : 1) * sizeof *D);
    for (long i = 0; i < nd; i++) D[i] = (leaf){dl[i].s[0], dl[i].s[1], dl[i].s[2], dl[i].s[3], 0};

    float *grid = tl_grid(dem, r->terrain.sz, 0);
    ref_terrain rt = {dem->width, dem->height, grid, r->terrain.sx, r->terrain.sy};
    ref_mipmap rm;
    CHECK(ref_mipmap_build(&rt, &rm) == 0);
    ref_camera rc = tl_to_ref_camera(cam);
    ref_leaf *rl = NULL;
    ref_leaf *rdrop = NULL;
    long ndrop = 0;
    long nr = ref_split_ex(&rt, &rm, &rc, tau, lodf, no_lod, &rl, &rdrop, &ndrop);
    CHECK(nr >= 0);
    leaf *R = malloc((size_t)(nr ? nr : 1) * sizeof *R);
    for (long i = 0; i < nr; i++) R[i] = (leaf){rl[i].k, rl[i].i, rl[i].j, rl[i].m, rl[i].margin};

    qsort(D, (size_t)nd, sizeof *D, cmp_leaf);
    qsort(R, (size_t)nr, sizeof *R, cmp_leaf);
    long only_d = 0, only_r = 0, unexplained = 0;
    for (long i = 0; i < nr; i++) {
        leaf *hit = bsearch(&R[i], D, (size_t)nd, sizeof *D, cmp_leaf);
        if (hit) {
            CHECK_INT_EQ(hit->m, R[i].m);
            continue;
        }
        only_r++;
        if (R[i].margin >= 1e-4) {
            fprintf(stderr, "  reference leaf (%d,%d,%d) margin %.3g missing on the device\n", R[i].k, R[i].i, R[i].j,
                    R[i].margin);
            unexplained++;
        }
    }
    for (long i = 0; i < nd; i++) {
        if (bsearch(&D[i], R, (size_t)nr, sizeof *R, cmp_leaf)) continue;
        only_d++;
        /* Explained if a reference leaf over the same cells was decided at a small margin. */
        int ok = 0;
        for (long j = 0; j < nr && !ok; j++) ok = overlaps(&D[i], &R[j]) && R[j].margin < 1e-4;
        for (long j = 0; j < ndrop && !ok; j++) {
            leaf dn = {rdrop[j].k, rdrop[j].i, rdrop[j].j, -1, rdrop[j].margin};
            ok = overlaps(&D[i], &dn) && dn.margin < 1e-4;
        }
        if (!ok) {
            fprintf(stderr, "  device leaf (%d,%d,%d) not in the reference\n", D[i].k, D[i].i, D[i].j);
            unexplained++;
        }
    }
    printf("%-40s tau %3d lod %-4g %-6s leaves device %6ld reference %6ld, only device %ld, only ref %ld\n", what,
           tau, lodf, no_lod ? "no-lod" : "", nd, nr, only_d, only_r);
    CHECK_INT_EQ(unexplained, 0);
    free(dl);
    free(D);
    free(R);
    free(rl);
    free(rdrop);
    free(grid);
    ref_mipmap_free(&rm);
}

static void run_dem(tb_cl *cl, const tb_dem *dem, double sx, double sy, double sz, const char *name)
{
    tb_error err = {0};
    tb_renderer r;
    if (tb_renderer_init(&r, cl, dem, sx, sy, sz, &err)) {
        fprintf(stderr, "%s\n", err.msg);
        exit(1);
    }
    struct { double az, el, dist; const char *what; } views[] = {
        {0, 25, 0.9, "oblique, whole DEM"}, {30, 4, 0.6, "low, towards the horizon"},
        {200, 70, 0.5, "high, steep"}, {90, 1, 0.05, "near the ground, inside the footprint"}};
    char what[128];
    for (size_t v = 0; v < sizeof views / sizeof views[0]; v++) {
        tb_camera cam = tl_camera_orbit(dem, sx, sy, sz, views[v].az, views[v].el, views[v].dist, 320, 180);
        snprintf(what, sizeof what, "%s: %s", name, views[v].what);
        check_case(&r, dem, &cam, 16, 4, 0, what);
        check_case(&r, dem, &cam, 4, 1, 0, what);
        check_case(&r, dem, &cam, 32, 16, 0, what);
        check_case(&r, dem, &cam, 16, 4, 1, what);
    }
    /* Looking away from the terrain: nothing survives the frustum. */
    tb_camera away = tl_camera_orbit(dem, sx, sy, sz, 0, 25, 1.0, 320, 180);
    for (int i = 0; i < 3; i++) away.at[i] = 2 * away.eye[i] - away.at[i];
    snprintf(what, sizeof what, "%s: looking away", name);
    check_case(&r, dem, &away, 16, 4, 0, what);
    CHECK_INT_EQ(r.split.nboxes, 0);
    tb_renderer_release(&r);
}

int main(void)
{
    tb_cl cl;
    tl_open_device(&cl);
    tb_dem dem;
    tl_dem_hills(&dem, 513, 385, 40, 0, 1);
    run_dem(&cl, &dem, 1, 1, 1, "hills 513x385");
    tb_dem_free(&dem);
    tl_dem_hills(&dem, 301, 457, 30, 11, 2);
    run_dem(&cl, &dem, 2, 1.5, 1, "hills 301x457 voids");
    tb_dem_free(&dem);
    if (tl_dem_shared(&dem, "puget_sound/ps_height_1k.png")) {
        run_dem(&cl, &dem, 160, 160, 0.1, "ps_height_1k.png");
        tb_dem_free(&dem);
    }
    tb_cl_close(&cl);
    return 0;
}
