/* The shade stage (kernels/shade.cl): every pixel's colour from the ray
 * cast's depth and surface buffers. */
#ifndef TB_SHADE_H
#define TB_SHADE_H

#include "clctx.h"
#include "ramp.h"
#include "terrain.h"
#include "texture.h"

/* How the surface's normal is found: SMOOTH (the default) from Horn's
 * gradients at the samples, interpolated across the cell at the hit; FLAT
 * from the hit's own bilinear patch (each cell's facets show). */
typedef enum { TB_SHADING_SMOOTH = 0, TB_SHADING_FLAT } tb_shading;

/* What colours the surface, fixed when the stage is built: each option left
 * out compiles no code for it. */
typedef struct tb_shade_opts {
    const tb_ramp *ramp; /* NULL: the fixed elevation ramp (the default look) */
    tb_ramp_mode ramp_mode; /* with ramp: interpolate (default), exact or nearest */
    int water;           /* flat water at water_level */
    double water_level;  /* world height */
    tb_shading shading;
    const tb_texture *texture; /* NULL: none; else its colours replace the ramp's
                                  (tb_texture_fit has run for this DEM) */
    double fog;          /* > 0: world distance at which the terrain is half mixed
                            into the sky's colour; 0: no fog */
    int shadows;         /* cast shadows: the direct light times the shadow
                            stage's mask (host/stages/shadow.h) */
    int ao_rays;         /* > 0: ambient occlusion with this many rays per hit: the
                            ambient light times the AO stage's value (host/stages/ao.h) */
    double ao_radius;    /* their reach, world units; <= 0: the AO stage's default */
} tb_shade_opts;

typedef struct tb_shade {
    cl_program prog;
    cl_kernel k;
    cl_mem colour; /* RGBA8 per pixel */
    size_t colour_cap;
    cl_mem ramp;   /* float4 (height - zref, r, g, b) per entry, then nv's colour */
    int nv;        /* voids in nv's colour */
    int ramp_exact;  /* built with TB_RAMP_EXACT: ramp_tol is an argument */
    float ramp_tol;  /* half a raw height unit (sz / 2): a hit this close to an entry matches it */
    int water;
    float water_z; /* water_level - zref */
    int smooth;    /* reads the heights (t->z) */
    cl_mem tex;    /* texture: one uint r | g << 8 | b << 16 per texel, rows south first */
    int tex_w, tex_h;
    float tex_off; /* grid position of texel (0, 0)'s centre: 0 (per sample) or 0.5 (per cell) */
    int fog;
    float fog_k;   /* 1 / fog distance */
    int shadows;   /* built with TB_SHADOWS: tb_shade_run takes the mask */
    int ao;        /* built with TB_AO: tb_shade_run takes the AO */
} tb_shade;

/* Builds the stage for terrain t with opts (NULL: the defaults): a ramp's
 * percentages are taken of t's height range, and it is uploaded once. */
tb_status tb_shade_init(tb_cl *cl, tb_shade *sh, const tb_terrain *t, const tb_shade_opts *opts, tb_error *err);

/* Colours a w x h frame from depth (float, inf on a miss) and surf (three
 * planes of floats: the hit's height above zref and the gradient per grid
 * unit, raycast.h); shadow: the shadow stage's mask when built with
 * shadows, else unused (NULL); ao: the AO stage's values when built with
 * ao_rays, else unused (NULL);
 * frame: the view and the sun. Adds device time to *ms. */
tb_status tb_shade_run(tb_cl *cl, tb_shade *sh, const tb_terrain *t, cl_mem frame, int w, int h, cl_mem depth,
                       cl_mem surf, cl_mem shadow, cl_mem ao, double *ms, tb_error *err);

void tb_shade_release(tb_shade *sh);

#endif
