/* The maximum mipmap, built once per DEM by kernels/mipmap.cl. */
#ifndef TB_MIPMAP_H
#define TB_MIPMAP_H

#include "clctx.h"
#include "terrain.h"

#define TB_MIP_MAX_LEVELS 32

typedef struct tb_mipmap {
    cl_program prog;
    cl_kernel k_base, k_reduce;
    cl_mem buf;                  /* the stored levels, level k (>= first) at offset[k] values: floats, or
                                    with z16 shorts coded as the terrain's heights, nodata = -inf */
    int z16;
    float zq;                    /* the terrain's (tb_terrain) */
    cl_mem levels;               /* cl_uint4 (offset, cw, ch, 0) per level, for kernels that walk levels;
                                    offset TB_MIP_NOT_STORED below first */
    int nlevels;                 /* 0 when the terrain has no cells */
    int first;                   /* the finest level stored: 1, or 0 when built with it or when it is the root */
    int cw[TB_MIP_MAX_LEVELS], ch[TB_MIP_MAX_LEVELS];
    size_t offset[TB_MIP_MAX_LEVELS];
    float top;                   /* the root's max; -inf if every cell is void */
} tb_mipmap;

#define TB_MIP_NOT_STORED 0xffffffffu

/* Builds the program and the levels of t; adds the device time to *ms.
 * Level 0 (one value per cell, as large as the DEM) is stored only with
 * level0 set: only a split at tau = 1 reads it, and the C walk and the
 * split at tau >= 2 start from level 1 (tb_renderer builds it on demand). */
tb_status tb_mipmap_build(tb_cl *cl, const tb_terrain *t, int level0, tb_mipmap *mm, double *ms, tb_error *err);

/* The levels from stored maxima instead of the heights (a tiled terrain,
 * whose heights never sit in one buffer: its pyramid file holds them).
 * tb_mipmap_alloc_levels makes room for levels first .. nlevels - 1 of the
 * given sizes; tb_mipmap_write_level then takes count of level k's cw[k] x
 * ch[k] raw maxima (grid order, -inf for a void node) from value first on
 * (raw points at value first), encoded as t encodes heights: the values
 * tb_mipmap_build computes from the same samples. Write every level, the
 * root (nlevels - 1) last, its values in order. */
tb_status tb_mipmap_alloc_levels(tb_cl *cl, const tb_terrain *t, int nlevels, int first, const int *cw, const int *ch,
                                 tb_mipmap *mm, tb_error *err);
tb_status tb_mipmap_write_level(tb_cl *cl, tb_mipmap *mm, const tb_terrain *t, int k, const float *raw, size_t first,
                                 size_t count, tb_error *err);

/* Copies level k (cw[k] * ch[k] floats, decoded) to host memory; TB_EUSAGE for a
 * level not stored (k < first). */
tb_status tb_mipmap_read(tb_cl *cl, const tb_mipmap *mm, int k, float *out, tb_error *err);

void tb_mipmap_release(tb_mipmap *mm);

#endif
