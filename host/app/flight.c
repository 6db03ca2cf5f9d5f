#define _POSIX_C_SOURCE 200809L
#include "flight.h"
#include "clock.h"

#include <errno.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "image_io.h"
#include "y4m.h"

static const char *STAGE = "path";

/* A run shorter than this prints no progress lines when stderr is not a
 * terminal (logs of short runs stay clean). */
static const double PROGRESS_QUIET_S = 3.0;

static int cmp_d(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

static tb_status make_dir(const char *dir, tb_error *err)
{
    struct stat st;
    if (stat(dir, &st) == 0) {
        if (S_ISDIR(st.st_mode)) return TB_OK;
        return tb_fail(err, TB_EIO, "%s: exists and is not a directory", dir);
    }
    if (mkdir(dir, 0777) != 0) return tb_fail(err, TB_EIO, "%s: cannot create directory: %s", dir, strerror(errno));
    return TB_OK;
}

/* done of total frames after elapsed seconds of wall time (rendering and
 * writing); the ETA assumes the rest go at the mean pace so far. */
static void progress(FILE *f, int done, int total, double ms, double elapsed)
{
    if (!f) return;
    double eta = done ? elapsed / done * (total - done) : 0;
    if (isatty(fileno(f))) {
        int width = 40, fill = total ? done * width / total : width;
        fprintf(f, "\r[%.*s%*s] %d/%d  %.1f fps  ETA %.0f s  ", fill, "########################################",
                width - fill, "", done, total, ms > 0 ? 1e3 / ms : 0.0, eta);
        if (done == total) fputc('\n', f);
    } else if (elapsed >= PROGRESS_QUIET_S && (done == total || done % (total / 20 > 0 ? total / 20 : 1) == 0)) {
        fprintf(f, "frame %d/%d: %.2f ms, %.0f s elapsed, ETA %.0f s\n", done, total, ms, elapsed, eta);
    }
    fflush(f);
}

/* A frame file --resume may keep: a regular, non-empty file. */
static int frame_exists(const char *file)
{
    struct stat st;
    return stat(file, &st) == 0 && S_ISREG(st.st_mode) && st.st_size > 0;
}

tb_status tb_flight_run(tb_renderer *r, const tb_path *path, const tb_camera *size, const tb_render_params *p,
                        const tb_flight_opts *fo, tb_flight_summary *sum, tb_error *err)
{
    memset(sum, 0, sizeof *sum);
    int total_frames = fo->nframes < 1 ? 1 : fo->nframes;
    if (fo->first < 0 || fo->last < fo->first || fo->last >= total_frames)
        return tb_fail(err, TB_EUSAGE, "%s: frames %d..%d are not within 0..%d", STAGE, fo->first, fo->last,
                       total_frames - 1);
    int n = fo->last - fo->first + 1;
    const size_t stride = (size_t)n; /* ms's runs, n frames each */
    tb_status s = fo->out_dir ? make_dir(fo->out_dir, err) : TB_OK;
    if (s) return s;
    size_t npix = (size_t)size->w * size->h;
    int images = fo->out_dir || fo->pipe;
    /* The frame times, then one run of n per stage (split, raster, raycast,
     * shade, shadow) for the summary's medians. */
    double *ms = malloc((size_t)n * 7 * sizeof *ms);
    uint8_t *rgba = images ? malloc(npix * 4) : NULL, *planes = fo->pipe ? malloc(npix * 3) : NULL;
    size_t plen = fo->out_dir ? strlen(fo->out_dir) + 32 : 0;
    char *file = fo->out_dir ? malloc(plen) : NULL;
    if (!ms || (images && !rgba) || (fo->out_dir && !file) || (fo->pipe && !planes)) {
        s = tb_fail(err, TB_ENOMEM, "%s: cannot allocate buffers for %d frames", STAGE, n);
        goto done;
    }
    if (fo->pipe && (s = tb_y4m_header(fo->pipe, "stdout", size->w, size->h, fo->fps, err))) goto done;
    /* --resume: the frames still to render, counted first so the progress
     * and its ETA are about them. */
    int todo = n;
    if (fo->resume && fo->out_dir)
        for (int i = 0; i < n; i++) {
            snprintf(file, plen, "%s/frame_%05d.png", fo->out_dir, fo->first + i);
            if (frame_exists(file)) sum->skipped++, todo--;
        }
    if (sum->skipped && fo->progress)
        fprintf(fo->progress, "terrabox: --resume: %d of %d frames exist in %s, rendering %d\n", sum->skipped, n,
                fo->out_dir, todo);
    double total = 0, start = tb_now_s();
    int done_frames = 0;
    for (int i = 0; i < n && !s; i++) {
        int f = fo->first + i;
        if (fo->out_dir) snprintf(file, plen, "%s/frame_%05d.png", fo->out_dir, f);
        if (sum->skipped && frame_exists(file)) continue;
        tb_camera cam = *size;
        tb_path_camera(path, f, total_frames, &cam);
        tb_frame_stats st;
        s = tb_renderer_frame(r, &cam, p, &st, err);
        if (s) break;
        const double stage[6] = {st.split_ms, st.raster_ms, st.raycast_ms, st.shade_ms, st.shadow_ms, st.ao_ms};
        for (int k = 0; k < 6; k++) ms[(k + 1) * stride + done_frames] = stage[k];
        ms[done_frames++] = st.frame_ms;
        total += st.frame_ms;
        if (images) s = tb_renderer_read(r, rgba, NULL, NULL, err);
        if (!s && fo->out_dir) s = tb_write_png_rgba(file, cam.w, cam.h, rgba, err);
        if (!s && fo->pipe) s = tb_y4m_frame(fo->pipe, "stdout", cam.w, cam.h, rgba, planes, err);
        if (fo->stats)
            fprintf(fo->stats,
                    "{\"frame\": %d, \"frame_ms\": %.3f, \"split_ms\": %.3f, \"raster_ms\": %.3f, "
                    "\"raycast_ms\": %.3f, \"shade_ms\": %.3f, \"shadow_ms\": %.3f, \"ao_ms\": %.3f, \"boxes\": %u, \"raster_boxes\": %u, \"binned\": %u, "
                    "\"split_passes\": %d, \"tiles_needed\": %u, \"tiles_loaded\": %u, \"tile_load_ms\": %.3f, "
                    "\"tiles_prefetched\": %u, \"eye\": [%.3f, %.3f, %.3f], \"at\": [%.3f, %.3f, %.3f]}\n",
                    f, st.frame_ms, st.split_ms, st.raster_ms, st.raycast_ms, st.shade_ms, st.shadow_ms, st.ao_ms, st.boxes,
                    st.raster_boxes, st.binned, st.split_passes, st.tiles_needed, st.tiles_loaded, st.tile_load_ms, st.tiles_prefetched, cam.eye[0],
                    cam.eye[1], cam.eye[2], cam.at[0], cam.at[1], cam.at[2]);
        progress(fo->progress, done_frames, todo, st.frame_ms, tb_now_s() - start);
    }
    n = done_frames;
    if (!s && n > 0) {
        sum->frames = n;
        sum->mean_fps = total > 0 ? 1e3 * n / total : 0;
        qsort(ms, (size_t)n, sizeof *ms, cmp_d);
        double med = n % 2 ? ms[n / 2] : 0.5 * (ms[n / 2 - 1] + ms[n / 2]);
        sum->median_fps = med > 0 ? 1e3 / med : 0;
        sum->max_fps = ms[0] > 0 ? 1e3 / ms[0] : 0;
        sum->min_fps = ms[n - 1] > 0 ? 1e3 / ms[n - 1] : 0;
        double *stage_med[6] = {&sum->split_ms, &sum->raster_ms, &sum->raycast_ms, &sum->shade_ms, &sum->shadow_ms,
                                &sum->ao_ms};
        for (int k = 0; k < 6; k++) {
            double *v = ms + (k + 1) * stride;
            qsort(v, (size_t)n, sizeof *v, cmp_d);
            *stage_med[k] = n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
        }
    }
done:
    free(ms);
    free(rgba);
    free(planes);
    free(file);
    return s;
}
