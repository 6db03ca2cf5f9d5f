/* Colour ramps for the shade stage: gdaldem color-relief's text format and a
 * few built-in ramps by name. Parsing and resolving only (no OpenCL). */
#ifndef TB_RAMP_H
#define TB_RAMP_H

#include "status.h"

#define TB_RAMP_MAX 256 /* entries; far more than any ramp file uses */

/* One line `elevation R G B [A]` or `elevation NAME [A]`: z is a world height, or a percentage of
 * the DEM's height range when percent is set; colours 0..255. */
typedef struct tb_ramp_entry {
    double z;
    int percent;
    double rgb[3];
} tb_ramp_entry;

/* Entries in the file's order; nv: the colour of nodata (has_nv). */
typedef struct tb_ramp {
    int n;
    tb_ramp_entry e[TB_RAMP_MAX];
    int has_nv;
    double nv[3];
} tb_ramp;

/* How a height between entries is coloured (--color-mode, gdaldem
 * color-relief's modes): INTERPOLATE linearly (the default), EXACT an
 * entry's colour only where the height matches it (-exact_color_entry;
 * black elsewhere), NEAREST the nearest entry's (-nearest_color_entry). */
typedef enum { TB_RAMP_INTERPOLATE = 0, TB_RAMP_EXACT, TB_RAMP_NEAREST } tb_ramp_mode;

/* "interpolate", "exact" or "nearest" into *mode; TB_EUSAGE naming
 * --color-mode otherwise. */
tb_status tb_ramp_mode_parse(const char *name, tb_ramp_mode *mode, tb_error *err);

/* The colour names a ramp line may give in place of R G B (GDAL's:
 * "white, black, ..."), and one's 0..255 components (0 if unknown). */
const char *tb_ramp_colour_names(void);
int tb_ramp_colour_lookup(const char *name, double rgb[3]);

/* The built-in ramps' names, comma separated ("terrain, gray, ..."). */
const char *tb_ramp_builtin_names(void);

/* spec: a built-in ramp's name, else a ramp file's path. An unknown name (no
 * '/' or '.', and no such file) is TB_EUSAGE; an unreadable file TB_EIO; a
 * malformed line TB_EFORMAT naming the file and line. */
tb_status tb_ramp_load(const char *spec, tb_ramp *r, tb_error *err);

/* Reads a ramp file (gdaldem color-relief's format, see README). */
tb_status tb_ramp_read(const char *path, tb_ramp *r, tb_error *err);

/* The entries at world heights, percentages taken of [zmin, zmax] (the DEM's
 * non-void world heights), sorted by height (stably: equal heights keep the
 * file's order), colours in [0, 1]: n entries into z[] and rgb[][3]. */
void tb_ramp_resolve(const tb_ramp *r, double zmin, double zmax, double *z, double (*rgb)[3]);

#endif
