/* Tile pyramids on disk: the streaming builder, the checked reader, the cache path. */
#define _XOPEN_SOURCE 700 /* realpath, mkstemp */
#define _DEFAULT_SOURCE  /* madvise (posix_madvise ignores DONTNEED on glibc) */

#include "pyramid.h"
#include "clock.h"

#include "cachedir.h"

#include <errno.h>
#include <fcntl.h>
#include <limits.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

const unsigned char tb_pyramid_magic[8] = {'T', 'B', 'P', 'Y', 'R', '\r', '\n', 0x1a};

/* The fixed header (docs/PYRAMID.md): field offsets in bytes. */
enum {
    H_MAGIC = 0, H_VERSION = 8, H_TILE = 12, H_WIDTH = 16, H_HEIGHT = 20, H_LEVELS = 24, H_NFILES = 28,
    H_NTILES = 32, H_DIR = 40, H_DATA = 48, H_FILE_SIZE = 56, H_RECORD = 64, H_SX = 72, H_SY = 80, H_SZ = 88,
    H_FLAGS = 96, H_CHECKSUM = 100, H_NODATA = 104, H_X0 = 112, H_Y0 = 120, H_DX = 128, H_DY = 136,
    H_NODATA_COUNT = 144, H_MIN = 152, H_MAX = 156, H_FORMAT = 160, H_SAMPLE_TYPE = 192, H_MEDIAN = 208,
    H_MIP_FIRST = 216, H_MIP_LEVELS = 220, H_MIP_DATA = 224, H_LIP_U = 232, H_LIP_V = 236, H_BYTES = 256
};
enum { F_NODATA = 1, F_ORIGIN = 2, F_GEOGRAPHIC = 4, F_SCALE_FROM_FILE = 8, F_INTEGRAL = 16, F_ALL = 31 };
/* A max-mipmap level record: checksum, zero, then cw x ch f32; padded to RECORD_ALIGN. */
enum { M_CHECKSUM = 0, M_VALUES = 8 };
/* A tile record: checksum, zero, max, min, then (T+1)^2 samples; padded to RECORD_ALIGN. */
enum { R_CHECKSUM = 0, R_MAX = 8, R_MIN = 12, R_SAMPLES = 16, RECORD_ALIGN = 64 };
#define DATA_ALIGN 4096 /* tile data starts on a page: a later pager maps or reads whole pages */
/* A fuzzer built with this (scripts/fuzz.sh) reaches the checks behind the
 * checksums, which random mutations otherwise never pass. */
#ifdef FUZZING_BUILD_MODE_UNSAFE_FOR_PRODUCTION
#define CHECKSUMS_OFF 1
#else
#define CHECKSUMS_OFF 0
#endif
#define MAX_FILES 65536
#define MAX_PATH_BYTES 4096

/* Little-endian fields, whatever the host's order. */
static void put_u32(unsigned char *b, uint32_t v)
{
    for (int i = 0; i < 4; i++) b[i] = (unsigned char)(v >> (8 * i));
}
static void put_u64(unsigned char *b, uint64_t v)
{
    for (int i = 0; i < 8; i++) b[i] = (unsigned char)(v >> (8 * i));
}
static void put_f32(unsigned char *b, float v)
{
    uint32_t u;
    memcpy(&u, &v, 4);
    put_u32(b, u);
}
static void put_f64(unsigned char *b, double v)
{
    uint64_t u;
    memcpy(&u, &v, 8);
    put_u64(b, u);
}
static uint32_t get_u32(const unsigned char *b)
{
    return (uint32_t)b[0] | (uint32_t)b[1] << 8 | (uint32_t)b[2] << 16 | (uint32_t)b[3] << 24;
}
static uint64_t get_u64(const unsigned char *b)
{
    return (uint64_t)get_u32(b) | (uint64_t)get_u32(b + 4) << 32;
}
static float get_f32(const unsigned char *b)
{
    uint32_t u = get_u32(b);
    float v;
    memcpy(&v, &u, 4);
    return v;
}
static double get_f64(const unsigned char *b)
{
    uint64_t u = get_u64(b);
    double v;
    memcpy(&v, &u, 8);
    return v;
}

/* FNV-1a, 32 bits, over bytes (header and directory). */
static uint32_t fnv1a(uint32_t h, const unsigned char *b, size_t n)
{
    for (size_t i = 0; i < n; i++) h = (h ^ b[i]) * 16777619u;
    return h;
}
#define FNV_INIT 2166136261u

/* FNV-1a over little-endian 32-bit words (tiles: a quarter of the steps of
 * the byte-wise hash; n is a multiple of 4). */
static uint32_t fnv1a_words(const unsigned char *b, size_t n)
{
    uint32_t h = FNV_INIT;
    for (size_t i = 0; i < n; i += 4) h = (h ^ get_u32(b + i)) * 16777619u;
    return h;
}

/* Level sides and tile counts (pyramid.h). */
static int level_side(int n, int m)
{
    return n == 1 ? 1 : (int)((((uint64_t)n - 1) + ((uint64_t)1 << m) - 1) >> m) + 1;
}
static int tile_count(int side, int t)
{
    return side == 1 ? 1 : (side - 1 + t - 1) / t;
}

/* The levels of a w x h raster with tiles of t cells; returns their count. */
static int plan_levels(int w, int h, int t, tb_pyramid_level *lv, uint64_t *ntiles)
{
    int m = 0;
    uint64_t total = 0;
    for (;; m++) {
        tb_pyramid_level *l = &lv[m];
        l->width = level_side(w, m);
        l->height = level_side(h, m);
        l->tiles_x = tile_count(l->width, t);
        l->tiles_y = tile_count(l->height, t);
        l->first_tile = total;
        total += (uint64_t)l->tiles_x * l->tiles_y;
        if ((l->width <= t + 1 && l->height <= t + 1) || m + 1 == TB_PYRAMID_MAX_LEVELS) break;
    }
    *ntiles = total;
    return m + 1;
}

/* The max mipmap's levels (tb_mipmap's: level k has ceil(cw0 / 2^k) x
 * ceil(ch0 / 2^k) nodes, up to the 1 x 1 root), those from mip_first stored;
 * offsets from the start of the mipmap's section. Returns its bytes. */
static uint64_t plan_mip(int w, int h, tb_pyramid *p)
{
    p->mip_levels = p->mip_first = 0;
    if (w < 2 || h < 2) return 0; /* no cells */
    int cw = w - 1, ch = h - 1;
    for (int k = 0;; k++) {
        p->mip_cw[k] = cw;
        p->mip_ch[k] = ch;
        p->mip_levels = k + 1;
        if (cw == 1 && ch == 1) break;
        cw = (cw + 1) / 2;
        ch = (ch + 1) / 2;
    }
    p->mip_first = p->mip_levels - 1 < TB_PYRAMID_MIP_FIRST ? p->mip_levels - 1 : TB_PYRAMID_MIP_FIRST;
    uint64_t at = 0;
    for (int k = p->mip_first; k < p->mip_levels; k++) {
        p->mip_off[k] = at;
        uint64_t n = M_VALUES + 4 * (uint64_t)p->mip_cw[k] * p->mip_ch[k];
        at += (n + RECORD_ALIGN - 1) / RECORD_ALIGN * RECORD_ALIGN;
    }
    return at;
}

static uint64_t record_bytes(int t)
{
    uint64_t n = R_SAMPLES + 4 * (uint64_t)(t + 1) * (t + 1);
    return (n + RECORD_ALIGN - 1) / RECORD_ALIGN * RECORD_ALIGN;
}

static uint64_t align_up(uint64_t v, uint64_t a)
{
    return (v + a - 1) / a * a;
}

/* Sources. */

static tb_status file_record(tb_pyramid_file *f, const char *path, tb_error *err)
{
    char *abs = realpath(path, NULL);
    if (!abs) return tb_fail(err, TB_EIO, "%s: cannot resolve its absolute path: %s", path, strerror(errno));
    struct stat sb;
    if (stat(abs, &sb) != 0) {
        free(abs);
        return tb_fail(err, TB_EIO, "%s: cannot stat: %s", path, strerror(errno));
    }
    f->path = abs;
    f->size = (uint64_t)sb.st_size;
    f->mtime_ns = (int64_t)sb.st_mtim.tv_sec * 1000000000 + sb.st_mtim.tv_nsec;
    return TB_OK;
}

static void files_free(tb_pyramid_file *f, int n)
{
    for (int i = 0; i < n && f; i++) free(f[i].path);
    free(f);
}

static tb_status read_mosaic(const tb_pyramid_source *s, int x0, int y0, int w, int h, float *out, tb_error *err)
{
    return tb_mosaic_read_window(s->mosaic, x0, y0, w, h, out, err);
}

/* A DEM in memory (borrowed). */
static tb_status read_dem(const tb_pyramid_source *s, int x0, int y0, int w, int h, float *out, tb_error *err)
{
    const tb_dem *d = s->dem;
    for (int r = 0; r < h; r++)
        memcpy(out + (size_t)r * w, d->h + (size_t)(y0 + r) * d->width + x0, sizeof *out * (size_t)w);
    return TB_OK;
}

/* A file source loads its DEM whole at the first window (tb_dem_load): the
 * single-file readers have no window reader yet. */
static tb_status read_file(const tb_pyramid_source *s, int x0, int y0, int w, int h, float *out, tb_error *err)
{
    tb_dem *d = s->loaded;
    if (!d->h) {
        tb_status st = tb_dem_load(s->dem_name, d, err);
        if (st != TB_OK) return st;
        if (d->width != s->width || d->height != s->height) {
            st = tb_fail(err, TB_EFORMAT, "%s: now %d x %d samples, %d x %d in its header", s->dem_name, d->width,
                         d->height, s->width, s->height);
            tb_dem_free(d);
            return st;
        }
    }
    for (int r = 0; r < h; r++)
        memcpy(out + (size_t)r * w, d->h + (size_t)(y0 + r) * d->width + x0, sizeof *out * (size_t)w);
    return TB_OK;
}

/* A TIFF, read by windows from the file held open. */
static tb_status read_tiff(const tb_pyramid_source *s, int x0, int y0, int w, int h, float *out, tb_error *err)
{
    return tb_dem_tiff_window_read(s->window, x0, y0, w, h, out, err);
}

tb_status tb_pyramid_source_mosaic(tb_pyramid_source *src, const tb_mosaic *m, tb_error *err)
{
    memset(src, 0, sizeof *src);
    src->files = calloc((size_t)m->count, sizeof *src->files);
    if (!src->files) return tb_fail(err, TB_ENOMEM, "%s: cannot allocate a list of %d files", m->name, m->count);
    for (int i = 0; i < m->count; i++) {
        tb_status st = file_record(&src->files[i], m->tiles[i].path, err);
        if (st != TB_OK) {
            tb_pyramid_source_free(src);
            return st;
        }
        src->nfiles = i + 1;
    }
    src->name = m->name;
    src->width = m->width;
    src->height = m->height;
    tb_mosaic_describe(m, &src->meta);
    src->mosaic = m;
    src->read = read_mosaic;
    return TB_OK;
}

tb_status tb_pyramid_source_file(tb_pyramid_source *src, const char *path, tb_error *err)
{
    memset(src, 0, sizeof *src);
    tb_status st = tb_dem_info_read(path, &src->meta, err);
    if (st != TB_OK) return st;
    /* Only the built-in TIFF reader names these formats (GDAL's say "GDAL ..."). */
    int tiff = !strcmp(src->meta.format, "GeoTIFF") || !strcmp(src->meta.format, "TIFF");
    src->files = calloc(1, sizeof *src->files);
    src->loaded = calloc(1, sizeof *src->loaded);
    if (!src->files || !src->loaded) st = tb_fail(err, TB_ENOMEM, "%s: cannot allocate", path);
    if (st == TB_OK) st = file_record(&src->files[0], path, err);
    if (st == TB_OK) src->nfiles = 1;
    if (st == TB_OK && src->meta.bands > 1)
        st = tb_fail(err, TB_EFORMAT, "%s: %d bands: a pyramid takes a single-band DEM", path, src->meta.bands);
    if (st == TB_OK && tiff) st = tb_dem_tiff_window_open(path, 0, &src->window, err);
    if (st != TB_OK) {
        tb_pyramid_source_free(src);
        return st;
    }
    snprintf(src->dem_name, sizeof src->dem_name, "%s", path);
    src->name = src->dem_name;
    src->width = src->meta.width;
    src->height = src->meta.height;
    src->read = src->window ? read_tiff : read_file;
    return TB_OK;
}

tb_status tb_pyramid_source_dem(tb_pyramid_source *src, const tb_dem *dem, const char *name, tb_error *err)
{
    memset(src, 0, sizeof *src);
    if (!dem->h || dem->width < 1 || dem->height < 1)
        return tb_fail(err, TB_EUSAGE, "%s: an empty DEM is no pyramid source", name);
    snprintf(src->dem_name, sizeof src->dem_name, "%s", name);
    src->name = src->dem_name;
    src->width = dem->width;
    src->height = dem->height;
    src->meta = *dem;
    src->meta.h = NULL; /* borrowed through src->dem, never freed here */
    src->dem = dem;
    src->read = read_dem;
    return TB_OK;
}

void tb_pyramid_source_free(tb_pyramid_source *src)
{
    if (!src) return;
    files_free(src->files, src->nfiles);
    tb_dem_free(&src->meta); /* h is NULL: a borrowed DEM's samples stay */
    tb_dem_free(src->loaded);
    free(src->loaded);
    tb_dem_tiff_window_close(src->window);
    memset(src, 0, sizeof *src);
}

/* The builder. Rows arrive at level 0 from the source, once each, in order;
 * a level holds the band of its current tile row (T + 1 rows, sharing its
 * first with the band above). Row r of level m is also row (r + 1) / 2 of
 * level m + 1 when r is even or the last (pyramid.h's rule), its columns
 * min(2x, n_m - 1). A band is written as tiles when its last row arrives.
 * Rows are grid rows (0 south): the source is read bottom-up. */

typedef struct build_level {
    float *band;         /* (T+1) x width */
    int tile_row;
} build_level;

typedef struct builder {
    const tb_pyramid_source *src;
    const char *out;     /* for messages */
    int fd;
    int t, nlevels;
    tb_pyramid_level lv[TB_PYRAMID_MAX_LEVELS];
    build_level bl[TB_PYRAMID_MAX_LEVELS];
    uint64_t ntiles, record, data_offset, dir_offset, mip_bytes;
    unsigned char *rec;  /* one tile record */
    size_t buffer_bytes;
    float min, max;      /* level 0 */
    uint64_t nodata_count;
    /* Level 0's largest difference of neighbours in a row and in a column,
     * over pairs without NaN; prev: the grid row below the current one */
    double lip_u, lip_v;
    float *prev;
    int integral;        /* every non-NaN sample so far is an integer */
    /* The median's samples (tb_dem_median_stride's), and the first finite
     * sample in row-major order (north first) for when none of them is. */
    float *med;
    size_t nmed, med_stride;
    uint64_t first_finite_at;
    float first_finite;
    /* The max mipmap (levels mip.mip_first ..), a row per level being
     * accumulated, written to mip_data as each row completes. */
    tb_pyramid mip;
    uint64_t mip_data;
    float *macc[TB_PYRAMID_MAX_LEVELS], *mrow;
    unsigned char *mle;  /* a row of level mip_first, little-endian */
    int mj[TB_PYRAMID_MAX_LEVELS];
    uint32_t msum[TB_PYRAMID_MAX_LEVELS];
} builder;

static uint64_t tile_offset(const builder *b, int m, int tx, int ty)
{
    return b->data_offset + (b->lv[m].first_tile + (uint64_t)ty * b->lv[m].tiles_x + tx) * b->record;
}

static tb_status write_at(builder *b, const void *data, size_t n, uint64_t off, tb_error *err)
{
    const unsigned char *p = data;
    while (n) {
        ssize_t k = pwrite(b->fd, p, n, (off_t)off);
        if (k < 0 && errno == EINTR) continue;
        if (k <= 0) return tb_fail(err, TB_EIO, "%s: cannot write: %s", b->out, k < 0 ? strerror(errno) : "no space");
        p += k;
        n -= (size_t)k;
        off += (uint64_t)k;
    }
    return TB_OK;
}

/* Writes level m's tile row from its band (rows tile_row T ..). */
static tb_status emit_tile_row(builder *b, int m, tb_error *err)
{
    const tb_pyramid_level *l = &b->lv[m];
    int t = b->t, ty = b->bl[m].tile_row;
    int rows = l->height - ty * t < t + 1 ? l->height - ty * t : t + 1;
    for (int tx = 0; tx < l->tiles_x; tx++) {
        int c0 = tx * t, cols = l->width - c0 < t + 1 ? l->width - c0 : t + 1;
        memset(b->rec, 0, b->record);
        float hi = -INFINITY, lo = INFINITY;
        unsigned char *s = b->rec + R_SAMPLES;
        for (int r = 0; r <= t; r++) {
            const float *src = b->bl[m].band + (size_t)r * l->width + c0;
            int n = r < rows ? cols : 0;
            for (int c = 0; c < n; c++) {
                float v = src[c];
                if (v > hi) hi = v; /* NaN compares false */
                if (v < lo) lo = v;
            }
            unsigned char *dst = s + 4 * (size_t)r * (t + 1);
#if defined(__BYTE_ORDER__) && __BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__
            memcpy(dst, src, sizeof *src * (size_t)n);
#else
            for (int c = 0; c < n; c++) put_f32(dst + 4 * c, src[c]);
#endif
            for (int c = n; c <= t; c++) put_f32(dst + 4 * c, NAN);
        }
        put_f32(b->rec + R_MAX, hi);
        put_f32(b->rec + R_MIN, lo);
        put_u32(b->rec + R_CHECKSUM, fnv1a_words(b->rec + 4, b->record - 4));
        tb_status st = write_at(b, b->rec, b->record, tile_offset(b, m, tx, ty), err);
        if (st != TB_OK) return st;
    }
    return TB_OK;
}

/* Row r of level m is in its band: pass it up, and write the band when full. */
static tb_status row_arrived(builder *b, int m, int r, tb_error *err)
{
    const tb_pyramid_level *l = &b->lv[m];
    build_level *bl = &b->bl[m];
    int t = b->t, slot = r - bl->tile_row * t;
    const float *row = bl->band + (size_t)slot * l->width;
    if (m + 1 < b->nlevels && (r % 2 == 0 || r == l->height - 1)) {
        const tb_pyramid_level *u = &b->lv[m + 1];
        build_level *ub = &b->bl[m + 1];
        int ur = (r + 1) / 2;
        float *dst = ub->band + (size_t)(ur - ub->tile_row * t) * u->width;
        for (int x = 0; x < u->width; x++) dst[x] = row[2 * x < l->width - 1 ? 2 * x : l->width - 1];
        tb_status st = row_arrived(b, m + 1, ur, err);
        if (st != TB_OK) return st;
    }
    if (slot == t || r == l->height - 1) {
        tb_status st = emit_tile_row(b, m, err);
        if (st != TB_OK) return st;
        memcpy(bl->band, bl->band + (size_t)t * l->width, sizeof *bl->band * (size_t)l->width);
        bl->tile_row++;
    }
    return TB_OK;
}

/* Row mj[k] of mipmap level k is complete: write it, fold it into level
 * k + 1's row (a node's max is its children's), and start the next. */
static tb_status mip_emit(builder *b, int k, tb_error *err)
{
    const tb_pyramid *mp = &b->mip;
    int cw = mp->mip_cw[k], j = b->mj[k];
    float *acc = b->macc[k];
    unsigned char *le = b->mle;
    for (int i = 0; i < cw; i++) put_f32(le + 4 * (size_t)i, acc[i]);
    for (int i = 0; i < cw; i++) b->msum[k] = (b->msum[k] ^ get_u32(le + 4 * (size_t)i)) * 16777619u;
    tb_status st = write_at(b, le, 4 * (size_t)cw,
                            b->mip_data + mp->mip_off[k] + M_VALUES + 4 * (uint64_t)j * cw, err);
    if (st != TB_OK) return st;
    if (k + 1 < mp->mip_levels) {
        float *up = b->macc[k + 1];
        for (int i = 0; i < mp->mip_cw[k + 1]; i++) {
            float a = acc[2 * i], c = acc[2 * i + 1 < cw ? 2 * i + 1 : cw - 1];
            if (a > up[i]) up[i] = a; /* NaN never: -inf marks a void node */
            if (c > up[i]) up[i] = c;
        }
    }
    for (int i = 0; i < cw; i++) acc[i] = -INFINITY;
    b->mj[k]++;
    if (k + 1 < mp->mip_levels && (j % 2 == 1 || j == mp->mip_ch[k] - 1)) return mip_emit(b, k + 1, err);
    return TB_OK;
}

/* Level-0 grid row r into the first stored level: node (i, j) of level f
 * holds the samples of columns i 2^f .. min((i+1) 2^f, cw0) and rows
 * j 2^f .. min((j+1) 2^f, ch0), so a row on a multiple of 2^f belongs to
 * two node rows (mip_base in kernels/mipmap.cl). */
static tb_status mip_row_arrived(builder *b, int r, const float *row, tb_error *err)
{
    const tb_pyramid *mp = &b->mip;
    if (!mp->mip_levels) return TB_OK;
    int f = mp->mip_first, s = 1 << f, cw0 = b->src->width - 1, ch0 = b->src->height - 1, cw = mp->mip_cw[f];
    float *rm = b->mrow, *acc = b->macc[f];
    for (int i = 0; i < cw; i++) {
        int x0 = i * s, x1 = x0 + s < cw0 ? x0 + s : cw0;
        float m = -INFINITY;
        for (int x = x0; x <= x1; x++)
            if (row[x] > m) m = row[x]; /* NaN compares false */
        rm[i] = m;
    }
    tb_status st = TB_OK;
    if (r % s == 0 && r > 0) { /* the last row of node row r / s - 1 */
        for (int i = 0; i < cw; i++)
            if (rm[i] > acc[i]) acc[i] = rm[i];
        st = mip_emit(b, f, err);
    }
    if (st == TB_OK && (r >> f) < mp->mip_ch[f]) {
        for (int i = 0; i < cw; i++)
            if (rm[i] > acc[i]) acc[i] = rm[i];
        if (r == ch0) st = mip_emit(b, f, err); /* ch0 not a multiple of 2^f: a narrower last row */
    }
    return st;
}

/* The level records' checksums, once every row is written. */
static tb_status mip_finish(builder *b, tb_error *err)
{
    for (int k = b->mip.mip_first; k < b->mip.mip_levels; k++) {
        unsigned char h[8] = {0};
        put_u32(h + M_CHECKSUM, b->msum[k]);
        tb_status st = write_at(b, h, 8, b->mip_data + b->mip.mip_off[k], err);
        if (st != TB_OK) return st;
    }
    /* The last record's padding, never written, is part of the file. */
    if (ftruncate(b->fd, (off_t)(b->mip_data + b->mip_bytes)) != 0)
        return tb_fail(err, TB_EIO, "%s: cannot set its size: %s", b->out, strerror(errno));
    return TB_OK;
}

/* A source row y (north first) for the median: the strided flat indices in it. */
static void median_row(builder *b, int y, const float *row)
{
    int w = b->src->width;
    uint64_t base = (uint64_t)y * w, stride = b->med_stride;
    for (uint64_t i = (base + stride - 1) / stride * stride; i < base + (uint64_t)w; i += stride)
        if (!isnan(row[i - base])) b->med[b->nmed++] = row[i - base];
    if (b->first_finite_at > base)
        for (int x = 0; x < w; x++)
            if (!isnan(row[x])) {
                if (base + (uint64_t)x < b->first_finite_at) {
                    b->first_finite_at = base + (uint64_t)x;
                    b->first_finite = row[x];
                }
                break;
            }
}

/* Header, sources and directory in one buffer of data_offset bytes. */
static tb_status write_header(builder *b, tb_error *err)
{
    const tb_pyramid_source *src = b->src;
    const tb_dem *d = &src->meta;
    unsigned char *h = calloc(1, b->data_offset);
    if (!h) return tb_fail(err, TB_ENOMEM, "%s: cannot allocate its header", b->out);
    memcpy(h + H_MAGIC, tb_pyramid_magic, 8);
    put_u32(h + H_VERSION, TB_PYRAMID_VERSION);
    put_u32(h + H_TILE, (uint32_t)b->t);
    put_u32(h + H_WIDTH, (uint32_t)src->width);
    put_u32(h + H_HEIGHT, (uint32_t)src->height);
    put_u32(h + H_LEVELS, (uint32_t)b->nlevels);
    put_u32(h + H_NFILES, (uint32_t)src->nfiles);
    put_u64(h + H_NTILES, b->ntiles);
    put_u64(h + H_DIR, b->dir_offset);
    put_u64(h + H_DATA, b->data_offset);
    put_u64(h + H_FILE_SIZE, b->mip_data + b->mip_bytes);
    put_u64(h + H_RECORD, b->record);
    put_f64(h + H_SX, d->sx);
    put_f64(h + H_SY, d->sy);
    put_f64(h + H_SZ, d->sz);
    put_u32(h + H_FLAGS, (d->has_nodata ? F_NODATA : 0) | (d->has_origin ? F_ORIGIN : 0) |
                         (d->geographic ? F_GEOGRAPHIC : 0) | (d->scale_from_file ? F_SCALE_FROM_FILE : 0) |
                         (b->integral ? F_INTEGRAL : 0));
    double median = b->nmed ? tb_dem_select_kth(b->med, b->nmed, (b->nmed - 1) / 2)
                    : b->first_finite_at != UINT64_MAX ? b->first_finite : 0;
    put_f64(h + H_MEDIAN, median);
    put_u32(h + H_MIP_FIRST, (uint32_t)b->mip.mip_first);
    put_u32(h + H_MIP_LEVELS, (uint32_t)b->mip.mip_levels);
    put_u64(h + H_MIP_DATA, b->mip_data);
    put_f32(h + H_LIP_U, b->nodata_count ? NAN : (float)b->lip_u);
    put_f32(h + H_LIP_V, b->nodata_count ? NAN : (float)b->lip_v);
    put_f64(h + H_NODATA, d->has_nodata ? d->nodata : 0);
    put_f64(h + H_X0, d->x0);
    put_f64(h + H_Y0, d->y0);
    put_f64(h + H_DX, d->dx);
    put_f64(h + H_DY, d->dy);
    put_u64(h + H_NODATA_COUNT, b->nodata_count);
    put_f32(h + H_MIN, b->nodata_count == (uint64_t)src->width * src->height ? NAN : b->min);
    put_f32(h + H_MAX, b->nodata_count == (uint64_t)src->width * src->height ? NAN : b->max);
    memcpy(h + H_FORMAT, d->format, strnlen(d->format, 31));
    memcpy(h + H_SAMPLE_TYPE, d->sample_type, strnlen(d->sample_type, 15));
    unsigned char *p = h + H_BYTES;
    for (int i = 0; i < src->nfiles; i++) {
        size_t len = strlen(src->files[i].path);
        put_u64(p, src->files[i].size);
        put_u64(p + 8, (uint64_t)src->files[i].mtime_ns);
        put_u32(p + 16, (uint32_t)len);
        memcpy(p + 20, src->files[i].path, len);
        p += align_up(20 + len, 8);
    }
    for (int m = 0; m < b->nlevels; m++)
        for (int ty = 0; ty < b->lv[m].tiles_y; ty++)
            for (int tx = 0; tx < b->lv[m].tiles_x; tx++)
                put_u64(h + b->dir_offset + 8 * (b->lv[m].first_tile + (uint64_t)ty * b->lv[m].tiles_x + tx),
                        tile_offset(b, m, tx, ty));
    put_u32(h + H_CHECKSUM, fnv1a(FNV_INIT, h, b->data_offset));
    tb_status st = write_at(b, h, b->data_offset, 0, err);
    free(h);
    return st;
}

static tb_status build(builder *b, FILE *progress, tb_error *err)
{
    const tb_pyramid_source *src = b->src;
    int t = b->t, w = src->width, hgt = src->height;
    for (int m = 0; m < b->nlevels; m++) {
        size_t n = (size_t)(t + 1) * (size_t)b->lv[m].width;
        b->bl[m].band = malloc(n * sizeof(float));
        if (!b->bl[m].band)
            return tb_fail(err, TB_ENOMEM, "%s: cannot allocate a band of %zu samples", b->out, n);
        b->buffer_bytes += n * sizeof(float);
    }
    b->rec = malloc(b->record);
    if (!b->rec) return tb_fail(err, TB_ENOMEM, "%s: cannot allocate a tile", b->out);
    b->buffer_bytes += b->record;
    const tb_pyramid *mp = &b->mip;
    for (int k = mp->mip_first; k < mp->mip_levels; k++) {
        b->macc[k] = malloc(sizeof(float) * (size_t)mp->mip_cw[k]);
        if (!b->macc[k]) return tb_fail(err, TB_ENOMEM, "%s: cannot allocate a mipmap row", b->out);
        for (int i = 0; i < mp->mip_cw[k]; i++) b->macc[k][i] = -INFINITY;
        b->msum[k] = FNV_INIT;
        b->buffer_bytes += sizeof(float) * (size_t)mp->mip_cw[k];
    }
    if (mp->mip_levels) {
        size_t n = (size_t)mp->mip_cw[mp->mip_first];
        b->mrow = malloc(sizeof(float) * n);
        b->mle = malloc(4 * n);
        if (!b->mrow || !b->mle) return tb_fail(err, TB_ENOMEM, "%s: cannot allocate a mipmap row", b->out);
        b->buffer_bytes += 8 * n;
    }
    uint64_t n_all = (uint64_t)w * hgt;
    b->med_stride = tb_dem_median_stride((size_t)n_all);
    b->med = malloc(sizeof(float) * (size_t)(n_all / b->med_stride + 1));
    if (!b->med) return tb_fail(err, TB_ENOMEM, "%s: cannot allocate the median's samples", b->out);
    b->buffer_bytes += sizeof(float) * (size_t)(n_all / b->med_stride + 1);
    b->first_finite_at = UINT64_MAX;
    b->integral = 1;
    b->min = INFINITY;
    b->max = -INFINITY;
    /* Levels are in grid order (row 0 south, docs/PYRAMID.md), so the
     * source is read from its last row up, in chunks: reads of more rows
     * than a band cost fewer passes over a mosaic's tiles (each read loads
     * every tile it touches). With more than three levels a chunk is
     * (levels - 2) T rows, which keeps all buffers under (T+1) W levels
     * floats; else T. */
    int chunk = b->nlevels > 3 ? (b->nlevels - 2) * t : t;
    if (chunk > hgt) chunk = hgt;
    b->prev = malloc(sizeof *b->prev * (size_t)w);
    if (!b->prev) return tb_fail(err, TB_ENOMEM, "%s: cannot allocate a row of %d samples", b->out, w);
    b->buffer_bytes += sizeof *b->prev * (size_t)w;
    float *rows = malloc(sizeof *rows * (size_t)chunk * (size_t)w);
    if (!rows && chunk > t) rows = malloc(sizeof *rows * (size_t)(chunk = t < hgt ? t : hgt) * (size_t)w);
    if (!rows) return tb_fail(err, TB_ENOMEM, "%s: cannot allocate %d rows of %d samples", b->out, chunk, w);
    b->buffer_bytes += sizeof *rows * (size_t)chunk * (size_t)w;
    double t0 = tb_now_s();
    int decile = 0;
    tb_status st = TB_OK;
    for (int first = 0; first < hgt && st == TB_OK;) {
        int last = first + chunk - 1 < hgt - 1 ? first + chunk - 1 : hgt - 1;
        /* Grid rows first..last are source rows hgt-1-last .. hgt-1-first. */
        st = src->read(src, 0, hgt - 1 - last, w, last - first + 1, rows, err);
        for (int r = first; r <= last && st == TB_OK; r++) {
            float *row = b->bl[0].band + (size_t)(r - b->bl[0].tile_row * t) * w;
            memcpy(row, rows + (size_t)(last - r) * w, sizeof *row * (size_t)w);
            for (int x = 0; x < w; x++) {
                float v = row[x];
                if (isnan(v)) b->nodata_count++;
                else {
                    if (v < b->min) b->min = v;
                    if (v > b->max) b->max = v;
                    b->integral &= v == floorf(v);
                }
                /* NaN differences compare false: voids drop out */
                if (x > 0 && fabs((double)v - row[x - 1]) > b->lip_u) b->lip_u = fabs((double)v - row[x - 1]);
                if (r > 0 && fabs((double)v - b->prev[x]) > b->lip_v) b->lip_v = fabs((double)v - b->prev[x]);
            }
            memcpy(b->prev, row, sizeof *row * (size_t)w);
            median_row(b, hgt - 1 - r, row);
            st = mip_row_arrived(b, r, row, err);
            if (st == TB_OK) st = row_arrived(b, 0, r, err);
        }
        first = last + 1;
        if (st == TB_OK && progress && 10 * (int64_t)first / hgt > decile) {
            decile = (int)(10 * (int64_t)first / hgt);
            fprintf(progress, "terrabox: pyramid %s: %d%% (%d of %d rows, %.1f s)\n", src->name, 10 * decile, first,
                    hgt, tb_now_s() - t0);
            fflush(progress);
        }
    }
    free(rows);
    if (st == TB_OK) st = mip_finish(b, err);
    if (st != TB_OK) return st;
    return write_header(b, err);
}

tb_status tb_pyramid_build(const tb_pyramid_source *src, const char *out_path, int tile_size, FILE *progress,
                           tb_pyramid_build_stats *stats, tb_error *err)
{
    double t0 = tb_now_s();
    if (stats) memset(stats, 0, sizeof *stats);
    int t = tile_size ? tile_size : TB_PYRAMID_TILE_DEFAULT;
    if (t < 1 || t > TB_PYRAMID_TILE_MAX)
        return tb_fail(err, TB_EUSAGE, "pyramid tile size %d is outside 1..%d", tile_size, TB_PYRAMID_TILE_MAX);
    tb_status st = tb_dem_check_size((uint64_t)src->width, (uint64_t)src->height, src->name, err);
    if (st == TB_ELIMIT && src->width <= TB_DEM_MAX_SIDE && src->height <= TB_DEM_MAX_SIDE)
        st = TB_OK; /* more samples than memory takes is what a pyramid is for */
    if (st != TB_OK) return st;
    builder b = {.src = src, .out = out_path, .fd = -1, .t = t};
    b.nlevels = plan_levels(src->width, src->height, t, b.lv, &b.ntiles);
    b.record = record_bytes(t);
    uint64_t files_bytes = 0;
    for (int i = 0; i < src->nfiles; i++) {
        size_t len = strlen(src->files[i].path);
        if (len > MAX_PATH_BYTES)
            return tb_fail(err, TB_ELIMIT, "%s: a path of %zu bytes (the limit is %d)", src->files[i].path, len,
                           MAX_PATH_BYTES);
        files_bytes += align_up(20 + len, 8);
    }
    if (src->nfiles > MAX_FILES)
        return tb_fail(err, TB_ELIMIT, "%s: %d files (the limit is %d)", src->name, src->nfiles, MAX_FILES);
    b.dir_offset = H_BYTES + files_bytes;
    b.data_offset = align_up(b.dir_offset + 8 * b.ntiles, DATA_ALIGN);
    b.mip_data = b.data_offset + b.ntiles * b.record;
    b.mip_bytes = plan_mip(src->width, src->height, &b.mip);
    if (b.data_offset > SIZE_MAX / 2)
        return tb_fail(err, TB_ELIMIT, "%s: a directory of %llu tiles", src->name, (unsigned long long)b.ntiles);

    size_t len = strlen(out_path) + 16;
    char *tmp = malloc(len);
    if (!tmp) return tb_fail(err, TB_ENOMEM, "%s: cannot allocate a name", out_path);
    snprintf(tmp, len, "%s.tmp.XXXXXX", out_path);
    b.fd = mkstemp(tmp);
    if (b.fd < 0) {
        st = tb_fail(err, TB_EIO, "%s: cannot create: %s", out_path, strerror(errno));
        free(tmp);
        return st;
    }
    st = build(&b, progress, err);
    if (st == TB_OK && fchmod(b.fd, 0644) != 0)
        st = tb_fail(err, TB_EIO, "%s: cannot set its mode: %s", out_path, strerror(errno));
    if (close(b.fd) != 0 && st == TB_OK) st = tb_fail(err, TB_EIO, "%s: cannot write: %s", out_path, strerror(errno));
    if (st == TB_OK && rename(tmp, out_path) != 0)
        st = tb_fail(err, TB_EIO, "%s: cannot rename %s to it: %s", out_path, tmp, strerror(errno));
    if (st != TB_OK) unlink(tmp);
    free(tmp);
    for (int m = 0; m < b.nlevels; m++) free(b.bl[m].band);
    for (int k = 0; k < TB_PYRAMID_MAX_LEVELS; k++) free(b.macc[k]);
    free(b.mrow);
    free(b.mle);
    free(b.prev);
    free(b.med);
    free(b.rec);
    if (st == TB_OK && stats) {
        stats->levels = b.nlevels;
        stats->tiles = b.ntiles;
        stats->file_bytes = b.mip_data + b.mip_bytes;
        stats->samples = (uint64_t)src->width * src->height;
        stats->buffer_bytes = b.buffer_bytes;
        stats->seconds = tb_now_s() - t0;
    }
    return st;
}

/* The reader. */

static tb_status bad(tb_error *err, const char *path, const char *what)
{
    return tb_fail(err, TB_EFORMAT, "%s: not a valid terrabox pyramid: %s", path, what);
}

static tb_status parse(tb_pyramid *p, tb_error *err)
{
    const unsigned char *h = p->map;
    const char *path = p->path;
    uint64_t size = p->map_bytes;
    char msg[256];
    if (memcmp(h + H_MAGIC, tb_pyramid_magic, 8) != 0) return bad(err, path, "wrong magic bytes");
    uint32_t version = get_u32(h + H_VERSION);
    if (version != TB_PYRAMID_VERSION) {
        snprintf(msg, sizeof msg, "format version %u (this terrabox reads version %d: rebuild it)", version,
                 TB_PYRAMID_VERSION);
        return bad(err, path, msg);
    }
    uint64_t file_size = get_u64(h + H_FILE_SIZE), dir = get_u64(h + H_DIR), data = get_u64(h + H_DATA);
    if (file_size != size) {
        snprintf(msg, sizeof msg, "%llu bytes, but its header says %llu (truncated?)", (unsigned long long)size,
                 (unsigned long long)file_size);
        return bad(err, path, msg);
    }
    if (!(dir >= H_BYTES && dir <= data && data <= size)) return bad(err, path, "header offsets outside the file");
    unsigned char zero[4] = {0};
    uint32_t sum = fnv1a(FNV_INIT, h, H_CHECKSUM);
    sum = fnv1a(sum, zero, 4);
    sum = fnv1a(sum, h + H_CHECKSUM + 4, data - H_CHECKSUM - 4);
    if (sum != get_u32(h + H_CHECKSUM) && !CHECKSUMS_OFF)
        return bad(err, path, "header or directory checksum mismatch (corrupt)");

    uint32_t t = get_u32(h + H_TILE), w = get_u32(h + H_WIDTH), ht = get_u32(h + H_HEIGHT);
    uint32_t nlevels = get_u32(h + H_LEVELS), nfiles = get_u32(h + H_NFILES), flags = get_u32(h + H_FLAGS);
    if (t < 1 || t > TB_PYRAMID_TILE_MAX) return bad(err, path, "tile size out of range");
    if (w < 1 || ht < 1 || w > TB_DEM_MAX_SIDE || ht > TB_DEM_MAX_SIDE) return bad(err, path, "raster size out of range");
    if (flags & ~(uint32_t)F_ALL) return bad(err, path, "unknown flags");
    p->width = (int)w;
    p->height = (int)ht;
    p->tile_size = (int)t;
    p->nlevels = plan_levels(p->width, p->height, p->tile_size, p->levels, &p->ntiles);
    if (nlevels != (uint32_t)p->nlevels || get_u64(h + H_NTILES) != p->ntiles)
        return bad(err, path, "level or tile count inconsistent with its size");
    uint64_t record = get_u64(h + H_RECORD);
    if (record != record_bytes(p->tile_size)) return bad(err, path, "tile record size inconsistent with the tile size");
    uint64_t mip_bytes = plan_mip(p->width, p->height, p), mip_data = get_u64(h + H_MIP_DATA);
    if (get_u32(h + H_MIP_FIRST) != (uint32_t)p->mip_first || get_u32(h + H_MIP_LEVELS) != (uint32_t)p->mip_levels)
        return bad(err, path, "max mipmap levels inconsistent with its size");
    if (p->ntiles > (size - data) / record || mip_data != data + p->ntiles * record || mip_data + mip_bytes != size)
        return bad(err, path, "max mipmap offset or size inconsistent with its tiles and file size");
    p->mip = h + mip_data;
    if (p->ntiles > (data - dir) / 8) return bad(err, path, "directory larger than its space");

    tb_dem *d = &p->meta;
    d->width = p->width;
    d->height = p->height;
    d->sx = get_f64(h + H_SX);
    d->sy = get_f64(h + H_SY);
    d->sz = get_f64(h + H_SZ);
    if (!(isfinite(d->sx) && isfinite(d->sy) && isfinite(d->sz))) return bad(err, path, "non-finite scales");
    d->has_nodata = (flags & F_NODATA) != 0;
    d->has_origin = (flags & F_ORIGIN) != 0;
    d->geographic = (flags & F_GEOGRAPHIC) != 0;
    d->scale_from_file = (flags & F_SCALE_FROM_FILE) != 0;
    d->nodata = get_f64(h + H_NODATA);
    d->x0 = get_f64(h + H_X0);
    d->y0 = get_f64(h + H_Y0);
    d->dx = get_f64(h + H_DX);
    d->dy = get_f64(h + H_DY);
    d->nodata_count = (size_t)get_u64(h + H_NODATA_COUNT);
    d->min = get_f32(h + H_MIN);
    d->max = get_f32(h + H_MAX);
    p->lip_u = get_f32(h + H_LIP_U);
    p->lip_v = get_f32(h + H_LIP_V);
    p->median = get_f64(h + H_MEDIAN);
    p->integral = (flags & F_INTEGRAL) != 0;
    if (!isfinite(p->median)) return bad(err, path, "non-finite median");
    d->bands = 1;
    snprintf(d->format, sizeof d->format, "terrabox pyramid");
    snprintf(d->sample_type, sizeof d->sample_type, "float32");

    if (nfiles > MAX_FILES) return bad(err, path, "too many sources");
    p->files = calloc(nfiles ? nfiles : 1, sizeof *p->files);
    if (!p->files) return tb_fail(err, TB_ENOMEM, "%s: cannot allocate %u source names", path, nfiles);
    uint64_t at = H_BYTES;
    for (uint32_t i = 0; i < nfiles; i++) {
        if (dir - at < 20) return bad(err, path, "source list overruns the directory");
        uint32_t len = get_u32(h + at + 16);
        if (len < 1 || len > MAX_PATH_BYTES || dir - at - 20 < len) return bad(err, path, "source path length out of range");
        tb_pyramid_file *f = &p->files[i];
        f->size = get_u64(h + at);
        f->mtime_ns = (int64_t)get_u64(h + at + 8);
        if (memchr(h + at + 20, 0, len)) return bad(err, path, "a source path holds a NUL byte");
        f->path = malloc(len + 1);
        if (!f->path) return tb_fail(err, TB_ENOMEM, "%s: cannot allocate a source name", path);
        memcpy(f->path, h + at + 20, len);
        f->path[len] = '\0';
        p->nfiles = (int)i + 1;
        at += align_up(20 + (uint64_t)len, 8);
    }
    if (at != dir) return bad(err, path, "source list does not end at the directory");
    /* Tiles in directory order, none overlapping the one before: the file
     * holds every tile, so a small file cannot claim a huge raster. */
    p->dir = h + dir;
    uint64_t end = data;
    for (uint64_t i = 0; i < p->ntiles; i++) {
        uint64_t off = get_u64(p->dir + 8 * i);
        if (off < end || off % 4 != 0 || off > mip_data || mip_data - off < record) {
            snprintf(msg, sizeof msg, "tile %llu's offset %llu is outside the tile data (%llu to %llu bytes) or "
                     "overlaps the tile before", (unsigned long long)i, (unsigned long long)off,
                     (unsigned long long)end, (unsigned long long)mip_data);
            return bad(err, path, msg);
        }
        end = off + record;
    }
    p->checked = calloc(p->ntiles, 1);
    if (!p->checked) return tb_fail(err, TB_ENOMEM, "%s: cannot allocate for %llu tiles", path,
                                    (unsigned long long)p->ntiles);
    return TB_OK;
}

tb_status tb_pyramid_open(const char *path, tb_pyramid *p, tb_error *err)
{
    memset(p, 0, sizeof *p);
    p->mip_slice = TB_PYRAMID_MIP_SLICE;
    int fd = open(path, O_RDONLY);
    if (fd < 0) return tb_fail(err, TB_EIO, "%s: cannot open: %s", path, strerror(errno));
    struct stat sb;
    tb_status st = TB_OK;
    if (fstat(fd, &sb) != 0) st = tb_fail(err, TB_EIO, "%s: cannot stat: %s", path, strerror(errno));
    else if (S_ISDIR(sb.st_mode)) st = tb_fail(err, TB_EIO, "%s: is a directory, not a pyramid file", path);
    else if (sb.st_size == 0) st = tb_fail(err, TB_EFORMAT, "%s: file is empty", path);
    else if (sb.st_size < H_BYTES) {
        unsigned char m[8];
        int ours = pread(fd, m, 8, 0) == 8 && !memcmp(m, tb_pyramid_magic, 8);
        st = ours || sb.st_size < 8
                 ? tb_fail(err, TB_EFORMAT, "%s: not a valid terrabox pyramid: %lld bytes, shorter than its %d-byte "
                           "header (truncated?)", path, (long long)sb.st_size, H_BYTES)
                 : bad(err, path, "wrong magic bytes");
    }
    else if ((uint64_t)sb.st_size > SIZE_MAX)
        st = tb_fail(err, TB_ELIMIT, "%s: too large to map", path);
    if (st == TB_OK && !(p->path = strdup(path))) st = tb_fail(err, TB_ENOMEM, "%s: cannot allocate its name", path);
    if (st == TB_OK) {
        void *m = mmap(NULL, (size_t)sb.st_size, PROT_READ, MAP_PRIVATE, fd, 0);
        if (m == MAP_FAILED) st = tb_fail(err, TB_EIO, "%s: cannot map: %s", path, strerror(errno));
        else {
            p->map = m;
            p->map_bytes = (size_t)sb.st_size;
        }
    }
    close(fd);
    if (st == TB_OK) st = parse(p, err);
    if (st != TB_OK) tb_pyramid_close(p);
    return st;
}

void tb_pyramid_close(tb_pyramid *p)
{
    if (!p) return;
    if (p->map) munmap((void *)p->map, p->map_bytes);
    files_free(p->files, p->nfiles);
    free(p->checked);
    free(p->path);
    memset(p, 0, sizeof *p);
}

int tb_pyramid_stale(const tb_pyramid *p, tb_error *err)
{
    for (int i = 0; i < p->nfiles; i++) {
        const tb_pyramid_file *f = &p->files[i];
        struct stat sb;
        if (stat(f->path, &sb) != 0) {
            tb_fail(err, TB_EIO, "%s: built from %s, which is gone: %s", p->path, f->path, strerror(errno));
            return 1;
        }
        int64_t mt = (int64_t)sb.st_mtim.tv_sec * 1000000000 + sb.st_mtim.tv_nsec;
        if ((uint64_t)sb.st_size != f->size || mt != f->mtime_ns) {
            tb_fail(err, TB_EIO, "%s: built from %s, which changed since (size or time)", p->path, f->path);
            return 1;
        }
    }
    return 0;
}

int tb_pyramid_matches(const tb_pyramid *p, const tb_pyramid_source *src, int tile_size)
{
    if (p->tile_size != (tile_size ? tile_size : TB_PYRAMID_TILE_DEFAULT)) return 0;
    if (p->width != src->width || p->height != src->height || p->nfiles != src->nfiles || !src->nfiles) return 0;
    for (int i = 0; i < p->nfiles; i++)
        if (strcmp(p->files[i].path, src->files[i].path) || p->files[i].size != src->files[i].size ||
            p->files[i].mtime_ns != src->files[i].mtime_ns)
            return 0;
    return !tb_pyramid_stale(p, NULL);
}

/* Whether tile (tx, ty) of level exists. */
static int has_tile(const tb_pyramid *p, int level, int tx, int ty)
{
    return level >= 0 && level < p->nlevels && tx >= 0 && ty >= 0 && tx < p->levels[level].tiles_x &&
           ty < p->levels[level].tiles_y;
}

tb_status tb_pyramid_tile_get(tb_pyramid *p, int level, int tx, int ty, tb_pyramid_tile *t, tb_error *err)
{
    if (!has_tile(p, level, tx, ty))
        return tb_fail(err, TB_EUSAGE, "%s: no tile (%d, %d) at level %d", p->path, tx, ty, level);
    const tb_pyramid_level *l = &p->levels[level];
    uint64_t i = l->first_tile + (uint64_t)ty * l->tiles_x + tx;
    const unsigned char *rec = p->map + get_u64(p->dir + 8 * i);
    uint64_t record = record_bytes(p->tile_size);
    if (!p->checked[i]) {
        if (fnv1a_words(rec + 4, record - 4) != get_u32(rec + R_CHECKSUM) && !CHECKSUMS_OFF)
            return tb_fail(err, TB_EFORMAT, "%s: tile (%d, %d) of level %d is corrupt (checksum mismatch)", p->path,
                           tx, ty, level);
        p->checked[i] = 1;
    }
    /* Records are 4-byte aligned in a page-aligned mapping: the samples can
     * be read in place (little-endian hosts; the format is little-endian). */
    t->h = (const float *)(const void *)(rec + R_SAMPLES);
    t->width = l->width - tx * p->tile_size < p->tile_size + 1 ? l->width - tx * p->tile_size : p->tile_size + 1;
    t->height = l->height - ty * p->tile_size < p->tile_size + 1 ? l->height - ty * p->tile_size : p->tile_size + 1;
    t->max = get_f32(rec + R_MAX);
    t->min = get_f32(rec + R_MIN);
    return TB_OK;
}

tb_status tb_pyramid_read_window(tb_pyramid *p, int level, int x0, int y0, int w, int h, float *out, tb_error *err)
{
    if (level < 0 || level >= p->nlevels)
        return tb_fail(err, TB_EUSAGE, "%s: no level %d (it has %d)", p->path, level, p->nlevels);
    const tb_pyramid_level *l = &p->levels[level];
    if (w < 1 || h < 1 || x0 < 0 || y0 < 0 || (int64_t)x0 + w > l->width || (int64_t)y0 + h > l->height)
        return tb_fail(err, TB_EUSAGE, "%s: window of %d x %d samples at column %d, row %d is not inside level %d's "
                       "%d x %d samples", p->path, w, h, x0, y0, level, l->width, l->height);
    int t = p->tile_size;
    /* Each sample from the tile whose interior or top-left edge holds it
     * (tile min(x / T, tiles - 1)); shared edges are equal in both tiles. */
    int tx0 = x0 / t, ty0 = y0 / t;
    int tx1 = (x0 + w - 1) / t < l->tiles_x - 1 ? (x0 + w - 1) / t : l->tiles_x - 1;
    int ty1 = (y0 + h - 1) / t < l->tiles_y - 1 ? (y0 + h - 1) / t : l->tiles_y - 1;
    if (tx0 > tx1) tx0 = tx1;
    if (ty0 > ty1) ty0 = ty1;
    for (int ty = ty0; ty <= ty1; ty++)
        for (int tx = tx0; tx <= tx1; tx++) {
            tb_pyramid_tile tile;
            tb_status st = tb_pyramid_tile_get(p, level, tx, ty, &tile, err);
            if (st != TB_OK) return st;
            int r0 = ty * t > y0 ? ty * t : y0, c0 = tx * t > x0 ? tx * t : x0;
            int r1 = ty == ty1 ? y0 + h : (ty + 1) * t, c1 = tx == tx1 ? x0 + w : (tx + 1) * t;
            for (int r = r0; r < r1; r++) {
                const float *s = tile.h + (size_t)(r - ty * t) * (t + 1) + (c0 - tx * t);
                float *d = out + (size_t)(r - y0) * w + (c0 - x0);
#if defined(__BYTE_ORDER__) && __BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__
                memcpy(d, s, sizeof *d * (size_t)(c1 - c0));
#else
                for (int c = 0; c < c1 - c0; c++) d[c] = get_f32((const unsigned char *)(s + c));
#endif
            }
        }
    return TB_OK;
}

tb_status tb_pyramid_mip_get(tb_pyramid *p, int k, const float **values, tb_error *err)
{
    if (k < p->mip_first || k >= p->mip_levels)
        return tb_fail(err, TB_EUSAGE, "%s: max mipmap level %d is not stored (levels %d to %d are)", p->path, k,
                       p->mip_first, p->mip_levels - 1);
    const unsigned char *rec = p->mip + p->mip_off[k];
    size_t n = (size_t)p->mip_cw[k] * p->mip_ch[k];
    if (!p->mip_checked[k]) {
        /* In slices whose pages are dropped once read, so that checking a
         * level (1 GiB at level 2 of a 65537^2 DEM) does not make it
         * resident: its copy reads it slice by slice again. */
        uint32_t sum = FNV_INIT;
        int bad = 0;
        float bad_v = 0;
        for (size_t at = 0; at < n; at += p->mip_slice) {
            size_t m = n - at < p->mip_slice ? n - at : p->mip_slice;
            for (size_t i = at; i < at + m; i++) {
                sum = (sum ^ get_u32(rec + M_VALUES + 4 * i)) * 16777619u;
                float v = get_f32(rec + M_VALUES + 4 * i);
                if (!bad && (isnan(v) || v == INFINITY)) { /* NaN or +inf would break the split's bounds */
                    bad = 1;
                    bad_v = v;
                }
            }
            tb_pyramid_mip_drop_range(p, k, at, m);
        }
        if (sum != get_u32(rec + M_CHECKSUM) && !CHECKSUMS_OFF)
            return tb_fail(err, TB_EFORMAT, "%s: max mipmap level %d is corrupt (checksum mismatch)", p->path, k);
        if (bad) return tb_fail(err, TB_EFORMAT, "%s: max mipmap level %d holds %g", p->path, k, bad_v);
        p->mip_checked[k] = 1;
    }
    *values = (const float *)(const void *)(rec + M_VALUES); /* 8-byte aligned in the mapping */
    return TB_OK;
}

static void tile_pages(const tb_pyramid *p, int level, int tx, int ty, size_t *a, size_t *n);

void tb_pyramid_tile_drop(tb_pyramid *p, int level, int tx, int ty)
{
    if (!has_tile(p, level, tx, ty)) return;
    size_t a, n;
    tile_pages(p, level, tx, ty, &a, &n);
    /* A read-only private mapping of a file: its pages come back from the file when touched again. */
    madvise((void *)(p->map + a), n, MADV_DONTNEED);
}

/* A tile's record as a range of whole pages of the mapping. */
static void tile_pages(const tb_pyramid *p, int level, int tx, int ty, size_t *a, size_t *n)
{
    const tb_pyramid_level *l = &p->levels[level];
    uint64_t off = get_u64(p->dir + 8 * (l->first_tile + (uint64_t)ty * l->tiles_x + tx));
    size_t page = (size_t)sysconf(_SC_PAGESIZE);
    *a = (size_t)off / page * page;
    *n = (size_t)(off + record_bytes(p->tile_size)) - *a;
}

int tb_pyramid_tile_prefetch(tb_pyramid *p, int level, int tx, int ty)
{
    if (!has_tile(p, level, tx, ty)) return 0;
    size_t a, n;
    tile_pages(p, level, tx, ty, &a, &n);
    /* The kernel reads the pages ahead, while the caller goes on. */
    return madvise((void *)(p->map + a), n, MADV_WILLNEED) == 0;
}

void tb_pyramid_mip_drop(tb_pyramid *p, int k)
{
    if (k < p->mip_first || k >= p->mip_levels) return;
    long page = sysconf(_SC_PAGESIZE);
    size_t a = (size_t)(p->mip + p->mip_off[k] - p->map), e = a + M_VALUES + 4 * (size_t)p->mip_cw[k] * p->mip_ch[k];
    a = a / (size_t)page * (size_t)page;
    madvise((void *)(p->map + a), e - a, MADV_DONTNEED);
}

void tb_pyramid_mip_drop_range(tb_pyramid *p, int k, size_t at, size_t n)
{
    if (k < p->mip_first || k >= p->mip_levels || n == 0) return;
    size_t page = (size_t)sysconf(_SC_PAGESIZE);
    size_t a = (size_t)(p->mip + p->mip_off[k] - p->map) + M_VALUES + 4 * at, e = a + 4 * n;
    /* the pages wholly inside the values: their neighbours' may still be read */
    a = (a + page - 1) / page * page;
    e = e / page * page;
    if (e > a) madvise((void *)(p->map + a), e - a, MADV_DONTNEED);
}

tb_status tb_pyramid_load_level0(tb_pyramid *p, tb_dem *dem, tb_error *err)
{
    memset(dem, 0, sizeof *dem);
    tb_status st = tb_dem_alloc(dem, p->width, p->height, p->path, err);
    if (st == TB_OK) st = tb_pyramid_read_window(p, 0, 0, 0, p->width, p->height, dem->h, err);
    if (st != TB_OK) {
        tb_dem_free(dem);
        return st;
    }
    float *h = dem->h;
    /* Grid order (row 0 south) to a DEM's (row 0 north). */
    for (int r = 0, q = p->height - 1; r < q; r++, q--)
        for (int c = 0; c < p->width; c++) {
            float v = h[(size_t)r * p->width + c];
            h[(size_t)r * p->width + c] = h[(size_t)q * p->width + c];
            h[(size_t)q * p->width + c] = v;
        }
    *dem = p->meta;
    dem->h = h;
    tb_dem_update_stats(dem);
    return TB_OK;
}

tb_status tb_dem_pyramid_read(const char *path, tb_dem *dem, int header_only, tb_error *err)
{
    memset(dem, 0, sizeof *dem);
    tb_pyramid p;
    tb_status st = tb_pyramid_open(path, &p, err);
    if (st != TB_OK) return st;
    if (header_only) {
        *dem = p.meta;
        st = TB_OK; /* a header may describe more samples than memory takes (render --tile-pool pages them) */
    } else {
        st = tb_pyramid_load_level0(&p, dem, err);
    }
    tb_error why = {0};
    if (st == TB_OK && tb_pyramid_stale(&p, &why)) tb_dem_note(dem, "stale: %s", why.msg);
    tb_pyramid_close(&p);
    if (st != TB_OK) memset(dem, 0, sizeof *dem);
    return st;
}

/* The cache. */

tb_status tb_pyramid_cache_path(const tb_pyramid_source *src, int tile_size, char *buf, size_t size, tb_error *err)
{
    if (!src->nfiles) return tb_fail(err, TB_EUSAGE, "%s: a DEM in memory has no cache file", src->name);
    char dir[PATH_MAX];
    tb_status st = tb_cache_dir(NULL, dir, sizeof dir, err);
    if (st != TB_OK) {
        if (err) snprintf(err->msg + strlen(err->msg), sizeof err->msg - strlen(err->msg), " (give -o FILE)");
        return st;
    }
    uint64_t h = TB_FNV64_INIT;
    for (int i = 0; i < src->nfiles; i++) h = tb_fnv1a64(h, src->files[i].path, strlen(src->files[i].path) + 1);
    int t = tile_size ? tile_size : TB_PYRAMID_TILE_DEFAULT;
    h = tb_fnv1a64(h, &t, sizeof t);
    /* A readable prefix: the first file's name without its extension. */
    const char *base = strrchr(src->files[0].path, '/');
    base = base ? base + 1 : src->files[0].path;
    char stem[33];
    size_t n = 0;
    for (; base[n] && base[n] != '.' && n < 32; n++)
        stem[n] = (base[n] >= 'A' && base[n] <= 'Z') || (base[n] >= 'a' && base[n] <= 'z') ||
                  (base[n] >= '0' && base[n] <= '9') || base[n] == '-' || base[n] == '_' ? base[n] : '_';
    stem[n] = '\0';
    if ((size_t)snprintf(buf, size, "%s/%s%s%016llx.tbpyr", dir, stem, n ? "-" : "", (unsigned long long)h) >= size)
        return tb_fail(err, TB_ELIMIT, "%s: the cache path is too long", dir);
    return TB_OK;
}
