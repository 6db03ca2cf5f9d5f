/* Camera paths for `terrabox render --path FILE`: keyframes read from a text
 * file and interpolated into one camera per frame. docs/PATHS.md has the
 * same description with examples.
 *
 * Format (plain text, "C" locale numbers as strtod reads them):
 *   - One keyframe per line: `eye_x eye_y eye_z  at_x at_y at_z  fov_deg`,
 *     seven numbers in world units (SCENE.md) and degrees. Any run of spaces,
 *     tabs and commas separates them, so `1,2,3, 4,5,6, 60` works too.
 *   - `#` starts a comment that runs to the end of the line. Blank lines and
 *     comment-only lines are ignored; CRLF line endings are accepted.
 *   - `up X Y Z` (at most once, anywhere in the file) sets the up vector of
 *     the whole path; the default is `0 0 1`.
 *   - `lonlat LON LAT ALT  LON LAT ALT  fov_deg`: a keyframe in degrees and
 *     metres (eye, then look-at) for a geographic DEM, placed by
 *     tb_path_georef once the DEM is known (georef.h); the two forms mix.
 *   - 1 to TB_PATH_MAX_KEYS keyframes. One keyframe is a still camera.
 *   - Each keyframe must be a valid camera on its own: finite numbers with
 *     |value| <= TB_PATH_MAX_COORD, fov in (0, 180), look-at distinct from eye
 *     (farther apart than 1e-9 of their coordinates' magnitude), and a view
 *     direction whose angle to up has a sine of at least TB_PATH_MIN_SINE.
 *
 * Errors are one line, "NAME:LINE: problem", e.g.
 *   "flight.path:7: expected 7 numbers, got 5"
 *   "flight.path:9: not a number: 'abc'"
 *   "flight.path:12: fov 190 is outside (0, 180)"
 *
 * Interpolation: keyframe k sits at time k / (n - 1) of the path, and frame f
 * of N at time f / (N - 1), so frame 0 is the first keyframe, frame N-1 the
 * last, and the keyframes are spread evenly over the frames. Eye and look-at
 * follow a uniform Catmull-Rom spline through every keyframe (the two ends
 * continue the first and last segment in a straight line). Uniform, not
 * centripetal, because keyframes are evenly spaced in *time*: the uniform
 * spline is C1 in the frame number, so the camera's velocity has no jumps at
 * keyframes. The fov is interpolated linearly between neighbouring keyframes.
 * Where an interpolated eye coincides with its look-at, or the view direction
 * becomes parallel to up (by the keyframe checks' thresholds), although no
 * keyframe is degenerate, the look-at is moved to eye + (at - eye) of the
 * nearest keyframe (the later one on a tie); should that still fail to
 * rounding, the frame is that keyframe's camera. So every frame is a valid
 * camera, and the same one on every run. */
#ifndef TB_PATH_H
#define TB_PATH_H

#include "camera.h"
#include "georef.h"
#include "status.h"

#define TB_PATH_MAX_KEYS  100000
/* Coordinates beyond this are taken as typos; the bound also keeps every
 * spline evaluation far from overflow. */
#define TB_PATH_MAX_COORD 1e12
/* Smallest accepted sine of the angle between view direction and up (the
 * camera's basis is ill-conditioned below it). */
#define TB_PATH_MIN_SINE  1e-6
/* Largest path file tb_path_load reads (bytes): 100000 keyframes need ~10 MB. */
#define TB_PATH_MAX_FILE  ((long)64 << 20)

typedef struct tb_path_key {
    double eye[3], at[3];
    double fov;  /* degrees */
    long line;   /* its line in the file, for messages */
    int lonlat;  /* eye and at are (lon, lat, alt) until tb_path_georef */
} tb_path_key;

typedef struct tb_path {
    tb_path_key *keys; /* n keyframes, owned; tb_path_free */
    int n;
    double up[3];      /* the whole path's up vector */
    int lonlat;        /* keyframes still in lon/lat (tb_path_georef converts them) */
} tb_path;

/* Parses NUL-terminated text; name is what messages call it (NULL: "path").
 * On success path holds n >= 1 keyframes. On failure path is left empty
 * (tb_path_free is still safe) and the status is TB_EFORMAT (TB_ELIMIT for
 * more than TB_PATH_MAX_KEYS keyframes, TB_ENOMEM), err "NAME:LINE: problem". */
tb_status tb_path_parse(const char *text, const char *name, tb_path *path, tb_error *err);

/* Reads file and parses it as tb_path_parse does, naming file in messages.
 * TB_EIO if it cannot be opened or read, TB_ELIMIT beyond TB_PATH_MAX_FILE
 * bytes, TB_EFORMAT for a NUL byte (not a text file) or any parse error. */
tb_status tb_path_load(const char *file, tb_path *path, tb_error *err);

/* The camera of frame `frame` of `nframes` (frame clamped to [0, nframes-1],
 * nframes < 1 taken as 1): sets cam->eye, at, up and fov and keeps cam->w and
 * cam->h. A frame that falls on a keyframe gets that keyframe's exact values;
 * nframes == 1 and one-keyframe paths give the first keyframe. path must have
 * been filled by tb_path_parse or tb_path_load (n >= 1); an empty path leaves
 * cam untouched. For a valid path and size every camera passes tb_camera_view. */
void tb_path_camera(const tb_path *path, int frame, int nframes, tb_camera *cam);

/* Places every `lonlat` keyframe in world coordinates through g (NULL:
 * the DEM has no geographic georeferencing, an error for such a path) and
 * checks it as the parser checks world keyframes; name is the file, for
 * "NAME:LINE: problem" messages (TB_EFORMAT; TB_EUSAGE without g). Far
 * outside the DEM is legal: the first such keyframe's warning goes to warn
 * (warn[0] = 0 if none). A path without lonlat keyframes is left as it is;
 * on failure the path is still the caller's to tb_path_free. */
tb_status tb_path_georef(tb_path *path, const tb_georef *g, const char *name, char *warn, size_t nwarn,
                         tb_error *err);

void tb_path_free(tb_path *path);

/* A text file read whole into a malloc'd buffer with one spare byte past
 * *len (for a terminator), up to TB_PATH_MAX_FILE bytes (TB_ELIMIT beyond,
 * TB_EIO when unreadable); shared with the GPX reader. */
tb_status tb_path_read_text(const char *file, char **out, size_t *len, tb_error *err);

#endif
