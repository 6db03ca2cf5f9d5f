#!/usr/bin/env bash
# The heights' storage (issues 10 and 12): every view of bench/views.txt on
# sierra_4096, A with the default LOD and exact A, rendered with the heights
# in one buffer as 16-bit integers (the default), in one buffer as float32
# (`--heights float32`), and through the tile pool (`--tile-pool 1024`,
# 16-bit), in turn, ROUNDS rounds of FRAMES frames each. A round's figure is
# its median frame; the table gives the median over the rounds, the ratios
# to the default (so 1.3 means 30% slower), the tiles the pool's last frame
# read and the device bytes. Every render shades flat (`--shading flat`):
# the smooth look reads the heights in one buffer, so a pool renders flat,
# and the comparison must not charge in-core renders for smooth shading.
# The pool is warm after
# the first frame (a fixed camera loads nothing more), which is what the
# issue's "warm pool within 1.3x of in-core" measures.
#   usage: bench/tiles.sh [BUILD_DIR]   (env: TERRABOX_DATA, ROUNDS=3, FRAMES=5)
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
build=${1:-$here/../build}
data=${TERRABOX_DATA:-$here/../../shared/data}
dem=$data/derived/sierra_4096.tif
rounds=${ROUNDS:-3}
frames=${FRAMES:-5}
[ -f "$dem" ] || { echo "tiles.sh: $dem not found (set TERRABOX_DATA)" >&2; exit 1; }
# shellcheck source=bench/views.sh
. "$here/views.sh"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
median() { sort -g | awk '{v[NR] = $1} END {print (NR % 2) ? v[(NR + 1) / 2] : (v[NR / 2] + v[NR / 2 + 1]) / 2}'; }
field() { python3 -c "import json, sys; print(json.load(sys.stdin)['$1'])"; }
echo "| view | A | int16 frame ms | float32 frame ms | float32 / int16 | pool frame ms | pool / int16 | tiles read (last frame) | device MiB int16 | float32 | pool |"
echo "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|"
for v in "${view_names[@]}"; do
    for lod in "" "--no-lod"; do
        : > "$tmp/core"; : > "$tmp/float"; : > "$tmp/pool"
        for ((i = 1; i <= rounds; i++)); do
            for mode in core float pool; do
                extra=""
                [ $mode = pool ] && extra="--tile-pool 1024"
                [ $mode = float ] && extra="--heights float32"
                # shellcheck disable=SC2086
                "$build/terrabox" render "$dem" $scale ${view[$v]} $lod $extra --shading flat --frames "$frames" --stats \
                    > "$tmp/$mode.json"
                field frame_ms < "$tmp/$mode.json" >> "$tmp/$mode"
                echo "$v ${lod:-lod} $mode round $i: $(field frame_ms < "$tmp/$mode.json") ms" >&2
            done
        done
        c=$(median < "$tmp/core"); f=$(median < "$tmp/float"); p=$(median < "$tmp/pool")
        need=$(field tiles_needed < "$tmp/pool.json")
        mc=$(python3 -c "import json; j=json.load(open('$tmp/core.json')); print('%.1f' % (j['dem_mib'] + j['frame_mib']))")
        mf=$(python3 -c "import json; j=json.load(open('$tmp/float.json')); print('%.1f' % (j['dem_mib'] + j['frame_mib']))")
        mp=$(python3 -c "import json; j=json.load(open('$tmp/pool.json')); print('%.1f' % (j['dem_mib'] + j['frame_mib']))")
        awk -v v="$v" -v l="${lod:+exact}" -v c="$c" -v f="$f" -v p="$p" -v n="$need" -v mc="$mc" -v mf="$mf" -v mp="$mp" 'BEGIN {
            printf "| %s | %s | %.1f | %.1f | %.2f | %.1f | %.2f | %d | %s | %s | %s |\n", v, l == "" ? "default LOD" : l,
                   c, f, f / c, p, p / c, n, mc, mf, mp }'
    done
done
