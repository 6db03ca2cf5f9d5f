/* Mosaics of DEM tiles: placement from the headers, windows read tile by tile. */
#define _POSIX_C_SOURCE 200809L

#include "dem_mosaic.h"

#include <dirent.h>
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/stat.h>

/* GeoTIFF tiles: pixel sizes equal to this relative tolerance are one size,
 * and an origin this close (in pixels) to the grid is on it. */
#define PIXEL_SIZE_RTOL 1e-9
#define GRID_TOL 1e-6
/* Offsets beyond this many pixels are taken as a corrupt georeferencing. */
#define MAX_OFFSET 1e12

/* One tile's header while the mosaic is placed. */
typedef struct tile_head {
    const char *path;
    int index;           /* in the caller's list: ties and messages keep its order */
    tb_dem_info info;
    int lat, lon;        /* SRTM: the square's south-west corner */
    int64_t col, row;    /* placement before the shift to (0, 0) */
} tile_head;

static int cmp_placement(const void *a, const void *b)
{
    const tile_head *x = a, *y = b;
    if (x->row != y->row) return x->row < y->row ? -1 : 1;
    if (x->col != y->col) return x->col < y->col ? -1 : 1;
    return (x->index > y->index) - (x->index < y->index);
}

static int cmp_int(const void *a, const void *b)
{
    int x = *(const int *)a, y = *(const int *)b;
    return (x > y) - (x < y);
}

static int cmp_name(const void *a, const void *b)
{
    return strcmp(*(char *const *)a, *(char *const *)b);
}

static const char *square_name(int lat, int lon, char buf[32])
{
    snprintf(buf, 32, "%c%02d%c%03d", lat < 0 ? 'S' : 'N', abs(lat), lon < 0 ? 'W' : 'E', abs(lon));
    return buf;
}

/* What a tile is: SRTM (placed by its name) or GeoTIFF (by its origin). */
static tb_status classify(tile_head *t, int *srtm, tb_error *err)
{
    const tb_dem_info *d = &t->info;
    if (d->bands > 1)
        return tb_fail(err, TB_EFORMAT, "%s: %d bands: a mosaic takes single-band tiles", t->path, d->bands);
    if (!strcmp(d->format, "SRTM hgt")) {
        if (!tb_hgt_parse_name(t->path, &t->lat, &t->lon))
            return tb_fail(err, TB_EFORMAT,
                           "%s: an .hgt tile is placed by its name, which must start with its square "
                           "(like N36W117.hgt)", t->path);
        *srtm = 1;
        return TB_OK;
    }
    if (!strcmp(d->format, "GeoTIFF") && d->has_origin) {
        *srtm = 0;
        return TB_OK;
    }
    return tb_fail(err, TB_EFORMAT,
                   "%s: %s without a north-up georeferencing (ModelPixelScale and ModelTiepoint, or an "
                   "unrotated ModelTransformation): a mosaic cannot place it", t->path, d->format);
}

/* Degree squares: tile (lat, lon) at column (lon - west) (n-1), row (north - lat) (n-1). */
static tb_status place_srtm(tile_head *t, int count, tb_mosaic *m, tb_error *err)
{
    int n = t[0].info.width;
    int lat_lo = t[0].lat, lat_hi = t[0].lat, lon_lo = t[0].lon, lon_hi = t[0].lon;
    for (int i = 0; i < count; i++) {
        const tb_dem_info *d = &t[i].info;
        if (d->width != n || d->height != n)
            return tb_fail(err, TB_EFORMAT,
                           "%s: %d x %d samples, but %s has %d x %d: the tiles of an SRTM mosaic have one size",
                           t[i].path, d->width, d->height, t[0].path, n, n);
        if (t[i].lat < lat_lo) lat_lo = t[i].lat;
        if (t[i].lat > lat_hi) lat_hi = t[i].lat;
        if (t[i].lon < lon_lo) lon_lo = t[i].lon;
        if (t[i].lon > lon_hi) lon_hi = t[i].lon;
    }
    int rows = lat_hi - lat_lo + 1, cols = lon_hi - lon_lo + 1;
    uint64_t w = (uint64_t)(n - 1) * cols + 1, h = (uint64_t)(n - 1) * rows + 1;
    if (w > TB_DEM_MAX_SIDE || h > TB_DEM_MAX_SIDE)
        return tb_fail(err, TB_ELIMIT, "%s: a mosaic of %d x %d squares is %llu x %llu samples: a side exceeds "
                       "the limit of %d", m->name, cols, rows, (unsigned long long)w, (unsigned long long)h,
                       TB_DEM_MAX_SIDE);
    for (int i = 0; i < count; i++) {
        t[i].col = (int64_t)(t[i].lon - lon_lo) * (n - 1);
        t[i].row = (int64_t)(lat_hi - t[i].lat) * (n - 1);
    }
    m->width = (int)w;
    m->height = (int)h;
    m->squares = rows * cols;
    m->geographic = 1;
    m->dx = m->dy = 1.0 / (n - 1);
    m->west = lon_lo;
    m->east = lon_hi + 1;
    m->north = lat_hi + 1;
    m->south = lat_lo;
    /* As one tile (dem_hgt.c): a step of 1/(n-1) degree, east-west at the
     * centre latitude. */
    tb_dem_geographic_scale(m->dx, m->dy, (m->north + m->south) / 2, &m->sx, &m->sy);
    snprintf(m->format, sizeof m->format, "SRTM hgt mosaic");
    return TB_OK;
}

/* Whole pixel offsets from the first tile's origin, on its pixel size. */
static tb_status place_geotiff(tile_head *t, int count, tb_mosaic *m, tb_error *err)
{
    const tb_dem_info *ref = &t[0].info;
    double dx = ref->dx, dy = ref->dy;
    for (int i = 0; i < count; i++) {
        const tb_dem_info *d = &t[i].info;
        if (d->geographic != ref->geographic)
            return tb_fail(err, TB_EFORMAT, "%s: %s coordinates, but %s has %s: a mosaic takes one kind",
                           t[i].path, d->geographic ? "geographic" : "projected", t[0].path,
                           ref->geographic ? "geographic" : "projected");
        if (fabs(d->dx - dx) > PIXEL_SIZE_RTOL * dx || fabs(d->dy - dy) > PIXEL_SIZE_RTOL * dy)
            return tb_fail(err, TB_EFORMAT,
                           "%s: pixel size %.12g x %.12g, but %s has %.12g x %.12g: the tiles of a GeoTIFF "
                           "mosaic have one pixel size", t[i].path, d->dx, d->dy, t[0].path, dx, dy);
        double fc = (d->x0 - ref->x0) / dx, fr = (ref->y0 - d->y0) / dy;
        if (!(fabs(fc) < MAX_OFFSET && fabs(fr) < MAX_OFFSET))
            return tb_fail(err, TB_ELIMIT, "%s: its origin (%.12g, %.12g) is %.6g columns, %.6g rows from %s's",
                           t[i].path, d->x0, d->y0, fc, fr, t[0].path);
        double c = nearbyint(fc), r = nearbyint(fr);
        if (fabs(fc - c) > GRID_TOL || fabs(fr - r) > GRID_TOL)
            return tb_fail(err, TB_EFORMAT,
                           "%s: its origin (%.12g, %.12g) is %.9g columns, %.9g rows from %s's: not on the same "
                           "grid (a whole number of pixels)", t[i].path, d->x0, d->y0, fc, fr, t[0].path);
        t[i].col = (int64_t)c;
        t[i].row = (int64_t)r;
    }
    int64_t c_lo = t[0].col, r_lo = t[0].row, c_hi = INT64_MIN, r_hi = INT64_MIN;
    for (int i = 0; i < count; i++) {
        if (t[i].col < c_lo) c_lo = t[i].col;
        if (t[i].row < r_lo) r_lo = t[i].row;
        if (t[i].col + t[i].info.width > c_hi) c_hi = t[i].col + t[i].info.width;
        if (t[i].row + t[i].info.height > r_hi) r_hi = t[i].row + t[i].info.height;
    }
    int64_t w = c_hi - c_lo, h = r_hi - r_lo;
    if (w > TB_DEM_MAX_SIDE || h > TB_DEM_MAX_SIDE)
        return tb_fail(err, TB_ELIMIT, "%s: the tiles span %lld x %lld samples: a side exceeds the limit of %d",
                       m->name, (long long)w, (long long)h, TB_DEM_MAX_SIDE);
    for (int i = 0; i < count; i++) {
        t[i].col -= c_lo;
        t[i].row -= r_lo;
    }
    m->width = (int)w;
    m->height = (int)h;
    m->geographic = ref->geographic;
    m->epsg = ref->epsg;
    m->dx = dx;
    m->dy = dy;
    m->west = ref->x0 + (double)c_lo * dx;
    m->north = ref->y0 - (double)r_lo * dy;
    m->east = m->west + (double)(w - 1) * dx;
    m->south = m->north - (double)(h - 1) * dy;
    if (m->geographic) {
        /* As one GeoTIFF (dem_tiff.c): degrees to metres at the centre latitude. */
        tb_dem_geographic_scale(dx, dy, (m->north + m->south) / 2, &m->sx, &m->sy);
    } else {
        m->sx = dx;
        m->sy = dy;
    }
    snprintf(m->format, sizeof m->format, "GeoTIFF mosaic");
    return TB_OK;
}

/* Samples of the bounding rectangle that no tile covers: rows in bands
 * between tile edges, per band the union of the tiles' columns. */
static tb_status count_voids(tb_mosaic *m, tb_error *err)
{
    int n = m->count;
    int *ys = malloc(sizeof *ys * 2 * (size_t)n);
    int *iv = malloc(sizeof *iv * 2 * (size_t)n); /* (start, end) pairs */
    if (!ys || !iv) {
        free(ys);
        free(iv);
        return tb_fail(err, TB_ENOMEM, "%s: cannot allocate for %d tiles", m->name, n);
    }
    for (int i = 0; i < n; i++) {
        ys[2 * i] = m->tiles[i].y0;
        ys[2 * i + 1] = m->tiles[i].y0 + m->tiles[i].height;
    }
    qsort(ys, 2 * (size_t)n, sizeof *ys, cmp_int);
    uint64_t voids = 0;
    for (int b = 0; b + 1 < 2 * n; b++) {
        int ya = ys[b], yb = ys[b + 1];
        if (ya == yb) continue;
        int k = 0;
        for (int i = 0; i < n; i++) {
            const tb_mosaic_tile *t = &m->tiles[i];
            if (t->y0 <= ya && ya < t->y0 + t->height) {
                iv[2 * k] = t->x0;
                iv[2 * k + 1] = t->x0 + t->width;
                k++;
            }
        }
        /* Pairs sort by their start (memory order: start, end). */
        qsort(iv, (size_t)k, 2 * sizeof *iv, cmp_int);
        int64_t covered = 0, reach = 0;
        for (int i = 0; i < k; i++) {
            int64_t s = iv[2 * i] > reach ? iv[2 * i] : reach, e = iv[2 * i + 1];
            if (e > s) covered += e - s;
            if (e > reach) reach = e;
        }
        voids += (uint64_t)(yb - ya) * (uint64_t)(m->width - covered);
    }
    free(ys);
    free(iv);
    m->void_samples = voids;
    return TB_OK;
}

/* The tiles' sample type and nodata, where they agree. */
static void common_samples(const tile_head *t, int count, tb_mosaic *m)
{
    snprintf(m->sample_type, sizeof m->sample_type, "%s", t[0].info.sample_type);
    m->has_nodata = t[0].info.has_nodata;
    m->nodata = t[0].info.nodata;
    for (int i = 1; i < count; i++) {
        if (strcmp(t[i].info.sample_type, m->sample_type))
            snprintf(m->sample_type, sizeof m->sample_type, "mixed");
        if (!t[i].info.has_nodata || !(t[i].info.nodata == m->nodata))
            m->has_nodata = 0;
    }
    if (!m->has_nodata) m->nodata = 0;
}

static tb_status read_heads(const char *const *paths, int count, tile_head *t, int *srtm, tb_error *err)
{
    for (int i = 0; i < count; i++) {
        t[i].path = paths[i];
        t[i].index = i;
        tb_status st = tb_dem_info_read(paths[i], &t[i].info, err);
        if (st != TB_OK) return st;
        int is_srtm = 0;
        if ((st = classify(&t[i], &is_srtm, err)) != TB_OK) return st;
        if (i == 0) *srtm = is_srtm;
        else if (is_srtm != *srtm)
            return tb_fail(err, TB_EFORMAT, "%s is %s, but %s is %s: a mosaic takes tiles of one format", paths[i],
                           is_srtm ? "an SRTM .hgt tile" : "a GeoTIFF", paths[0],
                           *srtm ? "an SRTM .hgt tile" : "a GeoTIFF");
    }
    return TB_OK;
}

/* Sorted north first, then west: equal neighbours are two files for one place. */
static tb_status check_duplicates(const tile_head *t, int count, int srtm, tb_error *err)
{
    for (int i = 1; i < count; i++) {
        if (t[i].col != t[i - 1].col || t[i].row != t[i - 1].row) continue;
        char sq[32];
        if (srtm)
            return tb_fail(err, TB_EFORMAT, "%s and %s are two files for one square (%s)", t[i - 1].path,
                           t[i].path, square_name(t[i].lat, t[i].lon, sq));
        return tb_fail(err, TB_EFORMAT, "%s and %s are two files for one place (origin %.12g, %.12g)",
                       t[i - 1].path, t[i].path, t[i].info.x0, t[i].info.y0);
    }
    return TB_OK;
}

static tb_status mosaic_open(const char *const *paths, int count, tb_mosaic *m, tb_error *err)
{
    if (count < 1) return tb_fail(err, TB_EUSAGE, "a mosaic needs at least one tile");
    size_t len = strlen(paths[0]) + 48;
    m->name = malloc(len);
    tile_head *t = calloc((size_t)count, sizeof *t);
    m->tiles = calloc((size_t)count, sizeof *m->tiles);
    if (!m->name || !t || !m->tiles) {
        free(t);
        return tb_fail(err, TB_ENOMEM, "%s: cannot allocate a mosaic of %d tiles", paths[0], count);
    }
    if (count == 1) snprintf(m->name, len, "%s", paths[0]);
    else snprintf(m->name, len, "%s and %d other tile%s", paths[0], count - 1, count == 2 ? "" : "s");
    int srtm = 0;
    tb_status st = read_heads(paths, count, t, &srtm, err);
    if (st == TB_OK) st = srtm ? place_srtm(t, count, m, err) : place_geotiff(t, count, m, err);
    if (st == TB_OK) {
        qsort(t, (size_t)count, sizeof *t, cmp_placement);
        st = check_duplicates(t, count, srtm, err);
    }
    for (int i = 0; i < count && st == TB_OK; i++) {
        tb_mosaic_tile *mt = &m->tiles[i];
        mt->path = strdup(t[i].path);
        if (!mt->path) st = tb_fail(err, TB_ENOMEM, "%s: cannot allocate its name", t[i].path);
        mt->x0 = (int)t[i].col;
        mt->y0 = (int)t[i].row;
        mt->width = t[i].info.width;
        mt->height = t[i].info.height;
        m->count = i + 1;
    }
    if (st == TB_OK) {
        common_samples(t, count, m);
        m->sz = 1;
        st = count_voids(m, err);
    }
    for (int i = 0; i < count; i++) tb_dem_free(&t[i].info);
    free(t);
    return st;
}

tb_status tb_mosaic_open(const char *const *paths, int count, tb_mosaic *m, tb_error *err)
{
    memset(m, 0, sizeof *m);
    tb_status st = mosaic_open(paths, count, m, err);
    if (st != TB_OK) tb_mosaic_close(m);
    return st;
}

static int is_tile_name(const char *name)
{
    const char *dot = strrchr(name, '.');
    return dot && dot != name && (!strcasecmp(dot, ".hgt") || !strcasecmp(dot, ".tif") || !strcasecmp(dot, ".tiff"));
}

/* The tile files of dir, sorted; *paths and each entry owned by the caller. */
static tb_status list_dir(const char *dir, char ***paths, int *count, tb_error *err)
{
    DIR *d = opendir(dir);
    if (!d) return tb_fail(err, TB_EIO, "%s: cannot open directory: %s", dir, strerror(errno));
    size_t n = 0, cap = 0, dlen = strlen(dir);
    const char *sep = dlen && dir[dlen - 1] == '/' ? "" : "/";
    char **p = NULL;
    tb_status st = TB_OK;
    struct dirent *e;
    while (st == TB_OK && (e = readdir(d)) != NULL) {
        if (!is_tile_name(e->d_name)) continue;
        size_t len = dlen + strlen(e->d_name) + 2;
        char *full = malloc(len);
        if (!full) {
            st = tb_fail(err, TB_ENOMEM, "%s: cannot allocate a file name", dir);
            break;
        }
        snprintf(full, len, "%s%s%s", dir, sep, e->d_name);
        struct stat sb;
        if (stat(full, &sb) == 0 && S_ISDIR(sb.st_mode)) { /* a folder named x.tif */
            free(full);
            continue;
        }
        if (n == cap) {
            cap = cap ? 2 * cap : 64;
            char **q = cap <= (size_t)(1 << 30) ? realloc(p, cap * sizeof *p) : NULL;
            if (!q) {
                free(full);
                st = tb_fail(err, TB_ENOMEM, "%s: cannot allocate a list of %zu files", dir, cap);
                break;
            }
            p = q;
        }
        p[n++] = full;
    }
    closedir(d);
    if (st == TB_OK && n == 0) st = tb_fail(err, TB_EIO, "%s: no .hgt, .tif or .tiff file in this directory", dir);
    if (st == TB_OK && n > (size_t)(1 << 30)) st = tb_fail(err, TB_ELIMIT, "%s: %zu files", dir, n);
    if (st != TB_OK) {
        for (size_t i = 0; i < n; i++) free(p[i]);
        free(p);
        return st;
    }
    qsort(p, n, sizeof *p, cmp_name);
    *paths = p;
    *count = (int)n;
    return TB_OK;
}

tb_status tb_mosaic_open_dir(const char *dir, tb_mosaic *m, tb_error *err)
{
    memset(m, 0, sizeof *m);
    char **paths = NULL;
    int count = 0;
    tb_status st = list_dir(dir, &paths, &count, err);
    if (st != TB_OK) return st;
    st = tb_mosaic_open((const char *const *)paths, count, m, err);
    for (int i = 0; i < count; i++) free(paths[i]);
    free(paths);
    if (st != TB_OK) return st;
    char *name = strdup(dir);
    if (!name) {
        tb_mosaic_close(m);
        return tb_fail(err, TB_ENOMEM, "%s: cannot allocate its name", dir);
    }
    free(m->name);
    m->name = name;
    return TB_OK;
}

/* The window from the tiles that overlap it, lowest precedence first, each
 * tile's values over what lies below (its voids keep it). notes: the DEM
 * whose note collects the tiles' loader notes, or NULL. */
static tb_status fill_window(const tb_mosaic *m, int x0, int y0, int w, int h, float *out, tb_dem *notes,
                             tb_error *err)
{
    for (size_t i = 0, n = (size_t)w * (size_t)h; i < n; i++) out[i] = NAN;
    for (int k = m->count - 1; k >= 0; k--) {
        const tb_mosaic_tile *t = &m->tiles[k];
        int c0 = t->x0 > x0 ? t->x0 : x0, r0 = t->y0 > y0 ? t->y0 : y0;
        int64_t c1 = (int64_t)t->x0 + t->width, r1 = (int64_t)t->y0 + t->height;
        if (c1 > (int64_t)x0 + w) c1 = (int64_t)x0 + w;
        if (r1 > (int64_t)y0 + h) r1 = (int64_t)y0 + h;
        if (c0 >= c1 || r0 >= r1) continue;
        tb_dem tile;
        tb_status st = tb_dem_load(t->path, &tile, err);
        if (st != TB_OK) return st;
        if (tile.width != t->width || tile.height != t->height) {
            st = tb_fail(err, TB_EFORMAT, "%s: now %d x %d samples, %d x %d when the mosaic was opened", t->path,
                         tile.width, tile.height, t->width, t->height);
            tb_dem_free(&tile);
            return st;
        }
        if (notes && tile.note[0]) tb_dem_note(notes, "%s: %s", t->path, tile.note);
        for (int r = r0; r < r1; r++) {
            const float *src = tile.h + (size_t)(r - t->y0) * t->width + (c0 - t->x0);
            float *dst = out + (size_t)(r - y0) * w + (c0 - x0);
            for (int c = 0; c < c1 - c0; c++)
                if (!isnan(src[c])) dst[c] = src[c];
        }
        tb_dem_free(&tile);
    }
    return TB_OK;
}

tb_status tb_mosaic_read_window(const tb_mosaic *m, int x0, int y0, int w, int h, float *out, tb_error *err)
{
    if (w < 1 || h < 1 || x0 < 0 || y0 < 0 || (int64_t)x0 + w > m->width || (int64_t)y0 + h > m->height)
        return tb_fail(err, TB_EUSAGE, "%s: window of %d x %d samples at column %d, row %d is not inside its "
                       "%d x %d samples", m->name, w, h, x0, y0, m->width, m->height);
    return fill_window(m, x0, y0, w, h, out, NULL, err);
}

tb_status tb_mosaic_load(const tb_mosaic *m, tb_dem *dem, tb_error *err)
{
    memset(dem, 0, sizeof *dem);
    tb_status st = tb_dem_alloc(dem, m->width, m->height, m->name, err);
    if (st == TB_OK) st = fill_window(m, 0, 0, m->width, m->height, dem->h, dem, err);
    if (st != TB_OK) {
        tb_dem_free(dem);
        return st;
    }
    tb_mosaic_describe(m, dem);
    tb_dem_update_stats(dem);
    return TB_OK;
}

void tb_mosaic_describe(const tb_mosaic *m, tb_dem *dem)
{
    dem->width = m->width;
    dem->height = m->height;
    dem->sx = m->sx;
    dem->sy = m->sy;
    dem->sz = m->sz;
    dem->scale_from_file = 1;
    snprintf(dem->format, sizeof dem->format, "%s", m->format);
    snprintf(dem->sample_type, sizeof dem->sample_type, "%s", m->sample_type);
    dem->bands = 1;
    dem->has_nodata = m->has_nodata;
    dem->nodata = m->nodata;
    dem->has_origin = 1;
    dem->x0 = m->west;
    dem->y0 = m->north;
    dem->dx = m->dx;
    dem->dy = m->dy;
    dem->geographic = m->geographic;
    dem->epsg = m->epsg;
}

void tb_mosaic_close(tb_mosaic *m)
{
    if (!m) return;
    for (int i = 0; i < m->count; i++) free(m->tiles[i].path);
    free(m->tiles);
    free(m->name);
    memset(m, 0, sizeof *m);
}
