/* A small scene through every kernel and every method, for tests/test-oclgrind.sh
 * to run under Oclgrind's memory, uninitialised-value and data-race checks:
 * a 41x33 DEM with voids and a cliff, two cameras (one inside the footprint),
 * 40x23 pixels, tau 4 so that the split has several levels; then method A
 * on that DEM without voids (solid_walks). Prints one line per frame; exits
 * 1 on any error.
 *
 * `oclgrind-scene METHOD` renders with that method only (boxes, plain,
 * maxmip, march; `solid`: the DEM without voids only); `oclgrind-scene
 * scalar` runs only the kernels whose buffers hold no vector
 * types (the mipmap reduction and the prefix sum, three levels deep), for
 * the uninitialised-value check where Oclgrind mishandles vectors
 * (tests/oclgrind/vector-store.cl). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "test.h"
#include "testlib.h"

/* The mipmap of the scene's DEM and a scan of 5000 host-written counts. */
static int scalar_kernels(tb_cl *cl, const tb_dem *dem)
{
    tb_error err = {0};
    tb_terrain t;
    tb_mipmap mm;
    tb_scan sc;
    double ms = 0;
    if (tb_terrain_upload(cl, dem, 1, 1, 1, TB_HEIGHTS_AUTO, &t, &err) || tb_mipmap_build(cl, &t, 1, &mm, &ms, &err) ||
        tb_scan_init(cl, &sc, &err)) {
        fprintf(stderr, "%s\n", err.msg);
        return 1;
    }
    enum { N = 5000 };
    static cl_uint in[N], out[N + 1];
    for (int i = 0; i < N; i++) out[i] = in[i] = (cl_uint)(i % 7);
    cl_mem buf;
    if (tb_cl_buffer(cl, CL_MEM_READ_WRITE, sizeof out, NULL, &buf, "scan", &err)) {
        fprintf(stderr, "%s\n", err.msg);
        return 1;
    }
    /* All N + 1 elements, the total's slot too, though the scan only reads N:
     * Oclgrind loses kernel writes to bytes a host write left out
     * (tests/oclgrind/partial-write.c). */
    cl_int e = clEnqueueWriteBuffer(cl->queue, buf, CL_TRUE, 0, sizeof out, out, 0, NULL, NULL);
    if (e || tb_scan_run(cl, &sc, buf, buf, N, N + 1, &ms, &err) ||
        clEnqueueReadBuffer(cl->queue, buf, CL_TRUE, 0, sizeof out, out, 0, NULL, NULL)) {
        fprintf(stderr, "scan: %s\n", e ? "write failed" : err.msg);
        return 1;
    }
    cl_uint total = 0;
    for (int i = 0; i < N; i++) total += in[i];
    printf("mipmap levels %d top %g; scan total %u (want %u)\n", mm.nlevels, mm.top, out[N], total);
    clReleaseMemObject(buf);
    tb_scan_release(&sc);
    tb_mipmap_release(&mm);
    tb_terrain_release(&t);
    return out[N] != total;
}

/* The walks only a DEM without voids compiles (TB_NO_VOIDS): A's fly-over,
 * and its column bound on one-level frames (exact, or a LOD frame cast at
 * level 0), in one buffer and through a tile pool, whose gathers and whose
 * reads of the eye's cell (tb_eye_clearance) no scene with voids reaches.
 * The scene's DEM with its voids filled by their row's neighbour, from three
 * eyes: outside the terrain's box, inside it over the footprint (every ray
 * starts at the eye), and beside the footprint but level with the box, so
 * that the rays still start at the eye, which has no cell under it. */
static int solid_walks(tb_cl *cl, const tb_dem *holes)
{
    tb_dem dem;
    tb_error err = {0};
    if (tb_dem_alloc(&dem, holes->width, holes->height, "solid", &err)) {
        fprintf(stderr, "%s\n", err.msg);
        return 1;
    }
    for (size_t i = 0; i < (size_t)dem.width * dem.height; i++)
        dem.h[i] = isnan(holes->h[i]) ? (i % dem.width ? dem.h[i - 1] : 10.0f) : holes->h[i];
    dem.sx = dem.sy = dem.sz = 1;
    tb_dem_update_stats(&dem);
    tb_camera cams[3] = {tl_camera_orbit(&dem, 1, 1, 1, 20, 30, 0.9, 40, 23),
                         {.eye = {12, 5, 25}, .at = {30, 28, 5}, .up = {0, 0, 1}, .fov = 70, .w = 40, .h = 23},
                         {.eye = {-6, 16, 30}, .at = {30, 14, 8}, .up = {0, 0, 1}, .fov = 60, .w = 40, .h = 23}};
    int rc = 0;
    for (int pool = 0; pool < 2 && !rc; pool++) {
        tb_renderer r;
        tb_shade_opts flat = {.shading = TB_SHADING_FLAT}; /* the smooth look reads the heights in one buffer */
        tb_renderer_opts o = {.shade = &flat, .pool_bytes = pool ? (size_t)8 << 20 : 0};
        if (tb_renderer_init_with(&r, cl, &dem, 1, 1, 1, &o, &err)) {
            fprintf(stderr, "%s\n", err.msg);
            rc = 1;
            break;
        }
        for (int c = 0; c < 3 && !rc; c++)
            for (int v = 0; v < 3 && !rc; v++) { /* LOD kept; cast at level 0; exact */
                tb_render_params p = {.method = TB_METHOD_BOXES, .tau = 4, .lod_factor = 1, .march_step = 1,
                                      .sun = {0, 0, 1}, .no_lod = v == 2, .lod_exact_below = v == 1 ? 1 : 0};
                tb_frame_stats st;
                float depth[40 * 23];
                if (tb_renderer_frame(&r, &cams[c], &p, &st, &err) || tb_renderer_read(&r, NULL, depth, NULL, &err)) {
                    fprintf(stderr, "%s\n", err.msg);
                    rc = 1;
                    break;
                }
                long hits = 0;
                for (int i = 0; i < 40 * 23; i++) hits += isfinite(depth[i]) != 0;
                printf("solid camera %d boxes%s %s: hits %ld%s\n", c, pool ? " in a tile pool" : "",
                       v == 2 ? "exact" : v == 1 ? "level 0" : "LOD", hits, st.column ? ", column bound" : "");
            }
        tb_renderer_release(&r);
    }
    tb_dem_free(&dem);
    return rc;
}

int main(int argc, char **argv)
{
    tb_cl cl;
    tl_open_device(&cl);
    tb_error err = {0};
    tb_dem dem;
    tl_dem_hills(&dem, 41, 33, 8, 17, 4);
    for (int r = 0; r < dem.height; r++) dem.h[(size_t)r * dem.width + 20] = 60; /* a cliff */
    tb_dem_update_stats(&dem);
    if (argc > 1 && !strcmp(argv[1], "scalar")) {
        int rc = scalar_kernels(&cl, &dem);
        tb_dem_free(&dem);
        tb_cl_close(&cl);
        return rc;
    }
    tb_renderer r;
    if (tb_renderer_init(&r, &cl, &dem, 1, 1, 1, &err)) {
        fprintf(stderr, "%s\n", err.msg);
        return 1;
    }
    tb_camera cams[2] = {tl_camera_orbit(&dem, 1, 1, 1, 20, 30, 0.9, 40, 23),
                         {.eye = {12, 5, 25}, .at = {30, 28, 5}, .up = {0, 0, 1}, .fov = 70, .w = 40, .h = 23}};
    /* Method A twice: with the LOD kept, and with its level counts and the
     * level-0 cast they may choose (lod_exact_below, renderer.h). */
    for (int c = 0; c < 2; c++)
        for (int m = 0; m <= TB_METHOD_COUNT; m++) {
            tb_method mt = m == TB_METHOD_COUNT ? TB_METHOD_BOXES : (tb_method)m;
            if (argc > 1 && strcmp(argv[1], tb_method_name(mt))) continue;
            tb_render_params p = {.method = mt, .tau = 4, .lod_factor = 1, .march_step = 1, .sun = {0, 0, 1},
                                  .lod_exact_below = m == TB_METHOD_COUNT ? 1 : 0};
            tb_frame_stats st;
            float depth[40 * 23];
            if (tb_renderer_frame(&r, &cams[c], &p, &st, &err) || tb_renderer_read(&r, NULL, depth, NULL, &err)) {
                fprintf(stderr, "%s\n", err.msg);
                return 1;
            }
            long hits = 0;
            for (int i = 0; i < 40 * 23; i++) hits += isfinite(depth[i]) != 0;
            printf("camera %d %-6s boxes %4u hits %ld%s\n", c, tb_method_name(p.method), st.boxes, hits,
                   p.lod_exact_below > 0 ? (st.level0_cast ? ", cast at level 0" : ", LOD kept") : "");
        }
    tb_renderer_release(&r);
    if ((argc == 1 || !strcmp(argv[1], "solid")) && solid_walks(&cl, &dem)) return 1;
    /* The shade stage's options: a ramp with nv (its constant buffer read to
     * the last entry) and water, one frame of B; each --color-mode. */
    for (int mode = TB_RAMP_INTERPOLATE; mode <= TB_RAMP_NEAREST && (argc == 1 || !strcmp(argv[1], "colour")); mode++) {
        tb_ramp ramp = {.n = 3, .e = {{0, 1, {0, 0, 255}}, {50, 1, {0, 255, 0}}, {100, 1, {255, 0, 0}}},
                        .has_nv = 1, .nv = {255, 0, 255}};
        tb_shade_opts so = {.ramp = &ramp, .ramp_mode = (tb_ramp_mode)mode, .water = 1, .water_level = dem.min + 2};
        tb_render_params p = {.method = TB_METHOD_PLAIN, .tau = 4, .lod_factor = 1, .march_step = 1, .sun = {0, 0, 1}};
        tb_frame_stats st;
        uint8_t rgba[40 * 23 * 4];
        if (tb_renderer_init_with(&r, &cl, &dem, 1, 1, 1, &(tb_renderer_opts){.shade = &so}, &err) || tb_renderer_frame(&r, &cams[0], &p, &st, &err) ||
            tb_renderer_read(&r, rgba, NULL, NULL, &err)) {
            fprintf(stderr, "%s\n", err.msg);
            return 1;
        }
        printf("camera 0 plain  with a ramp (mode %d), nv and water\n", mode);
        tb_renderer_release(&r);
    }
    /* The look: smooth shading (the heights' 4x4 block around each hit,
     * clamped at the DEM's edges) under a texture of a texel per cell (its
     * last row and column read) and fog, from the second camera; the heights
     * rounded, so stored as int16. */
    if (argc == 1 || !strcmp(argv[1], "colour")) {
        for (size_t i = 0; i < (size_t)dem.width * dem.height; i++) dem.h[i] = rintf(dem.h[i]);
        tb_dem_update_stats(&dem);
        tb_texture tex = {.w = dem.width - 1, .h = dem.height - 1, .cells = 1};
        static uint8_t rgb[40 * 32 * 3];
        for (size_t i = 0; i < sizeof rgb; i++) rgb[i] = (uint8_t)(i * 7);
        tex.rgb = rgb;
        tb_shade_opts so = {.texture = &tex, .fog = 20};
        tb_render_params p = {.method = TB_METHOD_PLAIN, .tau = 4, .lod_factor = 1, .march_step = 1, .sun = {0, 0, 1}};
        tb_frame_stats st;
        uint8_t rgba[40 * 23 * 4];
        if (tb_renderer_init_with(&r, &cl, &dem, 1, 1, 1, &(tb_renderer_opts){.shade = &so}, &err) || tb_renderer_frame(&r, &cams[1], &p, &st, &err) ||
            tb_renderer_read(&r, rgba, NULL, NULL, &err)) {
            fprintf(stderr, "%s\n", err.msg);
            return 1;
        }
        printf("camera 1 plain  smooth, %s heights, a texture per cell and fog\n", tb_terrain_format(&r.terrain));
        tb_renderer_release(&r);
    }
    /* Shadows: the shadow stage's walk over the mipmap and the shade stage's
     * mask, a low sun, A and C. 37 pixels a row here, and in the AO frame
     * below: a partial last group of those stages' 8 or 16 lanes. */
    tb_camera narrow = cams[1];
    narrow.w = 37;
    if (argc == 1 || !strcmp(argv[1], "shadows")) {
        tb_shade_opts so = {.shadows = 1};
        if (tb_renderer_init_with(&r, &cl, &dem, 1, 1, 1, &(tb_renderer_opts){.shade = &so}, &err)) {
            fprintf(stderr, "%s\n", err.msg);
            return 1;
        }
        for (int m = TB_METHOD_BOXES; m <= TB_METHOD_MAXMIP; m += TB_METHOD_MAXMIP - TB_METHOD_BOXES) {
            tb_render_params p = {.method = (tb_method)m, .tau = 4, .lod_factor = 1, .march_step = 1};
            tb_sun_direction(135, 10, p.sun);
            tb_frame_stats st;
            float mask[37 * 23];
            if (tb_renderer_frame(&r, &narrow, &p, &st, &err) || tb_renderer_read_shadow(&r, mask, &err)) {
                fprintf(stderr, "%s\n", err.msg);
                return 1;
            }
            long lit = 0, dark = 0;
            for (int i = 0; i < 37 * 23; i++) lit += mask[i] == 1, dark += mask[i] == 0;
            printf("camera 1 %-6s with shadows: %ld lit, %ld in shadow\n", tb_method_name(p.method), lit, dark);
        }
        tb_renderer_release(&r);
    }
    /* Ambient occlusion with shadows: the AO stage's walks (rays going up
     * and down) and the shade stage reading both (a partial last lane group). */
    if (argc == 1 || !strcmp(argv[1], "ao")) {
        tb_shade_opts so = {.shadows = 1, .ao_rays = 4, .ao_radius = 8};
        tb_render_params p = {.method = TB_METHOD_MAXMIP, .tau = 4, .lod_factor = 1, .march_step = 1};
        tb_sun_direction(135, 10, p.sun);
        tb_frame_stats st;
        float ao[37 * 23];
        if (tb_renderer_init_with(&r, &cl, &dem, 1, 1, 1, &(tb_renderer_opts){.shade = &so}, &err) ||
            tb_renderer_frame(&r, &narrow, &p, &st, &err) || tb_renderer_read_ao(&r, ao, &err)) {
            fprintf(stderr, "%s\n", err.msg);
            return 1;
        }
        long part = 0, hits = 0;
        for (int i = 0; i < 37 * 23; i++) part += ao[i] < 1, hits += ao[i] == ao[i];
        printf("camera 1 maxmip with AO (4 rays) and shadows: %ld hits, %ld occluded\n", hits, part);
        tb_renderer_release(&r);
    }
    tb_dem_free(&dem);
    tb_cl_close(&cl);
    return 0;
}
