#!/usr/bin/env bash
# Pyramid build of one big GeoTIFF through the TIFF window reader (issue 12):
# tb-bigdem writes an N x N int16 tiled GeoTIFF into a temporary folder,
# then ROUNDS times: cat of it (warm page cache: the floor any build that
# reads it pays) against `terrabox pyramid --force`, with its peak RSS
# (/usr/bin/time -v). Prints one line per round and the medians. The file
# takes 2 N^2 bytes (TMPDIR picks the disk; N = 32769 needs 2.1 GB, and the
# pyramid 1.4 times that again).
#   usage: bench/pyramid-tiff.sh [BUILD_DIR]   (env: N=4097, ROUNDS=3, DEFLATE=1 for --deflate)
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
build=${1:-$here/../build}
n=${N:-4097}
rounds=${ROUNDS:-3}
[ -x /usr/bin/time ] || { echo "pyramid-tiff.sh: needs /usr/bin/time (GNU time)" >&2; exit 1; }
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
export XDG_CACHE_HOME=$tmp/cache
now() { date +%s.%N; }
median() { sort -g | awk '{v[NR] = $1} END {print (NR % 2) ? v[(NR + 1) / 2] : (v[NR / 2] + v[NR / 2 + 1]) / 2}'; }
"$build/bench/tb-bigdem" "$n" "$tmp/big.tif" ${DEFLATE:+--deflate}
bytes=$(wc -c < "$tmp/big.tif")
cat "$tmp/big.tif" > /dev/null # warm the page cache
: > "$tmp/read"; : > "$tmp/build"; : > "$tmp/rate"; : > "$tmp/rss"
for ((i = 1; i <= rounds; i++)); do
    t0=$(now); cat "$tmp/big.tif" > /dev/null; t1=$(now)
    awk -v a="$t0" -v b="$t1" 'BEGIN {print b - a}' >> "$tmp/read"
    /usr/bin/time -v "$build/terrabox" pyramid --force -o "$tmp/big.tbpyr" "$tmp/big.tif" > "$tmp/out" 2> "$tmp/err"
    sed -n 's/^built: \([0-9.]*\) s, \([0-9.]*\) M samples\/s.*/\1/p' "$tmp/out" >> "$tmp/build"
    sed -n 's/^built: \([0-9.]*\) s, \([0-9.]*\) M samples\/s.*/\2/p' "$tmp/out" >> "$tmp/rate"
    sed -n 's/.*Maximum resident set size (kbytes): //p' "$tmp/err" >> "$tmp/rss"
    echo "round $i: read $(tail -1 "$tmp/read") s; $(grep '^built:' "$tmp/out"); peak RSS $(tail -1 "$tmp/rss") KiB"
done
grep -E '^(size|levels|tiles):' "$tmp/out"
r=$(median < "$tmp/read"); b=$(median < "$tmp/build"); m=$(median < "$tmp/rate"); k=$(median < "$tmp/rss")
awk -v r="$r" -v b="$b" -v m="$m" -v n="$bytes" -v k="$k" -v s="$n" 'BEGIN {
    printf "median: %d^2: read %.3f s (%.0f MB/s, %d bytes), build %.2f s (%.1f M samples/s), build / read %.1f, peak RSS %.0f MiB\n",
           s, r, n / r / 1e6, n, b, m, b / r, k / 1024 }'
