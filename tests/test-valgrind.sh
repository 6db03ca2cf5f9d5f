#!/usr/bin/env bash
# The host side of a render under Valgrind's memcheck: a frame of method A
# (every stage: mipmap, split, scan, raster, ray cast) and the PNG, TIFF and
# steps outputs; zero errors and no definitely lost memory.
set -u
tb=${TERRABOX:?TERRABOX must name the binary}
if ! command -v valgrind >/dev/null; then
    echo "SKIP: valgrind not installed"
    exit 77
fi
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
valgrind --error-exitcode=9 --num-callers=50 --suppressions="$(dirname "$0")/valgrind-pocl.supp" --leak-check=full --errors-for-leak-kinds=definite --show-leak-kinds=definite \
    "$tb" render --size 32x18 -o "$tmp/a.png" --depth "$tmp/a.tif" --steps "$tmp/s.png" 2> "$tmp/vg.log"
rc=$?
grep -E "ERROR SUMMARY|definitely lost" "$tmp/vg.log"
[ "$rc" -eq 0 ] || { tail -40 "$tmp/vg.log"; exit 1; }
