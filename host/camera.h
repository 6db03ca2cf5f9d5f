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

/* The kernels' cameras: cam in grid space (common.h), proj dualised to grid
 * space (split.cl). sx, sy: world units per texel. */
void tb_camera_pack(const tb_camera *cam, const tb_view *view, double sx, double sy,
                    cl_float16 *gcam, cl_float16 *proj);

#endif
