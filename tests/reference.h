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

/* Builds it; returns 0 on success, -1 if the terrain has no cells. */
int ref_mipmap_build(const ref_terrain *t, ref_mipmap *mm);
void ref_mipmap_free(ref_mipmap *mm);

/* One leaf of the split: node (k, i, j), cast level m, and the smallest
 * relative margin of any frustum or LOD decision on its path from the root
 * (|value - threshold| / max(|threshold|, tiny)); a small margin means float
 * arithmetic may legitimately decide the other way. */
typedef struct ref_leaf {
    int k, i, j, m;
    double margin;
} ref_leaf;

/* Recursive traversal with the split rule of DESIGN.md. Returns the number of
 * leaves (in *leaves, malloc'd, in any order), or -1 on allocation failure. */
long ref_split(const ref_terrain *t, const ref_mipmap *mm, const ref_camera *cam,
               int tau, double lod_factor, int no_lod, ref_leaf **leaves);

/* Grid-space box of node (k, i, j): lo = {u0, v0, zmin}, hi = {u1, v1, Mk}. */
void ref_node_box(const ref_mipmap *mm, int k, int i, int j, double lo[3], double hi[3]);

/* The pixel's ray in grid space: origin o, direction d (world |d| = 1, then
 * u and v divided by sx, sy), so t is world distance. */
void ref_pixel_ray(const ref_camera *cam, double sx, double sy, int px, int py,
                   double o[3], double d[3]);

/* Slab test of the grid-space ray against box [lo, hi]. Returns 1 and the entry
 * t (clamped to 0 if the origin is inside) when the ray meets the box at some
 * t >= 0, else 0. */
int ref_ray_box(const double o[3], const double d[3], const double lo[3], const double hi[3],
                double *t_enter, double *t_exit);

/* First hit of the ray with the level-m surface of DESIGN.md, searching
 * t >= t_start up to the exit of the terrain's bounding box. Returns the hit t,
 * or INFINITY on a miss; *steps (may be NULL) gets the number of cells visited. */
double ref_cast(const ref_terrain *t, const ref_mipmap *mm, const double o[3], const double d[3],
                int m, double t_start, long *steps);

#endif
