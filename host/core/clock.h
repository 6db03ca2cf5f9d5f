/* The monotonic clock every host timing reads (frame, load, fill and build
 * times, the benchmarks'): never set back, unlike the time of day. */
#ifndef TB_CLOCK_H
#define TB_CLOCK_H

/* Seconds, and milliseconds, since an arbitrary fixed point. */
double tb_now_s(void);
double tb_now_ms(void);

#endif
