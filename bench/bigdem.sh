#!/usr/bin/env bash
# DEMs larger than memory (issue 12): for each N of SIZES, an N x N int16
# GeoTIFF of bench/bigdem.h's terrain, written streaming by tb-bigdem (kept
# in BIG_DIR and reused: it is deterministic), its pyramid built by
# `terrabox pyramid --force` through the TIFF window reader, then rendered
# at 1600x900 straight from the pyramid through a tile pool of POOL MiB
# (`render FILE.tbpyr --tile-pool POOL`: the heights are never held whole),
# FRAMES frames per view, on two views: the default camera (the whole DEM
# from above) and a low view towards the horizon. Each line gives the time
# and the peak RSS (GNU time's maximum resident set size) of the step. A
# frame with --no-lod would read every level-0 tile it sees: at these sizes
# more than a pool of 1 GiB holds, which the renderer refuses (TB_ELIMIT)
# rather than show holes; one such attempt is shown. Last, a camera path of
# PATH_FRAMES frames flying low across the DEM, with the pyramid's pages
# dropped from the page cache first (where /proc/sys/vm/drop_caches is
# writable: root), with and without the read-ahead of neighbour tiles
# (TERRABOX_PREFETCH=0): the sum of the frames' tile loading time is what
# waiting for the disk costs.
#   usage: bench/bigdem.sh [BUILD_DIR]   (env: SIZES="32769 65537", POOL=1024, FRAMES=5, PATH_FRAMES=24, ROUNDS=3,
#                                          BIG_DIR=/var/tmp/terrabox-big: needs 2.2 N^2 bytes
#                                          for the TIFF and 6 N^2 for the pyramid)
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
build=${1:-$here/../build}
sizes=${SIZES:-32769 65537}
pool=${POOL:-1024}
frames=${FRAMES:-5}
path_frames=${PATH_FRAMES:-24}
rounds=${ROUNDS:-3}
dir=${BIG_DIR:-/var/tmp/terrabox-big}
[ -x /usr/bin/time ] || { echo "bigdem.sh: needs /usr/bin/time (GNU time)" >&2; exit 1; }
mkdir -p "$dir"
field() { python3 -c "import json, sys; j = json.loads(sys.stdin.read().strip().splitlines()[-1]); print(j['$1'])"; }
rss() { awk -F': ' '/Maximum resident/ {printf "%.0f", $2 / 1024}' "$1"; }
wall() { awk -F': ' '/Elapsed \(wall/ {print $2}' "$1"; }
echo "| N | step | wall | peak RSS MiB | figures |"
echo "|---|---|---:|---:|---|"
for n in $sizes; do
    tif=$dir/big_$n.tif pyr=$dir/big_$n.tbpyr
    if [ ! -f "$tif" ]; then
        /usr/bin/time -v "$build/bench/tb-bigdem" "$n" "$tif" > "$dir/gen.out" 2> "$dir/gen.err"
        echo "| $n | tb-bigdem (written) | $(wall "$dir/gen.err") | $(rss "$dir/gen.err") | $(tail -1 "$dir/gen.out" | sed 's/^.*int16, //') |"
    else
        echo "| $n | tb-bigdem | (reused $(du -h "$tif" | cut -f1) file) | | |"
    fi
    cat "$tif" > /dev/null # the read the build cannot beat, warm
    t0=$(date +%s.%N); cat "$tif" > /dev/null; t1=$(date +%s.%N)
    /usr/bin/time -v "$build/terrabox" pyramid --force -o "$pyr" "$tif" > "$dir/pyr.out" 2> "$dir/pyr.err"
    echo "| $n | pyramid build | $(wall "$dir/pyr.err") | $(rss "$dir/pyr.err") | $(sed -n 's/^built: //p' "$dir/pyr.out"); $(sed -n 's/^size: .*(\(.*\))/\1/p' "$dir/pyr.out"); reading the TIFF warm: $(awk -v a="$t0" -v b="$t1" 'BEGIN {printf "%.2f s", b - a}') |"
    # The low view: from over the south-west quarter towards the north-east, 6 km up.
    e=$(awk -v n="$n" 'BEGIN {printf "%d,%d,6000", (n - 1) * 30 * 0.2, (n - 1) * 30 * 0.15}')
    a=$(awk -v n="$n" 'BEGIN {printf "%d,%d,1500", (n - 1) * 30 * 0.4, (n - 1) * 30 * 0.4}')
    for v in default low; do
        cam=""
        [ $v = low ] && cam="--eye $e --at $a"
        # shellcheck disable=SC2086
        /usr/bin/time -v "$build/terrabox" render "$pyr" --tile-pool "$pool" --size 1600x900 --frames "$frames" $cam \
            --stats -o "$dir/big_${n}_$v.png" > "$dir/r.out" 2> "$dir/r.err"
        figs=$(python3 - "$dir/r.out" <<'EOF'
import json, sys
j = json.loads(open(sys.argv[1]).read().strip().splitlines()[-1])
print("frame %.1f ms (median of its frames; raycast %.1f), set-up mipmap %.0f ms, %d boxes, tiles needed %d, resident %d, "
      "device %.0f MiB (pool and mipmap), peak RSS %.0f MiB (--stats)" % (j["frame_ms"], j["raycast_ms"], j["mipmap_ms"],
      j["boxes"], j["tiles_needed"], j["tiles_resident"], j["dem_mib"], j["peak_rss_mib"]))
EOF
)
        echo "| $n | render $v view, pool $pool MiB | $(wall "$dir/r.err") | $(rss "$dir/r.err") | $figs |"
    done
    # shellcheck disable=SC2086
    if "$build/terrabox" render "$pyr" --tile-pool "$pool" --size 1600x900 --no-lod -q -o "$dir/x.png" 2> "$dir/x.err"; then
        echo "| $n | render default view --no-lod | | | rendered |"
    else
        echo "| $n | render default view --no-lod | | | refused: $(grep -o 'the frame needs.*' "$dir/x.err" | head -1) |"
    fi
    # The path: 5 km up, from a fifth of the way in towards the far corner.
    awk -v n="$n" 'BEGIN { x = (n - 1) * 30
        for (k = 0; k < 3; k++) { f = 0.2 + 0.15 * k
            printf "%d %d 5000 %d %d 1500 60\n", x * f, x * f, x * (f + 0.1), x * (f + 0.1) } }' > "$dir/fly.path"
    # Alternating rounds, each from a cold page cache where it can be had.
    : > "$dir/load1"; : > "$dir/load0"
    cold="warm page cache"
    for ((i = 1; i <= rounds; i++)); do
        for pf in 1 0; do
            if sync 2>/dev/null && echo 3 2>/dev/null > /proc/sys/vm/drop_caches; then cold="cold page cache"; fi
            TERRABOX_PREFETCH=$pf /usr/bin/time -v "$build/terrabox" render "$pyr" --tile-pool "$pool" --size 960x540 \
                --path "$dir/fly.path" --frames "$path_frames" --no-output --stats -q > "$dir/p$pf.out" 2> "$dir/p.err"
            python3 - "$dir/p$pf.out" >> "$dir/load$pf" <<'EOF'
import json, sys
rows = [json.loads(l) for l in open(sys.argv[1]) if l.startswith('{"frame"')]
print("%.1f %d %d %d %.1f" % (sum(r["tile_load_ms"] for r in rows), len(rows), sum(r["tiles_loaded"] for r in rows),
                              sum(r["tiles_prefetched"] for r in rows), sorted(r["frame_ms"] for r in rows)[len(rows) // 2]))
EOF
        done
    done
    for pf in 1 0; do
        all=$(awk '{printf "%s%.0f", (NR > 1 ? ", " : ""), $1}' "$dir/load$pf")
        figs=$(sort -g "$dir/load$pf" | awk -v all="$all" '{l[NR] = $0} END {split(l[int((NR + 1) / 2)], v, " ");
            printf "%d frames at 960x540: tile loading %.0f ms in all (median of %d rounds: %s), %d tiles loaded, %d read ahead; frame %.0f ms median",
                   v[2], v[1], NR, all, v[3], v[4], v[5]}')
        echo "| $n | path, read-ahead $([ $pf = 1 ] && echo on || echo off), $cold | | $(rss "$dir/p.err") | $figs |"
    done
    rm -f "$pyr" # 6 N^2 bytes; the TIFF stays for the next run
done
