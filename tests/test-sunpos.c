/* The sun's position (host/data/sunpos.c, --sun-time) against values that
 * do not come from the code:
 * - Meeus, "Astronomical Algorithms" (2nd ed.), Example 25.a: 1992 October
 *   13.0 TD (JDE 2448908.5), apparent right ascension 13h13m31.4s and
 *   declination -7 deg 47' 06"; and Example 28.b, the equation of time on
 *   that date, +13m42.7s (formula 28.3). Within 0.01 deg and 3 s.
 * - Solstices and equinoxes of 2026 (UTC, to the minute, as the almanacs
 *   give them: Mar 20 14:46, Jun 21 08:24, Sep 23 00:05, Dec 21 20:50): the
 *   declination is 0 within 0.03 deg at an equinox (it moves 0.0165 deg an
 *   hour there), +-(the mean obliquity, 23.4393 - 0.0130 T) within 0.01 at a
 *   solstice.
 * - Solar noon, from Meeus's equation of time: 12:00 UT - 13.71 min - 4 min
 *   per degree east. There the azimuth is 180 (the sun due south) in the
 *   north, 0 (due north) south of the declination, and the altitude is
 *   90 - |lat - dec|, dec the declination at that moment; an hour before
 *   the sun is in the south-east (north-east), an hour after in the south-
 *   west (north-west): clockwise from north, gdaldem's convention. Greenwich,
 *   120 W and Cape Town, so that the sign of the longitude counts.
 * - Sunrise and sunset on the equator: at hour angle -+90 deg the sun is on
 *   the horizon (sin alt = cos dec cos H) at azimuth 90 - dec and 270 + dec.
 *   The moment is set from the textbook approximation of the equation of
 *   time, E = 9.87 sin 2B - 7.53 cos B - 1.5 sin B minutes, B = 360 (N - 81)
 *   / 365 deg (good to about a minute: 0.25 deg of hour angle), so the bound
 *   is 0.35 deg.
 * - The ISO 8601 parser: Julian days of Meeus's Example 7.a (1957 October
 *   4.81 = JD 2436116.31) and J2000.0 (2000 January 1, 12h = 2451545.0); Z
 *   and +00:00 alike; other offsets, malformed text and impossible dates
 *   refused, naming the option. */
#include <math.h>
#include <string.h>

#include "sunpos.h"
#include "test.h"

static double jd_of(const char *iso)
{
    tb_error err = {0};
    double jd = 0;
    if (tb_sunpos_parse_utc(iso, "--sun-time", &jd, &err)) {
        fprintf(stderr, "%s: %s\n", iso, err.msg);
        exit(1);
    }
    return jd;
}

static void test_parse(void)
{
    CHECK_NEAR(jd_of("1957-10-04T19:26:24Z"), 2436116.31, 1e-6);
    CHECK_NEAR(jd_of("2000-01-01T12:00:00Z"), 2451545.0, 1e-9);
    CHECK_NEAR(jd_of("1992-10-13T00:00Z"), 2448908.5, 1e-9);
    CHECK_NEAR(jd_of("2026-06-21T18:00:00+00:00"), jd_of("2026-06-21T18:00:00Z"), 0);
    CHECK_NEAR(jd_of("2024-02-29T06:30:15.5Z"), jd_of("2024-02-29T06:30:15Z") + 0.5 / 86400, 1e-9);
    const struct { const char *text, *needle; } bad[] = {
        {"2026-06-21T18:00:00+01:00", "offset from UTC"}, {"2026-06-21T18:00:00-05:00", "offset from UTC"},
        {"2026-06-21T18:00:00", "no time zone"},          {"2026-06-21 18:00:00Z", "not an ISO 8601"},
        {"2026-6-21T18:00Z", "not an ISO 8601"},          {"noon", "not an ISO 8601"},
        {"2026-02-29T00:00Z", "not a valid date"},        {"2026-06-21T24:00Z", "not a valid date"},
        {"2026-13-01T00:00Z", "not a valid date"},        {"2026-06-21T18:00:00Zulu", "trailing text"},
        {"2026-06-21T18:00:00.Z", "not an ISO 8601"},
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        tb_error err = {0};
        double jd;
        tb_status s = tb_sunpos_parse_utc(bad[i].text, "--sun-time", &jd, &err);
        if (s != TB_EUSAGE || !strstr(err.msg, "--sun-time") || !strstr(err.msg, bad[i].needle)) {
            fprintf(stderr, "'%s': status %d, message '%s' (want '%s')\n", bad[i].text, (int)s, err.msg, bad[i].needle);
            exit(1);
        }
    }
}

static void test_meeus(void)
{
    tb_sun_equatorial eq;
    tb_sunpos_equatorial(2448908.5, &eq);
    CHECK_NEAR(eq.ra, (13 + 13 / 60.0 + 31.4 / 3600) * 15, 0.01);
    CHECK_NEAR(eq.dec, -(7 + 47 / 60.0 + 6 / 3600.0), 0.01);
    CHECK_NEAR(eq.eot_min, 13 + 42.7 / 60, 0.05);
}

static void test_seasons(void)
{
    const struct { const char *when; int sign; } s[] = {
        {"2026-03-20T14:46Z", 0}, {"2026-06-21T08:24Z", 1}, {"2026-09-23T00:05Z", 0}, {"2026-12-21T20:50Z", -1}};
    for (int i = 0; i < 4; i++) {
        double jd = jd_of(s[i].when), T = (jd - 2451545.0) / 36525;
        tb_sun_equatorial eq;
        tb_sunpos_equatorial(jd, &eq);
        if (s[i].sign) CHECK_NEAR(eq.dec, s[i].sign * (23.439291 - 0.0130042 * T), 0.01);
        else CHECK_NEAR(eq.dec, 0, 0.03);
    }
}

/* The sun at solar noon (Meeus's equation of time on 1992 October 13) at
 * lon, lat: due south (180) or due north (0), at 90 - |lat - dec|. */
static void check_noon(double lon, double lat)
{
    double jd = 2448908.5 + (12 * 60 - (13 + 42.7 / 60) - 4 * lon) / 1440;
    double az, alt, az0, alt0, az1, alt1;
    tb_sunpos_horizontal(jd, lon, lat, &az, &alt);
    tb_sun_equatorial eq;
    tb_sunpos_equatorial(jd, &eq);
    double want = lat > eq.dec ? 180 : 0;
    double daz = fmod(az - want + 540, 360) - 180; /* -180..180: 359.99 is 0 */
    printf("noon at lon %g, lat %g: azimuth %.4f (want %g), altitude %.4f (want %.4f)\n", lon, lat, az, want, alt,
           90 - fabs(lat - eq.dec));
    CHECK_NEAR(daz, 0, 0.1);
    CHECK_NEAR(alt, 90 - fabs(lat - eq.dec), 0.01);
    /* An hour either side: lower; seen from the north the sun runs east,
     * south, west (the azimuth grows), from the south east, north, west. */
    tb_sunpos_horizontal(jd - 1 / 24.0, lon, lat, &az0, &alt0);
    tb_sunpos_horizontal(jd + 1 / 24.0, lon, lat, &az1, &alt1);
    CHECK(alt0 < alt && alt1 < alt);
    if (want == 180) CHECK(az0 < 180 && az0 > 90 && az1 > 180 && az1 < 270);
    else CHECK(az0 > 0 && az0 < 90 && az1 > 270 && az1 < 360);
}

static void test_noon(void)
{
    check_noon(0, 51.4769);     /* Greenwich */
    check_noon(-120, 40);       /* the sun's noon 8 h later in UT */
    check_noon(18.42, -33.92);  /* Cape Town: the sun to the north */
}

/* On the equator (lat 0), 2026 March 20: the sun on the horizon at hour
 * angle -90 (azimuth 90 - dec) and +90 (270 + dec). */
static void test_sunrise(void)
{
    double B = 360.0 * (79 - 81) / 365 * M_PI / 180;
    double E = 9.87 * sin(2 * B) - 7.53 * cos(B) - 1.5 * sin(B); /* minutes */
    double lon = -60;
    for (int k = -1; k <= 1; k += 2) {
        /* Solar time 12:00 + k 6 h at lon is UT 12:00 + k 6h - E - 4 lon. */
        double jd = jd_of("2026-03-20T00:00Z") + (12 * 60 + k * 360 - E - 4 * lon) / 1440;
        double az, alt;
        tb_sunpos_horizontal(jd, lon, 0, &az, &alt);
        tb_sun_equatorial eq;
        tb_sunpos_equatorial(jd, &eq);
        printf("%s on the equator: azimuth %.4f, altitude %.4f (dec %.4f)\n", k < 0 ? "sunrise" : "sunset", az, alt,
               eq.dec);
        CHECK_NEAR(alt, 0, 0.35);
        CHECK_NEAR(az, k < 0 ? 90 - eq.dec : 270 + eq.dec, 0.35);
    }
}

int main(void)
{
    test_parse();
    test_meeus();
    test_seasons();
    test_noon();
    test_sunrise();
    printf("sunpos: ok\n");
    return 0;
}
