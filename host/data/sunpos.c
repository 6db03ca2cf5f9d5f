/* The sun's position: NOAA's solar calculator (its spreadsheet's formulas,
 * after Meeus ch. 25 and 28), in double (sunpos.h). */
#include "sunpos.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#define DEG (M_PI / 180.0)

static double wrap360(double a)
{
    a = fmod(a, 360.0);
    return a < 0 ? a + 360.0 : a;
}

void tb_sunpos_equatorial(double jd, tb_sun_equatorial *eq)
{
    /* UT stands in for TD: the ~70 s between them move the sun 0.001 degree. */
    double T = (jd - 2451545.0) / 36525.0; /* Julian centuries from J2000.0 */
    double L0 = wrap360(280.46646 + T * (36000.76983 + T * 0.0003032)); /* mean longitude */
    double M = 357.52911 + T * (35999.05029 - 0.0001537 * T);          /* mean anomaly */
    double e = 0.016708634 - T * (0.000042037 + 0.0000001267 * T);     /* orbit's eccentricity */
    double C = sin(M * DEG) * (1.914602 - T * (0.004817 + 0.000014 * T)) + sin(2 * M * DEG) * (0.019993 - 0.000101 * T) +
               sin(3 * M * DEG) * 0.000289; /* equation of the centre */
    double omega = 125.04 - 1934.136 * T;   /* the Moon's node: nutation and aberration */
    double lambda = L0 + C - 0.00569 - 0.00478 * sin(omega * DEG); /* apparent longitude */
    double eps0 = 23.0 + (26.0 + (21.448 - T * (46.815 + T * (0.00059 - T * 0.001813))) / 60.0) / 60.0;
    double eps = eps0 + 0.00256 * cos(omega * DEG); /* apparent obliquity */
    eq->ra = wrap360(atan2(cos(eps * DEG) * sin(lambda * DEG), cos(lambda * DEG)) / DEG);
    eq->dec = asin(sin(eps * DEG) * sin(lambda * DEG)) / DEG;
    /* Meeus (28.3), Smart's series, in radians, then 4 minutes a degree. */
    double y = tan(eps * DEG / 2) * tan(eps * DEG / 2);
    double E = y * sin(2 * L0 * DEG) - 2 * e * sin(M * DEG) + 4 * e * y * sin(M * DEG) * cos(2 * L0 * DEG) -
               0.5 * y * y * sin(4 * L0 * DEG) - 1.25 * e * e * sin(2 * M * DEG);
    eq->eot_min = 4.0 * E / DEG;
}

void tb_sunpos_horizontal(double jd, double lon, double lat, double *azimuth, double *altitude)
{
    tb_sun_equatorial eq;
    tb_sunpos_equatorial(jd, &eq);
    /* Minutes past 0h UT, then the apparent solar time at lon (4 minutes a
     * degree east) and the hour angle, 0 at solar noon, + in the afternoon. */
    double ut_min = (jd - 0.5 - floor(jd - 0.5)) * 1440.0;
    double solar_min = ut_min + eq.eot_min + 4.0 * lon;
    double H = solar_min / 4.0 - 180.0;
    double h = H * DEG, d = eq.dec * DEG, p = lat * DEG;
    *altitude = asin(fmax(-1.0, fmin(1.0, sin(p) * sin(d) + cos(p) * cos(d) * cos(h)))) / DEG;
    /* Measured from south towards west, then turned to clockwise from north. */
    *azimuth = wrap360(atan2(sin(h), cos(h) * sin(p) - tan(d) * cos(p)) / DEG + 180.0);
}

double tb_sunpos_julian_day(int year, int month, int day, int hour, int minute, double second)
{
    /* Days from 1970-01-01 of a Gregorian date (the civil-from-days inverse,
     * eras of 400 years), then JD 2440587.5 at that epoch. */
    long y = year - (month <= 2);
    long era = (y >= 0 ? y : y - 399) / 400;
    long yoe = y - era * 400;
    long doy = (153 * (month + (month > 2 ? -3 : 9)) + 2) / 5 + day - 1;
    long doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
    long days = era * 146097 + doe - 719468;
    return 2440587.5 + days + (hour * 3600.0 + minute * 60.0 + second) / 86400.0;
}

static int leap(int y)
{
    return (y % 4 == 0 && y % 100 != 0) || y % 400 == 0;
}

/* n decimal digits at *p into *v; advances *p. */
static int digits(const char **p, int n, int *v)
{
    *v = 0;
    for (int i = 0; i < n; i++, (*p)++) {
        if (**p < '0' || **p > '9') return 0;
        *v = *v * 10 + (**p - '0');
    }
    return 1;
}

tb_status tb_sunpos_parse_utc(const char *text, const char *what, double *jd, tb_error *err)
{
    const char *p = text;
    int Y, Mo, D, h, mi, s = 0;
    double frac = 0;
    int ok = digits(&p, 4, &Y) && *p++ == '-' && digits(&p, 2, &Mo) && *p++ == '-' && digits(&p, 2, &D) &&
             *p++ == 'T' && digits(&p, 2, &h) && *p++ == ':' && digits(&p, 2, &mi);
    if (ok && *p == ':') {
        p++;
        ok = digits(&p, 2, &s);
        if (ok && *p == '.') {
            double scale = 0.1;
            ok = p[1] >= '0' && p[1] <= '9';
            for (p++; *p >= '0' && *p <= '9'; p++, scale /= 10) frac += (*p - '0') * scale;
        }
    }
    if (!ok)
        return tb_fail(err, TB_EUSAGE, "%s: '%s' is not an ISO 8601 UTC time (YYYY-MM-DDTHH:MM[:SS]Z, e.g. "
                       "2026-06-21T18:00:00Z)", what, text);
    if (strcmp(p, "Z") && strcmp(p, "+00:00"))
        return tb_fail(err, TB_EUSAGE, "%s: '%s' %s: give the time in UTC, ending in Z or +00:00", what, text,
                       *p == '+' || *p == '-' ? "has an offset from UTC" : *p ? "has trailing text" : "has no time zone");
    static const int mdays[12] = {31, 28, 31, 30, 31, 30, 31, 31, 30, 31, 30, 31};
    if (Mo < 1 || Mo > 12 || D < 1 || D > mdays[Mo - 1] + (Mo == 2 && leap(Y)) || h > 23 || mi > 59 || s > 59)
        return tb_fail(err, TB_EUSAGE, "%s: '%s' is not a valid date and time", what, text);
    *jd = tb_sunpos_julian_day(Y, Mo, D, h, mi, s + frac);
    return TB_OK;
}
