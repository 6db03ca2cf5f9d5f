/* The ray-cast kernel's depth against the double-precision reference cast
 * from the same start (for method A the pixel's first box, each region at the
 * level of its leaf; for B the terrain box at level 0): relative error <= 1e-4
 * on >= 99.9% of hit pixels, identical hit/miss on >= 99.9%. Method A's level
 * map must equal the one the reference builds from the same leaves. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "test.h"
#include "testlib.h"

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
    tb_frame_consts fc = tl_read_view(r);
    double lo[3] = {0, 0, rm.zmin}, hi[3] = {dem->width - 1, dem->height - 1, rm.zmax};
    for (int py = 0; py < cam->h; py++)
        for (int px = 0; px < cam->w; px++) {
            long i = (long)py * cam->w + px;
            double o[3], d[3], tn, tf;
            ref_pixel_ray(&rc, r->terrain.sx, r->terrain.sy, px, py, o, d);
            ref[i] = INFINITY;
            if (!ref_ray_box(o, d, lo, hi, &tn, &tf)) continue;
            if (boxes_method) {
                if (eb[i] < 0) continue;
                ref[i] = ref_cast_map(&rt, &rm, o, d, map, bw, bh, p->tau,
                                      fmax(et[i] + tl_ray_start(&fc, cam, px, py), tn), NULL);
            } else if (uses_map) {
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
    char line[160];
    snprintf(line, sizeof line, "%s [%s%s]", what, tb_method_name(p->method), p->no_lod ? " no-lod" : "");
    int ok = tl_depth_ok(line, &c, 1e-4);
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

int main(void)
{
    tb_cl cl;
    tl_open_device(&cl);
    tb_error err = {0};
    int ok = 1;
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
            p.no_lod = 1;
            ok &= check_case(&r, &dem, &cam, &p, what);
            p.method = TB_METHOD_PLAIN;
            ok &= check_case(&r, &dem, &cam, &p, what);
            p.method = TB_METHOD_MAXMIP;
            ok &= check_case(&r, &dem, &cam, &p, what);
            p.no_lod = 0;
            ok &= check_case(&r, &dem, &cam, &p, what);
        }
        tb_renderer_release(&r);
        tb_dem_free(&dem);
    }
    tb_cl_close(&cl);
    CHECK(ok);
    return 0;
}
