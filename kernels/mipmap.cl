/* Maximum mipmap (Tevs et al. 2008), built once per DEM. */

/* Level 0: one value per cell, the max of its corner samples, which bounds
 * the bilinear patch from above. Nodata corners are left out, but the finite
 * corners of a void cell still count: then every finite sample a node touches
 * lies under the node's max, which the walks rely on when they carry the
 * ray's side of the surface past a skipped node (and the coarse LOD surfaces,
 * made of samples, never rise above their box). -inf: all four are nodata. */
kernel void mip_base(global const float *z, int W, int H, global float *m0)
{
    int i = get_global_id(0), j = get_global_id(1);
    int cw = W - 1, ch = H - 1;
    if (i >= cw || j >= ch) return;
    size_t a = (size_t)j * W + i;
    /* fmax returns the other operand for a NaN: nodata drops out by itself. */
    float m = fmax(fmax(z[a], z[a + 1]), fmax(z[a + W], z[a + W + 1]));
    m0[(size_t)j * cw + i] = isnan(m) ? -INFINITY : m;
}

/* Level k from level k-1 (all levels share one buffer; offsets in floats,
 * since sub-buffer offsets must be aligned to the device's base alignment): max of the children that exist (odd edges have
 * fewer), so the bound stays conservative for any size. */
kernel void mip_reduce(global float *mip, uint src_off, int sw, int sh, uint dst_off, int dw, int dh)
{
    int i = get_global_id(0), j = get_global_id(1);
    if (i >= dw || j >= dh) return;
    global const float *src = mip + src_off;
    global float *dst = mip + dst_off;
    int i0 = 2 * i, j0 = 2 * j;
    int i1 = min(i0 + 1, sw - 1), j1 = min(j0 + 1, sh - 1);
    float m = fmax(fmax(src[(size_t)j0 * sw + i0], src[(size_t)j0 * sw + i1]),
                   fmax(src[(size_t)j1 * sw + i0], src[(size_t)j1 * sw + i1]));
    dst[(size_t)j * dw + i] = m;
}
