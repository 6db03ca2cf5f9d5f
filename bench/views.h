/* The paper's views (bench/views.txt, embedded at build time): the one list
 * of cameras and scales that bench/views.sh reads for the shell benchmarks. */
#ifndef TB_BENCH_VIEWS_H
#define TB_BENCH_VIEWS_H

#include <stddef.h>

#include "camera.h"
#include "status.h"

/* The paper DEM's scales from the file's scale line (world units per column,
 * per row, per raw unit). TB_EFORMAT if the embedded file is malformed. */
tb_status bl_views_scale(double *sx, double *sy, double *sz, tb_error *err);

/* The camera of view `name`: eye, at, fov from its line, up 0,0,1; cam->w
 * and cam->h are left as the caller set them. TB_EUSAGE naming the views
 * there are when there is no such view, TB_EFORMAT if its line is malformed. */
tb_status bl_view_named(const char *name, tb_camera *cam, tb_error *err);

/* The view names in file order joined by `sep` ("low|ground|high|north"),
 * into buf; truncated to fit n bytes. Returns buf. */
const char *bl_view_names(const char *sep, char *buf, size_t n);

#endif
