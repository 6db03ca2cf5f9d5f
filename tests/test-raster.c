/* The tiled rasterizer's first box per pixel equals a brute-force loop of
 * the reference slab test over every box of the frame, in double: every
 * pixel's box is entered at the device's entry distance and no box is
 * entered before it, and every pixel whose ray enters a box gets one (so the
 * covered pixels are the brute force's, > 0 where the view shows terrain).
 * Only a ray within float32's reach of a box's silhouette (tl_entry_slack)
 * may be decided either way. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "test.h"
#include "testlib.h"

/* What the frame's boxes are, in the reference's frame: grid space, world z
 * (the device's boxes are in the device frame, heights from zref). */
typedef struct box_set {
    long n;
    double (*lo)[3], (*hi)[3];
    int *m; /* the cast level (the device box's s3) */
} box_set;

static box_set read_boxes(tb_renderer *r)
{
    box_set bs = {r->split.nboxes, NULL, NULL, NULL};
    size_t n = (size_t)(bs.n ? bs.n : 1);
    float (*raw)[8] = malloc(n * sizeof *raw); /* float8 each; malloc does not align cl_float8 */
    bs.lo = malloc(n * sizeof *bs.lo);
    bs.hi = malloc(n * sizeof *bs.hi);
    bs.m = malloc(n * sizeof *bs.m);
    CHECK(raw && bs.lo && bs.hi && bs.m);
    if (bs.n)
        CHECK(clEnqueueReadBuffer(r->cl->queue, r->split.boxes, CL_TRUE, 0, (size_t)bs.n * sizeof *raw, raw, 0, NULL,
                                  NULL) == CL_SUCCESS);
    double zref = r->terrain.zref;
    for (long b = 0; b < bs.n; b++) {
        for (int a = 0; a < 3; a++) {
            bs.lo[b][a] = raw[b][a] + (a == 2 ? zref : 0);
            bs.hi[b][a] = raw[b][4 + a] + (a == 2 ? zref : 0);
        }
        bs.m[b] = (int)raw[b][3];
    }
    free(raw);
    return bs;
}

static void read_entries(tb_renderer *r, long npix, cl_int *eb, cl_float *et)
{
    CHECK(clEnqueueReadBuffer(r->cl->queue, r->raster.entry_box, CL_TRUE, 0, (size_t)npix * sizeof *eb, eb, 0, NULL,
                              NULL) == CL_SUCCESS);
    CHECK(clEnqueueReadBuffer(r->cl->queue, r->raster.entry_t, CL_TRUE, 0, (size_t)npix * sizeof *et, et, 0, NULL,
                              NULL) == CL_SUCCESS);
}

/* expect_cover: the view shows terrain, so some pixel must get a box. */
static void check_case(tb_renderer *r, const tb_camera *cam, int tau, double lodf, int no_lod, int expect_cover,
                       const char *what)
{
    tb_error err = {0};
    tb_split_params sp;
    tl_split(r, cam, tau, lodf, no_lod, &sp);
    double ms = 0;
    double share = -1;
    size_t entered = 0;
    if (tb_raster_run(r->cl, &r->raster, &r->scan, r->split.boxes, r->split.nboxes, sp.frame, cam->w, cam->h, !no_lod,
                      &ms, &err) ||
        tb_cl_finish(r->cl, "raster", &err) ||
        (!no_lod && tb_raster_coarse_share(r->cl, &r->raster, cam->w, cam->h, &share, &entered, &err))) {
        fprintf(stderr, "%s: %s\n", what, err.msg);
        exit(1);
    }
    long npix = (long)cam->w * cam->h;
    box_set bs = read_boxes(r);
    cl_int *eb = malloc((size_t)npix * sizeof *eb);
    cl_float *et = malloc((size_t)npix * sizeof *et);
    CHECK(eb && et);
    read_entries(r, npix, eb, et);
    ref_camera rc = tl_to_ref_camera(cam);
    tb_frame_consts fc = tl_read_view(r);
    double zref = r->terrain.zref;
    const double tlo[3] = {0, 0, r->terrain.zmin + zref};
    const double thi[3] = {r->terrain.W - 1, r->terrain.H - 1, r->terrain.zmax + zref};
    tl_entry_slack slack = tl_entry_slack_for(&rc, r->terrain.sx, r->terrain.sy, tlo, thi);
    /* covered: pixels the device gave a box; brute: those whose ray enters a
     * box in the exact double test; grazing: those within delta of a box's
     * silhouette, where float32 may decide either way. */
    long covered = 0, brute = 0, grazing = 0, bad = 0;
    for (int py = 0; py < cam->h; py++)
        for (int px = 0; px < cam->w; px++) {
            double o[3], d[3];
            ref_pixel_ray(&rc, r->terrain.sx, r->terrain.sy, px, py, o, d);
            tl_first_entry e = tl_first_entry_find(o, d, (const double (*)[3])bs.lo, (const double (*)[3])bs.hi, bs.n,
                                                   &slack);
            long p = (long)py * cam->w + px;
            int b = eb[p];
            covered += b >= 0;
            brute += isfinite(e.t) != 0;
            grazing += isfinite(e.t_grown) && isinf(e.t_shrunk);
            double t = et[p] + tl_ray_start(&fc, cam, px, py);
            tl_entry_verdict v = b < -1 || b >= bs.n ? TL_ENTRY_WRONG
                                 : tl_entry_judge(&e, o, d, b >= 0 ? bs.lo[b] : NULL, b >= 0 ? bs.hi[b] : NULL, t,
                                                  &slack);
            if (v != TL_ENTRY_OK && bad++ < 5)
                fprintf(stderr, "  pixel (%d,%d): device box %d t %.9g, brute force t %.9g (grown %.9g shrunk %.9g): %s\n",
                        px, py, b, t, e.t, e.t_grown, e.t_shrunk, tl_entry_verdict_name(v));
        }
    printf("%-30s tau %2d %-6s boxes %5ld covered %5ld brute force %5ld (grazing %ld) of %ld, wrong %ld\n", what, tau,
           no_lod ? "no-lod" : "", bs.n, covered, brute, grazing, npix, bad);
    if (!no_lod) {
        /* The level counts (renderer.c's measure of how much the frame
         * coarsens) against the device's own entries: every
         * TB_RASTER_COUNT_ROWS-th row's pixels that got a box, and of them
         * those whose box is cast at a coarse level. */
        size_t in = 0, coarse = 0;
        for (int py = 0; py < cam->h; py += TB_RASTER_COUNT_ROWS)
            for (int px = 0; px < cam->w; px++) {
                int b = eb[(long)py * cam->w + px];
                in += b >= 0;
                coarse += b >= 0 && b < bs.n && bs.m[b] > 0;
            }
        double want = in ? (double)coarse / (double)in : 0;
        printf("%-30s level counts: %zu of %zu entering pixels coarse (device: share %.6f of %zu)\n", what, coarse, in,
               share, entered);
        CHECK(entered == in);
        CHECK(share == want);
    }
    /* Every pixel's box and entry within float32 of the brute force: no lost,
     * spurious, wrong or late entry anywhere. */
    CHECK_INT_EQ(bad, 0);
    /* So the coverage equals the brute force's but for grazing pixels. */
    CHECK_LE(labs(covered - brute), grazing);
    if (expect_cover) {
        CHECK(brute > 0);
        CHECK(covered > 0);
    } else {
        CHECK_INT_EQ(brute, 0);
        CHECK_INT_EQ(covered, 0);
    }
    free(bs.lo);
    free(bs.hi);
    free(bs.m);
    free(eb);
    free(et);
}

int main(void)
{
    tb_cl cl;
    tl_open_device(&cl);
    tb_error err = {0};
    tb_dem dem;
    tl_dem_hills(&dem, 700, 433, 30, 0, 5);
    tb_renderer r;
    CHECK(tb_renderer_init(&r, &cl, &dem, 1, 1, 1, &err) == TB_OK);
    struct { double az, el, dist; int w, h; const char *what; } views[] = {
        {0, 25, 0.9, 320, 180, "oblique"}, {40, 4, 0.5, 320, 180, "low, towards the horizon"},
        {180, 80, 0.6, 200, 200, "nearly straight down"}, {90, 2, 0.08, 256, 144, "near the ground"},
        {0, 25, 0.9, 7, 3, "7x3 image"}, {0, 25, 0.9, 1, 1, "1x1 image"}};
    for (size_t v = 0; v < sizeof views / sizeof views[0]; v++) {
        tb_camera cam = tl_camera_orbit(&dem, 1, 1, 1, views[v].az, views[v].el, views[v].dist, views[v].w, views[v].h);
        check_case(&r, &cam, 16, 4, 0, 1, views[v].what);
        check_case(&r, &cam, 8, 2, 0, 1, views[v].what);
        check_case(&r, &cam, 16, 4, 1, 1, views[v].what);
    }
    /* The eye over the terrain, among the boxes: those under, beside and
     * behind it reach through its plane, and their rectangles are bounded by
     * their corners in front on the sides of the eye they lie on
     * (tb_box_pixels), the screen's edges on the others. Most eyes are just
     * above the highest sample (X = c, Y = H - 1 - r, SCENE.md), so that the
     * lower rows' rays enter the box under the eye and its neighbours. */
    long top = 0;
    for (long i = 0; i < (long)dem.width * dem.height; i++)
        if (dem.h[i] > dem.h[top]) top = i;
    double tx = (double)(top % dem.width), ty = (double)(dem.height - 1 - top / dem.width), zt = dem.max;
    struct { double eye[3], at[3]; double fov; const char *what; } over[] = {
        {{tx - 0.3, ty + 0.2, zt + 0.5}, {tx + 300, ty + 40, zt}, 90, "above the highest sample, level"},
        {{tx + 0.4, ty - 0.3, zt + 0.5}, {tx - 200, ty - 260, zt - 5}, 90, "above the highest sample, back"},
        {{tx, ty, zt + 0.25}, {tx, ty + 300, zt - 20}, 100, "above the highest sample, along y"},
        {{tx + 0.1, ty + 0.1, zt + 2}, {tx + 40, ty + 30, zt - 40}, 60, "above the highest sample, down"},
        {{350, 216, zt + 3}, {650, 300, zt}, 60, "over the terrain, level"}};
    for (size_t v = 0; v < sizeof over / sizeof over[0]; v++) {
        tb_camera cam = {.fov = over[v].fov, .w = 256, .h = 144, .up = {0, 0, 1}};
        memcpy(cam.eye, over[v].eye, sizeof cam.eye);
        memcpy(cam.at, over[v].at, sizeof cam.at);
        check_case(&r, &cam, 16, 4, 0, 1, over[v].what);
        check_case(&r, &cam, 8, 2, 0, 1, over[v].what);
        check_case(&r, &cam, 16, 4, 1, 1, over[v].what);
    }
    /* A rows' list too small for the frame (it keeps its size from frame to
     * frame): the pass is void and runs again with room, the same result. */
    for (int no_lod = 0; no_lod < 2; no_lod++) {
        tb_camera low = tl_camera_orbit(&dem, 1, 1, 1, 40, 4, 0.5, 320, 180);
        clReleaseMemObject(r.raster.row_list);
        r.raster.row_list = NULL;
        r.raster.row_list_cap = 0;
        CHECK(tb_cl_reserve(&cl, &r.raster.row_list, &r.raster.row_list_cap, 3 * sizeof(cl_ulong), "test", &err) ==
              TB_OK);
        size_t small = r.raster.row_list_cap;
        check_case(&r, &low, 16, 4, no_lod, 1, no_lod ? "rows' list too small, no-lod" : "rows' list too small");
        CHECK(r.raster.row_list_cap > small);
    }
    /* Straight down with an axis-aligned basis: zero direction components. */
    tb_camera down = {.eye = {350, 216, 500}, .at = {350, 216, 0}, .up = {0, 1, 0}, .fov = 60, .w = 160, .h = 160};
    check_case(&r, &down, 16, 4, 0, 1, "straight down, axis-aligned");
    /* Looking away from the terrain: no box, no pixel covered. */
    tb_camera away = tl_camera_orbit(&dem, 1, 1, 1, 0, 25, 0.9, 320, 180);
    for (int i = 0; i < 3; i++) away.at[i] = 2 * away.eye[i] - away.at[i];
    check_case(&r, &away, 16, 4, 0, 0, "looking away");
    tb_renderer_release(&r);
    tb_dem_free(&dem);
    tb_cl_close(&cl);
    return 0;
}
