#include "cli.h"

#include "args.h"
#include "gpx.h"
#include "dem_fill.h"
#include "sunpos.h"

#include <errno.h>
#include <getopt.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

void tb_cli_render_help(FILE *out)
{
    fputs("usage: terrabox render [DEM... | DIR] [options]\n"
          "\n"
          "Ray casts a height field with OpenCL. DEM: GeoTIFF/TIFF (uint8, uint16, int16,\n"
          "int32, uint32, float32, float64, read into float32), SRTM .hgt, or 8/16-bit\n"
          "grey PNG; in a build with GDAL, any raster GDAL reads (VRT, USGS DEM, ESRI\n"
          "ASCII grid, NetCDF, ...). Without one, the built-in procedural terrain\n"
          "(1025x1025 samples, 30 m spacing) is rendered. Infinite samples are nodata.\n"
          "Several DEMs, or a directory (its *.hgt, *.tif, *.tiff files), render as one\n"
          "mosaic: SRTM .hgt tiles of one size placed by their names (N36W117 = the\n"
          "south-west corner), or GeoTIFF tiles of one pixel size by their georeferencing;\n"
          "where tiles overlap the northern, then the western tile's sample is taken,\n"
          "and places no tile covers are nodata. A pyramid file (terrabox pyramid) renders\n"
          "its level 0, as its source renders.\n"
          "  --band N             band N (from 1) of a multi-band raster (not for a mosaic)\n"
          "  --loader L           auto: the built-in readers for TIFF, PNG and .hgt, GDAL\n"
          "                       for the rest (default); builtin: never GDAL; gdal:\n"
          "                       GDAL for every file (not for a mosaic)\n"
          "\n"
          "Output:\n"
          "  -o FILE.png          colour image (default terrabox.png when no other output\n"
          "                       or --stats is asked for)\n"
          "  --depth FILE.tif     float32 depth: distance from the eye, +inf on a miss\n"
          "  --steps FILE         cells visited per ray: FILE.png a heat map (log scale,\n"
          "                       1..4096), FILE.tif the counts as float32 (bench/steps.c)\n"
          "  --shadow FILE.tif    float32 shadow mask: 1 lit, 0 in shadow, NaN on a miss\n"
          "                       (implies --shadows)\n"
          "  --ao-out FILE.tif    float32 ambient occlusion: the unblocked fraction in\n"
          "                       [0, 1], NaN on a miss (implies --ao 16 without --ao)\n"
          "  --stats              print one JSON object with timings on stdout; without\n"
          "                       -o the frame has no shade stage (shade_ms 0)\n"
          "  --frames N           render N times and report the median frame time\n"
          "                       (on stderr, or in the --stats JSON) (default 1)\n"
          "\n"
          "Method:\n"
          "  --method M           boxes: subdivided bounding boxes (the paper's A, default);\n"
          "                       plain: per-texel ray casting without acceleration (B);\n"
          "                       maxmip: per-ray maximum-mipmap traversal, same LOD (C);\n"
          "                       march: fixed steps of --step texels, refined at the hit\n"
          "  --step S             texels between samples of --method march (default 1)\n"
          "  --tau N              texels per box side, a power of two (default 16)\n"
          "  --lod-factor F       split a node while its bottom face covers at least\n"
          "                       F * tau^2 pixels (default 4)\n"
          "  --no-lod             every box cast on the full-resolution DEM: the exact\n"
          "                       image (its boxes split at F = 1, not --lod-factor)\n"
          "  --lod-exact-below S  cast a frame at full resolution with its LOD boxes (the\n"
          "                       exact image) when less than the share S of the pixels\n"
          "                       that reach the terrain start in a coarser box: there the\n"
          "                       LOD saves less than it costs (default 0.13; 0: never);\n"
          "                       twice S where the column bound reaches nearly the\n"
          "                       whole frame (--stats: column_reach, measured where\n"
          "                       it decides: shares from S to 2S)\n"
          "  --no-flyover         method boxes steps through every cell of a box even where\n"
          "                       the ray passes above the whole box (the same image, bit\n"
          "                       for bit, slower: for comparisons; docs/DESIGN.md)\n"
          "  --no-column          method boxes casts each ray of an exact frame from its box,\n"
          "                       not from where the ray below it in its column proved it\n"
          "                       cannot hit before (the same image up to float rounding,\n"
          "                       slower: for comparisons; docs/DESIGN.md)\n"
          "  --no-subboxes        method boxes rasterizes every leaf's own box, never its four\n"
          "                       children's where grazing rays would start nearer the\n"
          "                       surface (the same surface, slower: for comparisons)\n"
          "  --lanes N            rays per work-item of methods boxes and plain, 8 or 16, in\n"
          "                       float vectors (the same image; default: 16 where the\n"
          "                       device's native float vectors are 16 wide, else 8)\n"
          "  --heights H          auto: 16-bit heights on the device where every sample\n"
          "                       is an integer within a span of 65534 (default); float32:\n"
          "                       always float (twice the memory; for comparisons)\n"
          "  --tile-pool MIB      read the heights from a device pool of 257x257-sample\n"
          "                       tiles of every level, at most MIB MiB, holding only the\n"
          "                       tiles the frame's boxes need (least recently used ones\n"
          "                       evicted), instead of the whole DEM (method boxes, tau >= 2,\n"
          "                       flat shading); a pyramid file (FILE.tbpyr) or a mosaic is\n"
          "                       then paged tile by tile from its pyramid, never held whole\n"
          "                       (tau >= 4)\n"
          "\n"
          "Camera path:\n"
          "  --path FILE          render every frame of a camera path (docs/PATHS.md): --frames\n"
          "                       frames (default 240) to numbered PNGs in -o DIR, a y4m stream\n"
          "                       with --pipe, or timing only with --no-output; prints mean,\n"
          "                       median and max fps, and with --stats one JSON line per frame\n"
          "                       (each stage's ms, shadow_ms, ao_ms) and a summary line\n"
          "                       (the stages' medians, mipmap_ms). Keyframes may be in\n"
          "                       lon/lat ('lonlat' lines) for a geographic DEM. FILE.gpx: a\n"
          "                       GPX track, the camera --gpx-height above it looking\n"
          "                       --gpx-ahead along it\n"
          "  --gpx-height M       metres above the track's ele, or above the terrain where a\n"
          "                       point has none (default 300; scaled by -z as heights are)\n"
          "  --gpx-ahead D        the look-at point, D world units further along the track\n"
          "                       (metres at a geographic DEM's own scales; default 1000)\n"
          "  --no-output          with --path: write no images\n"
          "  --resume             with --path -o DIR: skip frames whose file exists (files are\n"
          "                       written whole and renamed, so an existing one is complete)\n"
          "  --pipe               with --path: the frames as a YUV4MPEG2 stream on stdout\n"
          "                       (C444, BT.601 full range; README), e.g. | ffmpeg -i - out.mp4\n"
          "  --fps N              the y4m stream's frame rate (default 30)\n"
          "  -q, --quiet          no progress, notes or summary on stderr (errors still)\n"
          "  --frame-range A:B    with --path: frames A to B (from 0, B included; A: to\n"
          "                       the end) of the --frames-frame path, each with its number\n"
          "                       and pixels in the whole run, to spread one path over\n"
          "                       processes or machines (README)\n"
          "\n"
          "Camera (world units, SCENE.md; default: the whole DEM from the south, low oblique):\n"
          "  --eye X,Y,Z  --at X,Y,Z  --up X,Y,Z (default 0,0,1)\n"
          "  --eye-lonlat LON,LAT,ALT  --at-lonlat LON,LAT,ALT\n"
          "                       eye or look-at in degrees and metres above the datum, for a\n"
          "                       DEM with geographic georeferencing (SRTM .hgt, a lon/lat\n"
          "                       GeoTIFF): placed by the DEM's origin and scales, as the\n"
          "                       loader places its samples; ALT is scaled by -z as heights\n"
          "                       are. Mixes with --eye/--at (terrabox info shows both boxes)\n"
          "  --fov DEG            vertical field of view, in (0, 180) (default 45)\n"
          "  --size WxH           image size (default 1600x900)\n"
          "  --sx S --sy S --sz S world units per column, per row, per raw height unit\n"
          "                       (default: from the file's georeferencing; without it\n"
          "                       sx = sy = 1 and sz makes the relief a quarter of the\n"
          "                       larger horizontal extent, said on stderr)\n"
          "  -z, --exaggeration F heights times F, as gdaldem's -z (default 1)\n"
          "\n"
          "Voids (nodata samples are holes unless filled):\n"
          "  --fill-voids[=R]     before rendering, give each void not connected to the\n"
          "                       DEM's outer border the inverse-distance (1/d^2) mean of\n"
          "                       the nearest valid sample in each quadrant within R\n"
          "                       samples (default 100), as gdal_fillnodata; voids farther\n"
          "                       from any, and those reaching the border, stay holes.\n"
          "                       The radius needs '=': --fill-voids=50\n"
          "  --fill-smooth N      then N passes of a 3x3 mean over the filled samples, as\n"
          "                       gdal_fillnodata's -si (default 0)\n"
          "\n"
          "Light (gdaldem's conventions):\n"
          "  --sun-azimuth DEG    the sun's direction, clockwise from north (default 315)\n"
          "  --sun-altitude DEG   its height above the horizon, in [-90, 90] (default 45)\n"
          "  --sun-time ISO8601   instead of both: the sun at that moment (UTC, e.g.\n"
          "                       2026-06-21T18:00:00Z, or +00:00) over the DEM's centre,\n"
          "                       for a DEM with geographic georeferencing (NOAA's solar\n"
          "                       position, no refraction); said on stderr\n"
          "  --shadows            cast shadows: a hit the sun does not see (the surface in\n"
          "                       the way, or its patch facing away) keeps only the\n"
          "                       ambient light; a sun at or below the horizon shadows\n"
          "                       everything (said on stderr)\n"
          "  --ao N               ambient occlusion: from each hit, N rays (up to 256) over\n"
          "                       the hemisphere around the surface's normal (a fixed\n"
          "                       cosine-weighted set, turned per pixel); the ambient light\n"
          "                       times the fraction that nothing blocks within --ao-radius.\n"
          "                       Costs about N shadow rays per hit (0: off, the default)\n"
          "  --ao-radius R        how far those rays reach, world units (default 1/32 of\n"
          "                       the DEM's larger horizontal extent)\n"
          "\n"
          "Colour:\n"
          "  --color-ramp RAMP    colours by height: a file in gdaldem color-relief's\n"
          "                       format, lines `elevation R G B [A]` (0-255; whitespace,\n"
          "                       commas or colons; '#' comments) or `elevation NAME [A]`\n"
          "                       (GDAL's colour names: white, black, red, green, blue,\n"
          "                       yellow, magenta, cyan, aqua, grey/gray, orange, brown,\n"
          "                       purple, violet, indigo; and fuchsia), elevation in world\n"
          "                       units or N% of the DEM's height range, `nv R G B` for\n"
          "                       voids (drawn where a ray falls through one to the DEM's\n"
          "                       lowest height); linear between entries, the end colours\n"
          "                       beyond them (see --color-mode); A is read and ignored\n"
          "                       (the image is opaque); lit by the sun. Or a built-in\n"
          "                       RAMP by name: terrain (the default look), gray,\n"
          "                       elevation (hypsometric tints), bathy (blues below 0 m,\n"
          "                       land above)\n"
          "  --color-mode M       with --color-ramp, gdaldem's modes: interpolate (default),\n"
          "                       exact (an entry's colour where the height rounds to it\n"
          "                       in the DEM's raw units, black elsewhere), nearest (the\n"
          "                       nearest entry's colour)\n"
          "  --water-level Z      flat water at world height Z: the plane z = Z over the\n"
          "                       DEM's footprint where it is in front of the terrain, and\n"
          "                       hits at or below Z; depth maps stay the terrain's\n"
          "  --shading S          smooth: normals from Horn's gradients at the samples (as\n"
          "                       gdaldem hillshade), interpolated across each cell\n"
          "                       (default; flat with --tile-pool); flat: each cell's own\n"
          "                       bilinear patch (facets)\n"
          "  --texture FILE       drape an RGB PNG or TIFF over the DEM instead of the\n"
          "                       ramp's colours, bilinear, still lit by the sun: the DEM's\n"
          "                       size (a texel per sample) or one less each way (a texel\n"
          "                       per cell), row 0 north; not with --color-ramp. A GeoTIFF\n"
          "                       texture over a georeferenced DEM in the same CRS (both\n"
          "                       lon/lat, or one EPSG code) is any size that covers the\n"
          "                       DEM: resampled onto its grid, bilinear\n"
          "  --fog DIST           aerial perspective: the colour mixed into the sky's by\n"
          "                       1 - 2^(-distance / DIST), half at DIST world units (off\n"
          "                       by default)\n"
          "\n"
          "Device:\n"
          "  --device N|NAME|all  index from `terrabox devices`, or a substring of a platform\n"
          "                       name (first) or a device name (`--device Intel` picks\n"
          "                       Intel's OpenCL runtime, `--device basic` PoCL's basic\n"
          "                       driver); all: the frame on every device, each depth map\n"
          "                       compared with the first device's (exit 1 if any\n"
          "                       disagrees); outputs are the first device's\n"
          "\n"
          "Exit status: 0 success, 1 failure, 2 usage error.\n",
          out);
}

/* "A:B" or "A:" (B = -1: to the end), A and B frame numbers from 0. */
static tb_status parse_range(const char *text, int *first, int *last, tb_error *err)
{
    const char *colon = strchr(text, ':');
    char a[32];
    if (!colon || (size_t)(colon - text) >= sizeof a || colon == text)
        return tb_fail(err, TB_EUSAGE, "--frame-range: '%s' is not A:B (frame numbers from 0)", text);
    memcpy(a, text, (size_t)(colon - text));
    a[colon - text] = '\0';
    tb_status s = tb_arg_int("--frame-range", a, 0, 99999, first, err);
    *last = -1;
    if (!s && colon[1]) s = tb_arg_int("--frame-range", colon + 1, 0, 99999, last, err);
    if (!s && *last >= 0 && *last < *first)
        s = tb_fail(err, TB_EUSAGE, "--frame-range: %s ends before it starts", text);
    return s;
}

enum {
    O_DEPTH = 256, O_STEPS, O_STATS, O_FRAMES, O_METHOD, O_TAU, O_LOD, O_NOLOD, O_LODEX, O_NOFLY, O_NOCOL, O_NOSUB, O_LANES, O_EYE, O_AT, O_UP, O_FOV, O_SIZE,
    O_SX, O_SY, O_SZ, O_DEVICE, O_STEP, O_PATH, O_NO_OUTPUT, O_BAND, O_LOADER, O_RANGE, O_SUN_AZ, O_SUN_ALT,
    O_EYE_LL, O_AT_LL, O_GPX_HEIGHT, O_GPX_AHEAD, O_RESUME, O_PIPE, O_FPS,
    O_HEIGHTS, O_POOL, O_FILL, O_FILL_SMOOTH, O_RAMP, O_WATER, O_SHADOWS, O_SHADOW, O_SHADING, O_TEXTURE, O_FOG,
    O_SUN_TIME, O_COLOR_MODE, O_AO, O_AO_RADIUS, O_AO_OUT
};

tb_status tb_cli_parse_render(int argc, char **argv, tb_render_opts *o, tb_error *err)
{
    static const struct option opts[] = {
        {"help", no_argument, 0, 'h'},        {"output", required_argument, 0, 'o'},
        {"depth", required_argument, 0, O_DEPTH}, {"steps", required_argument, 0, O_STEPS},
        {"stats", no_argument, 0, O_STATS},   {"frames", required_argument, 0, O_FRAMES},
        {"method", required_argument, 0, O_METHOD}, {"tau", required_argument, 0, O_TAU},
        {"lod-factor", required_argument, 0, O_LOD}, {"no-lod", no_argument, 0, O_NOLOD},
        {"lod-exact-below", required_argument, 0, O_LODEX},
        {"no-flyover", no_argument, 0, O_NOFLY}, {"no-column", no_argument, 0, O_NOCOL},
        {"no-subboxes", no_argument, 0, O_NOSUB},
        {"lanes", required_argument, 0, O_LANES},
        {"eye", required_argument, 0, O_EYE}, {"at", required_argument, 0, O_AT},
        {"up", required_argument, 0, O_UP},   {"fov", required_argument, 0, O_FOV},
        {"size", required_argument, 0, O_SIZE}, {"sx", required_argument, 0, O_SX},
        {"sy", required_argument, 0, O_SY},   {"sz", required_argument, 0, O_SZ},
        {"device", required_argument, 0, O_DEVICE}, {"step", required_argument, 0, O_STEP},
        {"path", required_argument, 0, O_PATH}, {"no-output", no_argument, 0, O_NO_OUTPUT},
        {"band", required_argument, 0, O_BAND}, {"loader", required_argument, 0, O_LOADER},
        {"frame-range", required_argument, 0, O_RANGE}, {"exaggeration", required_argument, 0, 'z'},
        {"sun-azimuth", required_argument, 0, O_SUN_AZ}, {"sun-altitude", required_argument, 0, O_SUN_ALT},
        {"eye-lonlat", required_argument, 0, O_EYE_LL}, {"at-lonlat", required_argument, 0, O_AT_LL},
        {"gpx-height", required_argument, 0, O_GPX_HEIGHT}, {"gpx-ahead", required_argument, 0, O_GPX_AHEAD},
        {"resume", no_argument, 0, O_RESUME}, {"pipe", no_argument, 0, O_PIPE},
        {"fps", required_argument, 0, O_FPS}, {"quiet", no_argument, 0, 'q'},
        {"heights", required_argument, 0, O_HEIGHTS}, {"tile-pool", required_argument, 0, O_POOL},
        {"fill-voids", optional_argument, 0, O_FILL}, {"fill-smooth", required_argument, 0, O_FILL_SMOOTH},
        {"color-ramp", required_argument, 0, O_RAMP}, {"water-level", required_argument, 0, O_WATER},
        {"shading", required_argument, 0, O_SHADING}, {"texture", required_argument, 0, O_TEXTURE},
        {"fog", required_argument, 0, O_FOG}, {"sun-time", required_argument, 0, O_SUN_TIME},
        {"color-mode", required_argument, 0, O_COLOR_MODE},
        {"shadows", no_argument, 0, O_SHADOWS}, {"shadow", required_argument, 0, O_SHADOW},
        {"ao", required_argument, 0, O_AO}, {"ao-radius", required_argument, 0, O_AO_RADIUS},
        {"ao-out", required_argument, 0, O_AO_OUT},
        {0, 0, 0, 0}};
    memset(o, 0, sizeof *o);
    o->params = (tb_render_params){.method = TB_METHOD_BOXES, .tau = 16, .lod_factor = 4.0,
                                   .lod_exact_below = TB_LOD_EXACT_BELOW, .march_step = 1.0,
                                   .sun = {0, 0, 1}}; /* set from --sun-* below */
    o->cam = (tb_camera){.up = {0, 0, 1}, .fov = 45.0, .w = 1600, .h = 900};
    o->frames = 1;
    o->exaggeration = 1;
    o->sun_azimuth = 315;
    o->sun_altitude = 45;
    o->fps = 30;
    o->gpx_height = 300;
    o->gpx_ahead = 1000;
    int eye_world = 0, at_world = 0;
    o->fill_radius = TB_FILL_RADIUS_DEFAULT;
    optind = 1;
    opterr = 0;
    tb_status s = TB_OK;
    int c, has_shading = 0, has_sun = 0, has_mode = 0;
    while (!s && (c = getopt_long(argc, argv, ":ho:z:q", opts, NULL)) != -1) {
        switch (c) {
        case 'h': o->help = 1; return TB_OK;
        case 'o': o->out = optarg; break;
        case O_DEPTH: o->depth = optarg; break;
        case O_STEPS: o->steps = optarg; break;
        case O_SHADOWS: o->params.shade.shadows = 1; break;
        case O_SHADOW: /* the mask is the shadows' own: asking for it asks for them */
            o->shadow = optarg;
            o->params.shade.shadows = 1;
            break;
        case O_AO:
            s = tb_arg_int("--ao", optarg, 0, TB_AO_RAYS_MAX, &o->params.shade.ao_rays, err);
            o->has_ao = 1;
            break;
        case O_AO_RADIUS:
            s = tb_arg_double("--ao-radius", optarg, &o->params.shade.ao_radius, err);
            if (!s && !(o->params.shade.ao_radius > 0 && o->params.shade.ao_radius <= 1e12))
                s = tb_fail(err, TB_EUSAGE, "--ao-radius: %s is outside (0, 1e12] world units", optarg);
            o->has_ao_radius = 1;
            break;
        case O_AO_OUT: o->ao_out = optarg; break;
        case O_STATS: o->stats = 1; break;
        case O_FRAMES:
            s = tb_arg_int("--frames", optarg, 1, 100000, &o->frames, err);
            o->has_frames = 1;
            break;
        case O_PATH: o->path = optarg; break;
        case O_NO_OUTPUT: o->no_output = 1; break;
        case O_BAND: s = tb_arg_int("--band", optarg, 1, 65535, &o->band, err); break;
        case O_LOADER: s = tb_dem_loader_parse(optarg, &o->loader, err); break;
        case O_POOL: {
            int mib;
            s = tb_arg_int("--tile-pool", optarg, 1, 1 << 20, &mib, err);
            o->params.pool_bytes = (size_t)mib << 20;
            break;
        }
        case O_HEIGHTS:
            if (!strcmp(optarg, "auto")) o->params.heights = TB_HEIGHTS_AUTO;
            else if (!strcmp(optarg, "float32")) o->params.heights = TB_HEIGHTS_FLOAT;
            else s = tb_fail(err, TB_EUSAGE, "--heights: %s is neither auto nor float32", optarg);
            break;
        case 'z':
            s = tb_arg_double("--exaggeration", optarg, &o->exaggeration, err);
            if (!s && !(o->exaggeration > 0 && o->exaggeration <= 1e6))
                s = tb_fail(err, TB_EUSAGE, "--exaggeration: %s is outside (0, 1e6]", optarg);
            break;
        case O_SUN_TIME:
            o->sun_time = optarg;
            s = tb_sunpos_parse_utc(optarg, "--sun-time", &o->sun_jd, err);
            break;
        case O_SUN_AZ:
            has_sun = 1;
            s = tb_arg_double("--sun-azimuth", optarg, &o->sun_azimuth, err);
            if (!s && !(fabs(o->sun_azimuth) <= 1e6))
                s = tb_fail(err, TB_EUSAGE, "--sun-azimuth: %s is not an angle in degrees", optarg);
            break;
        case O_SUN_ALT:
            has_sun = 1;
            s = tb_arg_double("--sun-altitude", optarg, &o->sun_altitude, err);
            if (!s && !(o->sun_altitude >= -90 && o->sun_altitude <= 90))
                s = tb_fail(err, TB_EUSAGE, "--sun-altitude: %s is outside [-90, 90] degrees", optarg);
            break;
        case O_FILL:
            o->fill_voids = 1;
            if (optarg) s = tb_arg_int("--fill-voids", optarg, 1, TB_FILL_RADIUS_MAX, &o->fill_radius, err);
            break;
        case O_FILL_SMOOTH:
            s = tb_arg_int("--fill-smooth", optarg, 0, TB_FILL_SMOOTH_MAX, &o->fill_smooth, err);
            o->has_fill_smooth = 1;
            break;
        case O_RAMP: o->color_ramp = optarg; break;
        case O_COLOR_MODE:
            has_mode = 1;
            s = tb_ramp_mode_parse(optarg, &o->params.shade.ramp_mode, err);
            break;
        case O_WATER:
            s = tb_arg_double("--water-level", optarg, &o->params.shade.water_level, err);
            if (!s && !(fabs(o->params.shade.water_level) <= 1e12))
                s = tb_fail(err, TB_EUSAGE, "--water-level: %s is outside [-1e12, 1e12]", optarg);
            o->params.shade.water = 1;
            break;
        case O_SHADING:
            has_shading = 1;
            if (!strcmp(optarg, "smooth")) o->params.shade.shading = TB_SHADING_SMOOTH;
            else if (!strcmp(optarg, "flat")) o->params.shade.shading = TB_SHADING_FLAT;
            else s = tb_fail(err, TB_EUSAGE, "--shading: %s is neither smooth nor flat", optarg);
            break;
        case O_TEXTURE: o->texture = optarg; break;
        case O_FOG:
            s = tb_arg_double("--fog", optarg, &o->params.shade.fog, err);
            if (!s && !(o->params.shade.fog > 0 && o->params.shade.fog <= 1e12))
                s = tb_fail(err, TB_EUSAGE, "--fog: %s is outside (0, 1e12] world units", optarg);
            break;
        case O_RANGE: s = parse_range(optarg, &o->first, &o->last, err); o->has_range = 1; break;
        case O_METHOD:
            o->params.method = tb_method_from_name(optarg);
            if (o->params.method == TB_METHOD_COUNT)
                s = tb_fail(err, TB_EUSAGE, "--method: '%s' is not boxes, plain, maxmip or march", optarg);
            break;
        case O_STEP:
            s = tb_arg_double("--step", optarg, &o->params.march_step, err);
            if (!s && !(o->params.march_step >= 1e-3 && o->params.march_step <= 1e6))
                s = tb_fail(err, TB_EUSAGE, "--step: %s is outside [0.001, 1e6] texels", optarg);
            break;
        case O_TAU:
            s = tb_arg_int("--tau", optarg, 1, 1 << 20, &o->params.tau, err);
            if (!s && (o->params.tau & (o->params.tau - 1)))
                s = tb_fail(err, TB_EUSAGE, "--tau: %d is not a power of two", o->params.tau);
            break;
        case O_LOD:
            s = tb_arg_double("--lod-factor", optarg, &o->params.lod_factor, err);
            if (!s && !(o->params.lod_factor > 0))
                s = tb_fail(err, TB_EUSAGE, "--lod-factor: %s must be positive", optarg);
            break;
        case O_NOLOD: o->params.no_lod = 1; break;
        case O_LODEX:
            s = tb_arg_double("--lod-exact-below", optarg, &o->params.lod_exact_below, err);
            if (!s && !(o->params.lod_exact_below >= 0 && o->params.lod_exact_below <= 1))
                s = tb_fail(err, TB_EUSAGE, "--lod-exact-below: %s is not a share in [0, 1]", optarg);
            break;
        case O_NOFLY: o->params.no_flyover = 1; break;
        case O_NOCOL: o->params.no_column = 1; break;
        case O_NOSUB: o->params.no_subboxes = 1; break;
        case O_LANES:
            s = tb_arg_int("--lanes", optarg, 8, 16, &o->params.lanes, err);
            if (!s && o->params.lanes != 8 && o->params.lanes != 16)
                s = tb_fail(err, TB_EUSAGE, "--lanes: %d is not 8 or 16", o->params.lanes);
            break;
        case O_EYE: s = tb_arg_vec3("--eye", optarg, o->cam.eye, err); o->has_eye = eye_world = 1; break;
        case O_AT: s = tb_arg_vec3("--at", optarg, o->cam.at, err); o->has_at = at_world = 1; break;
        case O_EYE_LL: s = tb_arg_vec3("--eye-lonlat", optarg, o->cam.eye, err); o->has_eye = o->eye_lonlat = 1; break;
        case O_AT_LL: s = tb_arg_vec3("--at-lonlat", optarg, o->cam.at, err); o->has_at = o->at_lonlat = 1; break;
        case O_GPX_HEIGHT: case O_GPX_AHEAD: {
            const char *name = c == O_GPX_HEIGHT ? "--gpx-height" : "--gpx-ahead";
            double *v = c == O_GPX_HEIGHT ? &o->gpx_height : &o->gpx_ahead;
            s = tb_arg_double(name, optarg, v, err);
            if (!s && c == O_GPX_HEIGHT && !(fabs(*v) <= 1e7))
                s = tb_fail(err, TB_EUSAGE, "%s: %s is outside [-1e7, 1e7] metres", name, optarg);
            if (!s && c == O_GPX_AHEAD && !(*v > 0 && *v <= 1e9))
                s = tb_fail(err, TB_EUSAGE, "%s: %s is outside (0, 1e9] world units", name, optarg);
            o->has_gpx_opts = 1;
            break;
        }
        case O_RESUME: o->resume = 1; break;
        case O_PIPE: o->pipe = 1; break;
        case O_FPS: s = tb_arg_int("--fps", optarg, 1, 1000, &o->fps, err); break;
        case 'q': o->quiet = 1; break;
        case O_UP: s = tb_arg_vec3("--up", optarg, o->cam.up, err); break;
        case O_FOV:
            s = tb_arg_double("--fov", optarg, &o->cam.fov, err);
            if (!s && !(o->cam.fov > 0 && o->cam.fov < 180))
                s = tb_fail(err, TB_EUSAGE, "--fov: %s is outside (0, 180) degrees", optarg);
            break;
        case O_SIZE: s = tb_arg_size(optarg, &o->cam.w, &o->cam.h, err); break;
        case O_SX: case O_SY: case O_SZ: {
            const char *name = c == O_SX ? "--sx" : c == O_SY ? "--sy" : "--sz";
            double *v = c == O_SX ? &o->sx : c == O_SY ? &o->sy : &o->sz;
            s = tb_arg_double(name, optarg, v, err);
            if (!s && !(*v > 0 && *v < 1e12)) s = tb_fail(err, TB_EUSAGE, "%s: %s must be in (0, 1e12)", name, optarg);
            *(c == O_SX ? &o->has_sx : c == O_SY ? &o->has_sy : &o->has_sz) = 1;
            break;
        }
        case O_DEVICE: o->device = optarg; break;
        case ':': s = tb_fail(err, TB_EUSAGE, "%s needs a value", argv[optind - 1]); break;
        default: s = tb_fail(err, TB_EUSAGE, "unknown option '%s' (see terrabox render --help)", argv[optind - 1]);
        }
    }
    if (s) return s;
    /* The AO file is the stage's own output: asking for it asks for the stage. */
    if (o->ao_out && !o->has_ao) o->params.shade.ao_rays = 16;
    if (o->ao_out && !o->params.shade.ao_rays) return tb_fail(err, TB_EUSAGE, "--ao-out: --ao 0 casts no AO to write");
    if (o->has_ao_radius && !o->params.shade.ao_rays) return tb_fail(err, TB_EUSAGE, "--ao-radius goes with --ao N (N > 0)");
    tb_sun_direction(o->sun_azimuth, o->sun_altitude, o->params.sun);
    /* getopt_long moved the operands to the end, in their order. */
    if (optind < argc) {
        o->dems = argv + optind;
        o->ndem = argc - optind;
        o->dem = argv[optind];
    }
    if (o->ndem > 1 && o->band)
        return tb_fail(err, TB_EUSAGE, "--band %d: a mosaic of %d DEMs takes single-band tiles", o->band, o->ndem);
    if (o->texture && o->color_ramp)
        return tb_fail(err, TB_EUSAGE, "--texture and --color-ramp both colour the terrain: give one");
    if (has_mode && !o->color_ramp) return tb_fail(err, TB_EUSAGE, "--color-mode goes with --color-ramp");
    if (o->sun_time && has_sun)
        return tb_fail(err, TB_EUSAGE, "--sun-time places the sun: not with --sun-azimuth/--sun-altitude");
    if (o->has_fill_smooth && !o->fill_voids) return tb_fail(err, TB_EUSAGE, "--fill-smooth goes with --fill-voids");
    /* Smooth shading reads the heights in one buffer, which a pool replaces. */
    if (o->params.pool_bytes && has_shading && o->params.shade.shading == TB_SHADING_SMOOTH)
        return tb_fail(err, TB_EUSAGE, "--shading smooth reads the heights in one buffer: not with --tile-pool");
    if (o->params.pool_bytes) o->params.shade.shading = TB_SHADING_FLAT;
    if ((eye_world && o->eye_lonlat) || (at_world && o->at_lonlat))
        return tb_fail(err, TB_EUSAGE, "%s given twice (in world units and in lon/lat)", eye_world && o->eye_lonlat ? "the eye" : "the look-at");
    if (o->has_eye != o->has_at) return tb_fail(err, TB_EUSAGE, "--eye and --at go together (either form, world or lon/lat)");
    if (o->path) {
        if (o->has_eye) return tb_fail(err, TB_EUSAGE, "--path sets the camera: no --eye/--at with it");
        if (o->depth || o->steps || o->shadow || o->ao_out)
            return tb_fail(err, TB_EUSAGE, "--path writes colour frames only: no --depth/--steps/--shadow/--ao-out");
        if ((o->out != NULL) + o->no_output + o->pipe != 1)
            return tb_fail(err, TB_EUSAGE, "--path needs one of -o DIR (numbered PNGs), --pipe (y4m on stdout) or --no-output");
        if (o->has_gpx_opts && !tb_gpx_is_gpx_name(o->path))
            return tb_fail(err, TB_EUSAGE, "--gpx-height/--gpx-ahead go with a GPX track (--path FILE.gpx), not %s", o->path);
        if (o->resume && !o->out) return tb_fail(err, TB_EUSAGE, "--resume goes with --path -o DIR (it skips frames that exist there)");
        if (o->pipe && o->stats) return tb_fail(err, TB_EUSAGE, "--pipe writes the video to stdout: no --stats with it");
        if (!o->has_frames) o->frames = 240;
        if (!o->has_range) o->first = 0, o->last = o->frames - 1;
        if (o->last < 0) o->last = o->frames - 1;
        if (o->first >= o->frames || o->last >= o->frames)
            return tb_fail(err, TB_EUSAGE, "--frame-range: frames %d to %d of a %d-frame path (0 to %d)", o->first,
                           o->last, o->frames, o->frames - 1);
        if (o->device && !strcmp(o->device, "all")) return tb_fail(err, TB_EUSAGE, "--device all renders one frame: not with --path");
        return TB_OK;
    }
    if (o->no_output) return tb_fail(err, TB_EUSAGE, "--no-output goes with --path");
    if (o->resume || o->pipe) return tb_fail(err, TB_EUSAGE, "%s goes with --path", o->resume ? "--resume" : "--pipe");
    if (o->has_gpx_opts) return tb_fail(err, TB_EUSAGE, "--gpx-height/--gpx-ahead go with --path FILE.gpx");
    if (o->has_range) return tb_fail(err, TB_EUSAGE, "--frame-range goes with --path");
    if (o->shadow && o->device && !strcmp(o->device, "all"))
        return tb_fail(err, TB_EUSAGE, "--shadow: --device all compares depth maps only");
    if (o->ao_out && o->device && !strcmp(o->device, "all"))
        return tb_fail(err, TB_EUSAGE, "--ao-out: --device all compares depth maps only");
    if (!o->out && !o->depth && !o->steps && !o->shadow && !o->ao_out && !o->stats) o->out = "terrabox.png";
    /* Without a colour image the frame ends at the ray cast (and the shadow
     * and AO maps): a depth map or a timing needs no shading. */
    o->params.no_colour = !o->out && !o->path;
    return TB_OK;
}
