#!/usr/bin/env bash
# The paper's setup: derived/sierra_4096.tif (4096^2, 16-bit), 1600x900,
# tau = 16, A (boxes) against B (plain) on the same frame, for three cameras:
# low (5 km, above every peak, looking across the range to the horizon),
# ground (about 430 m above the ground below it, looking along the range: the paper's
# game-like view) and high (160 km, oblique, the whole DEM).
# Each round renders A then B in turn (FRAMES frames each, median taken by
# terrabox); the table reports the median over ROUNDS rounds and the A:B ratio
# of the medians, both measured in this one run.
#   usage: bench/paper.sh [BUILD_DIR]    (env: ROUNDS=5 FRAMES=3 TERRABOX_DATA=...
#                                          DEVICE=N|NAME, as --device takes it)
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
build=${1:-$here/../build}
tb=$build/terrabox
data=${TERRABOX_DATA:-$here/../../shared/data}
dem=$data/derived/sierra_4096.tif
rounds=${ROUNDS:-5}
frames=${FRAMES:-3}
device=()
declare -A ms # per method, the view's median frame ms
[ -n "${DEVICE:-}" ] && device=(--device "$DEVICE")
[ -x "$tb" ] || { echo "bench: $tb not built" >&2; exit 1; }
[ -f "$dem" ] || { echo "bench: $dem not found (set TERRABOX_DATA)" >&2; exit 1; }

# shellcheck source=bench/views.sh
. "$here/views.sh"

field() { grep -o "\"$2\": [^,}]*" <<<"$1" | head -1 | sed 's/.*: //; s/"//g'; }
median() { sort -g | awk '{v[NR]=$1} END {print (NR%2 ? v[(NR+1)/2] : (v[NR/2]+v[NR/2+1])/2)}'; }

# The device the renders use, from a small render's stats.
probe=$("$tb" render --size 64x36 --frames 1 --stats "${device[@]}" -o /tmp/tb_bench_probe.png)
rm -f /tmp/tb_bench_probe.png
echo "# $(date -u +%Y-%m-%d) $(uname -n), device $(field "$probe" device), driver $(field "$probe" driver)"
echo "# rounds $rounds x frames $frames; command: $tb render $dem $scale --size 1600x900 --tau 16 <view> --frames $frames --stats --method boxes|plain"
printf '%-6s %-6s %10s %9s %9s %9s %7s %10s %9s\n' view method frame_ms split_ms raster_ms cast_ms boxes steps_mean steps_max
for v in low ground high; do
    for m in boxes plain; do : > "/tmp/tb_bench_${v}_${m}"; done
    for _ in $(seq "$rounds"); do
        for m in boxes plain; do
            # shellcheck disable=SC2086 # scale and the view are option words
            "$tb" render "$dem" $scale --size 1600x900 --tau 16 ${view[$v]} --frames "$frames" --stats --method $m \
                "${device[@]}" >> "/tmp/tb_bench_${v}_${m}"
        done
    done
    for m in boxes plain; do
        f=/tmp/tb_bench_${v}_${m}
        med() { while read -r l; do field "$l" "$1"; done < "$f" | median; }
        last=$(tail -1 "$f")
        printf '%-6s %-6s %10.1f %9.2f %9.2f %9.1f %7s %10s %9s\n' "$v" "$m" "$(med frame_ms)" "$(med split_ms)" \
            "$(med raster_ms)" "$(med raycast_ms)" "$(field "$last" boxes)" "$(field "$last" steps_mean)" \
            "$(field "$last" steps_max)"
        ms[$m]=$(med frame_ms)
    done
    awk -v a="${ms[boxes]}" -v b="${ms[plain]}" -v v="$v" 'BEGIN {printf "%-6s A:B speed-up %.1fx\n", v, b / a}'
    rm -f "/tmp/tb_bench_${v}_"*
done
