#!/usr/bin/env bash
# The host side of a render under Valgrind's memcheck: a frame of method A
# (every stage: mipmap, split, scan, raster, ray cast; shade with a ramp file
# and water) and the PNG, TIFF and
# steps outputs; zero errors and no definitely lost memory. Then the GDAL
# loader's test files, where the build has GDAL.
set -u
tb=${TERRABOX:?TERRABOX must name the binary}
if ! command -v valgrind >/dev/null; then
    echo "SKIP: valgrind not installed"
    exit 77
fi
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
printf '# a ramp\n0%% 0 0 255\n50%%, 0, 255, 0\n100%% 255 0 0 255\nnv 255 0 255\n' >"$tmp/r.ramp"
args=(render --size 32x18 -o "$tmp/a.png" --depth "$tmp/a.tif" --steps "$tmp/s.png" --color-ramp "$tmp/r.ramp"
      --water-level 100)
# PoCL compiles for the CPU it sees, and Valgrind (no AVX-512) shows it
# another one on CPUs that have AVX-512: then every kernel is compiled under
# Valgrind, LLVM at memcheck's speed, which on a cold cache ran past this
# test's 900 s. So both runs below use PoCL's SSE2 kernel library, which every
# x86-64 CPU and Valgrind run: the first, natively, fills PoCL's kernel cache,
# the second finds its kernels there and Valgrind checks the host alone.
case $(uname -m) in
    x86_64) export POCL_KERNELLIB_NAME=sse2 ;;
esac
"$tb" "${args[@]}" >/dev/null || { echo "the render fails without Valgrind"; exit 1; }
valgrind --error-exitcode=9 --num-callers=50 --suppressions="$(dirname "$0")/valgrind-pocl.supp" --leak-check=full --errors-for-leak-kinds=definite --show-leak-kinds=definite \
    "$tb" "${args[@]}" 2> "$tmp/vg.log"
rc=$?
grep -E "ERROR SUMMARY|definitely lost" "$tmp/vg.log"
[ "$rc" -eq 0 ] || { tail -40 "$tmp/vg.log"; exit 1; }
# The GDAL loader, where built (TB_TEST_GDAL names test-gdal): its
# hand-made rasters, every read path of host/data/dem_gdal.c.
if [ -n "${TB_TEST_GDAL:-}" ]; then
    valgrind --error-exitcode=9 --num-callers=50 --leak-check=full --errors-for-leak-kinds=definite \
        --show-leak-kinds=definite "$TB_TEST_GDAL" --synthetic > "$tmp/vg-gdal.log" 2>&1
    rc=$?
    grep -E "ERROR SUMMARY|definitely lost" "$tmp/vg-gdal.log"
    [ "$rc" -eq 0 ] || { tail -40 "$tmp/vg-gdal.log"; exit 1; }
fi
