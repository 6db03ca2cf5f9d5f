/* The tile pool (host/stages/tilepool.h): a render that reads its heights
 * from the pool gives the in-core render's depth and colour bit for bit, with
 * and without LOD, for both height formats, also while a small pool evicts
 * tiles along a camera path; every resident tile holds the level-m samples
 * the rule of tilepool.h gives, computed here from the DEM; a pool too small
 * for a frame fails, saying so, instead of rendering holes. All of it twice:
 * with the pool cut from the DEM in memory, and with the pool paged from a
 * pyramid file of it (tb_renderer_init_pyramid), which never holds the DEM. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "test.h"
#include "test_tmpdir.h"
#include "testlib.h"

static char tmpdir[256];
static int level0_coarse; /* frames cast at level 0 that had coarse boxes */
static int fallbacks;     /* frames whose level-0 cast a small pool could not hold */

enum { IMG_W = 160, IMG_H = 90 };

/* Level-m sample (x, y) of dem as the device stores it (tl_device_grid's
 * row order: v = 0 south), or NaN past the level's last sample. */
static float level_sample(const float *grid, int W, int H, int m, long x, long y)
{
    long last_x = ((long)(W - 2) >> m) + 1, last_y = ((long)(H - 2) >> m) + 1;
    if (x > last_x || y > last_y) return NAN;
    long u = x << m, v = y << m;
    if (u > W - 1) u = W - 1;
    if (v > H - 1) v = H - 1;
    return grid[(size_t)v * W + u];
}

/* Every resident tile against level_sample, through the host's page table. */
static void check_pool_contents(tb_renderer *r, const tb_dem *dem, const char *what)
{
    const tb_tilepool *tp = &r->tiles;
    float *grid = tl_device_grid(dem, &r->terrain);
    int T = 1 << TB_TILE_LOG, P = T + 1;
    size_t tb = tb_tilepool_tile_bytes(tp);
    unsigned char *tile = malloc(tb);
    CHECK(tile != NULL);
    long checked = 0;
    for (int m = 0; m < tp->nlevels; m++)
        for (int ty = 0; ty < tp->tiles_h[m]; ty++)
            for (int tx = 0; tx < tp->tiles_w[m]; tx++) {
                int slot = tp->page_slot[tp->page_off[m] + ty * tp->tiles_w[m] + tx];
                if (!slot) continue;
                CHECK(clEnqueueReadBuffer(r->cl->queue, tp->pool, CL_TRUE, (size_t)slot * tb, tb, tile, 0, NULL,
                                          NULL) == CL_SUCCESS);
                for (int y = 0; y < P; y++)
                    for (int x = 0; x < P; x++) {
                        float want = level_sample(grid, dem->width, dem->height, m, (long)tx * T + x,
                                                  (long)ty * T + y);
                        float got;
                        if (r->terrain.z16) {
                            cl_short q = ((cl_short *)tile)[y * P + x];
                            got = q == -32768 ? NAN : (float)q * r->terrain.zq;
                        } else {
                            got = ((float *)tile)[y * P + x];
                        }
                        if (!(got == want || (isnan(got) && isnan(want)))) {
                            fprintf(stderr, "%s: level %d tile (%d, %d) sample (%d, %d): pool %.9g, DEM %.9g\n", what,
                                    m, tx, ty, x, y, got, want);
                            exit(1);
                        }
                    }
                checked++;
            }
    CHECK_GE(checked, 1);
    free(tile);
    free(grid);
}

/* One frame of the in-core renderer ref with pr and of r with p; 1 when
 * depth and colour agree bit for bit. */
static int same_frames(tb_renderer *ref, const tb_render_params *pr, tb_renderer *r, const tb_camera *cam,
                       const tb_render_params *p, tb_frame_stats *st, const char *what)
{
    tb_error err = {0};
    size_t n = (size_t)cam->w * cam->h;
    float *d0 = malloc(n * sizeof *d0), *d1 = malloc(n * sizeof *d1);
    uint8_t *c0 = malloc(n * 4), *c1 = malloc(n * 4);
    CHECK(d0 && d1 && c0 && c1);
    tb_frame_stats st0;
    if (tb_renderer_frame(ref, cam, pr, &st0, &err) || tb_renderer_read(ref, c0, d0, NULL, &err) ||
        tb_renderer_frame(r, cam, p, st, &err) || tb_renderer_read(r, c1, d1, NULL, &err)) {
        fprintf(stderr, "%s: %s\n", what, err.msg);
        exit(1);
    }
    long bad = 0, hits = 0;
    for (size_t i = 0; i < n; i++) {
        bad += memcmp(&d0[i], &d1[i], sizeof *d0) != 0 || memcmp(c0 + 4 * i, c1 + 4 * i, 4) != 0;
        hits += isfinite(d0[i]) != 0;
    }
    printf("%-52s %s boxes %5u tiles needed %4u loaded %4u resident %4u: %ld of %zu pixels differ (%ld hits)\n", what,
           p->no_lod ? "exact" : "lod  ", st->boxes, st->tiles_needed, st->tiles_loaded,
           tb_tilepool_resident(&r->tiles), bad, n, hits);
    free(d0);
    free(d1);
    free(c0);
    free(c1);
    return bad == 0 && hits > 0;
}

/* One frame of both with the same parameters. */
static int same_frame(tb_renderer *ref, tb_renderer *r, const tb_camera *cam, const tb_render_params *p,
                      tb_frame_stats *st, const char *what)
{
    return same_frames(ref, p, r, cam, p, st, what);
}

/* A pooled renderer of dem: from memory, or paged from the pyramid pyr. */
static tb_status pool_init(tb_renderer *r, tb_cl *cl, const tb_dem *dem, tb_pyramid *pyr, double sx, double sy,
                           double sz, const tb_renderer_opts *o, tb_error *err)
{
    return pyr ? tb_renderer_init_pyramid(r, cl, pyr, sx, sy, sz, o, err)
               : tb_renderer_init_with(r, cl, dem, sx, sy, sz, o, err);
}

static void check_dem_with(tb_cl *cl, const tb_dem *dem, double sx, double sy, double sz, const char *name,
                           tb_pyramid *pyr)
{
    tb_error err = {0};
    tb_renderer ref, r;
    /* Flat shading: the smooth look reads the heights in one buffer. */
    tb_shade_opts flat = {.shading = TB_SHADING_FLAT};
    CHECK(tb_renderer_init_with(&ref, cl, dem, sx, sy, sz, &(tb_renderer_opts){.shade = &flat}, &err) == TB_OK);
    tb_renderer_opts o = {.shade = &flat, .pool_bytes = (size_t)1 << 30};
    tb_status s0 = pool_init(&r, cl, dem, pyr, sx, sy, sz, &o, &err);
    if (s0) fprintf(stderr, "%s: %s\n", name, err.msg);
    CHECK(s0 == TB_OK);
    CHECK(r.paged && r.terrain.z == NULL);
    /* The terrain's encoding, from the pyramid's stats or the samples, is the upload's. */
    CHECK(r.terrain.z16 == ref.terrain.z16 && r.terrain.zq == ref.terrain.zq && r.terrain.zref == ref.terrain.zref);
    CHECK(memcmp(&r.terrain.zmin, &ref.terrain.zmin, sizeof(float)) == 0 &&
          memcmp(&r.terrain.zmax, &ref.terrain.zmax, sizeof(float)) == 0);
    CHECK(r.mip.top == ref.mip.top && r.mip.nlevels == ref.mip.nlevels);
    CHECK(r.terrain.novoid == ref.terrain.novoid); /* which walk the pool gets: with the hole test or without */
    struct { double az, el, dist; } views[] = {{0, 25, 0.9}, {30, 4, 0.6}, {200, 70, 0.5}, {90, 2, 0.08}, {300, 12, 0.3}};
    char what[128];
    for (size_t v = 0; v < sizeof views / sizeof views[0]; v++) {
        tb_camera cam = tl_camera_orbit(dem, sx, sy, sz, views[v].az, views[v].el, views[v].dist, IMG_W, IMG_H);
        for (int exact = 0; exact < 2; exact++) {
            /* view 1 with 64-bit sample indices: every pool here gets 32-bit ones otherwise */
            tb_render_params p = {.method = TB_METHOD_BOXES, .tau = exact ? 4 : 16, .lod_factor = 4, .no_lod = exact,
                                  .sun = {0.3, 0.4, 0.866}, .index64 = v == 1};
            tb_frame_stats st;
            snprintf(what, sizeof what, "%s (%s): view %zu", name, tb_terrain_format(&ref.terrain), v);
            CHECK(same_frame(&ref, &r, &cam, &p, &st, what));
        }
    }
    /* tau 512: leaves wider than a tile, each reading several. */
    {
        tb_camera cam = tl_camera_orbit(dem, sx, sy, sz, 20, 30, 0.7, IMG_W, IMG_H);
        tb_render_params p = {.method = TB_METHOD_BOXES, .tau = 512, .lod_factor = 4, .sun = {0.3, 0.4, 0.866}};
        tb_frame_stats st;
        snprintf(what, sizeof what, "%s (%s): tau 512", name, tb_terrain_format(&ref.terrain));
        CHECK(same_frame(&ref, &r, &cam, &p, &st, what));
    }
    check_pool_contents(&r, dem, name);
    tb_renderer_release(&r);

    /* A LOD frame cast at level 0 (lod_exact_below, renderer.h) by a pool
     * that holds nothing yet: it must load level 0's tiles under the coarse
     * leaves too, not only their cast level's. */
    {
        CHECK(pool_init(&r, cl, dem, pyr, sx, sy, sz, &o, &err) == TB_OK);
        tb_camera cam = tl_camera_orbit(dem, sx, sy, sz, 40, 4, 0.5, IMG_W, IMG_H);
        tb_render_params p = {.method = TB_METHOD_BOXES, .tau = 16, .lod_factor = 4, .lod_exact_below = 1,
                              .sun = {0.3, 0.4, 0.866}};
        tb_frame_stats st;
        snprintf(what, sizeof what, "%s (%s): LOD boxes cast at level 0", name, tb_terrain_format(&ref.terrain));
        CHECK(same_frame(&ref, &r, &cam, &p, &st, what));
        printf("  coarse share %.3f, cast at level 0: %d\n", st.coarse_share, st.level0_cast);
        CHECK_INT_EQ(st.level0_cast, st.coarse_share < 1);
        level0_coarse += st.level0_cast && st.coarse_share > 0;
        unsigned level0_tiles = st.tiles_needed;
        int was_level0 = st.level0_cast;
        tb_renderer_release(&r);
        /* A pool that holds the LOD frame's tiles and not level 0's: the
         * frame keeps its LOD (the in-core LOD frame, bit for bit) instead
         * of failing. */
        tb_render_params plod = p;
        plod.lod_exact_below = 0;
        CHECK(pool_init(&r, cl, dem, pyr, sx, sy, sz, &o, &err) == TB_OK);
        CHECK(same_frame(&ref, &r, &cam, &plod, &st, what));
        unsigned lod_tiles = st.tiles_needed;
        tb_renderer_release(&r);
        if (was_level0 && lod_tiles < level0_tiles) { /* not N43E006's view, where every box is coarse */
            fallbacks++;
            tb_renderer_opts small = o;
            small.pool_bytes = (lod_tiles + 1) * (size_t)((1 << TB_TILE_LOG) + 1) * ((1 << TB_TILE_LOG) + 1) *
                               (ref.terrain.z16 ? 2 : 4); /* the void tile and the LOD's */
            CHECK(pool_init(&r, cl, dem, pyr, sx, sy, sz, &small, &err) == TB_OK);
            snprintf(what, sizeof what, "%s (%s): level 0 not held, the LOD kept", name, tb_terrain_format(&ref.terrain));
            CHECK(same_frames(&ref, &plod, &r, &cam, &p, &st, what));
            CHECK(st.level0_cast == 0 && st.coarse_share > 0 && st.coarse_share < 1);
            tb_renderer_release(&r);
        }
    }

    /* A pool of a few tiles along an orbit: tiles are evicted and reloaded,
     * the frames stay the in-core ones. */
    tb_render_params p = {.method = TB_METHOD_BOXES, .tau = 16, .lod_factor = 4, .sun = {0.3, 0.4, 0.866}};
    unsigned most = 0, evicted = 0, prefetched = 0;
    size_t tile = (size_t)((1 << TB_TILE_LOG) + 1) * ((1 << TB_TILE_LOG) + 1) * (ref.terrain.z16 ? 2 : 4);
    o.pool_bytes = 0;
    for (int pass = 0; pass < 2; pass++) {
        /* First with a roomy pool, to learn the most tiles a frame needs;
         * then with just that many, so that the orbit must evict. */
        if (pass) o.pool_bytes = (most + 1) * tile;
        else o.pool_bytes = (size_t)1 << 30;
        CHECK(pool_init(&r, cl, dem, pyr, sx, sy, sz, &o, &err) == TB_OK);
        for (int f = 0; f < 8; f++) {
            tb_camera cam = tl_camera_orbit(dem, sx, sy, sz, 45.0 * f, 8, 0.25, IMG_W, IMG_H);
            tb_frame_stats st;
            snprintf(what, sizeof what, "%s: orbit frame %d, pool of %d tiles", name, f, r.tiles.nslots - 1);
            CHECK(same_frame(&ref, &r, &cam, &p, &st, what));
            if (!pass && st.tiles_needed > most) most = st.tiles_needed;
            if (pass) evicted += r.tiles.evicted;
            /* Paged from a file, the frame's neighbour tiles are read ahead:
             * at most 8 per needed tile, none of them resident or needed. */
            CHECK(st.tiles_prefetched <= 8 * st.tiles_needed);
            CHECK(pyr || st.tiles_prefetched == 0);
            prefetched += st.tiles_prefetched;
            CHECK(tb_tilepool_resident(&r.tiles) <= (unsigned)r.tiles.nslots - 1);
        }
        if (pass) check_pool_contents(&r, dem, name);
        tb_renderer_release(&r);
    }
    printf("%s: %u evictions in the small pool's orbit, %u tiles read ahead\n", name, evicted, prefetched);
    CHECK_GE(evicted, 1);
    if (pyr) CHECK_GE(prefetched, 1);

    /* Too small for a frame: an error that says so, not a picture with holes. */
    tb_camera cam = tl_camera_orbit(dem, sx, sy, sz, 0, 25, 0.9, IMG_W, IMG_H);
    tb_render_params pe = p;
    pe.no_lod = 1;
    pe.tau = 4;
    o.pool_bytes = 3 * tile; /* the void tile and two */
    CHECK(pool_init(&r, cl, dem, pyr, sx, sy, sz, &o, &err) == TB_OK);
    tb_frame_stats st;
    CHECK_INT_EQ(tb_renderer_frame(&r, &cam, &pe, &st, &err), TB_ELIMIT);
    CHECK(strstr(err.msg, "the frame needs more than the pool's 2 tiles") != NULL);
    printf("%s: a pool of 2 tiles: %s\n", name, err.msg);
    /* Methods other than A are refused with a pool. */
    pe.method = TB_METHOD_PLAIN;
    CHECK_INT_EQ(tb_renderer_frame(&r, &cam, &pe, &st, &err), TB_EUSAGE);
    if (pyr) { /* its mipmap starts at level 2: tau 2 says so */
        pe.method = TB_METHOD_BOXES;
        pe.tau = 2;
        CHECK_INT_EQ(tb_renderer_frame(&r, &cam, &pe, &st, &err), TB_EUSAGE);
        CHECK(strstr(err.msg, "tau 4 or more") != NULL);
    }
    tb_renderer_release(&r);
    tb_renderer_release(&ref);
}

/* The pool cut from dem, then paged from a pyramid of it. */
static void check_dem(tb_cl *cl, const tb_dem *dem, double sx, double sy, double sz, const char *name)
{
    check_dem_with(cl, dem, sx, sy, sz, name, NULL);
    tb_error err = {0};
    char path[320], what[160];
    snprintf(path, sizeof path, "%s/dem.tbpyr", tmpdir);
    tb_pyramid_source src;
    CHECK(tb_pyramid_source_dem(&src, dem, name, &err) == TB_OK);
    CHECK(tb_pyramid_build(&src, path, 0, NULL, NULL, &err) == TB_OK);
    tb_pyramid_source_free(&src);
    tb_pyramid pyr;
    CHECK(tb_pyramid_open(path, &pyr, &err) == TB_OK);
    snprintf(what, sizeof what, "%s, pyramid", name);
    check_dem_with(cl, dem, sx, sy, sz, what, &pyr);
    tb_pyramid_close(&pyr);
    /* Its mipmap checked and copied to the device in many slices, of a size
     * no page or level is a multiple of: the same images. */
    CHECK(tb_pyramid_open(path, &pyr, &err) == TB_OK);
    pyr.mip_slice = 1001;
    snprintf(what, sizeof what, "%s, pyramid, mipmap in slices", name);
    check_dem_with(cl, dem, sx, sy, sz, what, &pyr);
    tb_pyramid_close(&pyr);
    /* A pool takes tiles of its own size only. */
    CHECK(tb_pyramid_source_dem(&src, dem, name, &err) == TB_OK);
    CHECK(tb_pyramid_build(&src, path, 128, NULL, NULL, &err) == TB_OK);
    tb_pyramid_source_free(&src);
    CHECK(tb_pyramid_open(path, &pyr, &err) == TB_OK);
    tb_renderer r;
    tb_shade_opts flat = {.shading = TB_SHADING_FLAT};
    tb_renderer_opts o = {.shade = &flat, .pool_bytes = (size_t)1 << 26};
    CHECK_INT_EQ(tb_renderer_init_pyramid(&r, cl, &pyr, sx, sy, sz, &o, &err), TB_EUSAGE);
    CHECK(strstr(err.msg, "tiles of 128 cells") != NULL);
    o.pool_bytes = 0;
    CHECK_INT_EQ(tb_renderer_init_pyramid(&r, cl, &pyr, sx, sy, sz, &o, &err), TB_EUSAGE);
    tb_pyramid_close(&pyr);
    unlink(path);
}

/* A ray that walks over a tile no leaf reads: the pool's void tile there,
 * where the in-core walk reads the DEM. Level 0 of a 769x257 DEM is three
 * tiles in a row, varying in x only: a ridge (tile 0), a flat valley (tile
 * 1) and a wall (tile 2). The eye, west of the ridge, looks up at the wall,
 * so that the valley lies below every ray: the frustum drops it, and in an
 * exact frame, whose walk never consults the level map, the rays that pass
 * above the ridge's boxes walk across it to the wall. Without the fly-over
 * they read every cell there. Without voids the pool's walk has no hole
 * test (raycast.cl, TB_WALK_SOLID): the frames must still be the in-core
 * ones. */
static void check_void_tile_walk(tb_cl *cl)
{
    tb_dem dem;
    tb_error err = {0};
    int W = 3 * (1 << TB_TILE_LOG) + 1, H = (1 << TB_TILE_LOG) + 1;
    CHECK(tb_dem_alloc(&dem, W, H, "ridge, valley, wall", &err) == TB_OK);
    for (int integral = 1; integral >= 0; integral--) {
        for (int r = 0; r < H; r++)
            for (int c = 0; c < W; c++) {
                double ridge = 130 * exp(-pow((c - 150) / 30.0, 2));
                double wall = c < 520 ? 0 : 400 * fmin((c - 520) / 60.0, 1.0);
                double h = ridge + wall + 3 * sin(0.1 * c + 0.07 * r);
                dem.h[(size_t)r * W + c] = (float)(integral ? rint(h) : h + 0.3);
            }
        dem.sx = dem.sy = dem.sz = 1;
        tb_dem_update_stats(&dem);
        tb_renderer ref, r;
        tb_shade_opts flat = {.shading = TB_SHADING_FLAT};
        CHECK(tb_renderer_init_with(&ref, cl, &dem, 1, 1, 1, &(tb_renderer_opts){.shade = &flat}, &err) == TB_OK);
        tb_renderer_opts o = {.shade = &flat, .pool_bytes = (size_t)64 << 20};
        CHECK(tb_renderer_init_with(&r, cl, &dem, 1, 1, 1, &o, &err) == TB_OK);
        CHECK(r.terrain.novoid && r.terrain.z16 == integral);
        tb_camera cam = {.eye = {-40, 128, 120}, .at = {700, 128, 220}, .up = {0, 0, 1}, .fov = 20, .w = IMG_W,
                         .h = IMG_H};
        for (int fly = 0; fly < 2; fly++) {
            tb_render_params p = {.method = TB_METHOD_BOXES, .tau = 4, .lod_factor = 4, .no_lod = 1,
                                  .no_flyover = !fly, .sun = {0.3, 0.4, 0.866}};
            tb_frame_stats st;
            char what[96];
            snprintf(what, sizeof what, "ridge, valley, wall (%s), exact%s", tb_terrain_format(&r.terrain),
                     fly ? "" : ", no fly-over");
            CHECK(same_frame(&ref, &r, &cam, &p, &st, what));
            /* the scene is what it says: the valley's level-0 tile not resident */
            CHECK(r.tiles.page_slot[r.tiles.page_off[0] + 1] == 0 && r.tiles.page_slot[r.tiles.page_off[0] + 2] != 0);
        }
        tb_renderer_release(&r);
        tb_renderer_release(&ref);
    }
    tb_dem_free(&dem);
}

int main(void)
{
    tb_test_make_tmpdir(tmpdir, sizeof tmpdir, "tiles");
    tb_cl cl;
    tl_open_device(&cl);
    check_void_tile_walk(&cl);
    tb_dem dem;
    /* Float heights with voids, several tiles per level 0 row (and an odd size). */
    tl_dem_hills(&dem, 701, 523, 60, 9, 21);
    check_dem(&cl, &dem, 10, 12, 1, "hills 701x523 with voids");
    /* Integer heights (16-bit on the device), sz not a power of two. */
    for (size_t k = 0; k < (size_t)dem.width * dem.height; k++) dem.h[k] = rintf(dem.h[k] * 10);
    tb_dem_update_stats(&dem);
    check_dem(&cl, &dem, 10, 12, 0.1, "integer hills 701x523");
    /* Without voids: the pool's walk leaves the nodata decode and the hole
     * test out (TB_WALK_SOLID), so the void tile's samples must still give
     * what the in-core walk gives, in both formats. */
    for (size_t k = 0; k < (size_t)dem.width * dem.height; k++)
        if (isnan(dem.h[k])) dem.h[k] = (float)(k % 7) - 40;
    tb_dem_update_stats(&dem);
    check_dem(&cl, &dem, 10, 12, 0.1, "integer hills 701x523 without voids");
    for (size_t k = 0; k < (size_t)dem.width * dem.height; k++) dem.h[k] += 0.25f * (float)(k % 3);
    tb_dem_update_stats(&dem);
    check_dem(&cl, &dem, 10, 12, 0.1, "hills 701x523 without voids");
    tb_dem_free(&dem);
    if (tl_dem_shared(&dem, "pyhgtmap/N43E006.hgt")) {
        check_dem(&cl, &dem, dem.sx, dem.sy, 1, "N43E006.hgt");
        tb_dem_free(&dem);
    }
    CHECK_GE(level0_coarse, 1); /* the check of level 0's tiles under coarse leaves ran */
    CHECK_GE(fallbacks, 1);     /* and the one of a pool too small for them */
    tb_cl_close(&cl);
    return 0;
}
