#include "heatmap.h"

#include <math.h>

void tb_heatmap_steps(const uint32_t *steps, size_t n, uint8_t *rgba)
{
    static const float stops[5][3] = {{0.05f, 0.05f, 0.3f}, {0.1f, 0.5f, 0.9f}, {0.9f, 0.9f, 0.2f},
                                      {0.9f, 0.15f, 0.1f}, {1, 1, 1}};
    for (size_t i = 0; i < n; i++) {
        float x = log2f((float)steps[i] + 1.0f) / 12.0f * 4.0f;
        x = x < 0 ? 0 : x > 4 ? 4 : x;
        int k = x >= 4 ? 3 : (int)x;
        float f = x - k;
        for (int c = 0; c < 3; c++)
            rgba[4 * i + c] = (uint8_t)lrintf(255.0f * (stops[k][c] * (1 - f) + stops[k + 1][c] * f));
        rgba[4 * i + 3] = 255;
    }
}
