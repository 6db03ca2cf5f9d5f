#include "terrain.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

tb_status tb_terrain_upload(tb_cl *cl, const tb_dem *dem, double sx, double sy, double sz,
                            tb_terrain *t, tb_error *err)
{
    memset(t, 0, sizeof *t);
    size_t n = (size_t)dem->width * (size_t)dem->height;
    size_t bytes = n * sizeof(float);
    /* Heights plus a max mipmap of about a third of them must fit. */
    if (bytes > cl->max_alloc || bytes + bytes / 2 > cl->global_mem)
        return tb_fail(err, TB_ELIMIT,
                       "terrain: a %dx%d DEM needs %zu MiB of device memory for its heights; %s allows %llu MiB "
                       "per buffer and %llu MiB in all",
                       dem->width, dem->height, bytes >> 20, cl->device_name,
                       (unsigned long long)(cl->max_alloc >> 20), (unsigned long long)(cl->global_mem >> 20));
    float *z = malloc(bytes);
    if (!z) return tb_fail(err, TB_ENOMEM, "terrain: cannot allocate %zu bytes", bytes);
    float zmin = INFINITY, zmax = -INFINITY;
    for (int r = 0; r < dem->height; r++) {
        const float *src = dem->h + (size_t)r * dem->width;
        float *dst = z + (size_t)(dem->height - 1 - r) * dem->width;
        for (int c = 0; c < dem->width; c++) {
            float v = isnan(src[c]) ? NAN : (float)(src[c] * sz);
            dst[c] = v;
            if (!isnan(v)) {
                zmin = fminf(zmin, v);
                zmax = fmaxf(zmax, v);
            }
        }
    }
    tb_status s = tb_cl_buffer(cl, CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR, bytes, z, &t->z, "terrain", err);
    free(z);
    if (s) return s;
    t->W = dem->width;
    t->H = dem->height;
    t->sx = sx;
    t->sy = sy;
    t->sz = sz;
    t->zmin = zmin <= zmax ? zmin : NAN;
    t->zmax = zmin <= zmax ? zmax : NAN;
    return TB_OK;
}

void tb_terrain_release(tb_terrain *t)
{
    if (t->z) clReleaseMemObject(t->z);
    t->z = NULL;
}
