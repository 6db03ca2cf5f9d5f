#define _POSIX_C_SOURCE 200809L
#include "renderer.h"
#include "clock.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

_Static_assert(TB_SUBBOX_MIN_LEVEL >= TB_PYRAMID_MIP_FIRST, "split.h's child boxes read mipmap levels a pyramid stores");

static const char *STAGE = "render";

_Static_assert((int)TB_METHOD_BOXES == (int)TB_WALK_BOXES && (int)TB_METHOD_PLAIN == (int)TB_WALK_PLAIN &&
                   (int)TB_METHOD_MAXMIP == (int)TB_WALK_MAXMIP && (int)TB_METHOD_MARCH == (int)TB_WALK_MARCH,
               "methods and ray-cast walks are numbered alike");

static const char *const METHOD_NAMES[TB_METHOD_COUNT] = {"boxes", "plain", "maxmip", "march"};

const char *tb_method_name(tb_method m)
{
    return m < TB_METHOD_COUNT ? METHOD_NAMES[m] : "unknown";
}

tb_method tb_method_from_name(const char *name)
{
    for (int m = 0; m < TB_METHOD_COUNT; m++)
        if (strcmp(name, METHOD_NAMES[m]) == 0) return (tb_method)m;
    return TB_METHOD_COUNT;
}

tb_status tb_renderer_init(tb_renderer *r, tb_cl *cl, const tb_dem *dem, double sx, double sy, double sz,
                           tb_error *err)
{
    return tb_renderer_init_with(r, cl, dem, sx, sy, sz, NULL, err);
}

tb_renderer_opts tb_renderer_opts_of(const tb_render_params *p)
{
    return (tb_renderer_opts){.shade = &p->shade, .heights = p->heights, .pool_bytes = p->pool_bytes};
}

/* What a tile pool cannot serve yet: these stages read the heights in one buffer. */
static tb_status pool_refusals(const tb_renderer_opts *o, tb_error *err)
{
    const tb_shade_opts *shade = o->shade;
    if (o->pool_bytes && shade && shade->shadows) /* the shadow walk reads the heights in one buffer */
        return tb_fail(err, TB_EUSAGE, "%s: shadows are not cast through a tile pool (yet): no --shadows with --tile-pool",
                       STAGE);
    if (o->pool_bytes && shade && shade->ao_rays > 0) /* the AO walk, as the shadow walk */
        return tb_fail(err, TB_EUSAGE, "%s: ambient occlusion is not cast through a tile pool (yet): no --ao with --tile-pool",
                       STAGE);
    if (o->pool_bytes && (!shade || shade->shading == TB_SHADING_SMOOTH)) /* it reads the heights in one buffer */
        return tb_fail(err, TB_EUSAGE, "%s: smooth shading reads the heights in one buffer: flat shading with a tile pool",
                       STAGE);
    return TB_OK;
}

/* The stages after the heights and the mipmap; releases r on failure. */
static tb_status init_stages(tb_renderer *r, tb_cl *cl, const tb_shade_opts *shade, tb_error *err)
{
    tb_status s = tb_scan_init(cl, &r->scan, err);
    if (!s) s = tb_split_init(cl, &r->terrain, &r->split, err);
    if (!s) s = tb_raster_init(cl, &r->raster, err);
    if (!s) s = tb_raycast_init(cl, &r->raycast, err);
    if (!s) s = tb_shade_init(cl, &r->shade, &r->terrain, shade, err);
    if (!s && shade && shade->shadows) s = tb_shadow_init(cl, &r->shadow, &r->terrain, err);
    if (!s && shade && shade->ao_rays > 0) s = tb_ao_init(cl, &r->ao, &r->terrain, shade->ao_rays, shade->ao_radius, err);
    if (!s) s = tb_cl_buffer(cl, CL_MEM_READ_ONLY, sizeof(tb_frame_consts), NULL, &r->frame, STAGE, err);
    if (s) tb_renderer_release(r);
    return s;
}

tb_status tb_renderer_init_with(tb_renderer *r, tb_cl *cl, const tb_dem *dem, double sx, double sy, double sz,
                                const tb_renderer_opts *o, tb_error *err)
{
    memset(r, 0, sizeof *r);
    r->cl = cl;
    tb_renderer_opts def = {0};
    if (!o) o = &def;
    tb_status s = pool_refusals(o, err);
    if (s) return s;
    /* With a pool, the mipmap is built from the heights in one buffer, which
     * then goes: the frames read the pool, cut from the same encoded samples.
     * (A DEM that is never held whole comes from a pyramid file instead:
     * tb_renderer_init_pyramid.) */
    void *src = NULL;
    s = tb_terrain_upload_keep(cl, dem, sx, sy, sz, o->heights, &r->terrain, o->pool_bytes ? &src : NULL, err);
    if (!s) s = tb_mipmap_build(cl, &r->terrain, 0, &r->mip, &r->mipmap_ms, err);
    if (s) free(src);
    if (!s && o->pool_bytes) {
        s = tb_tilepool_init(cl, &r->terrain, src, r->mip.nlevels, o->pool_bytes, &r->tiles, err);
        if (!s) {
            r->paged = 1;
            tb_terrain_release(&r->terrain);
        }
    }
    if (s) {
        tb_renderer_release(r);
        return s;
    }
    return init_stages(r, cl, o->shade, err);
}

tb_status tb_renderer_init_pyramid(tb_renderer *r, tb_cl *cl, tb_pyramid *p, double sx, double sy, double sz,
                                   const tb_renderer_opts *o, tb_error *err)
{
    memset(r, 0, sizeof *r);
    r->cl = cl;
    if (!o || !o->pool_bytes)
        return tb_fail(err, TB_EUSAGE, "%s: %s is read tile by tile through a tile pool: give it one (--tile-pool)",
                       STAGE, p->path);
    tb_status s = pool_refusals(o, err);
    if (s) return s;
    double t0 = tb_now_ms();
    const tb_dem *m = &p->meta;
    int any = !isnan(m->min);
    tb_terrain_stats st = {.W = p->width, .H = p->height, .integral = p->integral, .hmin = any ? m->min : INFINITY,
                           .hmax = any ? m->max : -INFINITY, .median = p->median, .novoid = m->nodata_count == 0,
                           .lip_u = p->lip_u, .lip_v = p->lip_v};
    tb_terrain_describe(&st, sx, sy, sz, o->heights, &r->terrain);
    /* Slice by slice, each one's pages of the file dropped once on the
     * device (and once checked, tb_pyramid_mip_get), so that no more than a
     * slice is resident at a time: a whole level took 1 GiB of resident
     * memory at 65537^2 (bench/RESULTS.md). */
    s = tb_mipmap_alloc_levels(cl, &r->terrain, p->mip_levels, p->mip_first, p->mip_cw, p->mip_ch, &r->mip, err);
    for (int k = p->mip_first; k < p->mip_levels && !s; k++) {
        const float *raw;
        size_t n = (size_t)p->mip_cw[k] * p->mip_ch[k];
        s = tb_pyramid_mip_get(p, k, &raw, err);
        for (size_t at = 0; at < n && !s; at += p->mip_slice) {
            size_t m = n - at < p->mip_slice ? n - at : p->mip_slice;
            s = tb_mipmap_write_level(cl, &r->mip, &r->terrain, k, raw + at, at, m, err);
            tb_pyramid_mip_drop_range(p, k, at, m);
        }
        tb_pyramid_mip_drop(p, k);
    }
    r->mipmap_ms = tb_now_ms() - t0; /* read and encoded on the host */
    if (!s) s = tb_tilepool_init_pyramid(cl, &r->terrain, p, r->mip.nlevels, o->pool_bytes, &r->tiles, err);
    if (s) {
        tb_renderer_release(r);
        return s;
    }
    r->paged = 1;
    return init_stages(r, cl, o->shade, err);
}

tb_status tb_renderer_view(tb_renderer *r, const tb_camera *cam, const double sun[3], tb_error *err)
{
    tb_view view;
    tb_status s = tb_camera_view(cam, &view, err);
    if (s) return s;
    const tb_terrain *t = &r->terrain;
    int empty = isnan(t->zmin);
    double lo[3] = {0, 0, empty ? 1 : t->zmin + t->zref};
    double hi[3] = {(t->W - 1) * t->sx, (t->H - 1) * t->sy, empty ? 0 : t->zmax + t->zref};
    tb_frame_consts fc;
    tb_camera_pack(cam, &view, t->sx, t->sy, lo, hi, t->zref, sun, &fc);
    /* Blocking: fc lives on this stack. 192 bytes, once a frame. */
    TB_CL_TRY(clEnqueueWriteBuffer(r->cl->queue, r->frame, CL_TRUE, 0, sizeof fc, &fc, 0, NULL, NULL), STAGE, err);
    r->w = cam->w;
    r->h = cam->h;
    return TB_OK;
fail:
    return TB_ECL;
}

tb_status tb_renderer_mipmap_for(tb_renderer *r, int tau, tb_error *err)
{
    /* Only a split at tau = 1 reads mipmap level 0: built then, once. */
    if (tau > 1 || r->mip.first == 0) return TB_OK;
    if (r->paged) /* the heights' buffer, which level 0 is built from, is gone */
        return tb_fail(err, TB_EUSAGE, "%s: tau 1 reads mipmap level 0, which a tile pool's mipmap does not store", STAGE);
    tb_mipmap_release(&r->mip);
    return tb_mipmap_build(r->cl, &r->terrain, 1, &r->mip, &r->mipmap_ms, err);
}

/* Makes the tiles the split's leaves read resident, for the ray cast. */
/* Makes the tiles the frame reads resident: each leaf's at its cast level,
 * or at level 0 where the frame is cast there (level0, a LOD frame cast at
 * level 0, st->level0_cast). Level 0's tiles under coarse leaves can be
 * many more than their own: where they do not fit the pool, the frame keeps
 * its LOD, which a pool sized for it holds, instead of failing. */
static tb_status tiles_for_frame(tb_renderer *r, tb_raycast_inputs *in, int level0, tb_frame_stats *st,
                                 tb_error *err)
{
    size_t n = r->split.nboxes;
    cl_int4 *leaves = n ? malloc(n * sizeof *leaves) : NULL;
    if (n && !leaves) return tb_fail(err, TB_ENOMEM, "%s: cannot allocate %zu leaves", STAGE, n);
    tb_status s = TB_OK;
    cl_int e = n ? clEnqueueReadBuffer(r->cl->queue, r->split.leaves, CL_TRUE, 0, n * sizeof *leaves, leaves, 0, NULL,
                                       NULL)
                 : CL_SUCCESS;
    if (e != CL_SUCCESS) s = tb_fail(err, TB_ECL, "%s: reading the leaves failed: %s", STAGE, tb_cl_error_name(e));
    if (!s && level0 && tb_tilepool_count(&r->tiles, leaves, n, 1) > (size_t)r->tiles.nslots - 1)
        level0 = in->one_level = st->level0_cast = 0;
    for (size_t l = 0; level0 && l < n; l++) leaves[l].s[3] = 0;
    if (!s) s = tb_tilepool_frame(r->cl, &r->tiles, leaves, n, err);
    free(leaves);
    in->pool = r->tiles.pool;
    in->page = r->tiles.page;
    in->plev = r->tiles.plev;
    in->pool_samples = tb_tilepool_samples(&r->tiles);
    st->tiles_needed = r->tiles.needed;
    st->tiles_loaded = r->tiles.loaded;
    st->tile_load_ms = r->tiles.load_ms;
    st->tiles_prefetched = r->tiles.prefetched;
    return s;
}

/* The cut at full reach: doubled, at most to 1 (a frame whose every first
 * box is coarse keeps its LOD). */
static double reach_cut(double below)
{
    return fmax(below, fmin(2 * below, 1));
}

int tb_renderer_level0_cast(double share, double below, double reach)
{
    return share < (reach >= TB_LOD_EXACT_REACH ? reach_cut(below) : below);
}

int tb_renderer_needs_reach(double share, double below)
{
    return share >= below && share < reach_cut(below);
}

tb_status tb_renderer_frame(tb_renderer *r, const tb_camera *cam, const tb_render_params *p, tb_frame_stats *st,
                            tb_error *err)
{
    memset(st, 0, sizeof *st);
    st->coarse_share = st->column_reach = -1;
    double t0 = tb_now_ms();
    tb_status s = tb_renderer_view(r, cam, p->sun, err);
    if (s) return s;
    tb_split_params sp = {.frame = r->frame, .w = cam->w, .h = cam->h, .tau = p->tau, .lod_factor = p->lod_factor,
                          .no_lod = p->no_lod, .subboxes = p->method == TB_METHOD_BOXES && !p->no_subboxes};
    int uses_split = p->method == TB_METHOD_BOXES || p->method == TB_METHOD_MAXMIP;
    if (r->paged && p->method != TB_METHOD_BOXES)
        return tb_fail(err, TB_EUSAGE, "%s: a tile pool serves method boxes only, not %s", STAGE,
                       tb_method_name(p->method));
    if (uses_split && (s = tb_renderer_mipmap_for(r, p->tau, err))) return s;
    tb_raycast_inputs in = {.mip = r->mip.buf, .levels = r->mip.levels, .nlevels = r->mip.nlevels,
                            .march_step = (float)p->march_step,
                            .no_surf = p->no_colour && !r->shadow.k && !r->ao.k, .no_flyover = p->no_flyover,
                            .no_column = p->no_column, .one_level = p->no_lod, .lanes = p->lanes, .index64 = p->index64,
                            .spread = p->spread};
    if (uses_split) {
        s = tb_split_run(r->cl, &r->split, &r->scan, &r->terrain, &r->mip, &sp, &st->split_ms, err);
        in.levelmap = r->split.levelmap;
        in.map_w = r->split.map_w;
        in.ltau = r->split.ltau;
        st->boxes = r->split.nboxes;
        st->split_passes = r->split.passes;
    }
    if (!s && p->method == TB_METHOD_BOXES) {
        unsigned nb;
        cl_mem boxes = tb_split_raster_list(&r->split, &nb);
        /* How much the LOD coarsens, where it may be left out (renderer.h) */
        int count = !p->no_lod && p->lod_exact_below > 0;
        s = tb_raster_run(r->cl, &r->raster, &r->scan, boxes, nb, r->frame, cam->w, cam->h, count, &st->raster_ms,
                          err);
        in.entry_box = r->raster.entry_box;
        in.entry_t = r->raster.entry_t;
        in.tile_far = r->raster.tile_far;
        st->binned = r->raster.binned;
        size_t entered;
        if (!s && count) s = tb_raster_coarse_share(r->cl, &r->raster, cam->w, cam->h, &st->coarse_share, &entered, err);
        /* Every leaf's box bounds its cells at level 0 too: the walk that
         * never re-levels (one_level) gives the exact surface from them,
         * and gets the column bound where the terrain allows it. The reach
         * only where it decides: the device waits for it (0.4 to 0.6 ms). */
        if (!s && count) {
            tb_view v;
            if (tb_renderer_needs_reach(st->coarse_share, p->lod_exact_below) &&
                tb_camera_view(cam, &v, NULL) == TB_OK)
                st->column_reach = tb_raycast_column_reach(v.f, v.r, v.u, v.tany, cam->w, cam->h, &r->terrain);
            if (tb_renderer_level0_cast(st->coarse_share, p->lod_exact_below, st->column_reach))
                in.one_level = st->level0_cast = 1;
        }
    }
    if (!s && r->paged) s = tiles_for_frame(r, &in, st->level0_cast, st, err);
    /* The walks are numbered like the methods (raycast.h). */
    st->column = tb_raycast_column((tb_walk)p->method, &r->terrain, &in);
    if (!s) s = tb_raycast_run(r->cl, &r->raycast, (tb_walk)p->method, &r->terrain, r->frame, cam->w, cam->h, &in,
                               &st->raycast_ms, err);
    /* Built only for shadows (tb_renderer_init_with): the shade stage reads its mask. */
    if (!s && r->shadow.k)
        s = tb_shadow_run(r->cl, &r->shadow, &r->terrain, &r->mip, r->frame, cam->w, cam->h, r->raycast.depth,
                          r->raycast.surf, &st->shadow_ms, err);
    /* Built only for --ao: the shade stage reads its values. */
    if (!s && r->ao.k)
        s = tb_ao_run(r->cl, &r->ao, &r->terrain, &r->mip, r->frame, cam->w, cam->h, r->raycast.depth, r->raycast.surf,
                      &st->ao_ms, err);
    if (!s && !p->no_colour)
        s = tb_shade_run(r->cl, &r->shade, &r->terrain, r->frame, cam->w, cam->h, r->raycast.depth, r->raycast.surf,
                         r->shadow.mask, r->ao.out, &st->shade_ms, err);
    tb_status fs = tb_cl_finish(r->cl, STAGE, s ? NULL : err);
    st->frame_ms = tb_now_ms() - t0;
    if (p->method == TB_METHOD_BOXES) st->raster_boxes = r->split.raster_boxes; /* read back during the frame */
    return s ? s : fs;
}

tb_status tb_renderer_read(tb_renderer *r, uint8_t *rgba, float *depth, uint32_t *steps, tb_error *err)
{
    size_t npix = (size_t)r->w * r->h;
    cl_command_queue q = r->cl->queue;
    if (rgba) TB_CL_TRY(clEnqueueReadBuffer(q, r->shade.colour, CL_TRUE, 0, npix * 4, rgba, 0, NULL, NULL), STAGE, err);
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

tb_status tb_renderer_read_shadow(tb_renderer *r, float *mask, tb_error *err)
{
    if (!r->shadow.k) return tb_fail(err, TB_EUSAGE, "%s: the renderer was built without shadows", STAGE);
    TB_CL_TRY(clEnqueueReadBuffer(r->cl->queue, r->shadow.mask, CL_TRUE, 0, (size_t)r->w * r->h * sizeof(float), mask,
                                  0, NULL, NULL),
              STAGE, err);
    return TB_OK;
fail:
    return TB_ECL;
}

tb_status tb_renderer_read_ao(tb_renderer *r, float *ao, tb_error *err)
{
    if (!r->ao.k) return tb_fail(err, TB_EUSAGE, "%s: the renderer was built without ambient occlusion", STAGE);
    TB_CL_TRY(clEnqueueReadBuffer(r->cl->queue, r->ao.out, CL_TRUE, 0, (size_t)r->w * r->h * sizeof(float), ao, 0,
                                  NULL, NULL),
              STAGE, err);
    return TB_OK;
fail:
    return TB_ECL;
}

static size_t mem_size(cl_mem m)
{
    size_t n = 0;
    if (m) clGetMemObjectInfo(m, CL_MEM_SIZE, sizeof n, &n, NULL);
    return n;
}

void tb_renderer_device_bytes(const tb_renderer *r, size_t *per_dem, size_t *per_frame)
{
    *per_dem = mem_size(r->terrain.z) + mem_size(r->mip.buf) + mem_size(r->mip.levels) + mem_size(r->tiles.pool) +
               mem_size(r->tiles.page) + mem_size(r->tiles.plev);
    const tb_split *sp = &r->split;
    const tb_raster *ra = &r->raster;
    const tb_raycast *rc = &r->raycast;
    cl_mem frame[] = {r->frame, sp->root, sp->nodes[0], sp->nodes[1], sp->counts, sp->flags, sp->leaves, sp->boxes, sp->rboxes, sp->counter,
                      sp->levelmap, ra->tile_count, ra->tile_cursor, ra->tile_list, ra->box_rect, ra->entry_box, ra->entry_t,
                      rc->surf, rc->depth, rc->steps, rc->dummy, r->shade.colour, r->shadow.mask, r->ao.out};
    size_t n = 0;
    for (size_t i = 0; i < sizeof frame / sizeof frame[0]; i++) n += mem_size(frame[i]);
    for (int i = 0; i < TB_SCAN_DEPTH; i++) n += mem_size(r->scan.sums[i]);
    *per_frame = n;
}

void tb_renderer_release(tb_renderer *r)
{
    if (r->frame) clReleaseMemObject(r->frame);
    r->frame = NULL;
    tb_shadow_release(&r->shadow);
    tb_ao_release(&r->ao);
    tb_shade_release(&r->shade);
    tb_raycast_release(&r->raycast);
    tb_raster_release(&r->raster);
    tb_split_release(&r->split);
    tb_scan_release(&r->scan);
    tb_mipmap_release(&r->mip);
    tb_terrain_release(&r->terrain);
    tb_tilepool_release(&r->tiles);
}
