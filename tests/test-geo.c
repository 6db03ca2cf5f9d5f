/* Cameras in lon/lat (host/data/georef.c, host/app/path.c's lonlat
 * keyframes) and GPX tracks as camera paths (host/app/gpx.c). Every
 * expected position is computed here in double from SCENE.md's rules: the
 * SRTM tile's origin from its name, sx = dlon pi/180 R cos(phi_centre),
 * sy = dlat pi/180 R, X = column sx, Y = (H - 1 - row) sy. Host only. */
#define _POSIX_C_SOURCE 200809L

#include "dem.h"
#include "georef.h"
#include "gpx.h"
#include "path.h"
#include "test.h"
#include "test_tmpdir.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static const double PI = 3.14159265358979323846, R = 6378137.0;
static char tmpdir[64];

#define CHECK_HAS(msg, sub) do { if (!strstr((msg), (sub))) { \
    fprintf(stderr, "%s:%d: message '%s' lacks '%s'\n", __FILE__, __LINE__, (msg), (sub)); exit(1); } } while (0)

/* The tile N43E006: 1201 x 1201 samples, 1/1200 degree apart, the first at
 * lon 6, lat 44; its scales at the centre latitude 43.5. */
typedef struct tile_ref { double lon0, lat0, step, sx, sy; int n; } tile_ref;

static tile_ref n43e006(void)
{
    tile_ref t = {6, 44, 1.0 / 1200, 0, 0, 1201};
    t.sx = t.step * PI / 180 * R * cos(43.5 * PI / 180);
    t.sy = t.step * PI / 180 * R;
    return t;
}

static void ref_world(const tile_ref *t, double lon, double lat, double alt, double zscale, double *xyz)
{
    double col = (lon - t->lon0) / t->step, row_from_north = (t->lat0 - lat) / t->step;
    xyz[0] = col * t->sx;
    xyz[1] = (t->n - 1 - row_from_north) * t->sy;
    xyz[2] = alt * zscale;
}

static void check_xyz(const double *got, const double *want, double tol)
{
    for (int i = 0; i < 3; i++) CHECK_NEAR(got[i], want[i], tol);
}

/* A real SRTM tile: the loader's origin and scales, points at known
 * lon/lat, the inverse, and the sample grid (sample (c, r) at its lon/lat
 * lands on SCENE.md's position of that sample). */
static int test_real_tile(void)
{
    char file[4096];
    if (!tb_test_data_file(file, sizeof file, "pyhgtmap/N43E006.hgt")) return 1;
    tb_dem dem;
    tb_error err = {0};
    CHECK_INT_EQ(tb_dem_load(file, &dem, &err), TB_OK);
    tile_ref t = n43e006();
    CHECK(dem.has_origin && dem.geographic);
    CHECK_NEAR(dem.sx, t.sx, 1e-9 * t.sx);
    CHECK_NEAR(dem.sy, t.sy, 1e-9 * t.sy);
    tb_georef g;
    CHECK_INT_EQ(tb_georef_from_dem(&dem, file, "--eye-lonlat", dem.sx, dem.sy, 1, &g, &err), TB_OK);
    const double pts[][3] = {{6.25, 43.75, 1000}, {6, 43, 0}, {7, 44, -50}, {6.5, 43.5, 2500.5},
                             {6.0123, 43.9876, 8848}, {5.5, 42.9, 100}, {7.3, 44.2, 300}};
    for (size_t i = 0; i < sizeof pts / sizeof pts[0]; i++) {
        double got[3], want[3], lon, lat;
        tb_georef_to_world(&g, pts[i][0], pts[i][1], pts[i][2], got);
        ref_world(&t, pts[i][0], pts[i][1], pts[i][2], 1, want);
        check_xyz(got, want, 1e-6);
        tb_georef_to_lonlat(&g, got[0], got[1], &lon, &lat);
        CHECK_NEAR(lon, pts[i][0], 1e-10);
        CHECK_NEAR(lat, pts[i][1], 1e-10);
    }
    /* (6.25, 43.75) is sample (300, 300): X = 300 sx, Y = 900 sy. */
    double p[3];
    tb_georef_to_world(&g, 6.25, 43.75, 1000, p);
    CHECK_NEAR(p[0], 300 * t.sx, 1e-6);
    CHECK_NEAR(p[1], 900 * t.sy, 1e-6);
    /* The grid: every 100th sample at its own lon/lat. */
    for (int r = 0; r < 1201; r += 100)
        for (int c = 0; c < 1201; c += 150) {
            tb_georef_to_world(&g, 6 + c / 1200.0, 44 - r / 1200.0, dem.h[(size_t)r * 1201 + c], p);
            CHECK_NEAR(p[0], c * t.sx, 1e-6);
            CHECK_NEAR(p[1], (1200 - r) * t.sy, 1e-6);
        }
    /* -z 2 doubles altitudes as it doubles heights; --sx/--sy are the columns' and rows' world size. */
    CHECK_INT_EQ(tb_georef_from_dem(&dem, file, "x", 50, 70, 2, &g, &err), TB_OK);
    tb_georef_to_world(&g, 6.25, 43.75, 1000, p);
    CHECK_NEAR(p[0], 300 * 50.0, 1e-7);
    CHECK_NEAR(p[1], 900 * 70.0, 1e-7);
    CHECK_NEAR(p[2], 2000, 1e-9);
    /* Checks: beyond the poles is an error; far outside a warning; outside but near, nothing. */
    char warn[512];
    CHECK_INT_EQ(tb_georef_check(&g, 6.5, 90.5, "--eye-lonlat", warn, sizeof warn, &err), TB_EUSAGE);
    CHECK_HAS(err.msg, "--eye-lonlat: longitude 6.5, latitude 90.5 is not a place on Earth");
    CHECK_INT_EQ(tb_georef_check(&g, 400, 43, "--at-lonlat", warn, sizeof warn, &err), TB_EUSAGE);
    CHECK_INT_EQ(tb_georef_check(&g, NAN, 43, "--at-lonlat", warn, sizeof warn, &err), TB_EUSAGE);
    CHECK_INT_EQ(tb_georef_check(&g, 7.5, 43.5, "--eye-lonlat", warn, sizeof warn, &err), TB_OK);
    CHECK_INT_EQ((int)strlen(warn), 0);
    CHECK_INT_EQ(tb_georef_check(&g, 9.5, 43.5, "--eye-lonlat", warn, sizeof warn, &err), TB_OK);
    CHECK_HAS(warn, "outside the DEM");
    tb_dem_free(&dem);
    printf("ok: N43E006's lon/lat mapping against SCENE.md's, in double\n");
    return 0;
}

static void no_georef(void)
{
    tb_dem dem;
    tb_error err = {0};
    CHECK_INT_EQ(tb_dem_procedural(9, 9, 1, &dem, &err), TB_OK);
    tb_georef g;
    CHECK_INT_EQ(tb_georef_from_dem(&dem, "procedural", "--eye-lonlat", 1, 1, 1, &g, &err), TB_EUSAGE);
    CHECK_HAS(err.msg, "--eye-lonlat: procedural has no geographic");
    dem.has_origin = 1; /* projected */
    CHECK_INT_EQ(tb_georef_from_dem(&dem, "proj.tif", "--at-lonlat", 1, 1, 1, &g, &err), TB_EUSAGE);
    CHECK_HAS(err.msg, "projected");
    tb_dem_free(&dem);
}

/* A synthetic geographic DEM: w x h samples on a tilted plane
 * h = 2 c + 3 r + 100 (raw units), the first sample at (lon0, lat0). */
static void plane_dem(tb_dem *dem, int w, int h, double lon0, double lat0, double step)
{
    tb_error err = {0};
    memset(dem, 0, sizeof *dem);
    CHECK_INT_EQ(tb_dem_alloc(dem, w, h, "plane", &err), TB_OK);
    for (int r = 0; r < h; r++)
        for (int c = 0; c < w; c++) dem->h[(size_t)r * w + c] = (float)(2 * c + 3 * r + 100);
    tb_dem_update_stats(dem);
    dem->has_origin = dem->geographic = 1;
    dem->x0 = lon0;
    dem->y0 = lat0;
    dem->dx = dem->dy = step;
    tb_dem_geographic_scale(step, step, lat0 - (h - 1) * step / 2, &dem->sx, &dem->sy);
    dem->sz = 1;
}

/* lonlat keyframes: placed as --eye-lonlat places points, checked as
 * cameras at their own lines once placed. */
static void test_path_lonlat(void)
{
    tb_path p;
    tb_error err = {0};
    const char *text = "# mixed\n"
                       "100 200 3000  5000 6000 100  50\n"
                       "lonlat 6.25 43.75 2000, 6.5 43.5 1000, 40\n"
                       "  lonlat\t6.1 43.1 500 6.2 43.2 0 30  # comment\n";
    CHECK_INT_EQ(tb_path_parse(text, "t.path", &p, &err), TB_OK);
    CHECK_INT_EQ(p.n, 3);
    CHECK_INT_EQ(p.lonlat, 1);
    tile_ref t = n43e006();
    tb_dem dem = {.width = 1201, .height = 1201, .has_origin = 1, .geographic = 1, .x0 = 6, .y0 = 44,
                  .dx = 1.0 / 1200, .dy = 1.0 / 1200};
    tb_georef g;
    CHECK_INT_EQ(tb_georef_from_dem(&dem, "N43E006.hgt", "t.path", t.sx, t.sy, 1.5, &g, &err), TB_OK);
    char warn[512];
    CHECK_INT_EQ(tb_path_georef(&p, &g, "t.path", warn, sizeof warn, &err), TB_OK);
    CHECK_INT_EQ(p.lonlat, 0);
    double want[3];
    check_xyz(p.keys[0].eye, (double[]){100, 200, 3000}, 0); /* world keyframes untouched */
    ref_world(&t, 6.25, 43.75, 2000, 1.5, want);
    check_xyz(p.keys[1].eye, want, 1e-6);
    ref_world(&t, 6.5, 43.5, 1000, 1.5, want);
    check_xyz(p.keys[1].at, want, 1e-6);
    ref_world(&t, 6.2, 43.2, 0, 1.5, want);
    check_xyz(p.keys[2].at, want, 1e-6);
    CHECK_NEAR(p.keys[2].fov, 30, 0);
    /* Frame 1 of 3 is keyframe 1, exactly. */
    tb_camera cam = {.w = 16, .h = 9};
    tb_path_camera(&p, 1, 3, &cam);
    ref_world(&t, 6.25, 43.75, 2000, 1.5, want);
    check_xyz(cam.eye, want, 1e-6);
    tb_path_free(&p);

    /* Errors, each at its line. */
    struct { const char *text, *msg; } bad[] = {
        {"1 2 3 4 5 6 7\nlonlat 6 95 100 6 43 0 40\n", "t.path:2: lonlat: eye longitude 6, latitude 95 is not a place on Earth"},
        {"lonlat 6 43 100 6 43 0\n", "t.path:1: lonlat: expected 7 numbers, got 6"},
        {"lonlat 6 43 100 6 43 0 190\n", "t.path:1: fov 190 is outside (0, 180)"},
        {"lonlat 6 43 100 500 43 0 40\n", "t.path:1: lonlat: look-at longitude 500"},
        {"lonlat 6 43 x 6 43 0 40\n", "t.path:1: not a number: 'x'"},
        {"lonlatx 6 43 100 6 43 0 40\n", "t.path:1: not a number: 'lonlatx'"},
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        CHECK_INT_EQ(tb_path_parse(bad[i].text, "t.path", &p, &err), TB_EFORMAT);
        CHECK_HAS(err.msg, bad[i].msg);
    }
    /* Errors found once placed. */
    CHECK_INT_EQ(tb_path_parse("\n\nlonlat 6.5 43.5 100 6.5 43.5 100 40\n", "t.path", &p, &err), TB_OK);
    CHECK_INT_EQ(tb_path_georef(&p, &g, "t.path", warn, sizeof warn, &err), TB_EFORMAT);
    CHECK_HAS(err.msg, "t.path:3: eye equals look-at");
    tb_path_free(&p); /* a failed placement leaves the path to its owner */
    CHECK_INT_EQ(tb_path_parse("1 1 1 2 2 2 40\nlonlat 6.5 43.5 900 6.5 43.5 100 40\n", "t.path", &p, &err), TB_OK);
    CHECK_INT_EQ(tb_path_georef(&p, &g, "t.path", warn, sizeof warn, &err), TB_EFORMAT);
    CHECK_HAS(err.msg, "t.path:2: view direction is parallel to up");
    tb_path_free(&p);
    CHECK_INT_EQ(tb_path_parse("1 1 1 2 2 2 40\nlonlat 6.5 43.5 900 6.6 43.5 100 40\n", "t.path", &p, &err), TB_OK);
    CHECK_INT_EQ(tb_path_georef(&p, NULL, "t.path", warn, sizeof warn, &err), TB_EUSAGE);
    CHECK_HAS(err.msg, "t.path:2: a lonlat keyframe needs a DEM with geographic");
    tb_path_free(&p);
    CHECK_INT_EQ(tb_path_parse("lonlat 16.5 43.5 900 6.6 43.5 100 40\n", "t.path", &p, &err), TB_OK);
    CHECK_INT_EQ(tb_path_georef(&p, &g, "t.path", warn, sizeof warn, &err), TB_OK);
    CHECK_HAS(warn, "t.path:1: longitude 16.5");
    tb_path_free(&p);
    printf("ok: lonlat keyframes\n");
}

static void write_text(const char *name, const char *text, char *path, size_t n)
{
    snprintf(path, n, "%s/%s", tmpdir, name);
    tb_test_write_bytes(path, text, strlen(text));
}

static void gpx_bad(const char *name, const char *text, const char *msg)
{
    char path[256], full[512];
    write_text(name, text, path, sizeof path);
    tb_gpx gpx;
    tb_error err = {0};
    CHECK(tb_gpx_load(path, &gpx, &err) != TB_OK);
    snprintf(full, sizeof full, "%s%s", path, msg);
    CHECK_HAS(err.msg, full);
    CHECK(gpx.n == 0 && gpx.pts == NULL);
}

static void test_gpx_parse(void)
{
    char path[256];
    write_text("ok.gpx",
               "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
               "<gpx version=\"1.1\" creator=\"test\">\n"
               "<!-- <trkpt lat=\"1\" lon=\"1\"/> commented out -->\n"
               "<wpt lat=\"9\" lon=\"9\"><name>not a track point</name></wpt>\n"
               "<trk><trkseg>\n"
               "  <trkpt lat=\"45.0\" lon=\"10.0\"><ele>100</ele><time>2026-01-01T00:00:00Z</time></trkpt>\n"
               "  <trkpt lon='10.1' lat='45.0'/>\n"
               "  <trkpt\n    lat = \"45\"\n    lon=\"1.04e1\">\n   <ele> 400.5 </ele>\n  </trkpt>\n"
               "</trkseg></trk></gpx>\n",
               path, sizeof path);
    tb_gpx gpx;
    tb_error err = {0};
    CHECK_INT_EQ(tb_gpx_load(path, &gpx, &err), TB_OK);
    CHECK_INT_EQ(gpx.n, 3);
    CHECK(gpx.pts[0].lat == 45.0 && gpx.pts[0].lon == 10.0 && gpx.pts[0].has_ele && gpx.pts[0].ele == 100);
    CHECK(gpx.pts[1].lat == 45.0 && gpx.pts[1].lon == 10.1 && !gpx.pts[1].has_ele);
    CHECK(gpx.pts[2].lon == 10.4 && gpx.pts[2].has_ele && gpx.pts[2].ele == 400.5);
    CHECK_INT_EQ(gpx.pts[0].line, 6);
    CHECK_INT_EQ(gpx.pts[2].line, 8);
    tb_gpx_free(&gpx);

    gpx_bad("none.gpx", "<gpx><trk><trkseg></trkseg></trk></gpx>\n", ": no track points");
    gpx_bad("wpt.gpx", "<gpx>\n<wpt lat=\"1\" lon=\"2\"/>\n<trkptx lat=\"1\" lon=\"2\"/></gpx>\n", ": no track points");
    gpx_bad("lat.gpx", "<gpx>\n<trkpt lat=\"45\" lon=\"10\"/>\n\n<trkpt lat=\"4x5\" lon=\"10\"/>\n</gpx>",
            ":4: trkpt lat: not a number: '4x5'");
    gpx_bad("lon.gpx", "<gpx>\n<trkpt lat=\"45\"/>\n</gpx>", ":2: trkpt without a lon attribute");
    gpx_bad("empty.gpx", "<gpx>\n<trkpt lat=\"\" lon=\"3\"/>\n</gpx>", ":2: trkpt lat: not a number: ''");
    gpx_bad("pole.gpx", "<gpx>\n<trkpt lat=\"95\" lon=\"3\"/>\n</gpx>", ":2: trkpt lat 95 is outside [-90, 90]");
    gpx_bad("ele.gpx", "<gpx>\n<trkpt lat=\"5\" lon=\"3\">\n<ele>high</ele></trkpt>\n</gpx>",
            ":3: ele: not a number: 'high'");
    gpx_bad("open.gpx", "<gpx>\n<trkpt lat=\"5\" lon=\"3\"", ":2: <trkpt tag without its '>'");
    gpx_bad("unclosed.gpx", "<gpx>\n<trkpt lat=\"5\" lon=\"3\">\n<ele>3</ele>\n", ":2: <trkpt> without its </trkpt>");
    gpx_bad("quote.gpx", "<gpx>\n\n<trkpt lat=5 lon=\"3\"/>\n", ":3: trkpt: lat= has no quoted value");
    tb_error e2 = {0};
    CHECK_INT_EQ(tb_gpx_load("/nonexistent/x.gpx", &gpx, &e2), TB_EIO);
    CHECK_HAS(e2.msg, "/nonexistent/x.gpx: cannot open");
    CHECK(tb_gpx_is_gpx_name("a/T.GPX") && !tb_gpx_is_gpx_name("a.gpx.path"));
    printf("ok: GPX parsing and its errors\n");
}

/* The path along a hand-made track over the plane DEM, against positions
 * computed here: points at lon 10.0, 10.1, 10.4 on latitude 45 (the second
 * without ele), so keyframes evenly spaced along the track's 0.4 degrees
 * fall at lon 10.0, 10.2 (a third into the second segment) and 10.4. */
static void test_gpx_path(void)
{
    tb_dem dem;
    const double step = 0.01;
    plane_dem(&dem, 101, 51, 9.8, 45.3, step); /* lon 9.8..10.8, lat 44.8..45.3 */
    tb_gpx_point pts[] = {{45.0, 10.0, 100, 1, 3}, {45.0, 10.1, 0, 0, 4}, {45.0, 10.4, 400, 1, 6}};
    tb_gpx gpx = {pts, 3};
    const double zscale = 2, sz = 1.5 * zscale, height = 300, ahead = 5000;
    double sx = dem.sx, sy = dem.sy;
    tb_georef g;
    tb_error err = {0};
    CHECK_INT_EQ(tb_georef_from_dem(&dem, "plane", "gpx", sx, sy, zscale, &g, &err), TB_OK);
    tb_path p;
    tb_gpx_camera cam = {height, ahead, 55};
    CHECK_INT_EQ(tb_gpx_path(&gpx, "t.gpx", &g, &dem, sz, &cam, &p, &err), TB_OK);
    CHECK_INT_EQ(p.n, 3);
    /* The reference: x from lon, y from lat, the plane's height at lon 10.1. */
    double lat = 45.0, row = (45.3 - lat) / step, y = (50 - row) * sy;
    double x0 = (10.0 - 9.8) / step * sx, x1 = (10.1 - 9.8) / step * sx, x2 = (10.4 - 9.8) / step * sx;
    double c1 = (10.1 - 9.8) / step, z1 = (2 * c1 + 3 * row + 100) * sz; /* the surface under point 2 */
    double z0 = 100 * zscale, z2 = 400 * zscale, len = x2 - x0;
    double kx[3] = {x0, x0 + len / 2, x2};
    double t = (kx[1] - x1) / (x2 - x1);
    double kz[3] = {z0, z1 + t * (z2 - z1), z2};
    for (int k = 0; k < 3; k++) {
        CHECK_NEAR(p.keys[k].eye[0], kx[k], 1e-6);
        CHECK_NEAR(p.keys[k].eye[1], y, 1e-6);
        CHECK_NEAR(p.keys[k].eye[2], kz[k] + height * zscale, 1e-6);
        CHECK_NEAR(p.keys[k].fov, 55, 0);
        /* Look-at: ahead further along, on the track's own height. */
        double ax = kx[k] + ahead, az;
        if (ax <= x1) az = z0 + (ax - x0) / (x1 - x0) * (z1 - z0);
        else if (ax <= x2) az = z1 + (ax - x1) / (x2 - x1) * (z2 - z1);
        else az = z2; /* past the end: straight on at the last height */
        CHECK_NEAR(p.keys[k].at[0], ax, 1e-6);
        CHECK_NEAR(p.keys[k].at[1], y, 1e-6);
        CHECK_NEAR(p.keys[k].at[2], az, 1e-6);
    }
    CHECK(p.up[0] == 0 && p.up[1] == 0 && p.up[2] == 1);
    tb_path_free(&p);

    /* A repeated point adds no keyframe and no length. */
    tb_gpx_point rep[] = {pts[0], pts[1], pts[1], pts[2]};
    gpx = (tb_gpx){rep, 4};
    CHECK_INT_EQ(tb_gpx_path(&gpx, "t.gpx", &g, &dem, sz, &cam, &p, &err), TB_OK);
    CHECK_INT_EQ(p.n, 3);
    CHECK_NEAR(p.keys[1].eye[0], kx[1], 1e-6);
    tb_path_free(&p);
    /* One place only: an error naming the file. */
    gpx = (tb_gpx){rep + 1, 2};
    CHECK_INT_EQ(tb_gpx_path(&gpx, "t.gpx", &g, &dem, sz, &cam, &p, &err), TB_EFORMAT);
    CHECK_HAS(err.msg, "t.gpx: the track has all its points at one place");
    gpx = (tb_gpx){rep, 1};
    CHECK_INT_EQ(tb_gpx_path(&gpx, "t.gpx", &g, &dem, sz, &cam, &p, &err), TB_EFORMAT);
    CHECK_HAS(err.msg, "t.gpx: the track has one point");
    tb_dem_free(&dem);
    printf("ok: a GPX track's camera path against hand-computed positions\n");
}

/* A point without ele on the real tile takes the bilinear surface there. */
static int test_gpx_real_surface(void)
{
    char file[4096];
    if (!tb_test_data_file(file, sizeof file, "pyhgtmap/N43E006.hgt")) return 1;
    tb_dem dem;
    tb_error err = {0};
    CHECK_INT_EQ(tb_dem_load(file, &dem, &err), TB_OK);
    tile_ref t = n43e006();
    tb_georef g;
    CHECK_INT_EQ(tb_georef_from_dem(&dem, file, "gpx", dem.sx, dem.sy, 1, &g, &err), TB_OK);
    /* A point a quarter and two thirds into cell (600, 400) (lon east, lat south). */
    double fc = 600.25, fr = 400 + 2.0 / 3;
    tb_gpx_point pts[] = {{44 - fr / 1200, 6 + fc / 1200, 0, 0, 1}, {43.2, 6.9, 0, 0, 2}};
    tb_gpx gpx = {pts, 2};
    tb_path p;
    tb_gpx_camera cam = {50, 1000, 45};
    CHECK_INT_EQ(tb_gpx_path(&gpx, "t.gpx", &g, &dem, 1, &cam, &p, &err), TB_OK);
    const float *h = dem.h;
    double u = 0.25, v = 2.0 / 3;
    double want = (1 - u) * (1 - v) * h[400 * 1201 + 600] + u * (1 - v) * h[400 * 1201 + 601] +
                  (1 - u) * v * h[401 * 1201 + 600] + u * v * h[401 * 1201 + 601];
    double xyz[3];
    ref_world(&t, pts[0].lon, pts[0].lat, 0, 1, xyz);
    CHECK_NEAR(p.keys[0].eye[0], xyz[0], 1e-6);
    CHECK_NEAR(p.keys[0].eye[1], xyz[1], 1e-6);
    CHECK_NEAR(p.keys[0].eye[2], want + 50, 1e-6);
    tb_path_free(&p);
    tb_dem_free(&dem);
    printf("ok: a GPX point without ele over N43E006's bilinear surface\n");
    return 0;
}

int main(void)
{
    tb_test_make_tmpdir(tmpdir, sizeof tmpdir, "geo");
    int skipped = test_real_tile();
    no_georef();
    test_path_lonlat();
    test_gpx_parse();
    test_gpx_path();
    skipped |= test_gpx_real_surface();
    return skipped ? TB_SKIP_CODE : 0;
}
