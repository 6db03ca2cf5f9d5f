/* The pinhole camera of SCENE.md, its validation, the default view, and its
 * packing into the float16 the kernels take (kernels/common.h). */
#ifndef TB_CAMERA_H
#define TB_CAMERA_H

#include "clctx.h"
#include "status.h"

typedef struct tb_camera {
    double eye[3], at[3], up[3]; /* world */
    double fov;                  /* vertical field of view, degrees, in (0, 180) */
    int w, h;                    /* image size, pixels */
} tb_camera;

/* The orthonormal basis and the image-plane half extents. */
typedef struct tb_view {
    double f[3], r[3], u[3];
    double tanx, tany;           /* tan(fov/2) * w/h, tan(fov/2) */
} tb_view;

/* Checks the camera (eye != at, up not parallel to the view direction, fov in
 * (0, 180), finite values, sane size) and computes its basis. TB_ECAMERA on error. */
tb_status tb_camera_view(const tb_camera *cam, tb_view *view, tb_error *err);

/* The default view of a terrain spanning [0, xmax] x [0, ymax] x [zmin, zmax]
 * in world units: from the south, 25 degrees above the horizon, far enough
 * that the whole terrain fits the image (cam->fov, w and h must be set). */
void tb_camera_default(tb_camera *cam, double xmax, double ymax, double zmin, double zmax);

/* Everything a frame's kernels know of the view (kernels/common.h, tb_frame),
 * in the device frame: grid space, z measured from the terrain's zref
 * (terrain.h). It reaches the kernels as one small constant buffer rather
 * than as vector arguments by value, which tools handle worst (Oclgrind 21.10
 * crashes on a float4 argument) and which would take six arguments.
 *
 * A pixel's ray starts on the plane n.f = k (the eye moved k along the view
 * direction), not at the eye: with the plane just before the terrain box the
 * start is a box-sized number, so float32 keeps its digits for where the ray
 * meets the terrain however far the camera is (docs/PRECISION.md). */
typedef struct tb_frame_consts {
    cl_float16 cam;  /* common.h: eye, basis and scales */
    cl_float16 proj; /* split.cl: the basis dualised to grid space */
    cl_float4 org;   /* xyz: start of the ray through the image centre; w: k, world units */
    cl_float4 org_x; /* xyz: the start's move per unit of image-plane x; w: tan(fov/2) / h, image-plane x or y per half pixel */
    cl_float4 org_y; /* xyz: the same for y; w unused */
    cl_float4 sun;   /* xyz: unit vector towards the sun (world) */
} tb_frame_consts;

/* Packs the view for a terrain whose box spans [box_lo, box_hi] in world
 * units (box_lo[2] > box_hi[2]: no terrain), with the device frame's z
 * origin at zref. sx, sy: world units per texel; sun: unit vector towards
 * the sun (world). */
void tb_camera_pack(const tb_camera *cam, const tb_view *view, double sx, double sy, const double box_lo[3],
                    const double box_hi[3], double zref, const double sun[3], tb_frame_consts *fc);

/* The unit vector towards a sun at azimuth_deg (clockwise from north, +Y)
 * and altitude_deg above the horizon, gdaldem hillshade's convention. */
void tb_sun_direction(double azimuth_deg, double altitude_deg, double sun[3]);

#endif
