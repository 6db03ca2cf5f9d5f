#include "shade.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static const char *STAGE = "shade";

/* The ramp's entries at device heights (world - zref), then nv's colour:
 * n + 1 float4 for the kernel's constant buffer. */
static tb_status upload_ramp(tb_cl *cl, tb_shade *sh, const tb_terrain *t, const tb_ramp *ramp, tb_error *err)
{
    double zmin = isnan(t->zmin) ? 0 : t->zmin, zmax = isnan(t->zmax) ? 0 : t->zmax;
    double z[TB_RAMP_MAX], rgb[TB_RAMP_MAX][3];
    tb_ramp_resolve(ramp, zmin + t->zref, zmax + t->zref, z, rgb);
    cl_float4 e[TB_RAMP_MAX + 1];
    memset(e, 0, sizeof e);
    for (int i = 0; i < ramp->n; i++) {
        e[i].s[0] = (float)(z[i] - t->zref);
        for (int k = 0; k < 3; k++) e[i].s[k + 1] = (float)rgb[i][k];
    }
    for (int k = 0; k < 3; k++) e[ramp->n].s[k + 1] = (float)(ramp->nv[k] / 255);
    return tb_cl_buffer(cl, CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR, (size_t)(ramp->n + 1) * sizeof e[0], e,
                        &sh->ramp, STAGE, err);
}

/* The texture with its rows flipped to the grid's (row 0 south), packed one
 * uint per texel so that the kernel gathers it like the heights. */
static tb_status upload_texture(tb_cl *cl, tb_shade *sh, const tb_texture *tex, tb_error *err)
{
    size_t n = (size_t)tex->w * tex->h;
    cl_uint *p = malloc(n * sizeof *p);
    if (!p) return tb_fail(err, TB_ENOMEM, "%s: cannot allocate %zu bytes for the texture", STAGE, n * sizeof *p);
    for (int r = 0; r < tex->h; r++)
        for (int c = 0; c < tex->w; c++) {
            const uint8_t *s = tex->rgb + 3 * ((size_t)r * tex->w + c);
            p[(size_t)(tex->h - 1 - r) * tex->w + c] = s[0] | (cl_uint)s[1] << 8 | (cl_uint)s[2] << 16;
        }
    tb_status s = tb_cl_buffer(cl, CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR, n * sizeof *p, p, &sh->tex, STAGE, err);
    free(p);
    sh->tex_w = tex->w;
    sh->tex_h = tex->h;
    sh->tex_off = tex->cells ? 0.5f : 0.0f;
    return s;
}

tb_status tb_shade_init(tb_cl *cl, tb_shade *sh, const tb_terrain *t, const tb_shade_opts *opts, tb_error *err)
{
    memset(sh, 0, sizeof *sh);
    char defs[320] = "";
    tb_status s = TB_OK;
    if (opts && opts->ramp) {
        snprintf(defs, sizeof defs, "-DTB_RAMP_N=%d%s%s", opts->ramp->n, opts->ramp->has_nv ? " -DTB_NV" : "",
                 opts->ramp_mode == TB_RAMP_EXACT     ? " -DTB_RAMP_EXACT"
                 : opts->ramp_mode == TB_RAMP_NEAREST ? " -DTB_RAMP_NEAREST"
                                                      : "");
        /* The hit's height is the ray's, not a sample's: "exact" is to the
         * nearest raw unit of the DEM, as gdaldem compares its samples. */
        sh->ramp_exact = opts->ramp_mode == TB_RAMP_EXACT;
        sh->ramp_tol = (float)(0.5 * t->sz);
        sh->nv = opts->ramp->has_nv;
        s = upload_ramp(cl, sh, t, opts->ramp, err);
    }
    if (opts && opts->water) {
        sh->water = 1;
        sh->water_z = (float)(opts->water_level - t->zref);
        strcat(defs, " -DTB_WATER");
    }
    sh->smooth = !opts || opts->shading == TB_SHADING_SMOOTH;
    if (sh->smooth) strcat(defs, " -DTB_SMOOTH");
    if (!s && opts && opts->texture) {
        strcat(defs, " -DTB_TEXTURE");
        s = upload_texture(cl, sh, opts->texture, err);
    }
    if (sh->smooth) {
        strcat(defs, " ");
        strcat(defs, tb_terrain_options(t));
    }
    if (opts && opts->fog > 0) {
        sh->fog = 1;
        sh->fog_k = (float)(1 / opts->fog);
        strcat(defs, " -DTB_FOG");
    }
    if (opts && opts->shadows) {
        sh->shadows = 1;
        strcat(defs, " -DTB_SHADOWS");
    }
    if (opts && opts->ao_rays > 0) {
        sh->ao = 1;
        strcat(defs, " -DTB_AO");
    }
    if (!s) s = tb_cl_build(cl, "shade", defs, &sh->prog, err);
    if (!s) s = tb_cl_kernel(sh->prog, "shade", STAGE, &sh->k, err);
    if (s) tb_shade_release(sh);
    return s;
}

tb_status tb_shade_run(tb_cl *cl, tb_shade *sh, const tb_terrain *t, cl_mem frame, int w, int h, cl_mem depth,
                       cl_mem surf, cl_mem shadow, cl_mem ao, double *ms, tb_error *err)
{
    tb_status s = tb_cl_reserve(cl, &sh->colour, &sh->colour_cap, (size_t)w * h * 4, STAGE, err);
    if (s) return s;
    float zmin, zmax;
    tb_terrain_zrange(t, &zmin, &zmax);
    float sx = (float)t->sx, sy = (float)t->sy;
    s = tb_cl_args(sh->k, STAGE, err, 10, sizeof(cl_mem), &frame, sizeof(int), &w, sizeof(int), &h,
                   sizeof(float), &zmin, sizeof(float), &zmax, sizeof(float), &sx, sizeof(float), &sy,
                   sizeof(cl_mem), &depth, sizeof(cl_mem), &surf, sizeof(cl_mem), &sh->colour);
    /* The options' arguments follow, in the kernel's order. */
    cl_uint at = 10;
    float umax = (float)(t->W - 1), vmax = (float)(t->H - 1);
    if (!s && sh->ramp) TB_CL_TRY(clSetKernelArg(sh->k, at++, sizeof(cl_mem), &sh->ramp), STAGE, err);
    if (!s && sh->ramp_exact) TB_CL_TRY(clSetKernelArg(sh->k, at++, sizeof(float), &sh->ramp_tol), STAGE, err);
    if (!s && sh->water) TB_CL_TRY(clSetKernelArg(sh->k, at++, sizeof(float), &sh->water_z), STAGE, err);
    if (!s && (sh->water || sh->nv)) {
        TB_CL_TRY(clSetKernelArg(sh->k, at++, sizeof(float), &umax), STAGE, err);
        TB_CL_TRY(clSetKernelArg(sh->k, at++, sizeof(float), &vmax), STAGE, err);
    }
    if (!s && (sh->smooth || sh->tex)) {
        TB_CL_TRY(clSetKernelArg(sh->k, at++, sizeof(int), &t->W), STAGE, err);
        TB_CL_TRY(clSetKernelArg(sh->k, at++, sizeof(int), &t->H), STAGE, err);
    }
    if (!s && sh->smooth) {
        TB_CL_TRY(clSetKernelArg(sh->k, at++, sizeof(cl_mem), &t->z), STAGE, err);
        TB_CL_TRY(clSetKernelArg(sh->k, at++, sizeof(float), &t->zq), STAGE, err);
    }
    if (!s && sh->tex) {
        TB_CL_TRY(clSetKernelArg(sh->k, at++, sizeof(cl_mem), &sh->tex), STAGE, err);
        TB_CL_TRY(clSetKernelArg(sh->k, at++, sizeof(int), &sh->tex_w), STAGE, err);
        TB_CL_TRY(clSetKernelArg(sh->k, at++, sizeof(int), &sh->tex_h), STAGE, err);
        TB_CL_TRY(clSetKernelArg(sh->k, at++, sizeof(float), &sh->tex_off), STAGE, err);
    }
    if (!s && sh->fog) TB_CL_TRY(clSetKernelArg(sh->k, at++, sizeof(float), &sh->fog_k), STAGE, err);
    if (!s && sh->shadows) TB_CL_TRY(clSetKernelArg(sh->k, at++, sizeof(cl_mem), &shadow), STAGE, err);
    if (!s && sh->ao) TB_CL_TRY(clSetKernelArg(sh->k, at++, sizeof(cl_mem), &ao), STAGE, err);
    size_t g[2] = {(size_t)(w + 15) / 16, (size_t)h}, want[2] = {8, 8}; /* 16 pixels per work-item */
    if (!s) s = tb_cl_run(cl, sh->k, 2, g, want, ms, STAGE, err);
    return s;
fail:
    return TB_ECL;
}

void tb_shade_release(tb_shade *sh)
{
    if (sh->k) clReleaseKernel(sh->k);
    if (sh->prog) clReleaseProgram(sh->prog);
    if (sh->colour) clReleaseMemObject(sh->colour);
    if (sh->ramp) clReleaseMemObject(sh->ramp);
    if (sh->tex) clReleaseMemObject(sh->tex);
    memset(sh, 0, sizeof *sh);
}
