/* GPX tracks as camera paths (`terrabox render --path track.gpx`).
 *
 * Reading: a small hand-written scanner, not an XML parser. Every
 * `<trkpt ...>` element (in file order, all tracks and segments as one)
 * gives a point from its `lat` and `lon` attributes (either quote style) and
 * its optional `<ele>` child (metres). Comments are skipped; other elements
 * are ignored. Errors name the file and line: no points, a missing or
 * malformed attribute, a latitude beyond +-90, an unterminated tag.
 *
 * The camera: the track is resampled into keyframes evenly spaced along
 * its length (in world x, y), as many as it has distinct points, so the
 * camera moves at constant speed. Each keyframe's eye is `height` metres
 * above the track there: above the point's ele where the track has one,
 * else above the DEM's surface; its look-at is the track (ele or surface,
 * no height added) `ahead` world units further along, continuing straight
 * past the last point. The path then interpolates as any path (path.h). */
#ifndef TB_GPX_H
#define TB_GPX_H

#include "dem.h"
#include "georef.h"
#include "path.h"

typedef struct tb_gpx_point {
    double lat, lon, ele; /* degrees, degrees, metres */
    int has_ele;
    long line;            /* of its <trkpt, for messages */
} tb_gpx_point;

typedef struct tb_gpx {
    tb_gpx_point *pts;    /* n points, owned; tb_gpx_free */
    int n;
} tb_gpx;

/* Parses text[0..len) (NUL bytes are errors); name is used in messages.
 * TB_EFORMAT "NAME:LINE: problem", or "NAME: no track points ..." for none;
 * on failure gpx is empty. */
tb_status tb_gpx_parse(const char *text, size_t len, const char *name, tb_gpx *gpx, tb_error *err);
/* Reads file (as tb_path_read_text does) and parses it. */
tb_status tb_gpx_load(const char *file, tb_gpx *gpx, tb_error *err);
void tb_gpx_free(tb_gpx *gpx);

/* A file name ending in .gpx (any case): --path reads it as a track. */
int tb_gpx_is_gpx_name(const char *file);

typedef struct tb_gpx_camera {
    double height; /* metres above the track (scaled by g->zscale, as altitudes are) */
    double ahead;  /* world units along the track to the look-at point, > 0 */
    double fov;    /* degrees */
} tb_gpx_camera;

/* The keyframes of the track's camera path (path->up = 0 0 1). dem gives
 * the surface under points without ele (its samples times sz, bilinear,
 * clamped to the footprint; voids skipped; a point with no valid sample
 * near takes the DEM's highest). TB_EFORMAT naming the file when the track
 * has fewer than two distinct places, or a keyframe is not a valid camera. */
tb_status tb_gpx_path(const tb_gpx *gpx, const char *name, const tb_georef *g, const tb_dem *dem, double sz,
                      const tb_gpx_camera *c, tb_path *path, tb_error *err);

#endif
