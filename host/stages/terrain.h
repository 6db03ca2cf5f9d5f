/* A DEM on the device: heights in world units measured from zref, their
 * median, rows flipped so that row v = 0 is the south edge (grid space,
 * docs/DESIGN.md). Heights near zref keep float32's digits for the relief,
 * not for an offset (2e4 m of it costs 0.002 per ulp). This is the only
 * module that knows the heights sit in one buffer; a tiled terrain would
 * replace it behind the same fields the stages read. */
#ifndef TB_TERRAIN_H
#define TB_TERRAIN_H

#include "clctx.h"
#include "dem.h"

/* How the heights are stored on the device. AUTO: as 16-bit integers where
 * every sample is an integer and the DEM's range spans at most 65534 raw
 * steps (SRTM, most GeoTIFFs: half the bytes, and the same surface: see
 * tb_terrain), float otherwise. FLOAT: float always (for comparisons). */
typedef enum { TB_HEIGHTS_AUTO = 0, TB_HEIGHTS_FLOAT } tb_heights;

typedef struct tb_terrain {
    cl_mem z;            /* W*H samples, row v = 0 south. float: z = h * sz - zref (in double, then
                            rounded), NaN = nodata. z16: shorts q with z = q * zq (float product),
                            -32768 = nodata; q = h - zref / sz exactly */
    int novoid;          /* no sample is nodata (kernels build with -DTB_NO_VOIDS) */
    int z16;             /* the samples are shorts (kernels build with -DTB_Z16, tb_terrain_options) */
    float zq;            /* z16: world units per raw step, (float)sz; 1 otherwise */
    int W, H;
    double sx, sy, sz;   /* world units per texel and per raw unit */
    double zref;         /* world height of the device's z = 0 (0 if every sample is nodata) */
    double zbase;        /* z16: the raw height stored as q = 0 (zref = zbase sz); 0 otherwise */
    float zmin, zmax;    /* over non-nodata samples, device frame: world - zref (NaN if none) */
    /* The largest change of the device's heights between neighbouring
     * samples of a row (lip_u) and of a column (lip_v), as the kernels
     * decode them: the bilinear surface changes by at most that per texel
     * along each axis. INFINITY where not known (voids, or a pyramid of an
     * older format): the ray cast's column bound (raycast.h) is then off. */
    float lip_u, lip_v;
} tb_terrain;

/* Uploads dem with the given scales, the heights stored as `heights` asks.
 * Fails with TB_ELIMIT, stating the sizes, when the heights do not fit the
 * device's max allocation or memory. */
tb_status tb_terrain_upload(tb_cl *cl, const tb_dem *dem, double sx, double sy, double sz, tb_heights heights,
                            tb_terrain *t, tb_error *err);
/* tb_terrain_upload that also hands back (in *keep, malloc'd, on success)
 * the samples as it stored them, for a tile pool to cut its tiles from. */
tb_status tb_terrain_upload_keep(tb_cl *cl, const tb_dem *dem, double sx, double sy, double sz, tb_heights heights,
                                 tb_terrain *t, void **keep, tb_error *err);
/* What the encoding of a DEM's heights depends on. */
typedef struct tb_terrain_stats {
    int W, H;
    int integral;        /* every non-nodata raw sample is an integer */
    int novoid;          /* no raw sample is nodata (0: unknown, or some are) */
    double hmin, hmax;   /* their raw range; hmin > hmax when all are nodata */
    double median;       /* raw, of the samples tb_dem_median_stride picks (0 if none) */
    double lip_u, lip_v; /* raw: the largest difference of neighbours in a row, in a column
                            (NaN: unknown, or voids) */
} tb_terrain_stats;

/* Every field of t but the buffer z, from the stats of a DEM: what
 * tb_terrain_upload of that DEM gives (a tiled terrain, whose heights never
 * sit in one buffer, takes its stats from its pyramid file). */
void tb_terrain_describe(const tb_terrain_stats *st, double sx, double sy, double sz, tb_heights heights,
                         tb_terrain *t);
/* n raw samples (NaN = nodata) as t stores them, into dst (shorts or floats). */
void tb_terrain_encode_row(const tb_terrain *t, const float *raw, size_t n, void *dst);

/* zmin and zmax as the kernels take them: 0 for an all-void terrain (NaN
 * bounds), where no ray can hit anything anyway. */
void tb_terrain_zrange(const tb_terrain *t, float *zmin, float *zmax);

/* The build options of a kernel that reads the heights ("-DTB_Z16" or ""). */
const char *tb_terrain_options(const tb_terrain *t);

/* Whether every sample's index fits 32 bits: a lane walk's gathers may then
 * take -DTB_INDEX32 (kernels/lanes.h). */
int tb_terrain_index32(const tb_terrain *t);

/* "int16" or "float32", for --stats. */
const char *tb_terrain_format(const tb_terrain *t);

void tb_terrain_release(tb_terrain *t);

#endif
