#!/usr/bin/env bash
# The command line: exit statuses (0 ok, 1 failure, 2 usage), one-line
# errors naming the file or option, and no output file left by a failure.
set -u
tb=${TERRABOX:?TERRABOX must name the binary}
data=${TERRABOX_DATA:-${TB_TEST_DIR:?}/../../shared/data}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
pass=0 fail=0

# expect STATUS PATTERN -- ARGS...: runs terrabox, checks the exit status and
# that stderr matches PATTERN (grep -E), and that no output file was left.
expect() {
    local want=$1 pat=$2
    shift 3
    rm -f "$tmp/out.png" "$tmp/out.tif"
    "$tb" "$@" >"$tmp/stdout" 2>"$tmp/stderr"
    local got=$?
    local ok=1
    [ "$got" -eq "$want" ] || ok=0
    if [ -n "$pat" ] && ! grep -Eq -- "$pat" "$tmp/stderr"; then ok=0; fi
    if [ "$want" -ne 0 ] && { [ -e "$tmp/out.png" ] || [ -e "$tmp/out.tif" ]; }; then ok=0; fi
    if [ "$want" -ne 0 ] && compgen -G "$tmp/*.tmp.*" > /dev/null; then ok=0; fi
    if [ $ok -eq 1 ]; then
        pass=$((pass + 1))
    else
        fail=$((fail + 1))
        echo "FAIL: terrabox $* -> status $got (want $want), stderr: $(head -c 300 "$tmp/stderr")"
    fi
}

small=(--size 64x36)
# Renders that take a cache directory of their own (for the pyramid) keep
# PoCL's kernel cache where it is, or they would compile every kernel anew.
pocl_cache=${POCL_CACHE_DIR:-${XDG_CACHE_HOME:-$HOME/.cache}/pocl/kcache}
# The script runs in three parts of about equal time, so that ctest runs
# them side by side: TB_CLI_PART=1 (usage errors, failures, paths, faults),
# 2 (outputs, heights, colour, the look) or 3 (shadows, AO, loaders,
# mosaics, pyramids, voids); unset, all three.
part() { [ -z "${TB_CLI_PART:-}" ] || [ "$TB_CLI_PART" = "$1" ]; }
# Inputs the parts share.
printf 'garbage, not a DEM' > "$tmp/junk.tif"
: > "$tmp/empty.png"
head -c 1000 /dev/zero > "$tmp/short.hgt"
printf '# two keyframes over the default terrain\n15000,-20000,9000  15000,15000,500  45\n20000,-15000,8000, 15000,15000,500, 40\n' > "$tmp/ok.path"
printf '15000,-20000,9000 15000,15000,500 45\n1 2 3 4 5\n' > "$tmp/bad.path"
printf 'lonlat 6.2 43.2 3000 6.5 43.5 1000 50\n' > "$tmp/ll.path"
printf '<gpx><trk><trkseg>\n<trkpt lat="43.2" lon="6.3"><ele>1500</ele></trkpt>\n<trkpt lat="43.6" lon="6.6"/>\n</trkseg></trk></gpx>\n' > "$tmp/t.gpx"

if part 1; then
# Usage errors: status 2.
expect 2 "unknown command"            -- frobnicate
expect 2 "usage"                      --
expect 2 "unknown option '--bogus'"   -- render --bogus -o "$tmp/out.png"
expect 2 "--tau: 3 is not a power of two" -- render --tau 3 -o "$tmp/out.png"
expect 2 "--tau"                      -- render --tau 0 -o "$tmp/out.png"
expect 2 "--lanes: 12 is not 8 or 16" -- render --lanes 12 -o "$tmp/out.png"
# A render that compiles its kernels says nothing on stderr: no compiler
# diagnostic reaches the user (clang's -Wpsabi printed hundreds of lines on
# AVX2). Both kernel caches are bypassed, so that every kernel compiles.
# Under AddressSanitizer, LeakSanitizer reports what PoCL's compiler (LLVM)
# never frees when it builds from source; leak detection is off for this
# one render, whose point is its stderr.
if TERRABOX_KERNEL_CACHE=off POCL_CACHE_DIR="$tmp/pocl-fresh" ASAN_OPTIONS="${ASAN_OPTIONS:+$ASAN_OPTIONS:}detect_leaks=0" \
       "$tb" render "${small[@]}" -o "$tmp/quiet.png" 2>"$tmp/quiet.err" && [ ! -s "$tmp/quiet.err" ]; then pass=$((pass + 1))
else fail=$((fail + 1)); echo "FAIL: a compiling render wrote to stderr: $(head -c 300 "$tmp/quiet.err")"; fi
expect 2 "--method: 'fast' is not boxes, plain, maxmip or march" -- render --method fast -o "$tmp/out.png"
expect 2 "--eye: '1,2' is not three"  -- render --eye 1,2 --at 0,0,0 -o "$tmp/out.png"
expect 2 "--heights: int8 is neither auto nor float32" -- render --heights int8 -o "$tmp/out.png"
expect 2 "no --shadows with --tile-pool" -- render --shadows --tile-pool 64 "${small[@]}" -o "$tmp/out.png"
expect 2 "a tile pool serves method boxes only, not plain" -- render --method plain --tile-pool 64 "${small[@]}" -o "$tmp/out.png"
expect 2 "--tile-pool" -- render --tile-pool 0 "${small[@]}" -o "$tmp/out.png"
expect 2 "--shading smooth reads the heights in one buffer: not with --tile-pool" -- render --shading smooth --tile-pool 64 "${small[@]}" -o "$tmp/out.png"
expect 2 "--eye: .* not three"        -- render --eye 1,2,3,4 --at 0,0,0 -o "$tmp/out.png"
expect 2 "--at: .* not three"         -- render --eye 1,2,3 --at a,b,c -o "$tmp/out.png"
expect 2 "--eye and --at go together" -- render --eye 1,2,3 -o "$tmp/out.png"
expect 2 "--eye equals --at"          -- render --eye 5,5,5 --at 5,5,5 "${small[@]}" -o "$tmp/out.png"
expect 2 "parallel to the view"       -- render --eye 5,5,100 --at 5,5,0 --up 0,0,1 "${small[@]}" -o "$tmp/out.png"
expect 2 "--fov: 180 is outside"      -- render --fov 180 -o "$tmp/out.png"
expect 2 "--fov: 0 is outside"        -- render --fov 0 -o "$tmp/out.png"
expect 2 "--fov: 'nan'"                -- render --fov nan -o "$tmp/out.png"
expect 2 "--size: '12' is not WxH"    -- render --size 12 -o "$tmp/out.png"
expect 2 "--size: 0x5"                -- render --size 0x5 -o "$tmp/out.png"
expect 2 "--size: 99999999x99999999"  -- render --size 99999999x99999999 -o "$tmp/out.png"
expect 2 "--sz: -1 must be"           -- render --sz -1 -o "$tmp/out.png"
expect 2 "--frames"                   -- render --frames 0 -o "$tmp/out.png"
expect 2 "--lod-factor"               -- render --lod-factor 0 -o "$tmp/out.png"
expect 2 "--lod-exact-below: 1.5 is not a share" -- render --lod-exact-below 1.5 -o "$tmp/out.png"
expect 2 "--step: 0 is outside"       -- render --method march --step 0 -o "$tmp/out.png"
expect 2 "--band: '0' is not an integer" -- render --band 0 -o "$tmp/out.png"
expect 2 "--band 2: the built-in terrain has one band" -- render --band 2 "${small[@]}" -o "$tmp/out.png"
expect 2 "--sun-time: '2026-06-21T18:00:00\+02:00' has an offset from UTC" -- render --sun-time 2026-06-21T18:00:00+02:00 "${small[@]}" -o "$tmp/out.png"
expect 2 "--sun-time: '21/06/2026' is not an ISO 8601 UTC time" -- render --sun-time 21/06/2026 "${small[@]}" -o "$tmp/out.png"
expect 2 "--sun-time: procedural has no geographic" -- render --sun-time 2026-06-21T18:00Z "${small[@]}" -o "$tmp/out.png"
expect 2 "--sun-altitude: 91 is outside \[-90, 90\]" -- render --sun-altitude 91 "${small[@]}" -o "$tmp/out.png"
expect 2 "--sun-azimuth: 'east' is not"  -- render --sun-azimuth east "${small[@]}" -o "$tmp/out.png"
expect 2 "--exaggeration: 0 is outside"  -- render -z 0 "${small[@]}" -o "$tmp/out.png"
expect 2 "needs a value"              -- render -o
expect 2 "--band 2: a mosaic of 2 DEMs takes single-band tiles" -- render a.hgt b.hgt --band 2 -o "$tmp/out.png"
expect 2 "--device 99: no such device" -- render --device 99 "${small[@]}" -o "$tmp/out.png"
expect 2 "info takes a DEM, several DEMs or a directory" -- info
expect 2 "info: unknown option '--band'" -- info --band 2 x.tif
# Failures: status 1, the file named.
expect 1 "$tmp/missing.tif"           -- render "$tmp/missing.tif" -o "$tmp/out.png"
expect 1 "$tmp/junk.tif"              -- render "$tmp/junk.tif" "${small[@]}" -o "$tmp/out.png"
expect 1 "$tmp/empty.png"             -- render "$tmp/empty.png" "${small[@]}" -o "$tmp/out.png"
expect 1 "$tmp/short.hgt"             -- render "$tmp/short.hgt" "${small[@]}" -o "$tmp/out.png"
expect 1 "$tmp/nodir/x.png"           -- render "${small[@]}" -o "$tmp/nodir/x.png"
expect 1 "$tmp/nodir/d.tif"           -- render "${small[@]}" -o "$tmp/out.png" --depth "$tmp/nodir/d.tif"
expect 1 "$tmp/junk.tif"              -- info "$tmp/junk.tif"

# Camera paths.
expect 1 "$tmp/missing.path"          -- render --path "$tmp/missing.path" --no-output
expect 1 "$tmp/bad.path:2: expected 7 numbers, got 5" -- render --path "$tmp/bad.path" --no-output "${small[@]}"
expect 2 "needs one of -o DIR"        -- render --path "$tmp/ok.path" "${small[@]}"
expect 2 "needs one of -o DIR"        -- render --path "$tmp/ok.path" --pipe -o "$tmp/frames" "${small[@]}"
expect 2 "--resume goes with --path -o DIR" -- render --path "$tmp/ok.path" --no-output --resume
expect 2 "--resume goes with --path"  -- render --resume "${small[@]}" -o "$tmp/out.png"
expect 2 "--pipe goes with --path"    -- render --pipe "${small[@]}"
expect 2 "no --stats with it"         -- render --path "$tmp/ok.path" --pipe --stats
expect 2 "--fps"                      -- render --path "$tmp/ok.path" --pipe --fps 0
expect 2 "--gpx-height/--gpx-ahead go with a GPX track" -- render --path "$tmp/ok.path" --no-output --gpx-height 10
expect 2 "--gpx-ahead: 0 is outside"  -- render --path "$tmp/t.gpx" --no-output --gpx-ahead 0
expect 2 "--gpx-height/--gpx-ahead go with --path" -- render --gpx-height 10 "${small[@]}" -o "$tmp/out.png"
# Cameras in lon/lat need a geographic DEM (the built-in terrain has none).
expect 2 "--eye-lonlat: procedural has no geographic" -- render --eye-lonlat 6,43,100 --at-lonlat 6.1,43.1,0 -o "$tmp/out.png"
expect 2 "the eye given twice"        -- render --eye 1,2,3 --eye-lonlat 6,43,100 --at 0,0,0 -o "$tmp/out.png"
expect 2 "--eye and --at go together" -- render --eye-lonlat 6,43,100 -o "$tmp/out.png"
expect 2 "ll.path:1: a lonlat keyframe needs a DEM with geographic" -- render --path "$tmp/ll.path" --no-output "${small[@]}"
printf '<gpx>\n<trk/>\n</gpx>\n' > "$tmp/none.gpx"
printf '<gpx>\n\n<trkpt lat="4,3" lon="6.6"/>\n</gpx>\n' > "$tmp/bad.gpx"
expect 2 "t.gpx has no geographic|procedural has no geographic" -- render --path "$tmp/t.gpx" --no-output "${small[@]}"
expect 1 "$tmp/none.gpx: no track points" -- render --path "$tmp/none.gpx" --no-output "${small[@]}"
expect 1 "$tmp/bad.gpx:3: trkpt lat: not a number: '4,3'" -- render --path "$tmp/bad.gpx" --no-output "${small[@]}"
expect 1 "$tmp/missing.gpx: cannot open" -- render --path "$tmp/missing.gpx" --no-output "${small[@]}"
expect 2 "no --eye/--at"              -- render --path "$tmp/ok.path" --no-output --eye 1,2,3 --at 0,0,0
expect 2 "no --depth/--steps"         -- render --path "$tmp/ok.path" -o "$tmp/frames" --depth "$tmp/d.tif"
expect 2 "--no-output goes with --path" -- render --no-output
expect 0 "mean .* fps, median"        -- render --path "$tmp/ok.path" --frames 3 --no-output --stats "${small[@]}"
if [ "$(grep -c '"frame_ms"' "$tmp/stdout")" -eq 3 ] && grep -q '"summary": true' "$tmp/stdout"; then pass=$((pass + 1));
else fail=$((fail + 1)); echo "FAIL: --path --stats lines: $(cat "$tmp/stdout")"; fi
# Each frame's line and the summary carry every stage single-frame --stats
# prints; shadow_ms is 0 without --shadows, > 0 in every frame with them,
# and the summary's stage times are the medians of the frames' (3 frames:
# the middle value, computed here).
stage_check() { # $1: "zero" or "positive"
    awk -v want="$1" '
        function val(k,   m) { if (!match($0, "\"" k "\": [0-9.]+")) return -1; m = substr($0, RSTART, RLENGTH); sub(/.*: /, "", m); return m + 0 }
        /"frame":/ { n++; s = val("shadow_ms"); if (s < 0 || (want == "zero" ? s != 0 : s <= 0)) bad = 1
                     for (i = 1; i <= 5; i++) { v[i, n] = val(st[i]); if (v[i, n] < 0) bad = 1 } }
        /"summary": true/ { if (val("mipmap_ms") <= 0) bad = 1
                     for (i = 1; i <= 5; i++) sum[i] = val(st[i]) }
        BEGIN { split("split_ms raster_ms raycast_ms shade_ms shadow_ms", st, " ") }
        END { if (n != 3) bad = 1
              for (i = 1; i <= 5; i++) { a = v[i, 1]; b = v[i, 2]; c = v[i, 3]
                  # the middle value, ties included (one of the three, never a sum)
                  med = a >= b ? (b >= c ? b : (a >= c ? c : a)) : (a >= c ? a : (b >= c ? c : b))
                  if (sum[i] != med) bad = 1 }
              exit bad }' "$tmp/stdout"
}
if stage_check zero; then pass=$((pass + 1));
else fail=$((fail + 1)); echo "FAIL: --path --stats stages without shadows: $(cat "$tmp/stdout")"; fi
expect 0 "" -- render --path "$tmp/ok.path" --frames 3 --no-output --stats --shadows -q "${small[@]}"
if stage_check positive; then pass=$((pass + 1));
else fail=$((fail + 1)); echo "FAIL: --path --stats shadow_ms with --shadows: $(cat "$tmp/stdout")"; fi
expect 0 "" -- render --path "$tmp/ok.path" --frames 3 -o "$tmp/frames" "${small[@]}"
frames=("$tmp"/frames/frame_0000[0-2].png) # all three, or fewer names (one unmatched pattern for none)
if [ ${#frames[@]} -eq 3 ]; then pass=$((pass + 1));
else fail=$((fail + 1)); echo "FAIL: --path frames: $(ls "$tmp/frames")"; fi
# --frame-range: slices of a path rendered by GNU parallel in separate
# processes give the whole run's files, byte for byte, and nothing more.
expect 2 "--frame-range: '3' is not A:B"     -- render --path "$tmp/ok.path" --no-output --frame-range 3
expect 2 "--frame-range: 4:2 ends before"    -- render --path "$tmp/ok.path" --no-output --frame-range 4:2
expect 2 "frames 5 to 6 of a 6-frame path"   -- render --path "$tmp/ok.path" --frames 6 --no-output --frame-range 5:6
expect 2 "--frame-range goes with --path"    -- render --frame-range 0:1 "${small[@]}" -o "$tmp/out.png"
expect 0 "" -- render --path "$tmp/ok.path" --frames 7 -o "$tmp/whole" "${small[@]}"
if command -v parallel >/dev/null; then
    parallel --halt now,fail=1 -j2 "$tb" render --path "$tmp/ok.path" --frames 7 -o "$tmp/sliced" "${small[@]}" \
        --frame-range {} ::: 0:2 3:3 4: 2>"$tmp/parallel.err"
    rc=$?
    differing() { for f in "$1"/*; do cmp -s "$f" "$2/$(basename "$f")" || printf '%s ' "$(basename "$f")"; done; }
    diff_files=$(differing "$tmp/whole" "$tmp/sliced")
    if [ $rc -eq 0 ] && [ "$(ls "$tmp/sliced")" = "$(ls "$tmp/whole")" ] && whole=("$tmp"/whole/*) && [ ${#whole[@]} -eq 7 ] &&
       [ -z "$diff_files" ]; then
        pass=$((pass + 1))
    else
        fail=$((fail + 1))
        echo "FAIL: --frame-range slices through GNU parallel differ from the whole run: status $rc," \
             "whole: $(ls "$tmp/whole" | tr '\n' ' '), sliced: $(ls "$tmp/sliced" | tr '\n' ' '), differing: ${diff_files:-none};" \
             "stderr: $(head -c 600 "$tmp/parallel.err")"
    fi
else
    fail=$((fail + 1)); echo "FAIL: GNU parallel not installed (scripts/install-deps.sh installs it)"
fi

# OpenCL faults, injected by the wrapper's hook (host/core/clctx.h): named, status
# 1, no output file (and, in the sanitizer pass, no leak).
TERRABOX_FAULT=alloc:1 expect 1 "terrain: clCreateBuffer.*CL_MEM_OBJECT_ALLOCATION_FAILURE" -- render "${small[@]}" -o "$tmp/out.png"
TERRABOX_FAULT=alloc:12 expect 1 "clCreateBuffer.*CL_MEM_OBJECT_ALLOCATION_FAILURE" -- render "${small[@]}" -o "$tmp/out.png"
TERRABOX_FAULT=enqueue:1 expect 1 "mipmap: clEnqueueNDRangeKernel\(mip_base\) failed: CL_OUT_OF_RESOURCES" -- render "${small[@]}" -o "$tmp/out.png"
TERRABOX_FAULT=enqueue:20 expect 1 "clEnqueueNDRangeKernel.*CL_OUT_OF_RESOURCES" -- render "${small[@]}" -o "$tmp/out.png"
TERRABOX_FAULT=build:2 expect 1 "kernels/scan.cl: clBuildProgram failed: CL_BUILD_PROGRAM_FAILURE" -- render "${small[@]}" -o "$tmp/out.png"
TERRABOX_FAULT=finish:2 expect 1 "render: clFinish failed: CL_DEVICE_NOT_AVAILABLE" -- render "${small[@]}" -o "$tmp/out.png"
TERRABOX_FAULT=finish:3 expect 1 "CL_DEVICE_NOT_AVAILABLE" -- render "${small[@]}" --path "$tmp/ok.path" --frames 3 -o "$tmp/ff"
TERRABOX_FAULT=bogus expect 2 "TERRABOX_FAULT=bogus" -- render "${small[@]}" -o "$tmp/out.png"

fi

if part 2; then
# Successes: the default scene, every output, stats as one JSON line.
expect 0 "" -- render "${small[@]}" -o "$tmp/ok.png" --depth "$tmp/ok.tif" --steps "$tmp/steps.png"
# --steps FILE.tif: the counts as float32 (bench-tools reads them back with tb-steps)
expect 0 "" -- render "${small[@]}" --steps "$tmp/steps.TIFF"
# That depth map, sky (+inf) in its top rows, as a float32 DEM: its infinite
# samples are nodata, said once, and the default camera still works.
expect 0 "ok.tif: [0-9]+ infinite samples \(the first at column 0, row 0\) read as nodata" \
    -- render "$tmp/ok.tif" "${small[@]}" -o "$tmp/inf.png"
# A 1x1 DEM (a one-pixel depth map) still has a default view.
expect 0 "" -- render --size 1x1 --depth "$tmp/one.tif" -o "$tmp/one.png"
expect 0 "" -- render "$tmp/one.tif" "${small[@]}" -o "$tmp/one.png"
# Heights the renderer cannot resolve: refused before anything is drawn.
expect 1 "the sample at column [0-9]+, row [0-9]+ is .* heights beyond \+-1e12 world units" \
    -- render --sz 1e11 "${small[@]}" -o "$tmp/out.png"
for f in ok.png ok.tif steps.png steps.TIFF; do
    if [ -s "$tmp/$f" ]; then pass=$((pass + 1)); else fail=$((fail + 1)); echo "FAIL: $f not written"; fi
done
magic=$(head -c 4 "$tmp/steps.TIFF" | od -An -c | tr -d ' ')
if [ "$magic" = 'II*\0' ] || [ "$magic" = 'MM\0*' ]; then pass=$((pass + 1));
else fail=$((fail + 1)); echo "FAIL: --steps steps.TIFF is not a TIFF (starts with '$magic')"; fi
expect 0 "" -- render "${small[@]}" --method plain --stats --frames 2
if grep -q '"method": "plain"' "$tmp/stdout" && grep -q '"frame_ms"' "$tmp/stdout" &&
   grep -Eq '"peak_rss_mib": [1-9][0-9]*\.[0-9]' "$tmp/stdout"; then pass=$((pass + 1));
else fail=$((fail + 1)); echo "FAIL: --stats JSON: $(cat "$tmp/stdout")"; fi
# --no-subboxes: the rasterizer takes the leaves' own boxes, as many as the
# split's; by default the default view (at a size where it has leaves to
# split) rasterizes some leaves' children.
expect 0 "" -- render --size 320x180 --no-subboxes --stats
nb=$(sed -n 's/.*"boxes": \([0-9]*\), "raster_boxes": \([0-9]*\).*/\1 \2/p' "$tmp/stdout")
if [ -n "$nb" ] && [ "${nb% *}" = "${nb#* }" ]; then pass=$((pass + 1));
else fail=$((fail + 1)); echo "FAIL: --no-subboxes: boxes and raster_boxes differ: $(cat "$tmp/stdout")"; fi
expect 0 "" -- render --size 320x180 --stats
nb=$(sed -n 's/.*"boxes": \([0-9]*\), "raster_boxes": \([0-9]*\).*/\1 \2/p' "$tmp/stdout")
if [ -n "$nb" ] && [ "${nb#* }" -gt "${nb% *}" ]; then pass=$((pass + 1));
else fail=$((fail + 1)); echo "FAIL: default render: no leaf's children rasterized: $(cat "$tmp/stdout")"; fi
# The LOD's coarse share is measured and, at the default view's share (every
# box coarse at this size), the frame keeps its LOD, whatever the column
# reach, which is then not measured; below a share of 1 (here 0.72) it is
# cast at level 0; with 0 nothing is measured.
if grep -Eq '"lod_exact_below": 0.13, "coarse_share": 1.000000, "column_reach": -1.000000, "level0_cast": false' "$tmp/stdout"; then pass=$((pass + 1));
else fail=$((fail + 1)); echo "FAIL: default render: coarse share: $(cat "$tmp/stdout")"; fi
expect 0 "" -- render --size 1600x900 --tau 4 --stats --lod-exact-below 1
if grep -q '"level0_cast": true' "$tmp/stdout"; then pass=$((pass + 1));
else fail=$((fail + 1)); echo "FAIL: --lod-exact-below 1: $(cat "$tmp/stdout")"; fi
expect 0 "" -- render --size 320x180 --stats --lod-exact-below 0
if grep -q '"coarse_share": -1.000000, "column_reach": -1.000000, "level0_cast": false' "$tmp/stdout"; then pass=$((pass + 1));
else fail=$((fail + 1)); echo "FAIL: --lod-exact-below 0: $(cat "$tmp/stdout")"; fi
# The column bound (docs/DESIGN.md) runs for exact frames of a DEM without
# voids, whose neighbour differences the stats report; --no-column turns it
# off, for more steps; a LOD frame kept at its levels never has it.
expect 0 "" -- render --size 320x180 --no-lod --stats
col_steps=$(sed -n 's/.*"steps_mean": \([0-9.]*\).*/\1/p' "$tmp/stdout")
if grep -q '"column": true, "lip_u": [1-9]' "$tmp/stdout"; then pass=$((pass + 1));
else fail=$((fail + 1)); echo "FAIL: --no-lod: no column bound: $(cat "$tmp/stdout")"; fi
expect 0 "" -- render --size 320x180 --no-lod --no-column --stats
nocol_steps=$(sed -n 's/.*"steps_mean": \([0-9.]*\).*/\1/p' "$tmp/stdout")
if grep -q '"column": false' "$tmp/stdout" && awk -v a="$col_steps" -v b="$nocol_steps" 'BEGIN { exit !(a + 0 < b + 0) }'; then
    pass=$((pass + 1))
else fail=$((fail + 1)); echo "FAIL: --no-column: steps $nocol_steps against $col_steps: $(cat "$tmp/stdout")"; fi
expect 0 "" -- render --size 320x180 --stats --lod-exact-below 0
if grep -q '"column": false' "$tmp/stdout"; then pass=$((pass + 1));
else fail=$((fail + 1)); echo "FAIL: a LOD frame under the column bound: $(cat "$tmp/stdout")"; fi
for m in maxmip march; do
    expect 0 "" -- render "${small[@]}" --method $m --stats
    if grep -q "\"method\": \"$m\"" "$tmp/stdout"; then pass=$((pass + 1)); else fail=$((fail + 1)); echo "FAIL: --method $m stats"; fi
done
POCL_DEVICES="pthread basic" expect 0 "" -- render --device all "${small[@]}" -o "$tmp/all.png"
if grep -q "device 1 .*: agree" "$tmp/stdout" && [ -s "$tmp/all.png" ]; then pass=$((pass + 1));
else fail=$((fail + 1)); echo "FAIL: --device all: $(cat "$tmp/stdout")"; fi
expect 2 "not with --path" -- render --device all --path "$tmp/ok.path" --no-output
expect 0 "" -- render --help
expect 0 "" -- devices
expect 0 "" -- info --help
if [ -f "$data/pyhgtmap/N43E006.hgt" ]; then
    expect 0 "" -- info "$data/pyhgtmap/N43E006.hgt"
    if grep -q "1201 x 1201" "$tmp/stdout"; then pass=$((pass + 1)); else fail=$((fail + 1)); echo "FAIL: info size"; fi
    # The world box both ways: the tile's corners, from its name.
    if grep -q "world box in lon/lat: (x 0, y 0) = lon 6, lat 43 (south-west); (80748.30562, 111319.4908) = lon 7, lat 44 (north-east)" "$tmp/stdout"
    then pass=$((pass + 1)); else fail=$((fail + 1)); echo "FAIL: info world box: $(cat "$tmp/stdout")"; fi
    expect 0 "" -- render "$data/pyhgtmap/N43E006.hgt" "${small[@]}" -o "$tmp/ok.png"
    # --eye-lonlat/--at-lonlat land where SCENE.md puts those lon/lat (computed
    # here by awk, in double): the same depth map as --eye/--at given in world units.
    world() { awk -v lon="$1" -v lat="$2" -v alt="$3" -v z="${4:-1}" 'BEGIN { pi = atan2(0, -1); R = 6378137;
        sx = pi / 180 * R * cos(43.5 * pi / 180) / 1200; sy = pi / 180 * R / 1200;
        printf "%.17g,%.17g,%.17g", (lon - 6) * 1200 * sx, (1200 - (44 - lat) * 1200) * sy, alt * z }'; }
    hgt="$data/pyhgtmap/N43E006.hgt"
    # --sun-time over the tile's centre (6.5 E, 43.5 N): at solar noon of the
    # 2026 June solstice (12:00 UTC - 26 min for 6.5 degrees east + 1.7 min,
    # the equation of time then) the sun is due south at 90 - (43.5 - 23.44).
    # It moves the light, not the geometry; -q silences the line.
    expect 0 "sun azimuth (179\.[7-9][0-9]|180\.[0-2][0-9]), altitude 69\.9[0-9] degrees" -- \
        render "$hgt" "${small[@]}" --sun-time 2026-06-21T11:35:42+00:00 --depth "$tmp/st.tif" -o "$tmp/st.png"
    expect 0 "" -- render "$hgt" "${small[@]}" --depth "$tmp/st0.tif" -o "$tmp/st0.png"
    if cmp -s "$tmp/st.tif" "$tmp/st0.tif" && ! cmp -s "$tmp/st.png" "$tmp/st0.png"; then pass=$((pass + 1));
    else fail=$((fail + 1)); echo "FAIL: --sun-time changing the depth or not the colours"; fi
    expect 0 "" -- render "$hgt" "${small[@]}" -q --sun-time 2026-06-21T03:00Z -o "$tmp/st1.png"
    if [ ! -s "$tmp/stderr" ]; then pass=$((pass + 1)); else fail=$((fail + 1)); echo "FAIL: --sun-time -q: $(cat "$tmp/stderr")"; fi
    expect 0 "at or below the horizon" -- render "$hgt" "${small[@]}" --sun-time 2026-06-21T23:00Z -o "$tmp/st1.png"
    expect 2 "--sun-time places the sun: not with --sun-azimuth" -- \
        render "$hgt" "${small[@]}" --sun-time 2026-06-21T12:00Z --sun-altitude 30 -o "$tmp/out.png"
    expect 0 "" -- render "$hgt" "${small[@]}" --eye-lonlat 6.3,43.2,2500 --at-lonlat 6.5,43.5,800 --depth "$tmp/ll1.tif"
    expect 0 "" -- render "$hgt" "${small[@]}" --eye "$(world 6.3 43.2 2500)" --at "$(world 6.5 43.5 800)" --depth "$tmp/ll2.tif"
    expect 0 "" -- render "$hgt" "${small[@]}" -z 2 --eye-lonlat 6.3,43.2,2500 --at "$(world 6.5 43.5 800 2)" --depth "$tmp/ll3.tif"
    expect 0 "" -- render "$hgt" "${small[@]}" -z 2 --eye "$(world 6.3 43.2 2500 2)" --at "$(world 6.5 43.5 800 2)" --depth "$tmp/ll4.tif"
    if cmp -s "$tmp/ll1.tif" "$tmp/ll2.tif" && cmp -s "$tmp/ll3.tif" "$tmp/ll4.tif" && ! cmp -s "$tmp/ll1.tif" "$tmp/ll3.tif"
    then pass=$((pass + 1)); else fail=$((fail + 1)); echo "FAIL: --eye-lonlat/--at-lonlat against world coordinates"; fi
    expect 2 "--eye-lonlat: longitude 6.3, latitude 95 is not a place on Earth" -- render "$hgt" "${small[@]}" --eye-lonlat 6.3,95,2500 --at-lonlat 6.5,43.5,800 -o "$tmp/out.png"
    expect 0 "warning: --at-lonlat: longitude 20.000000, latitude 43.500000 is 13 degrees east-west" -- render "$hgt" "${small[@]}" --eye-lonlat 6.3,43.2,2500 --at-lonlat 20,43.5,800 -o "$tmp/ll.png"
    expect 0 "" -- render "$hgt" "${small[@]}" -q --eye-lonlat 6.3,43.2,2500 --at-lonlat 20,43.5,800 -o "$tmp/ll.png"
    if [ ! -s "$tmp/stderr" ]; then pass=$((pass + 1)); else fail=$((fail + 1)); echo "FAIL: -q printed: $(cat "$tmp/stderr")"; fi
    # A lonlat path keyframe and a GPX track: the cameras --stats reports.
    expect 0 "" -- render "$hgt" "${small[@]}" --path "$tmp/ll.path" --frames 1 --no-output --stats
    want="$(world 6.2 43.2 3000) $(world 6.5 43.5 1000)"
    got=$(sed -n 's/.*"eye": \[\(.*\)\], "at": \[\(.*\)\]}/\1,\2/p' "$tmp/stdout" | head -1)
    near() { awk -v a="$1" -v b="$2" 'BEGIN { n = split(a, x, /[, ]+/); split(b, y, /[, ]+/); if (n != 6) exit 1;
        for (i = 1; i <= 6; i++) if ((x[i] - y[i]) > 0.002 || (y[i] - x[i]) > 0.002) exit 1 }'; }
    if near "$got" "$want"; then pass=$((pass + 1)); else fail=$((fail + 1)); echo "FAIL: lonlat path: $got, want $want"; fi
    expect 0 "" -- render "$hgt" "${small[@]}" --path "$tmp/t.gpx" --frames 2 --no-output --stats --gpx-height 200 --gpx-ahead 100000
    # Frame 0: 200 m over the first point's ele; the look-at 100 km on, past
    # the end, along the last segment at the last point's surface height.
    got=$(sed -n 's/.*"eye": \[\(.*\)\], "at".*/\1/p' "$tmp/stdout" | head -1)
    want=$(world 6.3 43.2 1700)
    if near "$got,0,0,0" "$want,0,0,0"; then pass=$((pass + 1)); else fail=$((fail + 1)); echo "FAIL: GPX eye: $got, want $want"; fi
    # Integer heights go to the device in 16 bits; at sz = 1 that is the
    # float32 surface exactly: the same depth and colours, byte for byte.
    for h in auto float32; do
        expect 0 "" -- render "$data/pyhgtmap/N43E006.hgt" --heights $h "${small[@]}" --stats --depth "$tmp/h_$h.tif" -o "$tmp/h_$h.png"
        cp "$tmp/stdout" "$tmp/h_$h.json"
    done
    if grep -q '"heights": "int16"' "$tmp/h_auto.json" && grep -q '"heights": "float32"' "$tmp/h_float32.json" &&
       cmp -s "$tmp/h_auto.tif" "$tmp/h_float32.tif" && cmp -s "$tmp/h_auto.png" "$tmp/h_float32.png"; then
        pass=$((pass + 1))
    else fail=$((fail + 1)); echo "FAIL: --heights auto (int16) against float32 on N43E006.hgt"; fi
else
    echo "SKIP: $data/pyhgtmap/N43E006.hgt not found (set TERRABOX_DATA)"
fi

# -z multiplies the heights as --sz does (the same depth map, byte for byte);
# the sun moves the light, not the geometry.
expect 0 "" -- render "${small[@]}" -z 2.5 --depth "$tmp/z1.tif" -o "$tmp/z1.png"
expect 0 "" -- render "${small[@]}" --sz 2.5 --depth "$tmp/z2.tif" -o "$tmp/z2.png"
expect 0 "" -- render "${small[@]}" -z 2.5 --sun-azimuth 90 --sun-altitude 5 --depth "$tmp/z3.tif" -o "$tmp/z3.png"
if cmp -s "$tmp/z1.tif" "$tmp/z2.tif" && cmp -s "$tmp/z1.png" "$tmp/z2.png" && cmp -s "$tmp/z1.tif" "$tmp/z3.tif" &&
   ! cmp -s "$tmp/z1.png" "$tmp/z3.png"; then pass=$((pass + 1));
else fail=$((fail + 1)); echo "FAIL: -z against --sz, or --sun-* changing the depth or not the colours"; fi

# Colour: a ramp file's errors name the file and line; an unknown built-in
# name and --water-level's value are usage errors; a ramp and water change
# the colours and leave the depth map the terrain's, byte for byte.
printf '# heights\n0 10 20 30\n50%% 40 50\n' >"$tmp/bad.ramp"
printf '0%%, 0, 0, 90\n100%% 255 255 255 255\nnv 255 0 0\n' >"$tmp/ok.ramp"
expect 1 "$tmp/bad.ramp:3: fewer than 4 fields" -- render --color-ramp "$tmp/bad.ramp" "${small[@]}" -o "$tmp/out.png"
expect 2 "--color-ramp: 'rainbow' is neither a file nor a built-in ramp \(terrain, gray, elevation, bathy\)" \
    -- render --color-ramp rainbow "${small[@]}" -o "$tmp/out.png"
expect 1 "$tmp/none.ramp: cannot open colour ramp" -- render --color-ramp "$tmp/none.ramp" "${small[@]}" -o "$tmp/out.png"
expect 2 "--water-level: 'deep' is not a finite number" -- render --water-level deep "${small[@]}" -o "$tmp/out.png"
expect 2 "--water-level: 'nan' is not" -- render --water-level nan "${small[@]}" -o "$tmp/out.png"
expect 2 "--water-level needs a value" -- render "${small[@]}" -o "$tmp/out.png" --water-level
expect 2 "--color-ramp needs a value" -- render "${small[@]}" -o "$tmp/out.png" --color-ramp
expect 0 "" -- render "${small[@]}" --depth "$tmp/c0.tif" -o "$tmp/c0.png"
expect 0 "" -- render "${small[@]}" --color-ramp "$tmp/ok.ramp" --water-level 300 --depth "$tmp/c1.tif" -o "$tmp/c1.png"
expect 0 "" -- render "${small[@]}" --color-ramp gray --depth "$tmp/c2.tif" -o "$tmp/c2.png"
if cmp -s "$tmp/c0.tif" "$tmp/c1.tif" && cmp -s "$tmp/c0.tif" "$tmp/c2.tif" && ! cmp -s "$tmp/c0.png" "$tmp/c1.png" &&
   ! cmp -s "$tmp/c0.png" "$tmp/c2.png" && ! cmp -s "$tmp/c1.png" "$tmp/c2.png"; then pass=$((pass + 1));
else fail=$((fail + 1)); echo "FAIL: --color-ramp/--water-level changing the depth or not the colours"; fi
if "$tb" render --help | grep -q -- "--color-ramp" && "$tb" render --help | grep -q -- "--water-level"; then
    pass=$((pass + 1)); else fail=$((fail + 1)); echo "FAIL: --help lacks --color-ramp or --water-level"; fi
# gdaldem's colour names and modes: interpolate is the default, byte for
# byte; exact and nearest change the colours, not the depth; an unknown name
# names the file and line; the mode's errors are usage errors.
printf '0%% blue\n50%% Yellow 128\n100%% 255:255:255\n' >"$tmp/names.ramp"
printf '0 red\n10 ultraviolet\n' >"$tmp/badname.ramp"
expect 1 "$tmp/badname.ramp:2: unknown colour name 'ultraviolet'" -- render --color-ramp "$tmp/badname.ramp" "${small[@]}" -o "$tmp/out.png"
expect 2 "--color-mode: 'linear' is not interpolate, exact or nearest" -- render --color-ramp gray --color-mode linear "${small[@]}" -o "$tmp/out.png"
expect 2 "--color-mode goes with --color-ramp" -- render --color-mode nearest "${small[@]}" -o "$tmp/out.png"
expect 0 "" -- render "${small[@]}" --color-ramp "$tmp/names.ramp" -o "$tmp/m0.png"
expect 0 "" -- render "${small[@]}" --color-ramp "$tmp/names.ramp" --color-mode interpolate -o "$tmp/m1.png"
expect 0 "" -- render "${small[@]}" --color-ramp "$tmp/names.ramp" --color-mode exact --depth "$tmp/m2.tif" -o "$tmp/m2.png"
expect 0 "" -- render "${small[@]}" --color-ramp "$tmp/names.ramp" --color-mode nearest -o "$tmp/m3.png"
if cmp -s "$tmp/m0.png" "$tmp/m1.png" && ! cmp -s "$tmp/m0.png" "$tmp/m2.png" && ! cmp -s "$tmp/m0.png" "$tmp/m3.png" &&
   ! cmp -s "$tmp/m2.png" "$tmp/m3.png" && cmp -s "$tmp/m2.tif" "$tmp/c0.tif"; then pass=$((pass + 1));
else fail=$((fail + 1)); echo "FAIL: --color-mode: interpolate not the default, or exact/nearest not changing the colours only"; fi

# The look: --shading, --fog and --texture change the colours, never the
# depth map; their errors are usage errors, or name the texture file (and its
# size against the DEM's).
expect 2 "--shading: glossy is neither smooth nor flat" -- render --shading glossy "${small[@]}" -o "$tmp/out.png"
expect 2 "--fog: 0 is outside" -- render --fog 0 "${small[@]}" -o "$tmp/out.png"
expect 2 "--fog: 'far' is not a finite number" -- render --fog far "${small[@]}" -o "$tmp/out.png"
expect 2 "--texture and --color-ramp both colour the terrain" -- render --texture "$tmp/c0.png" --color-ramp gray "${small[@]}" -o "$tmp/out.png"
expect 1 "$tmp/none.png: cannot open the texture" -- render --texture "$tmp/none.png" "${small[@]}" -o "$tmp/out.png"
expect 1 "$tmp/c0.png: texture is 64x36 pixels, the DEM 1025x1025 samples: it needs 1025x1025 \\(a texel per sample\\) or 1024x1024" \
    -- render --texture "$tmp/c0.png" "${small[@]}" -o "$tmp/out.png"
printf 'not an image' >"$tmp/junk.png"
expect 1 "$tmp/junk.png: a texture is a PNG or TIFF image" -- render --texture "$tmp/junk.png" "${small[@]}" -o "$tmp/out.png"
expect 0 "" -- render "${small[@]}" --shading flat --depth "$tmp/l1.tif" -o "$tmp/l1.png"
expect 0 "" -- render "${small[@]}" --fog 3000 --depth "$tmp/l2.tif" -o "$tmp/l2.png"
if cmp -s "$tmp/c0.tif" "$tmp/l1.tif" && cmp -s "$tmp/c0.tif" "$tmp/l2.tif" && ! cmp -s "$tmp/c0.png" "$tmp/l1.png" &&
   ! cmp -s "$tmp/c0.png" "$tmp/l2.png"; then pass=$((pass + 1));
else fail=$((fail + 1)); echo "FAIL: --shading flat/--fog changing the depth or not the colours"; fi
if "$tb" render --help | grep -q -- "--shading S" && "$tb" render --help | grep -q -- "--texture FILE" &&
   "$tb" render --help | grep -q -- "--fog DIST"; then
    pass=$((pass + 1)); else fail=$((fail + 1)); echo "FAIL: --help lacks --shading, --texture or --fog"; fi
fi

if part 3; then
# The default image, as part 2 renders it too: the shadows and AO leave its
# depth map as it is.
expect 0 "" -- render "${small[@]}" --depth "$tmp/c0.tif" -o "$tmp/c0.png"
# Shadows: --shadow FILE implies --shadows and writes float32 0 / 1 / NaN,
# NaN exactly where the depth is +inf (shadow-mask-check); shadows change
# the colours, not the depth; without them the image is the default's, byte
# for byte. A sun at or below the horizon is a note, not an error. --shadow
# goes with neither --path nor --device all.
mc=${SHADOW_MASK_CHECK:?SHADOW_MASK_CHECK must name tests/shadow-mask-check}
expect 0 "" -- render "${small[@]}" --sun-altitude 10 --shadow "$tmp/sh.tif" --depth "$tmp/sh_d.tif" -o "$tmp/sh.png"
if "$mc" "$tmp/sh.tif" "$tmp/sh_d.tif" >"$tmp/mc.out" && grep -Eq ": [1-9][0-9]* lit, [1-9][0-9]* shadow, [1-9][0-9]* NaN" "$tmp/mc.out" &&
   cmp -s "$tmp/sh_d.tif" "$tmp/c0.tif" && ! cmp -s "$tmp/sh.png" "$tmp/c0.png"; then pass=$((pass + 1));
else fail=$((fail + 1)); echo "FAIL: --shadow mask: $(cat "$tmp/mc.out")"; fi
expect 0 "" -- render "${small[@]}" --sun-altitude 10 --shadows -o "$tmp/sh2.png"
expect 0 "" -- render "${small[@]}" --sun-altitude 10 -o "$tmp/sh3.png"
if cmp -s "$tmp/sh.png" "$tmp/sh2.png" && ! cmp -s "$tmp/sh2.png" "$tmp/sh3.png"; then pass=$((pass + 1));
else fail=$((fail + 1)); echo "FAIL: --shadow FILE does not render as --shadows does"; fi
expect 0 "note: the sun is at or below the horizon" -- render "${small[@]}" --sun-altitude -3 --shadow "$tmp/low.tif" --depth "$tmp/low_d.tif"
if [ "$(grep -c "horizon" "$tmp/stderr")" -eq 1 ] && "$mc" "$tmp/low.tif" "$tmp/low_d.tif" >"$tmp/mc.out" &&
   grep -Eq ": 0 lit, [1-9][0-9]* shadow" "$tmp/mc.out"; then pass=$((pass + 1));
else fail=$((fail + 1)); echo "FAIL: a sun below the horizon: $(cat "$tmp/mc.out")"; fi
expect 0 "" -- render "${small[@]}" --sun-altitude -3 -o "$tmp/low.png"
if ! grep -q "horizon" "$tmp/stderr"; then pass=$((pass + 1));
else fail=$((fail + 1)); echo "FAIL: the horizon note without --shadows"; fi
expect 1 "$tmp/nodir/s.tif" -- render "${small[@]}" -o "$tmp/out.png" --shadow "$tmp/nodir/s.tif"
expect 2 "no --depth/--steps/--shadow" -- render --path "$tmp/ok.path" -o "$tmp/frames" --shadow "$tmp/s.tif"
expect 2 "--shadow: --device all" -- render "${small[@]}" --device all --shadow "$tmp/out.tif"
expect 2 "--shadow needs a value" -- render "${small[@]}" -o "$tmp/out.png" --shadow
if "$tb" render --help | grep -q -- "--shadows" && "$tb" render --help | grep -q -- "--shadow FILE"; then
    pass=$((pass + 1)); else fail=$((fail + 1)); echo "FAIL: --help lacks --shadows or --shadow"; fi
# Ambient occlusion: --ao-out FILE writes float32 in [0, 1], NaN exactly where
# the depth is +inf, and implies --ao 16; AO changes the colours, not the
# depth; with --shadows too. Usage errors: the count's range, --ao-radius or
# --ao-out with no AO, --tile-pool, --path, --device all.
expect 0 "" -- render "${small[@]}" --ao-out "$tmp/ao.tif" --depth "$tmp/ao_d.tif" -o "$tmp/ao.png" --stats
if "$mc" --fraction "$tmp/ao.tif" "$tmp/ao_d.tif" >"$tmp/mc.out" && grep -Eq ": [1-9][0-9]* at 1, [0-9]* at 0, [1-9][0-9]* partial, [1-9][0-9]* NaN" "$tmp/mc.out" &&
   grep -q '"ao_rays": 16' "$tmp/stdout" && cmp -s "$tmp/ao_d.tif" "$tmp/c0.tif" && ! cmp -s "$tmp/ao.png" "$tmp/c0.png"; then pass=$((pass + 1));
else fail=$((fail + 1)); echo "FAIL: --ao-out map: $(cat "$tmp/mc.out")"; fi
expect 0 "" -- render "${small[@]}" --ao 16 -o "$tmp/ao2.png"
expect 0 "" -- render "${small[@]}" --ao 8 --ao-radius 500 --shadows --sun-altitude 10 -o "$tmp/ao3.png" --stats
if cmp -s "$tmp/ao.png" "$tmp/ao2.png" && grep -q '"ao_rays": 8' "$tmp/stdout"; then pass=$((pass + 1));
else fail=$((fail + 1)); echo "FAIL: --ao-out FILE does not render as --ao 16 does"; fi
expect 0 "" -- render "${small[@]}" --ao 0 -o "$tmp/ao0.png"
if cmp -s "$tmp/ao0.png" "$tmp/c0.png"; then pass=$((pass + 1)); else fail=$((fail + 1)); echo "FAIL: --ao 0 is not the default image"; fi
expect 2 "--ao" -- render "${small[@]}" --ao 257 -o "$tmp/out.png"
expect 2 "--ao-radius goes with --ao N" -- render "${small[@]}" --ao-radius 100 -o "$tmp/out.png"
expect 2 "--ao-out: --ao 0" -- render "${small[@]}" --ao 0 --ao-out "$tmp/out.tif"
expect 2 "--ao-radius: -1 is outside" -- render "${small[@]}" --ao 4 --ao-radius -1 -o "$tmp/out.png"
expect 2 "no --ao with --tile-pool" -- render --ao 4 --tile-pool 64 "${small[@]}" -o "$tmp/out.png"
expect 2 "no --depth/--steps/--shadow/--ao-out" -- render --path "$tmp/ok.path" -o "$tmp/frames" --ao-out "$tmp/s.tif"
expect 2 "--ao-out: --device all" -- render "${small[@]}" --device all --ao-out "$tmp/out.tif"
expect 1 "$tmp/nodir/a.tif" -- render "${small[@]}" -o "$tmp/out.png" --ao-out "$tmp/nodir/a.tif"
if "$tb" render --help | grep -q -- "--ao N" && "$tb" render --help | grep -q -- "--ao-radius R" &&
   "$tb" render --help | grep -q -- "--ao-out FILE"; then
    pass=$((pass + 1)); else fail=$((fail + 1)); echo "FAIL: --help lacks --ao, --ao-radius or --ao-out"; fi

# Loaders: --loader, and formats only GDAL reads (an ESRI ASCII grid), in a
# build with GDAL and in one without it (the ASan pass of scripts/test.sh).
printf 'ncols 4\nnrows 3\nxllcorner 0\nyllcorner 0\ncellsize 30\nNODATA_value -9999\n1 2 3 4\n5 -9999 7 8\n9 10 11 12\n' \
    > "$tmp/grid.asc"
expect 2 "--loader: 'bogus' is not auto, builtin or gdal" -- render --loader bogus "${small[@]}" -o "$tmp/out.png"
expect 1 "grid.asc: not a TIFF, PNG or SRTM .hgt file" -- render --loader builtin "$tmp/grid.asc" "${small[@]}" -o "$tmp/out.png"
expect 0 "" -- version
if grep -q "GDAL not built" "$tmp/stdout"; then
    expect 1 "grid.asc: .*this build of terrabox has no GDAL" -- render "$tmp/grid.asc" "${small[@]}" -o "$tmp/out.png"
    expect 1 "grid.asc: .*this build of terrabox has no GDAL" -- info "$tmp/grid.asc"
    expect 2 "--loader gdal: this build of terrabox has no GDAL" -- render --loader gdal "$tmp/grid.asc" "${small[@]}" -o "$tmp/out.png"
else
    expect 0 "" -- info "$tmp/grid.asc"
    if grep -q "format: GDAL AAIGrid" "$tmp/stdout" && grep -q "size: 4 x 3" "$tmp/stdout" &&
       grep -q "scale: sx 30, sy 30" "$tmp/stdout" && grep -q "nodata: -9999" "$tmp/stdout"; then pass=$((pass + 1));
    else fail=$((fail + 1)); echo "FAIL: info of an ASCII grid: $(cat "$tmp/stdout")"; fi
    expect 0 "" -- render "$tmp/grid.asc" "${small[@]}" --depth "$tmp/grid.tif"
    if [ -s "$tmp/grid.tif" ]; then pass=$((pass + 1)); else fail=$((fail + 1)); echo "FAIL: grid.asc not rendered"; fi
    expect 0 "" -- info --loader gdal "$tmp/c0.png"
    if grep -q "format: GDAL PNG" "$tmp/stdout"; then pass=$((pass + 1)); else fail=$((fail + 1)); echo "FAIL: --loader gdal"; fi
    expect 2 "--band 2: .*grid.asc has 1 band" -- render --band 2 "$tmp/grid.asc" "${small[@]}" -o "$tmp/out.png"
    printf 'not a raster\n' > "$tmp/words.txt"
    expect 1 "words.txt: not a TIFF, PNG or .hgt file, nor a raster GDAL reads: " -- render "$tmp/words.txt" "${small[@]}" -o "$tmp/out.png"
    # gdalbuildvrt of the California tiles in name order renders as
    # terrabox's mosaic of their directory does, byte for byte.
    if [ ! -d "$data/srtm3_california" ]; then
        echo "SKIP: $data/srtm3_california not found (set TERRABOX_DATA)"
    elif command -v gdalbuildvrt >/dev/null; then
        gdalbuildvrt -q "$tmp/ca.vrt" "$data"/srtm3_california/*.hgt
        expect 0 "" -- render "$tmp/ca.vrt" --size 160x90 --depth "$tmp/ca_vrt.tif" -o "$tmp/ca_vrt.png"
        expect 0 "" -- render "$data/srtm3_california" --size 160x90 --depth "$tmp/ca_dir.tif" -o "$tmp/ca_dir.png"
        if cmp -s "$tmp/ca_vrt.tif" "$tmp/ca_dir.tif" && cmp -s "$tmp/ca_vrt.png" "$tmp/ca_dir.png"; then pass=$((pass + 1));
        else fail=$((fail + 1)); echo "FAIL: the California VRT and mosaic render differently"; fi
    else
        fail=$((fail + 1)); echo "FAIL: no gdalbuildvrt (gdal-bin, scripts/install-deps.sh) for the VRT render"
    fi
fi

# Mosaics: tiles of n = 5 (0.25 degree squares), each a constant height.
# hgt FILE N BYTE-PAIR: N x N big-endian samples of one value.
hgt() {
    local i
    for ((i = 0; i < $2 * $2; i++)); do printf '%b' "$3"; done > "$1"
}
mkdir -p "$tmp/tiles" "$tmp/empty" "$tmp/sizes" "$tmp/twice"
hgt "$tmp/tiles/N10E000.hgt" 5 '\000\144'   # 100 m
hgt "$tmp/tiles/N10E001.hgt" 5 '\000\310'   # 200 m
hgt "$tmp/tiles/N11E000.hgt" 5 '\001\054'   # 300 m; N11E001 missing
expect 0 "" -- info "$tmp/tiles"
for want in "format: SRTM hgt mosaic" "tiles: 3, 5 x 5 samples each" "size: 9 x 9" \
            "longitude 0 to 2, latitude 10 to 12" "missing tiles: 1 of 4 squares" "voids: 16 samples"; do
    if grep -q "$want" "$tmp/stdout"; then pass=$((pass + 1)); else fail=$((fail + 1)); echo "FAIL: info DIR: no '$want' in $(cat "$tmp/stdout")"; fi
done
expect 0 "" -- info "$tmp/tiles/N10E000.hgt" "$tmp/tiles/N10E001.hgt"
if grep -q "size: 9 x 5" "$tmp/stdout"; then pass=$((pass + 1)); else fail=$((fail + 1)); echo "FAIL: info A B: $(cat "$tmp/stdout")"; fi
expect 0 "" -- render "$tmp/tiles" "${small[@]}" -o "$tmp/mosaic.png"
expect 0 "" -- render "$tmp/tiles/N11E000.hgt" "$tmp/tiles/N10E000.hgt" "${small[@]}" --stats -o "$tmp/mosaic2.png"
for f in mosaic.png mosaic2.png; do
    if [ -s "$tmp/$f" ]; then pass=$((pass + 1)); else fail=$((fail + 1)); echo "FAIL: $f not written"; fi
done
if grep -q '"dem_size": "5x9"' "$tmp/stdout"; then pass=$((pass + 1)); else fail=$((fail + 1)); echo "FAIL: mosaic --stats: $(cat "$tmp/stdout")"; fi
# Pyramids: built from the mosaic (into -o, or the cache), reused when up to
# date, rendered to the same depth and colour bytes as the mosaic itself.
expect 0 "" -- pyramid -o "$tmp/tiles.tbpyr" "$tmp/tiles"
if grep -q "^pyramid: $tmp/tiles.tbpyr$" "$tmp/stdout" && grep -q "^built: " "$tmp/stdout" && [ -s "$tmp/tiles.tbpyr" ]; then
    pass=$((pass + 1)); else fail=$((fail + 1)); echo "FAIL: pyramid -o: $(cat "$tmp/stdout")"; fi
XDG_CACHE_HOME="$tmp/cache" "$tb" pyramid "$tmp/tiles" > "$tmp/stdout" 2>&1
XDG_CACHE_HOME="$tmp/cache" "$tb" pyramid "$tmp/tiles" > "$tmp/stdout2" 2>&1
cached=$(sed -n 's/^pyramid: //p' "$tmp/stdout")
if [[ $cached == "$tmp/cache/terrabox/"*.tbpyr ]] && [ -s "$cached" ] && grep -q "^reused: " "$tmp/stdout2"; then
    pass=$((pass + 1)); else fail=$((fail + 1)); echo "FAIL: pyramid in the cache: $(cat "$tmp/stdout" "$tmp/stdout2")"; fi
expect 0 "" -- render "$tmp/tiles" "${small[@]}" --depth "$tmp/direct.tif" -o "$tmp/direct.png"
expect 0 "" -- render "$tmp/tiles.tbpyr" "${small[@]}" --depth "$tmp/pyr.tif" -o "$tmp/pyr.png"
if cmp -s "$tmp/direct.tif" "$tmp/pyr.tif" && cmp -s "$tmp/direct.png" "$tmp/pyr.png"; then pass=$((pass + 1));
else fail=$((fail + 1)); echo "FAIL: the pyramid renders otherwise than its mosaic"; fi
# Paged from the pyramid (--tile-pool: the file's tiles, never the DEM), the
# pyramid and the mosaic itself (through its cached pyramid) render as the
# mosaic in memory does, byte for byte.
expect 0 "" -- render "$tmp/tiles" "${small[@]}" --shading flat --depth "$tmp/flat.tif" -o "$tmp/flat.png"
expect 0 "" -- render "$tmp/tiles.tbpyr" "${small[@]}" --tile-pool 16 --depth "$tmp/paged.tif" -o "$tmp/paged.png"
POCL_CACHE_DIR="$pocl_cache" XDG_CACHE_HOME="$tmp/cache" expect 0 "" -- render "$tmp/tiles" "${small[@]}" --tile-pool 16 --depth "$tmp/paged2.tif" -o "$tmp/paged2.png"
if grep -q "tiles from the pyramid $tmp/cache/terrabox/.*tbpyr (reused)" "$tmp/stderr" && cmp -s "$tmp/flat.tif" "$tmp/paged.tif" &&
    cmp -s "$tmp/flat.png" "$tmp/paged.png" && cmp -s "$tmp/flat.tif" "$tmp/paged2.tif" && cmp -s "$tmp/flat.png" "$tmp/paged2.png"; then
    pass=$((pass + 1)); else fail=$((fail + 1)); echo "FAIL: paged from the pyramid, the mosaic renders otherwise: $(cat "$tmp/stderr")"; fi
expect 2 "--fill-voids fills a DEM in memory" -- render "$tmp/tiles.tbpyr" "${small[@]}" --tile-pool 16 --fill-voids -o "$tmp/out.png"
expect 2 "tau 2 reads mipmap level 1" -- render "$tmp/tiles.tbpyr" "${small[@]}" --tile-pool 16 --tau 2 -o "$tmp/out.png"
cp "$tmp/tiles.tbpyr" "$tmp/bad.tbpyr"
printf 'x' | dd of="$tmp/bad.tbpyr" bs=1 seek=5000 conv=notrunc 2>/dev/null  # a sample of tile (0, 0)
expect 1 "$tmp/bad.tbpyr: tile \(0, 0\) of level 0 is corrupt" -- render "$tmp/bad.tbpyr" "${small[@]}" -o "$tmp/out.png" --depth "$tmp/out.tif"
expect 1 "$tmp/bad.tbpyr: tile \(0, 0\) of level 0 is corrupt" -- render "$tmp/bad.tbpyr" "${small[@]}" --tile-pool 16 -o "$tmp/out.png" --depth "$tmp/out.tif"
head -c 300 "$tmp/tiles.tbpyr" > "$tmp/short.tbpyr"
expect 1 "$tmp/short.tbpyr: not a valid terrabox pyramid" -- render "$tmp/short.tbpyr" "${small[@]}" -o "$tmp/out.png"
expect 1 "$tmp/short.tbpyr: not a valid terrabox pyramid" -- info "$tmp/short.tbpyr"
expect 2 "pyramid takes a DEM"            -- pyramid
expect 2 "--tile: '0' is not an integer" -- pyramid --tile 0 "$tmp/tiles"
expect 2 "pyramid: unknown option '--bogus'" -- pyramid --bogus "$tmp/tiles"
expect 1 "$tmp/missing.hgt"               -- pyramid -o "$tmp/out.tif" "$tmp/missing.hgt"
expect 1 "$tmp/nodir/p.tbpyr"             -- pyramid -o "$tmp/nodir/p.tbpyr" "$tmp/tiles"
# Mosaic errors: status 1 naming the file(s), or 2 for --band; no output.
cp "$tmp/tiles/N10E000.hgt" "$tmp/sizes/"
hgt "$tmp/sizes/N10E001.hgt" 7 '\000\144'
expect 1 "$tmp/sizes/N10E001.hgt: 7 x 7 samples, but $tmp/sizes/N10E000.hgt has 5 x 5" -- render "$tmp/sizes" "${small[@]}" -o "$tmp/out.png"
expect 1 "$tmp/sizes/N10E001.hgt: 7 x 7 samples" -- info "$tmp/sizes"
cp "$tmp/tiles/N10E000.hgt" "$tmp/twice/N10E000.hgt"
cp "$tmp/tiles/N10E000.hgt" "$tmp/twice/n10e000.hgt"
expect 1 "$tmp/twice/N10E000.hgt and $tmp/twice/n10e000.hgt are two files for one square \(N10E000\)" \
    -- render "$tmp/twice" "${small[@]}" -o "$tmp/out.png"
expect 1 "$tmp/tiles/N12E000.hgt: cannot open" -- render "$tmp/tiles/N10E000.hgt" "$tmp/tiles/N12E000.hgt" "${small[@]}" -o "$tmp/out.png"
expect 1 "$tmp/short.hgt: file length 1000" -- render "$tmp/tiles/N10E000.hgt" "$tmp/short.hgt" "${small[@]}" -o "$tmp/out.png"
expect 1 "$tmp/empty: no .hgt, .tif or .tiff file in this directory" -- render "$tmp/empty" "${small[@]}" -o "$tmp/out.png"
expect 1 "$tmp/empty: no .hgt, .tif or .tiff file" -- info "$tmp/empty"
expect 1 "$tmp/tiles: is a directory" -- render "$tmp/tiles" "$tmp/tiles/N10E000.hgt" "${small[@]}" -o "$tmp/out.png"
expect 1 "$tmp/junk.tif: not a TIFF" -- render "$tmp/tiles/N10E000.hgt" "$tmp/junk.tif" "${small[@]}" -o "$tmp/out.png"
expect 2 "--band 1: $tmp/tiles is a mosaic" -- render "$tmp/tiles" --band 1 "${small[@]}" -o "$tmp/out.png"
expect 2 "--loader: $tmp/tiles is a mosaic" -- render "$tmp/tiles" --loader gdal "${small[@]}" -o "$tmp/out.png"
if [ -d "$data/srtm3_california" ]; then
    expect 0 "" -- info "$data/srtm3_california"
    if grep -q "size: 10801 x 4801" "$tmp/stdout" && grep -q "tiles: 36, 1201 x 1201" "$tmp/stdout"; then pass=$((pass + 1));
    else fail=$((fail + 1)); echo "FAIL: info california: $(cat "$tmp/stdout")"; fi
    # The 36 tiles paged from their pyramid (built into the cache) through a
    # small pool, against the mosaic merged in memory: the same bytes.
    ca="$data/srtm3_california --size 160x90 --eye 300000,-60000,12000 --at 500000,250000,1000"
    # shellcheck disable=SC2086
    expect 0 "" -- render $ca --shading flat --depth "$tmp/ca_core.tif" -o "$tmp/ca_core.png"
    # shellcheck disable=SC2086
    POCL_CACHE_DIR="$pocl_cache" XDG_CACHE_HOME="$tmp/cache" expect 0 "" -- render $ca --tile-pool 64 --stats --depth "$tmp/ca_pool.tif" -o "$tmp/ca_pool.png"
    if cmp -s "$tmp/ca_core.tif" "$tmp/ca_pool.tif" && cmp -s "$tmp/ca_core.png" "$tmp/ca_pool.png" &&
        grep -q '"tile_pool": true' "$tmp/stdout"; then pass=$((pass + 1));
    else fail=$((fail + 1)); echo "FAIL: california paged from its pyramid renders otherwise: $(cat "$tmp/stderr")"; fi
else
    echo "SKIP: $data/srtm3_california not found (set TERRABOX_DATA)"
fi
if [ -f "$data/pyhgtmap/N43E007.hgt" ]; then
    expect 0 "" -- render "$data/pyhgtmap/N43E006.hgt" "$data/pyhgtmap/N43E007.hgt" "${small[@]}" --stats -o "$tmp/nice.png"
    if grep -q '"dem_size": "2401x1201"' "$tmp/stdout" && [ -s "$tmp/nice.png" ]; then pass=$((pass + 1));
    else fail=$((fail + 1)); echo "FAIL: render N43E006 N43E007: $(cat "$tmp/stdout")"; fi
fi

# --fill-voids: usage errors; a 3 x 3 block of constant tiles missing its
# middle tile has 9 interior voids (the shared edges are the neighbours'),
# all filled, with 100 m, the only height around; the missing corner tile of
# tiles/ reaches the border and stays void.
expect 2 "--fill-voids: '0' is not an integer"  -- render --fill-voids=0 "${small[@]}" -o "$tmp/out.png"
expect 2 "--fill-smooth goes with --fill-voids" -- render --fill-smooth 2 "${small[@]}" -o "$tmp/out.png"
expect 2 "--fill-smooth: '-1' is not an integer" -- render --fill-voids --fill-smooth -1 "${small[@]}" -o "$tmp/out.png"
mkdir -p "$tmp/ring"
for t in N10E000 N10E001 N10E002 N11E000 N11E002 N12E000 N12E001 N12E002; do hgt "$tmp/ring/$t.hgt" 5 '\000\144'; done
expect 0 "filled 9 of 9 void samples .*0 left" -- render "$tmp/ring" --fill-voids "${small[@]}" --stats --depth "$tmp/ring.tif"
if grep -q '"voids_filled": 9, "voids_left": 0' "$tmp/stdout"; then pass=$((pass + 1));
else fail=$((fail + 1)); echo "FAIL: --fill-voids on a mosaic with a hole: $(cat "$tmp/stdout")"; fi
expect 0 "filled 0 of 16 void samples .*16 left: 16 reach the DEM's border" -- render "$tmp/tiles" --fill-voids "${small[@]}" --stats
if grep -q '"voids_filled": 0, "voids_left": 16' "$tmp/stdout"; then pass=$((pass + 1));
else fail=$((fail + 1)); echo "FAIL: --fill-voids left the border voids of a mosaic: $(cat "$tmp/stdout")"; fi
# The Everest GeoTIFF: 130953 voids (SOURCES.md); filled, the default view
# hits the terrain on more pixels, and the fill's note and --stats agree.
everest="$data/osgearth/mt_everest_90m.tif"
if [ -f "$everest" ]; then
    hits() { sed -n 's/.*"hit_fraction": \([0-9.]*\).*/\1/p' "$tmp/stdout"; }
    expect 0 "" -- render "$everest" --size 320x180 --stats
    h0=$(hits)
    if grep -q '"voids_filled": 0, "voids_left": 130953' "$tmp/stdout"; then pass=$((pass + 1));
    else fail=$((fail + 1)); echo "FAIL: Everest's voids in --stats: $(cat "$tmp/stdout")"; fi
    expect 0 "filled [0-9]+ of 130953 void samples" -- render "$everest" --size 320x180 --stats --fill-voids
    h1=$(hits)
    filled=$(sed -n 's/.*"voids_filled": \([0-9]*\), "voids_left": \([0-9]*\).*/\1/p' "$tmp/stdout")
    left=$(sed -n 's/.*"voids_filled": \([0-9]*\), "voids_left": \([0-9]*\).*/\2/p' "$tmp/stdout")
    # at least 2% more of the image is terrain (0.316 -> 0.339 when written)
    if [ -n "$h0" ] && [ -n "$h1" ] && awk -v a="$h0" -v b="$h1" 'BEGIN { exit !(b > a + 0.02) }' &&
       [ $((filled + left)) -eq 130953 ] && [ "$filled" -gt 50000 ] &&
       grep -q "filled $filled of 130953 void samples .*($left left" "$tmp/stderr"; then pass=$((pass + 1));
    else fail=$((fail + 1)); echo "FAIL: --fill-voids on Everest: hits $h0 -> $h1, filled $filled, left $left"; fi
else
    echo "SKIP: $everest not found (set TERRABOX_DATA)"; fail=$((fail + 1))
fi

# A DEM without georeferencing: sx = sy = 1 and sz making the relief a
# quarter of the larger extent, said once. ps_height_1k.png: 1025 x 1025,
# 0 .. 43798 (SOURCES.md), so sz = 0.25 * 1024 / 43798; with --sx 2,
# 0.25 * 2048 / 43798. --sz overrides: the hand-computed sz given as --sz
# renders the same depth map, byte for byte, and --sz 1 another, both
# silently; georeferenced DEMs keep their scales and say nothing.
ps="$data/puget_sound/ps_height_1k.png"
if [ -f "$ps" ]; then
    scale_ok() { # WANT_SX WANT_SZ: the line on stderr, sz within 1e-5
        local line; line=$(grep "no georeferencing: scales" "$tmp/stderr")
        [ "$(grep -c "no georeferencing" "$tmp/stderr")" -eq 1 ] || return 1
        echo "$line" | awk -v sx="$1" -v sz="$2" '{ for (i = 1; i < NF; i++) { if ($i == "sx") gx = $(i + 1) + 0;
            if ($i == "sy") gy = $(i + 1) + 0; if ($i == "sz") gz = $(i + 1) + 0 } }
            END { d = gz / sz - 1; exit !(gx == sx && gy == 1 && d < 1e-5 && d > -1e-5) }'
    }
    expect 0 "ps_height_1k.png: no georeferencing: scales sx 1, sy 1, sz " -- render "$ps" "${small[@]}" --depth "$tmp/ps_auto.tif"
    if scale_ok 1 "$(awk 'BEGIN { printf "%.17g", 0.25 * 1024 / 43798 }')"; then pass=$((pass + 1));
    else fail=$((fail + 1)); echo "FAIL: the scales chosen for ps_height_1k.png: $(cat "$tmp/stderr")"; fi
    expect 0 "" -- render "$ps" "${small[@]}" --sx 2
    if scale_ok 2 "$(awk 'BEGIN { printf "%.17g", 0.25 * 2048 / 43798 }')"; then pass=$((pass + 1));
    else fail=$((fail + 1)); echo "FAIL: the scales chosen for ps_height_1k.png with --sx 2: $(cat "$tmp/stderr")"; fi
    expect 0 "" -- render "$ps" "${small[@]}" --sz "$(awk 'BEGIN { printf "%.17g", 0.25 * 1024 / 43798 }')" --depth "$tmp/ps_sz.tif"
    expect 0 "" -- render "$ps" "${small[@]}" --sz 1 --depth "$tmp/ps_1.tif"
    if ! grep -q "no georeferencing" "$tmp/stderr" && cmp -s "$tmp/ps_auto.tif" "$tmp/ps_sz.tif" &&
       ! cmp -s "$tmp/ps_auto.tif" "$tmp/ps_1.tif"; then pass=$((pass + 1));
    else fail=$((fail + 1)); echo "FAIL: --sz does not override the chosen scale of ps_height_1k.png"; fi
    # The Puget Sound texture (1024 x 1024, a texel per cell of the 1025 x
    # 1025 DEM) drapes over it: other colours, the same depth map.
    pst="$data/puget_sound/ps_texture_1k.png"
    expect 0 "" -- render "$ps" "${small[@]}" --texture "$pst" --depth "$tmp/ps_tex.tif" -o "$tmp/ps_tex.png"
    expect 0 "" -- render "$ps" "${small[@]}" -o "$tmp/ps_plain.png"
    if [ -s "$tmp/ps_tex.png" ] && cmp -s "$tmp/ps_auto.tif" "$tmp/ps_tex.tif" && ! cmp -s "$tmp/ps_tex.png" "$tmp/ps_plain.png"; then
        pass=$((pass + 1)); else fail=$((fail + 1)); echo "FAIL: the Puget Sound texture over its DEM"; fi
else
    echo "SKIP: $ps not found (set TERRABOX_DATA)"; fail=$((fail + 1))
fi
if [ -f "$data/pyhgtmap/N43E006.hgt" ]; then
    expect 0 "" -- render "$data/pyhgtmap/N43E006.hgt" "${small[@]}" -o "$tmp/ok.png"
    if ! grep -q "no georeferencing" "$tmp/stderr"; then pass=$((pass + 1));
    else fail=$((fail + 1)); echo "FAIL: a georeferenced DEM got chosen scales: $(cat "$tmp/stderr")"; fi
fi

fi

echo "cli: $pass passed, $fail failed"
[ "$fail" -eq 0 ]
