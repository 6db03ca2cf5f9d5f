/* The steps-per-ray heat map (as in the paper's Fig. 8). */
#ifndef TB_HEATMAP_H
#define TB_HEATMAP_H

#include <stddef.h>
#include <stdint.h>

/* RGBA8 for n step counts: log2 scale from 1 to 4096 steps, dark blue to
 * red to white, fixed so that images of different methods compare. */
void tb_heatmap_steps(const uint32_t *steps, size_t n, uint8_t *rgba);

#endif
