#!/usr/bin/env bash
# Pyramid build throughput against the time to read its source (issue 12):
# `terrabox pyramid --force` of the 36 California SRTM tiles (10801 x 4801),
# ROUNDS times, against reading the same files (cat to /dev/null, warm page
# cache: the floor any build that reads them pays). Prints one line per run
# and the medians.
#   usage: bench/pyramid.sh [BUILD_DIR]   (env: TERRABOX_DATA, ROUNDS=3)
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
build=${1:-$here/../build}
data=${TERRABOX_DATA:-$here/../../shared/data}
src=$data/srtm3_california
rounds=${ROUNDS:-3}
[ -d "$src" ] || { echo "pyramid.sh: $src not found (set TERRABOX_DATA)" >&2; exit 1; }
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
now() { date +%s.%N; }
median() { sort -g | awk '{v[NR] = $1} END {print (NR % 2) ? v[(NR + 1) / 2] : (v[NR / 2] + v[NR / 2 + 1]) / 2}'; }
bytes=$(cat "$src"/*.hgt | wc -c)
cat "$src"/*.hgt > /dev/null # warm the page cache
: > "$tmp/read" ; : > "$tmp/build"; : > "$tmp/rate"
for ((i = 1; i <= rounds; i++)); do
    t0=$(now); cat "$src"/*.hgt > /dev/null; t1=$(now)
    awk -v a="$t0" -v b="$t1" 'BEGIN {print b - a}' >> "$tmp/read"
    out=$("$build/terrabox" pyramid --force -o "$tmp/ca.tbpyr" "$src")
    echo "$out" | sed -n 's/^built: \([0-9.]*\) s, \([0-9.]*\) M samples\/s.*/\1/p' >> "$tmp/build"
    echo "$out" | sed -n 's/^built: \([0-9.]*\) s, \([0-9.]*\) M samples\/s.*/\2/p' >> "$tmp/rate"
    echo "round $i: read $(tail -1 "$tmp/read") s; $(echo "$out" | grep '^built:')"
done
echo "$out" | grep -E '^(size|levels|tiles):'
r=$(median < "$tmp/read"); b=$(median < "$tmp/build"); m=$(median < "$tmp/rate")
awk -v r="$r" -v b="$b" -v m="$m" -v n="$bytes" 'BEGIN {
    printf "median: read %.3f s (%.0f MB/s, %d bytes), build %.2f s (%.1f M samples/s), build / read %.1f\n",
           r, n / r / 1e6, n, b, m, b / r }'
