/* Mosaics of DEM tiles: synthetic SRTM and GeoTIFF tiles the test writes
 * (always run), against a reference computed here from the tile values and
 * the north-then-west rule; errors; and the real 4 x 9 block of 3" tiles in
 * the shared data, checked against its raw bytes and against GDAL's window
 * of it (derived/sierra_4096.tif). */
#define _POSIX_C_SOURCE 200809L

#include "dem.h"
#include "dem_mosaic.h"
#include "test.h"
#include "test_tmpdir.h"

#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <tiffio.h>
#include <unistd.h>

#define PI 3.14159265358979323846
#define R_EARTH 6378137.0
#define HGT_VOID (-32768)

static char tmpdir[64];

/* "<tmpdir>/<sub>/<name>" (sub may be NULL); makes <tmpdir>/<sub>. */
static const char *tmp_file(char *buf, size_t n, const char *sub, const char *name)
{
    if (sub) {
        snprintf(buf, n, "%s/%s", tmpdir, sub);
        mkdir(buf, 0700);
        snprintf(buf, n, "%s/%s/%s", tmpdir, sub, name);
    } else {
        snprintf(buf, n, "%s/%s", tmpdir, name);
    }
    return buf;
}


/* An n x n .hgt of big-endian int16 values v[r * n + c]. */
static void write_hgt(const char *path, int n, const int16_t *v)
{
    size_t len = 2 * (size_t)n * n;
    unsigned char *b = malloc(len);
    CHECK(b);
    for (size_t i = 0; i < (size_t)n * n; i++) {
        b[2 * i] = (unsigned char)((uint16_t)v[i] >> 8);
        b[2 * i + 1] = (unsigned char)(uint16_t)v[i];
    }
    tb_test_write_bytes(path, b, len);
    free(b);
}

static int is_zeroed(const void *p, size_t n)
{
    const unsigned char *b = p;
    for (size_t i = 0; i < n; i++)
        if (b[i]) return 0;
    return 1;
}

/* tb_mosaic_open must succeed on paths (and is closed again). */
static void expect_open_ok(const char *const *paths, int count)
{
    tb_mosaic m;
    tb_error err = {0};
    tb_status st = tb_mosaic_open(paths, count, &m, &err);
    if (st) fprintf(stderr, "%s\n", err.msg);
    CHECK_INT_EQ(st, TB_OK);
    tb_mosaic_close(&m);
}

/* An n x n .hgt of zeros that takes no disk space. */
static void write_sparse_hgt(const char *path, int n)
{
    FILE *f = fopen(path, "wb");
    CHECK(f);
    CHECK(ftruncate(fileno(f), 2 * (off_t)n * n) == 0);
    CHECK(fclose(f) == 0);
}

static int same_sample(float a, float b)
{
    return a == b || (isnan(a) && isnan(b));
}

/* tb_mosaic_open (count > 0) or tb_mosaic_open_dir (dir) must fail with
 * `want`, name each needle in one line, and leave m zeroed. */
static void expect_open_failure(const char *const *paths, int count, const char *dir, tb_status want,
                                const char *n1, const char *n2, const char *n3)
{
    tb_mosaic m;
    memset(&m, 0x5a, sizeof m);
    tb_error err = {0};
    tb_status st = dir ? tb_mosaic_open_dir(dir, &m, &err) : tb_mosaic_open(paths, count, &m, &err);
    const char *needles[3] = {n1, n2, n3};
    int ok = st == want && err.status == want && !strchr(err.msg, '\n') && is_zeroed(&m, sizeof m);
    for (int i = 0; i < 3; i++) ok = ok && (!needles[i] || strstr(err.msg, needles[i]));
    if (!ok || getenv("TB_TEST_VERBOSE"))
        printf("  %-10s %s\n", tb_status_name(st), err.msg);
    if (!ok) fprintf(stderr, "want %s naming %s, %s, %s\n", tb_status_name(want), n1, n2 ? n2 : "", n3 ? n3 : "");
    CHECK(ok);
}

/* ---- synthetic SRTM tiles ---- */

/* A 2 x 3 block of n = 5 squares, N10..N11 x W001..E001, without N11E001.
 * Tile k holds 1000 k + 10 r + c: every shared sample disagrees. Voids: the
 * north tile's at a shared row (the south tile's value shows), the west
 * tile's at a shared column, both tiles' at one shared sample, and one
 * inside a tile. */
#define SN 5
static const struct {
    const char *name;
    int lat, lon;
} squares[] = {
    {"N10W001.hgt", 10, -1}, {"N10E000.hgt", 10, 0}, {"N10E001.hgt", 10, 1},
    {"N11W001.hgt", 11, -1}, {"N11E000.hgt", 11, 0},
};
#define NSQ ((int)(sizeof squares / sizeof squares[0]))

static int16_t synth_hgt_value(int k, int r, int c)
{
    if (k == 4 && r == SN - 1 && c == 2) return HGT_VOID; /* N11E000's south row: N10E000 shows */
    if (k == 3 && r == 2 && c == SN - 1) return HGT_VOID; /* N11W001's east column: N11E000 shows */
    if ((k == 0 && r == 0 && c == 1) || (k == 3 && r == SN - 1 && c == 1)) return HGT_VOID; /* both: a void */
    if (k == 2 && r == 2 && c == 2) return HGT_VOID; /* inside N10E001 */
    return (int16_t)(1000 * k + 10 * r + c);
}

static void write_synth_srtm(const char *sub, char paths[][512])
{
    int16_t v[SN * SN];
    for (int k = 0; k < NSQ; k++) {
        for (int r = 0; r < SN; r++)
            for (int c = 0; c < SN; c++) v[r * SN + c] = synth_hgt_value(k, r, c);
        write_hgt(tmp_file(paths[k], 512, sub, squares[k].name), SN, v);
    }
}

/* The reference at mosaic sample (x, y): of the tiles holding a value there,
 * the northern, then the western one's. The block's north-west sample is
 * N11W001's (0, 0), so a tile's (0, 0) is at ((lon + 1) (n-1), (11 - lat) (n-1)). */
static float srtm_reference(int x, int y)
{
    int best = -1;
    float v = NAN;
    for (int k = 0; k < NSQ; k++) {
        int c = x - (squares[k].lon + 1) * (SN - 1), r = y - (11 - squares[k].lat) * (SN - 1);
        if (c < 0 || c >= SN || r < 0 || r >= SN) continue;
        int16_t s = synth_hgt_value(k, r, c);
        if (s == HGT_VOID) continue;
        if (best < 0 || squares[k].lat > squares[best].lat ||
            (squares[k].lat == squares[best].lat && squares[k].lon < squares[best].lon)) {
            best = k;
            v = s;
        }
    }
    return v;
}

static void check_window(const tb_mosaic *m, const tb_dem *full, int x0, int y0, int w, int h)
{
    float *out = malloc(sizeof *out * (size_t)w * h);
    CHECK(out);
    tb_error err = {0};
    tb_status st = tb_mosaic_read_window(m, x0, y0, w, h, out, &err);
    if (st) fprintf(stderr, "window %dx%d at %d,%d: %s\n", w, h, x0, y0, err.msg);
    CHECK_INT_EQ(st, TB_OK);
    for (int r = 0; r < h; r++)
        for (int c = 0; c < w; c++)
            if (!same_sample(out[(size_t)r * w + c], full->h[(size_t)(y0 + r) * full->width + x0 + c])) {
                fprintf(stderr, "window %dx%d at %d,%d: sample (%d, %d) is %g, the full load's %g\n", w, h, x0, y0,
                        c, r, out[(size_t)r * w + c], full->h[(size_t)(y0 + r) * full->width + x0 + c]);
                CHECK(0);
            }
    free(out);
}

static void test_synth_srtm(void)
{
    char paths[NSQ][512];
    write_synth_srtm("srtm", paths);
    char dir[512];
    snprintf(dir, sizeof dir, "%s/srtm", tmpdir);
    tb_mosaic m;
    tb_error err = {0};
    CHECK_INT_EQ(tb_mosaic_open_dir(dir, &m, &err), TB_OK);
    CHECK_INT_EQ(m.count, NSQ);
    CHECK_INT_EQ(m.width, 3 * (SN - 1) + 1);
    CHECK_INT_EQ(m.height, 2 * (SN - 1) + 1);
    CHECK_INT_EQ(m.squares, 6);
    /* N11E001's square less its west column and south row, which neighbours hold */
    CHECK_INT_EQ(m.void_samples, (SN - 1) * (SN - 1));
    CHECK(strcmp(m.format, "SRTM hgt mosaic") == 0);
    CHECK(strcmp(m.name, dir) == 0);
    CHECK(m.geographic && m.west == -1 && m.east == 2 && m.south == 10 && m.north == 12);
    double step = 1.0 / (SN - 1) * PI / 180 * R_EARTH;
    CHECK_NEAR(m.sy, step, 1e-9);
    CHECK_NEAR(m.sx, step * cos(11.0 * PI / 180), 1e-9); /* the centre of 10..12 N */
    CHECK(m.sz == 1);
    CHECK(m.has_nodata && m.nodata == HGT_VOID);

    tb_dem d;
    CHECK_INT_EQ(tb_mosaic_load(&m, &d, &err), TB_OK);
    CHECK_INT_EQ(d.width, m.width);
    CHECK_INT_EQ(d.height, m.height);
    CHECK(strcmp(d.format, "SRTM hgt mosaic") == 0 && strcmp(d.sample_type, "int16") == 0);
    CHECK(d.sx == m.sx && d.sy == m.sy && d.scale_from_file == 1);
    size_t voids = 0;
    float lo = INFINITY, hi = -INFINITY;
    for (int y = 0; y < d.height; y++)
        for (int x = 0; x < d.width; x++) {
            float want = srtm_reference(x, y), got = d.h[(size_t)y * d.width + x];
            if (!same_sample(got, want)) {
                fprintf(stderr, "mosaic sample (%d, %d): %g, want %g\n", x, y, got, want);
                CHECK(0);
            }
            if (isnan(want)) voids++;
            else { lo = fminf(lo, want); hi = fmaxf(hi, want); }
        }
    /* 16 in the missing square, one shared void, one inside a tile */
    CHECK_INT_EQ(voids, (SN - 1) * (SN - 1) + 2);
    CHECK_INT_EQ(d.nodata_count, voids);
    CHECK(d.min == lo && d.max == hi);
    /* Spot checks the reference must agree with (tile k, row, column). */
    CHECK_NEAR(d.h[0], 3000, 0);                                   /* N11W001 (0, 0) */
    CHECK_NEAR(d.h[(size_t)4 * d.width + 4], 3044, 0);             /* 4 tiles' corner: N11W001's */
    CHECK_NEAR(d.h[(size_t)4 * d.width + 6], 1002, 0);             /* N11E000's void: N10E000 row 0 */
    CHECK_NEAR(d.h[(size_t)2 * d.width + 4], 4020, 0);             /* N11W001's void: N11E000 column 0 */
    CHECK(isnan(d.h[(size_t)4 * d.width + 1]));                    /* void in both */
    CHECK_NEAR(d.h[(size_t)4 * d.width + 8], 4044, 0);             /* N11E000 over N10E000, N10E001 */

    /* Windows: single samples, across shared edges, inside the missing
     * square, the whole mosaic. */
    const int win[][4] = {{0, 0, 1, 1}, {4, 4, 1, 1}, {3, 3, 3, 3}, {2, 1, 9, 7}, {9, 0, 4, 4},
                          {0, 8, 13, 1}, {12, 0, 1, 9}, {5, 2, 8, 7}, {0, 0, 13, 9}};
    for (size_t i = 0; i < sizeof win / sizeof win[0]; i++)
        check_window(&m, &d, win[i][0], win[i][1], win[i][2], win[i][3]);
    float one;
    const int bad[][4] = {{-1, 0, 1, 1}, {0, -1, 1, 1}, {12, 0, 2, 1}, {0, 8, 1, 2}, {0, 0, 0, 1}, {0, 0, 1, 0}};
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++)
        CHECK_INT_EQ(tb_mosaic_read_window(&m, bad[i][0], bad[i][1], bad[i][2], bad[i][3], &one, &err), TB_EUSAGE);

    /* A tile broken after opening: windows away from it read (it is not
     * read), windows over it fail naming it, with its loader's message. */
    char broken[600];
    snprintf(broken, sizeof broken, "%s/N10E001.hgt", dir);
    tb_test_write_bytes(broken, "xyz", 3);
    float w4[4];
    CHECK_INT_EQ(tb_mosaic_read_window(&m, 0, 0, 2, 2, w4, &err), TB_OK);
    CHECK_NEAR(w4[3], 3011, 0);
    CHECK_INT_EQ(tb_mosaic_read_window(&m, 9, 5, 1, 1, w4, &err), TB_EFORMAT);
    CHECK(strstr(err.msg, broken) && strstr(err.msg, "file length 3"));
    tb_dem d2;
    memset(&d2, 0x5a, sizeof d2);
    CHECK_INT_EQ(tb_mosaic_load(&m, &d2, &err), TB_EFORMAT);
    CHECK(strstr(err.msg, broken));
    CHECK(is_zeroed(&d2, sizeof d2));
    /* Another size since opening: said, not read out of bounds. */
    int16_t big[7 * 7] = {0};
    write_hgt(broken, 7, big);
    CHECK_INT_EQ(tb_mosaic_read_window(&m, 9, 5, 1, 1, w4, &err), TB_EFORMAT);
    CHECK(strstr(err.msg, broken) && strstr(err.msg, "now 7 x 7"));
    tb_dem_free(&d);
    tb_mosaic_close(&m);
    CHECK(is_zeroed(&m, sizeof m));
    tb_mosaic_close(&m); /* twice is fine */

    /* The same tiles as a list, in another order, name a mosaic of the same
     * placement. */
    write_synth_srtm("srtm", paths);
    const char *list[NSQ];
    for (int k = 0; k < NSQ; k++) list[k] = paths[NSQ - 1 - k];
    CHECK_INT_EQ(tb_mosaic_open(list, NSQ, &m, &err), TB_OK);
    CHECK(strstr(m.name, paths[NSQ - 1]) && strstr(m.name, "and 4 other tiles"));
    CHECK(m.width == 13 && m.height == 9);
    CHECK_INT_EQ(tb_mosaic_load(&m, &d, &err), TB_OK);
    for (int y = 0; y < d.height; y++)
        for (int x = 0; x < d.width; x++) CHECK(same_sample(d.h[(size_t)y * d.width + x], srtm_reference(x, y)));
    tb_dem_free(&d);
    tb_mosaic_close(&m);
    printf("synthetic SRTM mosaic: 13 x 9 samples, reference, windows, broken tiles: ok\n");
}

static void test_srtm_errors(void)
{
    char p[8][512];
    int16_t v5[SN * SN], v7[7 * 7];
    for (int i = 0; i < SN * SN; i++) v5[i] = (int16_t)i;
    for (int i = 0; i < 7 * 7; i++) v7[i] = (int16_t)i;

    /* A tile of another size: both files and both sizes named. */
    write_hgt(tmp_file(p[0], 512, "size", "N10E000.hgt"), SN, v5);
    write_hgt(tmp_file(p[1], 512, "size", "N10E001.hgt"), 7, v7);
    const char *a[] = {p[0], p[1]};
    expect_open_failure(a, 2, NULL, TB_EFORMAT, p[1], "7 x 7", "5 x 5");
    CHECK(strstr(p[0], "size"));
    char dir[512];
    /* A directory's files go in name order: the first is the one the others
     * are held to (12 files, so that another order is unlikely to pass). */
    for (int k = 11; k >= 0; k--) {
        char name[32], path[512];
        snprintf(name, sizeof name, "N10E%03d.hgt", k);
        tmp_file(path, sizeof path, "sorted", name);
        if (k == 5) write_hgt(path, 7, v7);
        else write_hgt(path, SN, v5);
    }
    snprintf(dir, sizeof dir, "%s/sorted", tmpdir);
    char want[1200];
    snprintf(want, sizeof want, "%s/N10E005.hgt: 7 x 7 samples, but %s/N10E000.hgt has 5 x 5", dir, dir);
    expect_open_failure(NULL, 0, dir, TB_EFORMAT, want, NULL, NULL);

    /* Two files for one square, whatever the case of their names. */
    write_hgt(tmp_file(p[2], 512, "twice", "N36W117.hgt"), SN, v5);
    write_hgt(tmp_file(p[3], 512, "twice", "n36w117.hgt"), SN, v5);
    write_hgt(tmp_file(p[4], 512, "twice", "N36W116.hgt"), SN, v5);
    snprintf(dir, sizeof dir, "%s/twice", tmpdir);
    expect_open_failure(NULL, 0, dir, TB_EFORMAT, p[2], p[3], "N36W117");

    /* An unreadable tile: the loader's own message, naming it. */
    tmp_file(p[5], 512, "unreadable", "N10E002.hgt");
    tb_test_write_bytes(p[5], "abcde", 5);
    const char *b[] = {p[0], p[5]};
    expect_open_failure(b, 2, NULL, TB_EFORMAT, p[5], "file length 5 is not 2*n*n", NULL);
    tmp_file(p[6], 512, NULL, "N11E000.hgt"); /* never written */
    const char *c[] = {p[0], p[6]};
    expect_open_failure(c, 2, NULL, TB_EIO, p[6], "cannot open", NULL);
    if (geteuid() != 0) {
        write_hgt(p[5], SN, v5);
        CHECK(chmod(p[5], 0) == 0);
        expect_open_failure(b, 2, NULL, TB_EIO, p[5], "cannot open", NULL);
        chmod(p[5], 0600);
    } else {
        printf("  (root: the unreadable-permission case is not tried)\n");
    }

    /* A directory without tiles; a name that gives no square. */
    tmp_file(p[7], 512, "empty", "readme.txt");
    tb_test_write_bytes(p[7], "no tiles here", 13);
    snprintf(dir, sizeof dir, "%s/empty", tmpdir);
    expect_open_failure(NULL, 0, dir, TB_EIO, dir, "no .hgt, .tif or .tiff file", NULL);
    snprintf(dir, sizeof dir, "%s/nonexistent", tmpdir);
    expect_open_failure(NULL, 0, dir, TB_EIO, dir, "cannot open directory", NULL);
    write_hgt(tmp_file(p[7], 512, NULL, "terrain.hgt"), SN, v5);
    const char *d[] = {p[0], p[7]};
    expect_open_failure(d, 2, NULL, TB_EFORMAT, p[7], "placed by its name", NULL);
    expect_open_failure(d, 0, NULL, TB_EUSAGE, "at least one tile", NULL, NULL);

    /* A mosaic beyond memory: opening works (headers only, sparse files),
     * the load is refused by tb_dem_alloc's sample limit. */
    char q[4][512];
    write_sparse_hgt(tmp_file(q[0], 512, "huge", "N00E000.hgt"), 3601);
    write_sparse_hgt(tmp_file(q[1], 512, "huge", "N89E179.hgt"), 3601);
    write_sparse_hgt(tmp_file(q[2], 512, "huge", "N00W180.hgt"), 3601);
    write_sparse_hgt(tmp_file(q[3], 512, "huge", "N00E179.hgt"), 3601);
    const char *far[2] = {q[0], q[1]};
    tb_mosaic m;
    tb_error err = {0};
    CHECK_INT_EQ(tb_mosaic_open(far, 2, &m, &err), TB_OK);
    CHECK_INT_EQ(m.width, 180 * 3600 + 1);
    CHECK_INT_EQ(m.height, 90 * 3600 + 1);
    CHECK_INT_EQ(m.squares, 180 * 90);
    CHECK_INT_EQ(m.void_samples, (uint64_t)m.width * m.height - 2ull * 3601 * 3601);
    tb_dem dem;
    CHECK_INT_EQ(tb_mosaic_load(&m, &dem, &err), TB_ELIMIT);
    CHECK(strstr(err.msg, q[0]) && strstr(err.msg, "exceeds the limit"));
    float one;
    CHECK_INT_EQ(tb_mosaic_read_window(&m, 3600, 3600 * 89, 1, 1, &one, &err), TB_OK);
    CHECK_NEAR(one, 0, 0); /* N00E000's north-east corner: a sparse file reads zeros */
    CHECK_INT_EQ(tb_mosaic_read_window(&m, 3601, 3600 * 89, 1, 1, &one, &err), TB_OK);
    CHECK(isnan(one)); /* no tile there, none read */
    tb_mosaic_close(&m);
    /* 181 squares side by side fit TB_DEM_MAX_SIDE (2^20), 360 do not. */
    const char *wide[2] = {q[2], q[0]}, *world[2] = {q[2], q[3]};
    expect_open_ok(wide, 2);
    char side[64];
    snprintf(side, sizeof side, "%d x %d samples", 360 * 3600 + 1, 3601);
    expect_open_failure(world, 2, NULL, TB_ELIMIT, "360 x 1 squares", side, "exceeds the limit of 1048576");
    printf("SRTM mosaic errors: ok\n");
}

/* ---- synthetic GeoTIFF tiles ---- */

static void register_geotiff_tags(TIFF *tif)
{
    static const TIFFFieldInfo info[] = {
        {33550, -1, -1, TIFF_DOUBLE, FIELD_CUSTOM, 1, 1, "ModelPixelScaleTag"},
        {33922, -1, -1, TIFF_DOUBLE, FIELD_CUSTOM, 1, 1, "ModelTiepointTag"},
        {34735, -1, -1, TIFF_SHORT, FIELD_CUSTOM, 1, 1, "GeoKeyDirectoryTag"},
        {42113, -1, -1, TIFF_ASCII, FIELD_CUSTOM, 1, 0, "GDALNoDataValue"},
    };
    CHECK(TIFFMergeFieldInfo(tif, info, 4) == 0);
}

/* A w x h int16 GeoTIFF, value v(c, r) = base + 10 r + c, but -32768 at
 * (void_c, void_r); geographic (or projected), PixelIsArea (or Point), the
 * tiepoint raster (0, 0) at map (tx, ty), pixel px x py; GDAL_NODATA -32768. */
typedef struct gtile {
    const char *name;
    int w, h, base;
    double tx, ty, px, py;
    int point, projected, void_c, void_r;
    int col, row; /* where the test expects it in the mosaic */
} gtile;

static void write_geotiff(const char *path, const gtile *g)
{
    TIFF *tif = TIFFOpen(path, "w");
    CHECK(tif);
    register_geotiff_tags(tif);
    CHECK(TIFFSetField(tif, TIFFTAG_IMAGEWIDTH, (uint32_t)g->w));
    CHECK(TIFFSetField(tif, TIFFTAG_IMAGELENGTH, (uint32_t)g->h));
    CHECK(TIFFSetField(tif, TIFFTAG_BITSPERSAMPLE, 16));
    CHECK(TIFFSetField(tif, TIFFTAG_SAMPLESPERPIXEL, 1));
    CHECK(TIFFSetField(tif, TIFFTAG_SAMPLEFORMAT, SAMPLEFORMAT_INT));
    CHECK(TIFFSetField(tif, TIFFTAG_PHOTOMETRIC, PHOTOMETRIC_MINISBLACK));
    CHECK(TIFFSetField(tif, TIFFTAG_ROWSPERSTRIP, 1));
    CHECK(TIFFSetField(tif, 42113, "-32768"));
    if (g->px > 0) {
        const double scale[3] = {g->px, g->py, 0}, tie[6] = {0, 0, 0, g->tx, g->ty, 0};
        uint16_t keys[16] = {1, 1, 0, 3, 1024, 0, 1, 2, 1025, 0, 1, 1, 2048, 0, 1, 4326};
        if (g->point) keys[11] = 2;
        if (g->projected) {
            keys[7] = 1;
            keys[12] = 3072;
            keys[15] = 32611;
        }
        CHECK(TIFFSetField(tif, 33550, 3, scale));
        CHECK(TIFFSetField(tif, 33922, 6, tie));
        CHECK(TIFFSetField(tif, 34735, 16, keys));
    }
    int16_t *row = malloc(sizeof *row * (size_t)g->w);
    CHECK(row);
    for (int r = 0; r < g->h; r++) {
        for (int c = 0; c < g->w; c++)
            row[c] = c == g->void_c && r == g->void_r ? HGT_VOID : (int16_t)(g->base + 10 * r + c);
        CHECK(TIFFWriteScanline(tif, row, (uint32_t)r, 0) == 1);
    }
    free(row);
    CHECK(TIFFWriteDirectory(tif));
    TIFFClose(tif);
}

/* Four tiles of 0.25 degree pixels. A's sample (0, 0) is centred on
 * (10.125, 49.875); B overlaps A's east column, C A's south row (and takes
 * A's void there), D (PixelIsPoint) B's south row; 11 samples no tile
 * covers (3 north of D, 2 x 2 west of C, 2 x 2 between C and D). */
static const gtile gtiles[] = {
    {"a.tif", 6, 4, 1000, 10.0, 50.0, 0.25, 0.25, 0, 0, 3, 3, 0, 0},
    {"b.TIFF", 5, 4, 2000, 11.25, 50.0, 0.25, 0.25, 0, 0, -1, -1, 5, 0},
    {"c.tif", 4, 3, 3000, 10.5, 49.25, 0.25, 0.25, 0, 0, -1, -1, 2, 3},
    {"d.tif", 3, 3, 4000, 12.125, 49.125, 0.25, 0.25, 1, 0, -1, -1, 8, 3},
};
#define NGT ((int)(sizeof gtiles / sizeof gtiles[0]))

static float geotiff_reference(int x, int y)
{
    int best = -1;
    float v = NAN;
    for (int k = 0; k < NGT; k++) {
        const gtile *g = &gtiles[k];
        int c = x - g->col, r = y - g->row;
        if (c < 0 || c >= g->w || r < 0 || r >= g->h || (c == g->void_c && r == g->void_r)) continue;
        if (best < 0 || g->row < gtiles[best].row || (g->row == gtiles[best].row && g->col < gtiles[best].col)) {
            best = k;
            v = (float)(g->base + 10 * r + c);
        }
    }
    return v;
}

static void test_synth_geotiff(void)
{
    char p[NGT][512], dir[512];
    for (int k = 0; k < NGT; k++) write_geotiff(tmp_file(p[k], 512, "gtiff", gtiles[k].name), &gtiles[k]);
    snprintf(dir, sizeof dir, "%s/gtiff", tmpdir);
    tb_mosaic m;
    tb_error err = {0};
    tb_status st = tb_mosaic_open_dir(dir, &m, &err);
    if (st) fprintf(stderr, "%s\n", err.msg);
    CHECK_INT_EQ(st, TB_OK);
    CHECK_INT_EQ(m.count, NGT);
    CHECK_INT_EQ(m.width, 11);
    CHECK_INT_EQ(m.height, 6);
    CHECK_INT_EQ(m.squares, 0);
    CHECK_INT_EQ(m.void_samples, 11);
    CHECK(strcmp(m.format, "GeoTIFF mosaic") == 0);
    CHECK(m.geographic);
    CHECK_NEAR(m.west, 10.125, 1e-12);
    CHECK_NEAR(m.north, 49.875, 1e-12);
    CHECK_NEAR(m.east, 10.125 + 10 * 0.25, 1e-12);
    CHECK_NEAR(m.south, 49.875 - 5 * 0.25, 1e-12);
    double phi = (49.875 + 48.625) / 2 * PI / 180;
    CHECK_NEAR(m.sy, 0.25 * PI / 180 * R_EARTH, 1e-6);
    CHECK_NEAR(m.sx, 0.25 * PI / 180 * R_EARTH * cos(phi), 1e-6);
    CHECK(m.has_nodata && m.nodata == -32768);
    for (int k = 0; k < NGT; k++) { /* north first, then west */
        CHECK_INT_EQ(m.tiles[k].x0, gtiles[k].col);
        CHECK_INT_EQ(m.tiles[k].y0, gtiles[k].row);
        CHECK(strcmp(m.tiles[k].path, p[k]) == 0);
    }
    tb_dem d;
    CHECK_INT_EQ(tb_mosaic_load(&m, &d, &err), TB_OK);
    for (int y = 0; y < d.height; y++)
        for (int x = 0; x < d.width; x++) {
            float want = geotiff_reference(x, y), got = d.h[(size_t)y * d.width + x];
            if (!same_sample(got, want)) {
                fprintf(stderr, "GeoTIFF mosaic sample (%d, %d): %g, want %g\n", x, y, got, want);
                CHECK(0);
            }
        }
    CHECK_NEAR(d.h[3 * 11 + 3], 3001, 0); /* A's void: C's row 0 */
    CHECK_NEAR(d.h[3 * 11 + 2], 1032, 0); /* A over C */
    CHECK_NEAR(d.h[5], 1005, 0);          /* A over B */
    CHECK_NEAR(d.h[3 * 11 + 8], 2033, 0); /* B over D */
    CHECK_INT_EQ(d.nodata_count, 11);
    CHECK(d.has_origin && d.x0 == m.west && d.y0 == m.north);
    for (int y0 = 0; y0 < 6; y0 += 2)
        for (int x0 = 0; x0 < 11; x0 += 3) check_window(&m, &d, x0, y0, 11 - x0 < 4 ? 11 - x0 : 4, 6 - y0 < 3 ? 6 - y0 : 3);
    tb_dem_free(&d);
    tb_mosaic_close(&m);

    /* Projected: the pixel size is the scale. */
    gtile u = {"utm.tif", 3, 2, 0, 500000, 4000000, 30, 30, 0, 1, -1, -1, 0, 0};
    gtile u2 = u;
    u2.tx += 60; /* overlapping one column */
    char up[2][512];
    write_geotiff(tmp_file(up[0], 512, "utm", "u1.tif"), &u);
    write_geotiff(tmp_file(up[1], 512, "utm", "u2.tif"), &u2);
    const char *ul[2] = {up[0], up[1]};
    CHECK_INT_EQ(tb_mosaic_open(ul, 2, &m, &err), TB_OK);
    CHECK(m.width == 5 && m.height == 2 && !m.geographic && m.sx == 30 && m.sy == 30);
    CHECK(m.west == 500015 && m.north == 3999985);
    tb_mosaic_close(&m);

    /* Errors: another pixel size, off the grid, no georeferencing, mixed
     * with .hgt, geographic with projected, two tiles at one place. */
    gtile e = gtiles[1];
    e.px = 0.5;
    char ep[512];
    write_geotiff(tmp_file(ep, sizeof ep, NULL, "coarse.tif"), &e);
    const char *l1[2] = {p[0], ep};
    expect_open_failure(l1, 2, NULL, TB_EFORMAT, ep, "pixel size 0.5 x 0.25", "0.25 x 0.25");
    e = gtiles[1];
    e.tx += 0.25 * 0.01;
    write_geotiff(ep, &e);
    expect_open_failure(l1, 2, NULL, TB_EFORMAT, ep, "not on the same grid", p[0]);
    for (int sign = -1; sign <= 1; sign += 2) { /* within 1e-6 of a pixel: on the grid, at column 5 */
        e.tx = gtiles[1].tx + sign * 0.25 * 1e-8;
        write_geotiff(ep, &e);
        CHECK_INT_EQ(tb_mosaic_open(l1, 2, &m, &err), TB_OK);
        CHECK(m.count == 2 && m.tiles[1].x0 == 5 && m.tiles[1].y0 == 0 && m.width == 10);
        tb_mosaic_close(&m);
    }
    e = gtiles[1];
    e.px = 0;
    write_geotiff(ep, &e);
    expect_open_failure(l1, 2, NULL, TB_EFORMAT, ep, "north-up georeferencing", NULL);
    const char *l2[2] = {p[0], up[0]};
    expect_open_failure(l2, 2, NULL, TB_EFORMAT, up[0], "projected", "geographic");
    const char *l3[2] = {p[0], p[0]};
    expect_open_failure(l3, 2, NULL, TB_EFORMAT, "two files for one place", p[0], NULL);
    char hp[512];
    int16_t v[4] = {1, 2, 3, 4};
    write_hgt(tmp_file(hp, sizeof hp, NULL, "N10E010.hgt"), 2, v);
    const char *l4[2] = {p[0], hp};
    expect_open_failure(l4, 2, NULL, TB_EFORMAT, hp, "a mosaic takes tiles of one format", p[0]);
    printf("synthetic GeoTIFF mosaic: 11 x 6 samples, reference, windows, errors: ok\n");
}

/* ---- real data: the 4 x 9 block of 3" tiles ---- */

#define CAL_N 1201
#define CAL_ROWS 4 /* N39 (north) .. N36 */
#define CAL_COLS 9 /* W123 (west) .. W115 */

/* A tile's raw samples, big-endian int16 (-32768 = void), read here and not
 * through the loader. */
static int16_t *read_raw_hgt(const char *path)
{
    size_t n = 0;
    unsigned char *b = tb_test_read_bytes(path, &n);
    CHECK_INT_EQ(n, 2 * CAL_N * CAL_N);
    int16_t *v = malloc(sizeof *v * CAL_N * CAL_N);
    CHECK(v);
    for (size_t i = 0; i < (size_t)CAL_N * CAL_N; i++) v[i] = (int16_t)(uint16_t)((b[2 * i] << 8) | b[2 * i + 1]);
    free(b);
    return v;
}

static float raw_value(int16_t s)
{
    return s == HGT_VOID ? NAN : (float)s;
}

static int test_real_california(void)
{
    char dir[512], probe[600];
    snprintf(dir, sizeof dir, "%s/srtm3_california", tb_test_data_dir());
    snprintf(probe, sizeof probe, "srtm3_california/N36W115.hgt");
    char buf[600];
    if (!tb_test_data_file(buf, sizeof buf, probe)) return 0;

    tb_mosaic m;
    tb_error err = {0};
    tb_status st = tb_mosaic_open_dir(dir, &m, &err);
    if (st) fprintf(stderr, "%s\n", err.msg);
    CHECK_INT_EQ(st, TB_OK);
    CHECK_INT_EQ(m.count, 36);
    CHECK_INT_EQ(m.width, 10801);
    CHECK_INT_EQ(m.height, 4801);
    CHECK_INT_EQ(m.squares, 36);
    CHECK_INT_EQ(m.void_samples, 0);
    CHECK(m.west == -123 && m.east == -114 && m.south == 36 && m.north == 40);
    double step = 1.0 / 1200 * PI / 180 * R_EARTH;
    CHECK_NEAR(m.sy, step, 1e-9);
    CHECK_NEAR(m.sx, step * cos(38.0 * PI / 180), 1e-9);
    tb_dem d;
    st = tb_mosaic_load(&m, &d, &err);
    if (st) fprintf(stderr, "%s\n", err.msg);
    CHECK_INT_EQ(st, TB_OK);

    /* Every sample against its owner's raw value: tile row i (from the
     * north) holds mosaic rows i*1200 + r for r in 1..1200 (and row 0 for
     * i = 0), as the northern tile gives a shared row; columns likewise,
     * the western tile giving a shared column. Meanwhile each tile's edges
     * are kept to count where neighbours disagree. */
    static int16_t edge_n[CAL_ROWS][CAL_COLS][CAL_N], edge_s[CAL_ROWS][CAL_COLS][CAL_N];
    static int16_t edge_w[CAL_ROWS][CAL_COLS][CAL_N], edge_e[CAL_ROWS][CAL_COLS][CAL_N];
    size_t checked = 0;
    for (int i = 0; i < CAL_ROWS; i++)
        for (int j = 0; j < CAL_COLS; j++) {
            char path[600];
            snprintf(path, sizeof path, "%s/N%02dW%03d.hgt", dir, 39 - i, 123 - j);
            int16_t *raw = read_raw_hgt(path);
            for (int k = 0; k < CAL_N; k++) {
                edge_n[i][j][k] = raw[k];
                edge_s[i][j][k] = raw[(size_t)(CAL_N - 1) * CAL_N + k];
                edge_w[i][j][k] = raw[(size_t)k * CAL_N];
                edge_e[i][j][k] = raw[(size_t)k * CAL_N + CAL_N - 1];
            }
            for (int r = i == 0 ? 0 : 1; r < CAL_N; r++)
                for (int c = j == 0 ? 0 : 1; c < CAL_N; c++) {
                    size_t at = (size_t)(i * 1200 + r) * 10801 + (size_t)(j * 1200 + c);
                    float want = raw_value(raw[(size_t)r * CAL_N + c]);
                    if (!same_sample(d.h[at], want)) {
                        fprintf(stderr, "%s (%d, %d) = mosaic (%d, %d): %g, want %g\n", path, c, r, j * 1200 + c,
                                i * 1200 + r, d.h[at], want);
                        CHECK(0);
                    }
                    checked++;
                }
            free(raw);
        }
    CHECK_INT_EQ(checked, (size_t)10801 * 4801); /* each sample once */
    CHECK_INT_EQ(d.nodata_count, 0);
    CHECK_NEAR(d.min, -85, 0); /* SOURCES.md: -85 .. 4404 m over the block */
    CHECK_NEAR(d.max, 4404, 0);

    /* Shared edges: 3 x 9 north-south pairs and 4 x 8 west-east pairs of
     * 1201 samples each. */
    long shared = 0, differ = 0, differ_ns = 0, worst = 0;
    for (int i = 0; i < CAL_ROWS; i++)
        for (int j = 0; j < CAL_COLS; j++)
            for (int k = 0; k < CAL_N; k++) {
                if (i + 1 < CAL_ROWS) {
                    int a = edge_s[i][j][k], b = edge_n[i + 1][j][k];
                    shared++;
                    if (a != b) { differ++; differ_ns++; worst = labs(a - b) > worst ? labs(a - b) : worst; }
                }
                if (j + 1 < CAL_COLS) {
                    int a = edge_e[i][j][k], b = edge_w[i][j + 1][k];
                    shared++;
                    if (a != b) { differ++; worst = labs(a - b) > worst ? labs(a - b) : worst; }
                }
            }
    printf("california: 10801 x 4801 samples; neighbours disagree on %ld of %ld shared-edge samples "
           "(%ld on north-south edges, %ld on west-east), by at most %ld m\n",
           differ, shared, differ_ns, differ - differ_ns, worst);
    CHECK_INT_EQ(shared, 70859);
    CHECK_INT_EQ(differ, 5873);

    /* A window over the corner of four tiles (columns and rows 1200 shared),
     * read on its own, equals the full load there. */
    check_window(&m, &d, 1000, 1100, 1400, 1300);

    /* GDAL's window of the same block (SOURCES.md: gdalbuildvrt of the tiles
     * in name order, gdal_translate -srcwin 2400 705 4096 4096), placed by
     * its own georeferencing: 1200 samples per degree from 123 W, 40 N. */
    tb_dem s;
    char sp[600];
    if (tb_test_data_file(sp, sizeof sp, "derived/sierra_4096.tif")) {
        CHECK_INT_EQ(tb_dem_load(sp, &s, &err), TB_OK);
        CHECK(s.has_origin && s.width == 4096 && s.height == 4096);
        double fc = (s.x0 + 123) * 1200, fr = (40 - s.y0) * 1200;
        int col = (int)lround(fc), row = (int)lround(fr);
        CHECK_NEAR(fc, col, 1e-6);
        CHECK_NEAR(fr, row, 1e-6);
        CHECK_INT_EQ(col, 2400);
        CHECK_INT_EQ(row, 705);
        size_t unequal = 0;
        for (int r = 0; r < 4096; r++)
            for (int c = 0; c < 4096; c++)
                unequal += !same_sample(d.h[(size_t)(row + r) * 10801 + col + c], s.h[(size_t)r * 4096 + c]);
        printf("sierra_4096.tif = the mosaic's window at column %d, row %d: %zu of %d samples differ\n", col, row,
               unequal, 4096 * 4096);
        CHECK_INT_EQ(unequal, 0);
        tb_dem_free(&s);
    }
    tb_dem_free(&d);
    tb_mosaic_close(&m);
    return 1;
}

int main(void)
{
    tb_test_make_tmpdir(tmpdir, sizeof tmpdir, "mosaic");

    test_synth_srtm();
    test_srtm_errors();
    test_synth_geotiff();
    printf("synthetic tests passed\n");
    if (!test_real_california()) {
        printf("SKIP: no srtm3_california in %s\n", tb_test_data_dir());
        return TB_SKIP_CODE;
    }
    printf("real-data tests passed\n");
    return 0;
}
