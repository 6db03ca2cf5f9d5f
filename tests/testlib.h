/* What the kernel tests share: a device, synthetic DEMs, the grid-space view
 * of a DEM for the reference, and depth-map comparison. */
#ifndef TB_TESTLIB_H
#define TB_TESTLIB_H

#include "dem.h"
#include "reference.h"
#include "renderer.h"

/* Opens the device named by $TERRABOX_DEVICE (default: the first) and prints
 * which it is; exits 1 with the error when there is none (the suite needs its
 * devices), or 77 with the reason where Intel's runtime refuses the CPU. */
void tl_open_device(tb_cl *cl);

/* 1 (with the reason in why) when Intel's OpenCL CPU runtime cannot run on
 * this machine's CPU: the one case in which its tests may skip. */
int tl_intel_refuses_cpu(char *why, size_t n);

/* Synthetic DEMs (raw values, row 0 north, sx = sy = sz = 1 unless set):
 * rolling hills with ridges; every `void_every`-th sample in a sparse pattern
 * set to NaN when void_every > 0. Deterministic from seed. */
void tl_dem_hills(tb_dem *dem, int w, int h, double amp, int void_every, unsigned seed);

/* Loads a file from the shared data folder; returns 0 (after a SKIP line) if absent. */
int tl_dem_shared(tb_dem *dem, const char *rel);

/* The reference's view of a DEM: heights * sz - zref (in double, rounded
 * once, as the device stores them: zref 0 gives world heights) with rows
 * flipped (row 0 south). */
float *tl_grid(const tb_dem *dem, double sz, double zref);

/* The heights as terrain t stores them on the device, decoded (terrain.h):
 * tl_grid(dem, sz, zref) for float heights; for 16-bit ones the float
 * product (float)(h - zref / sz) * (float)sz. */
float *tl_device_grid(const tb_dem *dem, const tb_terrain *t);

/* One DEM on the device (a renderer) and in the reference's view of it (its
 * world grid and max mipmap), for the tests that compare the two. */
typedef struct tl_scene {
    tb_renderer r;
    float *grid;
    ref_terrain rt;
    ref_mipmap rm;
    int has_cells; /* the reference has a mipmap: W, H >= 2 and a non-void cell */
    /* The same DEM read through a tile pool (tl_scene_check_paged), opened
     * at its first use; the scene keeps what it needs to open it. */
    tb_renderer paged;
    int paged_open;
    long paged_frames;
    /* Frames also walked cell by cell (tl_scene_check_cellwalk), and the
     * steps they took so and with the fly-over. */
    long cells_frames;
    double cells_steps, fly_steps;
    const tb_dem *dem;
    double sx, sy, sz;
} tl_scene;

/* Opens s for dem with scales sx, sy, sz; exits 1 with the error (prefixed by
 * name) when the renderer cannot be set up. */
void tl_scene_open(tl_scene *s, tb_cl *cl, const tb_dem *dem, double sx, double sy, double sz, const char *name);
void tl_scene_close(tl_scene *s);

/* Method A's frame cam, p through a tile pool (the tiled path: heights from
 * the pool's pages, tests/test-tiles.c) against depth, the in-core
 * renderer's depth of the same frame (s->r): they must agree bit for bit,
 * else it says where (name) and exits 1. A DEM without cells has no pool:
 * nothing to check. */
void tl_scene_check_paged(tl_scene *s, const tb_camera *cam, const tb_render_params *p, const float *depth,
                          const char *name);

/* Method A's frame cam, p again on s->r, with the fly-over (docs/DESIGN.md)
 * and by the plain cell walk (no_flyover): both must give depth, the
 * caller's frame, bit for bit, else it says where (name) and exits 1. Adds
 * both frames' steps to s->fly_steps and s->cells_steps. */
void tl_scene_check_cellwalk(tl_scene *s, const tb_camera *cam, const tb_render_params *p, const float *depth,
                             const char *name);

/* A camera looking at the middle of the DEM from direction (az, el) degrees
 * at distance dist_factor * the footprint's diagonal. */
tb_camera tl_camera_orbit(const tb_dem *dem, double sx, double sy, double sz, double az_deg, double el_deg,
                          double dist_factor, int w, int h);

ref_camera tl_to_ref_camera(const tb_camera *c);

/* Runs the split of one frame on r's device (and waits for it); exits with
 * the error on failure. sp (may be NULL) receives the packed parameters. */
void tl_split(tb_renderer *r, const tb_camera *cam, int tau, double lod_factor, int no_lod, tb_split_params *sp);

/* The view r's last frame uploaded (tb_renderer_view), read back. */
tb_frame_consts tl_read_view(tb_renderer *r);

/* The surface r's last frame's ray cast wrote (three planes of w x h floats:
 * the hit's height above zref and its gradient per grid unit in u and v),
 * read back into a new array; written where a shade, shadow or AO stage reads
 * it (renderer.c). */
float *tl_read_surf(tb_renderer *r);

/* Distance from the eye to the start of pixel (px, py)'s ray in the kernels
 * (kernels/common.h tb_pixel_ray) under view fc: entry distances on the
 * device are measured from there. */
double tl_ray_start(const tb_frame_consts *fc, const tb_camera *cam, int px, int py);

/* Agreement of two depth maps (inf = miss). */
typedef struct tl_depth_cmp {
    long pixels, hits_a, hits_b, hitmiss_diff, both_hit, rel_bad;
    double rel_max, rel_p999;
} tl_depth_cmp;

/* Compares a against b (b is the reference); rel_bad counts both-hit pixels
 * with |a-b|/b > rel_tol. */
tl_depth_cmp tl_compare_depth(const float *a, const double *b, long n, double rel_tol);

/* Prints the comparison and checks the thresholds: identical hit/miss
 * on >= 99.9% of pixels and rel error <= rel_tol on >= 99.9% of hit pixels.
 * Returns 1 on pass. */
int tl_depth_ok(const char *what, const tl_depth_cmp *c, double rel_tol);

/* First-box entries (DESIGN.md "First box per pixel") judged against a
 * double-precision brute force. The device decides in float32, so its ray
 * may sit up to delta[a] texels (grid axis a) off the exact one, and its
 * entry distance may be off by t_tol beyond that. tl_entry_slack bounds
 * both for a camera and a terrain box [lo, hi] (grid space, world z): the
 * kernels form the ray start, the direction and the slab's t in float, each
 * rounding contributing a few FLT_EPSILON of the coordinates involved (the
 * terrain box, the eye) or of the distance travelled (up to the farthest
 * terrain corner, which also bounds every entry); 32 FLT_EPSILON of their
 * sum covers that several times over and is still far below a pixel's
 * footprint. A ray missing a box by more than delta is a miss on every
 * float32 device; one entering it by more than delta is a hit. */
typedef struct tl_entry_slack {
    double delta[3]; /* per grid axis (u, v in texels, z in world units) */
    double t_tol;    /* on an entry distance, world units */
} tl_entry_slack;

tl_entry_slack tl_entry_slack_for(const ref_camera *cam, double sx, double sy, const double lo[3],
                                  const double hi[3]);

/* The brute-force first entry (from the eye, the reference ray o, d) over n
 * boxes lo[b], hi[b]: exact, over the boxes grown by delta (the earliest any
 * float device may see) and shrunk by delta (the latest it may see; inf when
 * no shrunk box is entered). */
typedef struct tl_first_entry {
    double t, t_grown, t_shrunk;
} tl_first_entry;

tl_first_entry tl_first_entry_find(const double o[3], const double d[3], const double (*lo)[3],
                                   const double (*hi)[3], long n, const tl_entry_slack *s);

/* The verdict on a device's answer for one pixel: box [blo, bhi] (NULL: the
 * device gave the pixel no box) entered at t (from the eye). */
typedef enum tl_entry_verdict {
    TL_ENTRY_OK,
    TL_ENTRY_LOST,     /* no box, but a box is entered by more than delta */
    TL_ENTRY_SPURIOUS, /* a box, but the ray passes every box by more than delta */
    TL_ENTRY_WRONG,    /* the device's box is not entered at the device's t */
    TL_ENTRY_LATE      /* another box is entered before the device's t */
} tl_entry_verdict;

tl_entry_verdict tl_entry_judge(const tl_first_entry *e, const double o[3], const double d[3], const double *blo,
                                const double *bhi, double t, const tl_entry_slack *s);

/* Name of a verdict, for messages. */
const char *tl_entry_verdict_name(tl_entry_verdict v);

/* Method A's LOD surface over level-0 cell (a, b) (DESIGN.md "Coarse
 * surfaces"): the level-m cell holding it, m from the level map lv (bw blocks
 * of tau cells per row), its corners point-sampled at multiples of 2^m
 * clamped to the last sample, its extent ext = {u0, u1, v0, v1} clamped to
 * W-1, H-1, its corner heights cz = {u0v0, u1v0, u0v1, u1v1}. A block of -1
 * (no leaf) is taken at level `unleafed`, or has no surface when that is < 0.
 * Returns 0 where there is no surface (also: a nodata corner). */
int tl_lod_patch(const ref_terrain *t, const int *lv, int bw, int tau, int unleafed, long a, long b, double ext[4],
                 double cz[4]);

/* The bilinear height of patch (ext, cz) at grid point (u, v). */
double tl_patch_height(const double ext[4], const double cz[4], double u, double v);

#endif
