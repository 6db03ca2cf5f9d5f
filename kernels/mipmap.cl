/* Maximum mipmap (Tevs et al. 2008), built once per DEM. */
#include "common.h"


/* The first stored level from the heights. Level 0 holds one value per
 * cell, the max of its corner samples, which bounds the bilinear patch from
 * above. Nodata corners are left out, but the finite corners of a void cell
 * still count: then every finite sample a node touches lies under the node's
 * max, which the walks rely on when they carry the ray's side of the surface
 * past a skipped node (and the coarse LOD surfaces, made of samples, never
 * rise above their box). -inf: all its corners are nodata.
 * A node of level l covers s x s level-0 cells (s = 2^l, here 1 or 2): its
 * max is that of the (s+1)^2 samples they touch (fewer at the far edges),
 * exactly the max of its cells' maxima, so level 1 is built straight from the
 * heights and level 0, unused by frames with tau >= 2, need not be stored. */
kernel void mip_base(global const tb_zs *z, int W, int H, int s, global tb_zs *out, int cw, int ch)
{
    int i = get_global_id(0), j = get_global_id(1);
    if (i >= cw || j >= ch) return;
    int x0 = s * i, y0 = s * j, x1 = min(x0 + s, W - 1), y1 = min(y0 + s, H - 1);
    /* Stored values, as the heights are (common.h): their max decodes to
     * the max of the decoded heights, since decoding is monotonic. Nodata
     * drops out of TB_ZMAX by itself. */
    tb_zs m = TB_ZVOID;
    for (int y = y0; y <= y1; y++)
        for (int x = x0; x <= x1; x++) m = TB_ZMAX(m, z[(size_t)y * W + x]);
    out[(size_t)j * cw + i] = m;
}

/* Level k from level k-1 (all levels share one buffer; offsets in values,
 * since sub-buffer offsets must be aligned to the device's base alignment): max of the children that exist (odd edges have
 * fewer), so the bound stays conservative for any size. */
kernel void mip_reduce(global tb_zs *mip, uint src_off, int sw, int sh, uint dst_off, int dw, int dh)
{
    int i = get_global_id(0), j = get_global_id(1);
    if (i >= dw || j >= dh) return;
    global const tb_zs *src = mip + src_off;
    global tb_zs *dst = mip + dst_off;
    int i0 = 2 * i, j0 = 2 * j;
    int i1 = min(i0 + 1, sw - 1), j1 = min(j0 + 1, sh - 1);
    tb_zs m = TB_ZMAX(TB_ZMAX(src[(size_t)j0 * sw + i0], src[(size_t)j0 * sw + i1]),
                      TB_ZMAX(src[(size_t)j1 * sw + i0], src[(size_t)j1 * sw + i1]));
    dst[(size_t)j * dw + i] = m;
}
