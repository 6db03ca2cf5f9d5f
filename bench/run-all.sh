#!/usr/bin/env bash
# Every benchmark of bench/RESULTS.md, in one go (32 minutes on 2 cores of a
# Sapphire Rapids Xeon, about an hour on a 2 GHz Xeon): terrabox against
# Embree on every view and both OpenCL implementations (peers.sh), and on 8
# random views no kernel was tuned for
# (the same script on bench/randviews.py's seed 13) and 8 on the ground
# (seed 17), Table 1 (tau sweep,
# A/B/C), the camera paths' fps, Fig. 8 (steps images), error against run time (CSV and Pareto plot,
# Embree as its own point), the pyramid build's throughput (California's
# mosaic, one big GeoTIFF), DEMs larger than memory (bigdem.sh: 32769^2 and
# 65537^2 generated once into BIG_DIR, their pyramids built and rendered
# through a 1 GiB pool: about 20 of those minutes, and 45 GB of disk), the
# heights' storage and the tile pool, the gallery and the kernel
# microbenchmarks, and where the LOD is left out (lodcut.py). Writes its outputs
# into bench/ and a log to bench/run-all.log (peers.sh's raw measurements:
# bench/peers.log, bench/heldout.log and bench/ground.log), and copies the
# log's tables into bench/RESULTS.md between its markers (results_splice.py).
#   usage: bench/run-all.sh [BUILD_DIR]   (env: TERRABOX_DATA, ROUNDS=3, FRAMES=3, PATH_FRAMES=60,
#                                          ONLY=peers, OUT=DIR)
# ONLY=peers runs the three sections against Embree and stops (about 12
# minutes): issue 10's figures on another machine. OUT puts the log and the
# peers' raw logs in DIR instead of bench/, so that such a run keeps the
# full run's files.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
build=${1:-$here/../build}
data=${TERRABOX_DATA:-$here/../../shared/data}
dem=$data/derived/sierra_4096.tif
rounds=${ROUNDS:-3}
frames=${FRAMES:-3}
path_frames=${PATH_FRAMES:-60}
[ -f "$dem" ] || { echo "run-all: $dem not found (set TERRABOX_DATA)" >&2; exit 1; }
# Built first, so that every figure is of the source tree it runs in (a
# binary older than its kernels once measured an experiment's kernel).
echo "run-all: building $build" >&2
cmake --build "$build" -j "$(nproc)" > /dev/null || { echo "run-all: the build in $build failed" >&2; exit 1; }
for t in terrabox bench/tb-table1 bench/tb-fig8 bench/tb-pareto bench/tb-micro bench/tb-embree bench/tb-depthcmp bench/tb-bigdem bench/tb-height; do
    if [ ! -x "$build/$t" ]; then
        echo "run-all: $build/$t is not built" >&2
        [ "$t" = bench/tb-embree ] &&
            echo "run-all: tb-embree needs Embree 3 (scripts/install-bench-deps.sh), then re-run cmake" >&2
        exit 1
    fi
done
export TERRABOX_DATA=$data
# tb-micro records the commit of its build's configuration; the one run is this.
TB_COMMIT=$(git -C "$here" rev-parse --short HEAD 2>/dev/null || echo unknown)
export TB_COMMIT
# shellcheck source=bench/views.sh
. "$here/views.sh"
common=(--rounds "$rounds" --frames "$frames")
out=${OUT:-$here}
mkdir -p "$out"
only=${ONLY:-}
case $only in
    "" | peers) ;;
    *) echo "run-all: ONLY=$only: only ONLY=peers is known" >&2; exit 2 ;;
esac
log=$out/run-all.log
exec 3>&1 > >(tee "$log") 2>&1
tee_pid=$!
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
echo "# run-all $(date -u +%Y-%m-%dT%H:%M:%SZ), commit $TB_COMMIT${only:+, ONLY=$only}, $(grep -m1 "model name" /proc/cpuinfo | sed "s/.*: //"), $(nproc) cores"

echo "## Peers: A, exact A, B, C and Embree on every view, PoCL and Intel's runtime"
ROUNDS=$rounds FRAMES=$frames RAW=$out/peers.log "$here/peers.sh" "$build"
echo "## Views not tuned for: A, exact A and Embree on 8 random cameras (bench/randviews.py, seed 13)"
python3 "$here/randviews.py" 13 8 > "$tmp/heldout.txt"
VIEWS_FILE=$tmp/heldout.txt RENDERERS="A,exact A,Embree" ROUNDS=$rounds FRAMES=$frames RAW=$out/heldout.log \
    "$here/peers.sh" "$build"
echo "## Views on the ground: A, exact A, B and Embree on 8 random cameras 50 to 600 m up (bench/randviews.py, seed 17)"
python3 "$here/randviews.py" 17 8 --ground "$build/bench/tb-height" "$dem" > "$tmp/ground.txt"
VIEWS_FILE=$tmp/ground.txt RENDERERS="A,exact A,B,Embree" ROUNDS=$rounds FRAMES=$frames RAW=$out/ground.log \
    "$here/peers.sh" "$build"
[ "$only" = peers ] && exit 0
echo "## Where the LOD is left out: the default LOD against the level-0 cast, by coarse share"
ROUNDS=$rounds FRAMES=5 python3 "$here/lodcut.py" "$build"
echo "## Table 1 (low and ground views)"
for v in low ground; do "$build/bench/tb-table1" --view $v "${common[@]}"; done
echo "## Camera paths ($path_frames frames each, 1600x900, tau 16)"
for p in flythrough overview; do
    for m in boxes maxmip plain; do
        echo -n "$p $m: "
        # shellcheck disable=SC2086
        "$build/terrabox" render "$dem" $scale --path "$here/$p.path" --frames "$path_frames" \
            --no-output --method $m 2>&1 | tail -1
    done
done
echo "## Fig. 8 (low view, 800x450 panels)"
"$build/bench/tb-fig8" --view low --frames "$frames" --size 800x450  # panels of 800x450 keep the PNG small
echo "## Error against run time (low view)"
"$build/bench/tb-pareto" --view low "${common[@]}"
# Embree on the same view, right after, as its own point on the plot.
# shellcheck disable=SC2086
"$build/terrabox" render "$dem" $scale ${view[low]} --no-lod --depth "$tmp/exact_low.tif" --stats > /dev/null
"$build/bench/tb-embree" --view low --frames "$frames" --ref "$tmp/exact_low.tif" --json | tee "$here/embree_low.json"
# Debian's python3-matplotlib lives under /usr/bin/python3, which another
# python3 earlier on PATH (pyenv, a venv) does not see.
py=""
for p in /usr/bin/python3 python3; do
    if "$p" -c 'import matplotlib' 2>/dev/null; then py=$p; break; fi
done
if [ -n "$py" ]; then
    "$py" "$here/plot_pareto.py" "$here/pareto_low.csv" "$here/pareto_low.png" "$here/embree_low.json"
else
    echo "(matplotlib missing: scripts/install-bench-deps.sh installs it; no plot drawn)"
fi
echo "## Pyramid build against reading its source (California, 36 tiles)"
ROUNDS=$rounds "$here/pyramid.sh" "$build"
echo "## Pyramid build of one big GeoTIFF through the window reader (4097^2)"
ROUNDS=$rounds "$here/pyramid-tiff.sh" "$build"
echo "## DEMs larger than memory: 32769^2 and 65537^2, paged from their pyramids"
"$here/bigdem.sh" "$build"
echo "## Heights: 16-bit, float32 and the tile pool (sierra_4096, every view)"
ROUNDS=$rounds "$here/tiles.sh" "$build"
echo "## Gallery: each picture option on and off (docs/gallery/, 640x360)"
ROUNDS=$rounds FRAMES=$frames "$here/gallery.sh" "$build"
echo "## Kernel microbenchmarks"
"$build/bench/tb-micro" --paper --json "$here/micro.json"
# The page's tables from this log, once tee has written all of it: the
# prose that quotes them is rewritten by hand (bench/results_splice.py).
exec 1>&3 2>&3
wait "$tee_pid"
if [ "$(cd "$out" && pwd)" = "$here" ]; then # OUT=bench too
    python3 "$here/results_splice.py" "$log" "$here/RESULTS.md"
else
    echo "run-all: the log is in $out; bench/RESULTS.md left as it is"
fi
