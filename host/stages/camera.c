#define _DEFAULT_SOURCE /* M_PI */
#include "camera.h"

#include <math.h>
#include <stddef.h>

/* The layout of kernels/common.h's tb_frame (float16 aligned to 64 bytes,
 * float4 to 16): the buffer is copied byte for byte. */
_Static_assert(offsetof(tb_frame_consts, proj) == 64 && offsetof(tb_frame_consts, org) == 128 &&
                   offsetof(tb_frame_consts, sun) == 176 && sizeof(tb_frame_consts) == 192,
               "tb_frame_consts matches tb_frame");

static double dot3(const double *a, const double *b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

static void cross3(const double *a, const double *b, double *c)
{
    c[0] = a[1] * b[2] - a[2] * b[1];
    c[1] = a[2] * b[0] - a[0] * b[2];
    c[2] = a[0] * b[1] - a[1] * b[0];
}

static int normalize3(double *v)
{
    double n = sqrt(dot3(v, v));
    if (!(n > 0) || !isfinite(n)) return 0;
    for (int i = 0; i < 3; i++) v[i] /= n;
    return 1;
}

tb_status tb_camera_view(const tb_camera *cam, tb_view *view, tb_error *err)
{
    for (int i = 0; i < 3; i++)
        if (!isfinite(cam->eye[i]) || !isfinite(cam->at[i]) || !isfinite(cam->up[i]))
            return tb_fail(err, TB_ECAMERA, "camera: --eye, --at and --up must be finite");
    if (!(cam->fov > 0 && cam->fov < 180))
        return tb_fail(err, TB_ECAMERA, "camera: --fov %g is outside (0, 180) degrees", cam->fov);
    if (cam->w < 1 || cam->h < 1)
        return tb_fail(err, TB_ECAMERA, "camera: --size %dx%d must be at least 1x1", cam->w, cam->h);
    double f[3] = {cam->at[0] - cam->eye[0], cam->at[1] - cam->eye[1], cam->at[2] - cam->eye[2]};
    if (!normalize3(f)) return tb_fail(err, TB_ECAMERA, "camera: --eye equals --at, there is no view direction");
    double up[3] = {cam->up[0], cam->up[1], cam->up[2]};
    if (!normalize3(up)) return tb_fail(err, TB_ECAMERA, "camera: --up is the zero vector");
    double r[3];
    cross3(f, up, r);
    /* sin of the angle between up and the view direction: below ~1e-9 the
     * basis is not defined (SCENE.md: an error, not an image). */
    if (sqrt(dot3(r, r)) < 1e-9 || !normalize3(r))
        return tb_fail(err, TB_ECAMERA, "camera: --up is parallel to the view direction (--at minus --eye)");
    double u[3];
    cross3(r, f, u);
    for (int i = 0; i < 3; i++) {
        view->f[i] = f[i];
        view->r[i] = r[i];
        view->u[i] = u[i];
    }
    view->tany = tan(cam->fov * M_PI / 360.0);
    view->tanx = view->tany * (double)cam->w / (double)cam->h;
    return TB_OK;
}

void tb_camera_default(tb_camera *cam, double xmax, double ymax, double zmin, double zmax)
{
    double cx = 0.5 * xmax, cy = 0.5 * ymax, cz = 0.5 * (zmin + zmax);
    double radius = 0.5 * sqrt(xmax * xmax + ymax * ymax + (zmax - zmin) * (zmax - zmin));
    /* A single sample (or a flat single row) has no extent to frame: look at
     * it from a unit away, scaled up with its height so the offset survives
     * rounding in double. */
    if (!(radius > 0)) radius = fmax(1.0, fabs(cz) * 1e-9);
    double tany = tan(cam->fov * M_PI / 360.0), tanx = tany * cam->w / cam->h;
    /* The footprint's diagonal fits the horizontal field of view; seen from
     * 25 degrees up, its vertical extent is about 0.6 of that. */
    double dist = fmax(radius / sin(atan(tanx)), 0.6 * radius / sin(atan(tany))) * 1.02;
    double el = 25.0 * M_PI / 180.0;
    cam->eye[0] = cx;
    cam->eye[1] = cy - dist * cos(el);
    cam->eye[2] = cz + dist * sin(el);
    cam->at[0] = cx;
    cam->at[1] = cy;
    cam->at[2] = cz;
    cam->up[0] = 0;
    cam->up[1] = 0;
    cam->up[2] = 1;
}

void tb_camera_pack(const tb_camera *cam, const tb_view *view, double sx, double sy, const double box_lo[3],
                    const double box_hi[3], double zref, const double sun[3], tb_frame_consts *fc)
{
    const double g[3] = {sx, sy, 1.0}, eye[3] = {cam->eye[0], cam->eye[1], cam->eye[2] - zref};
    cl_float *c = fc->cam.s, *p = fc->proj.s;
    for (int i = 0; i < 3; i++) {
        c[i] = (cl_float)(eye[i] / g[i]);
        c[4 + i] = (cl_float)view->f[i];
        c[8 + i] = (cl_float)view->r[i];
        c[12 + i] = (cl_float)view->u[i];
        p[i] = (cl_float)(view->f[i] * g[i]);
        p[4 + i] = (cl_float)(view->r[i] * g[i]);
        p[8 + i] = (cl_float)(view->u[i] * g[i]);
    }
    c[3] = p[3] = (cl_float)view->tanx;
    c[7] = p[7] = (cl_float)view->tany;
    c[11] = (cl_float)(1.0 / sx);
    c[15] = (cl_float)(1.0 / sy);
    p[11] = (cl_float)sx;
    p[15] = (cl_float)sy;

    /* k: the nearest box corner's distance along f, less a margin of 1% of
     * the box's diagonal so that starts stay outside the box after rounding;
     * 0 (start at the eye) when the box reaches the eye plane or there is
     * no terrain. Every point of the box lies beyond the plane, so no ray
     * loses a hit by starting there. */
    double k = 0;
    if (box_lo[2] <= box_hi[2]) {
        double dmin = INFINITY, diag2 = 0;
        for (int q = 0; q < 8; q++) {
            double dq = 0;
            for (int i = 0; i < 3; i++) dq += (((q >> i) & 1 ? box_hi[i] : box_lo[i]) - cam->eye[i]) * view->f[i];
            dmin = fmin(dmin, dq);
        }
        for (int i = 0; i < 3; i++) diag2 += (box_hi[i] - box_lo[i]) * (box_hi[i] - box_lo[i]);
        k = fmax(0.0, dmin - 0.01 * sqrt(diag2) - 1e-6 * fabs(dmin));
    }
    /* Start of pixel (x, y) on the image plane: eye + k (f + x r + y u),
     * linear in x and y, so the kernels add two small products to a small
     * centre point in float32 and nothing large cancels. */
    for (int i = 0; i < 3; i++) {
        fc->org.s[i] = (cl_float)((eye[i] + k * view->f[i]) / g[i]);
        fc->org_x.s[i] = (cl_float)(k * view->r[i] / g[i]);
        fc->org_y.s[i] = (cl_float)(k * view->u[i] / g[i]);
        fc->sun.s[i] = (cl_float)sun[i];
    }
    fc->org.s[3] = (cl_float)k;
    fc->org_x.s[3] = (cl_float)(view->tany / cam->h);
    fc->org_y.s[3] = 0;
    fc->sun.s[3] = 0;
}

void tb_sun_direction(double azimuth_deg, double altitude_deg, double sun[3])
{
    double az = azimuth_deg * M_PI / 180.0, alt = altitude_deg * M_PI / 180.0;
    sun[0] = sin(az) * cos(alt); /* east */
    sun[1] = cos(az) * cos(alt); /* north */
    sun[2] = sin(alt);
}
