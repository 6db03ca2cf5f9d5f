/* The sun's position in the sky for a moment (UTC) and a place: NOAA's
 * solar calculator, itself Meeus's low-precision algorithm ("Astronomical
 * Algorithms", ch. 25 and 28: the sun's apparent longitude, declination and
 * the equation of time; ~0.01 degree between 1950 and 2050). Geometric:
 * atmospheric refraction, which lifts a sun near the horizon by up to ~0.6
 * degree, is left out, so the altitude is the true one (the light's
 * direction the shading wants) and sunrise is at altitude 0, not -0.833. */
#ifndef TB_SUNPOS_H
#define TB_SUNPOS_H

#include "status.h"

/* The apparent position at Julian day jd (UT): right ascension and
 * declination (degrees, ra in [0, 360)), and the equation of time
 * (minutes: apparent minus mean solar time, + when a sundial is fast). */
typedef struct tb_sun_equatorial {
    double ra, dec, eot_min;
} tb_sun_equatorial;

void tb_sunpos_equatorial(double jd, tb_sun_equatorial *eq);

/* Azimuth (degrees clockwise from north, in [0, 360), gdaldem's and
 * --sun-azimuth's convention) and altitude above the horizon (degrees,
 * no refraction) at Julian day jd (UT), longitude lon (east +) and
 * latitude lat (north +), in degrees. */
void tb_sunpos_horizontal(double jd, double lon, double lat, double *azimuth, double *altitude);

/* ISO 8601 UTC text, YYYY-MM-DDTHH:MM[:SS[.fff]] and Z or +00:00, to a
 * Julian day; what (the option) names it in TB_EUSAGE errors for any other
 * offset, a malformed text or an impossible date. */
tb_status tb_sunpos_parse_utc(const char *text, const char *what, double *jd, tb_error *err);

/* The Julian day of a UTC calendar moment (proleptic Gregorian). */
double tb_sunpos_julian_day(int year, int month, int day, int hour, int minute, double second);

#endif
