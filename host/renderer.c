#define _POSIX_C_SOURCE 200809L
#include "renderer.h"

#include <string.h>
#include <time.h>

static const char *STAGE = "render";

const char *tb_method_name(tb_method m)
{
    return m == TB_METHOD_PLAIN ? "plain" : "boxes";
}

static double now_ms(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec * 1e3 + ts.tv_nsec * 1e-6;
}

tb_status tb_renderer_init(tb_renderer *r, tb_cl *cl, const tb_dem *dem, double sx, double sy, double sz,
                           tb_error *err)
{
    memset(r, 0, sizeof *r);
    r->cl = cl;
    tb_status s = tb_terrain_upload(cl, dem, sx, sy, sz, &r->terrain, err);
    if (!s) s = tb_mipmap_build(cl, &r->terrain, &r->mip, &r->mipmap_ms, err);
    if (!s) s = tb_scan_init(cl, &r->scan, err);
    if (!s) s = tb_split_init(cl, &r->split, err);
    if (!s) s = tb_raster_init(cl, &r->raster, err);
    if (!s) s = tb_raycast_init(cl, &r->raycast, err);
    if (s) tb_renderer_release(r);
    return s;
}

tb_status tb_renderer_frame(tb_renderer *r, const tb_camera *cam, const tb_render_params *p, tb_frame_stats *st,
                            tb_error *err)
{
    memset(st, 0, sizeof *st);
    tb_view view;
    tb_status s = tb_camera_view(cam, &view, err);
    if (s) return s;
    tb_split_params sp = {.w = cam->w, .h = cam->h, .tau = p->tau, .lod_factor = p->lod_factor, .no_lod = p->no_lod};
    tb_camera_pack(cam, &view, r->terrain.sx, r->terrain.sy, &sp.cam, &sp.proj);
    r->w = cam->w;
    r->h = cam->h;

    double t0 = now_ms();
    if (p->method == TB_METHOD_BOXES) {
        s = tb_split_run(r->cl, &r->split, &r->scan, &r->terrain, &r->mip, &sp, &st->split_ms, err);
        if (!s) s = tb_raster_run(r->cl, &r->raster, &r->scan, r->split.boxes, r->split.nboxes, &sp.cam, &sp.proj,
                                  cam->w, cam->h, &st->raster_ms, err);
        tb_raycast_start from = {r->raster.entry_box, r->raster.entry_t, r->split.levelmap, r->split.map_w,
                                 r->split.ltau};
        if (!s) s = tb_raycast_run(r->cl, &r->raycast, TB_START_BOXES, &r->terrain, &sp.cam, cam->w, cam->h, &from,
                                   p->sun, &st->raycast_ms, err);
        st->boxes = r->split.nboxes;
        st->binned = r->raster.binned;
        st->split_passes = r->split.passes;
    } else {
        s = tb_raycast_run(r->cl, &r->raycast, TB_START_ROOT, &r->terrain, &sp.cam, cam->w, cam->h, NULL, p->sun,
                           &st->raycast_ms, err);
    }
    tb_status fs = tb_cl_finish(r->cl, STAGE, s ? NULL : err);
    st->frame_ms = now_ms() - t0;
    return s ? s : fs;
}

tb_status tb_renderer_read(tb_renderer *r, uint8_t *rgba, float *depth, uint32_t *steps, tb_error *err)
{
    size_t npix = (size_t)r->w * r->h;
    cl_command_queue q = r->cl->queue;
    if (rgba) TB_CL_TRY(clEnqueueReadBuffer(q, r->raycast.colour, CL_TRUE, 0, npix * 4, rgba, 0, NULL, NULL), STAGE, err);
    if (depth)
        TB_CL_TRY(clEnqueueReadBuffer(q, r->raycast.depth, CL_TRUE, 0, npix * sizeof(float), depth, 0, NULL, NULL),
                  STAGE, err);
    if (steps)
        TB_CL_TRY(clEnqueueReadBuffer(q, r->raycast.steps, CL_TRUE, 0, npix * sizeof(uint32_t), steps, 0, NULL, NULL),
                  STAGE, err);
    return TB_OK;
fail:
    return TB_ECL;
}

void tb_renderer_release(tb_renderer *r)
{
    tb_raycast_release(&r->raycast);
    tb_raster_release(&r->raster);
    tb_split_release(&r->split);
    tb_scan_release(&r->scan);
    tb_mipmap_release(&r->mip);
    tb_terrain_release(&r->terrain);
}
