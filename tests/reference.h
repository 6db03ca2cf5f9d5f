/* The independent reference: plain C, double precision, written from
 * docs/DESIGN.md alone and sharing no code with host/ or kernels/.
 * Tests compare every kernel against it. */
#ifndef TB_REFERENCE_H
#define TB_REFERENCE_H

#include <stddef.h>

typedef struct ref_terrain {
    int W, H;            /* samples */
    const float *z;      /* W*H heights in world units, row v = 0 SOUTH first
                            (grid space, DESIGN.md), NaN = nodata */
    double sx, sy;       /* world units per texel */
} ref_terrain;

typedef struct ref_camera {
    double eye[3], at[3], up[3]; /* world */
    double fov_deg;              /* vertical */
    int w, h;                    /* pixels */
} ref_camera;

/* The maximum mipmap of DESIGN.md: levels 0..nlevels-1, level k is
 * cw[k] x ch[k] floats at data + offset[k], row j = v index, -INFINITY = void. */
typedef struct ref_mipmap {
    int nlevels;
    int cw[40], ch[40];
    size_t offset[40];
    float *data;
    double zmin, zmax;   /* over non-nodata samples; zmax = max of level L */
} ref_mipmap;

/* Builds it; returns 0 on success, -1 if the terrain has no cells (W < 2 or
 * H < 2, or z NULL) or on allocation failure (mm is then zeroed, and
 * ref_mipmap_free on it is harmless). All-void terrain builds: every level is
 * -inf, zmax = -inf, zmin = the smallest non-NaN sample or +inf if none. */
int ref_mipmap_build(const ref_terrain *t, ref_mipmap *mm);
void ref_mipmap_free(ref_mipmap *mm);

/* One leaf of the split: node (k, i, j), cast level m, and margin: the
 * smallest margin of the decisions taken on its path from the root, the leaf's
 * own included. A small margin means float arithmetic may legitimately decide
 * the other way (tests accept a mismatch only where margin < 1e-4). Exactly:
 * - Frustum, at every node on the path: per side plane p, r_p = max over the
 *   8 corners of (signed distance to p) / |P - E| (sine of the angle, > 0
 *   inside); the node is dropped iff some r_p < 0. Kept: margin
 *   min_p r_p. Dropped (ref_split_ex): max of |r_p| over the dropping planes.
 * - LOD, only where evaluated (k > log2 tau), split or leaf:
 *   |area - thr| / thr with thr = lod_factor tau^2 (inf when area is inf or
 *   thr <= 0, where the comparison cannot flip), and the eye-plane test's
 *   |min over the 4 bottom corners of (P-E).f / |P-E|  -  1e-6|.
 * - The integer tests (k > log2 tau, child exists) have no margin.
 * Always finite: every node on the path takes a frustum decision. */
typedef struct ref_leaf {
    int k, i, j, m;
    double margin;
} ref_leaf;

/* An exact frame's (no_lod) split factor, DESIGN.md's: its boxes split by the
 * same area rule with this factor in place of lod_factor, and every leaf
 * casts at level 0 (m = 0). test-split checks that the renderer's
 * TB_EXACT_BOX_FACTOR is this one. */
#define REF_EXACT_BOX_FACTOR 1.0

/* Recursive traversal with the split rule of DESIGN.md. Returns the number of
 * leaves (in *leaves, malloc'd, in any order; NULL when none), or -1 on
 * allocation failure or invalid input (tau not a power of two >= 1, camera
 * with up parallel to the view or eye == at). An all-void terrain has 0. */
long ref_split(const ref_terrain *t, const ref_mipmap *mm, const ref_camera *cam,
               int tau, double lod_factor, int no_lod, ref_leaf **leaves);

/* ref_split, and also the nodes the frustum dropped (in *dropped, malloc'd,
 * *ndropped of them; m = -1, margin = min of the path's margin and the drop's,
 * see ref_leaf), so a test can judge a device leaf the reference dropped.
 * Leaves and dropped nodes together cover every non-void cell exactly once.
 * dropped and ndropped may be NULL. */
long ref_split_ex(const ref_terrain *t, const ref_mipmap *mm, const ref_camera *cam,
                  int tau, double lod_factor, int no_lod, ref_leaf **leaves,
                  ref_leaf **dropped, long *ndropped);

/* The rasterizer's boxes for the split's leaves (DESIGN.md, "Boxes for the
 * rasterizer"): each leaf's own node, or its children that are not void
 * where max over the children of (Mleaf - Mchild) exceeds gain * slope *
 * 2^m * max(sx, sy), slope = |eye z - Mleaf| / the world horizontal distance
 * from the eye to the leaf's centre (a void child's drop is infinite);
 * children only where their level is at least `first` (the finest level a
 * child box may have on the device). Out: nodes (k, i, j, m) of the boxes, margin = the
 * decision's |drop - need| / need (inf where it cannot flip). Returns their
 * number (*out malloc'd), or -1 when out of memory. */
long ref_raster_boxes(const ref_terrain *t, const ref_mipmap *mm, const ref_camera *cam, const ref_leaf *leaves,
                      long n, double gain, int first, ref_leaf **out);

/* Grid-space box of node (k, i, j): lo = {u0, v0, zmin}, hi = {u1, v1, Mk}. */
void ref_node_box(const ref_mipmap *mm, int k, int i, int j, double lo[3], double hi[3]);

/* The pixel's ray in grid space: origin o, direction d (world |d| = 1, then
 * u and v divided by sx, sy), so t is world distance. */
void ref_pixel_ray(const ref_camera *cam, double sx, double sy, int px, int py,
                   double o[3], double d[3]);

/* Slab test of the grid-space ray against the closed box [lo, hi]. Returns 1
 * and the entry t (clamped to 0 if the origin is inside) and exit t when the
 * ray meets the box at some t >= 0, else 0 (also when lo > hi on an axis).
 * A zero direction component: origin inside that slab (boundary included) -
 * no constraint; outside - miss. t_enter, t_exit may be NULL. */
int ref_ray_box(const double o[3], const double d[3], const double lo[3], const double hi[3],
                double *t_enter, double *t_exit);

/* First hit of the ray with the level-m surface of DESIGN.md, searching
 * t >= t_start up to the exit of the terrain's bounding box (its z slab widened
 * by 1e-9 (1 + max|z|) against rounding). Two-sided: a sign change or a zero
 * of ray z - surface z counts, tangency and a ray lying in the surface too.
 * Returns the hit t (to ~1e-14 relative where the root is well conditioned),
 * or INFINITY on a miss or a zero direction; *steps (may be NULL) gets the
 * number of level-m cells visited, void ones and the hit's included (a DDA step
 * through a cell corner moves diagonally and counts one). m is clamped to
 * [0, 40]. */
double ref_cast(const ref_terrain *t, const ref_mipmap *mm, const double o[3], const double d[3],
                int m, double t_start, long *steps);


/* The level map of method A (DESIGN.md "Level map"): for each block of
 * tau x tau level-0 cells, (bw = ceil((W-1)/tau)) x (bh = ...) of them, the
 * cast level m of the leaf covering it, -1 where no leaf does. Built from a
 * leaf list (k, i, j, m); returns a malloc'd bw*bh array, row-major in j. */
int *ref_level_map(const ref_leaf *leaves, long n, int W, int H, int tau, int *bw, int *bh);

/* First hit t >= t_start of the ray with method A's surface: in every block
 * the level-m surface of its map entry, none where the entry is -1. Walks
 * level-0 cells (unlike the kernel, which walks each region at its own level)
 * and tests, over each level-0 cell's t-interval, the patch of the level-m
 * cell that contains it. Where the ray's height above the surface changes
 * sign across a cell boundary between two non-void cells (only possible where
 * regions of different levels meet), it hits there: the wall closing the
 * crack. *steps (may be NULL) counts level-0 cells visited. */
double ref_cast_map(const ref_terrain *t, const ref_mipmap *mm, const double o[3], const double d[3],
                    const int *map, int bw, int bh, int tau, double t_start, long *steps);

#endif
