/* The terrain tb-bigdem writes (bench/tb-bigdem.c), as its definition: a
 * sum of ridged sine waves in metres, sample (x, y) at 30 m spacing, rows
 * south from the north edge. Waves k = 0 .. BIGDEM_WAVES - 1 have
 * wavelengths 60 km / 1.7^k, directions stepping by the golden angle and
 * amplitudes 1.7^-k; each is ridged (1 - 2 |sin|: sharp crests, round
 * valleys), and the first one's crest weights the finer ones (mountain
 * ranges rough, plains smooth). Heights about 0 .. 3000 m, rounded to int16.
 * tb-bigdem evaluates it by angle addition from per-column tables; this
 * plain form is what tests check its output against. */
#ifndef TB_BIGDEM_H
#define TB_BIGDEM_H

#include <math.h>

#define BIGDEM_WAVES 12
#define BIGDEM_SPACING 30.0 /* metres per sample */

/* Wave k: phase = ax * x + ay * y + c (x, y in samples), amplitude amp. */
static inline void bigdem_wave(int k, double *ax, double *ay, double *c, double *amp)
{
    const double pi = 3.14159265358979323846, golden = 2.39996322972865332;
    double lambda = 60000.0 / pow(1.7, k), theta = golden * k;
    double f = 2 * pi * BIGDEM_SPACING / lambda;
    *ax = f * cos(theta);
    *ay = f * sin(theta);
    *c = 0.7 * k + 0.3;
    *amp = 1100.0 / pow(1.7, k);
}

/* The ridge of a wave's sine. */
static inline double bigdem_ridge(double s)
{
    return 1.0 - 2.0 * fabs(s);
}

/* The weight wave 0's ridge r0 gives the finer waves. */
static inline double bigdem_weight(double r0)
{
    return 0.4 + 0.6 * (0.5 + 0.5 * r0);
}

/* Height in metres before rounding (the plain evaluation). */
static inline double bigdem_height(double x, double y)
{
    double ax, ay, c, amp;
    bigdem_wave(0, &ax, &ay, &c, &amp);
    double r0 = bigdem_ridge(sin(ax * x + ay * y + c));
    double h = 1400.0 + amp * r0, wt = bigdem_weight(r0);
    for (int k = 1; k < BIGDEM_WAVES; k++) {
        bigdem_wave(k, &ax, &ay, &c, &amp);
        h += wt * amp * bigdem_ridge(sin(ax * x + ay * y + c));
    }
    return h;
}

#endif
