#!/usr/bin/env bash
# Builds terrabox and runs the whole test suite (ctest) twice: the Release
# build, then an AddressSanitizer + UndefinedBehaviorSanitizer build of the
# same suite (host-side memory errors and undefined behaviour; the kernels
# are checked by the Oclgrind test). Installs what is missing first (Debian
# packages, Intel's OpenCL runtime), so it works on a fresh clone.
#
# Each pass must run whole: scripts/ctest-audit.py prints which devices its
# tests ran on and fails the pass when any test skipped (TERRABOX_ALLOW_SKIPS=1
# accepts skips, for a machine without ../shared/data; CI never sets it).
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/install-deps.sh

run_pass() { # build-dir name ctest-args...
  local dir=$1 name=$2
  shift 2
  local rc=0
  (cd "$dir" && ctest --output-on-failure -j2 --test-output-size-passed 4000000 --test-output-size-failed 4000000 \
                --output-junit ctest-report.xml "$@") || rc=$?
  python3 scripts/ctest-audit.py "$name" "$dir/ctest-report.xml" || rc=1
  return $rc
}

cmake -S . -B build -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build build -j2
status=0
run_pass build release || status=1
# Oclgrind and Valgrind run the program under their own runtimes, which
# ASan's cannot share: those two run in the Release pass only. -O1, as
# AddressSanitizer's documentation advises: at -O0 the tests' brute-force
# references made this pass take 659 s of ctest instead of 345 s (2 cores,
# 2026-12-16), for the same checks.
#
# The ASan build is also the build without GDAL (TERRABOX_GDAL=OFF): the
# Release pass tests the GDAL loader, this one that the product and its
# suite stand without it, and that GDAL-only formats say so.
cmake -S . -B build-asan -DCMAKE_BUILD_TYPE=Debug -DTERRABOX_GDAL=OFF \
      -DCMAKE_C_FLAGS="-O1 -fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined" >/dev/null
cmake --build build-asan -j2
# The -basic and -intel repeats of the kernel tests run the same host code as
# their pthread runs, only on another OpenCL driver, so they tell ASan nothing
# more: the Release pass runs them. Leaving them out here saves about 2 + 4
# of the suite's minutes (CI took 1070 s with the -intel repeats in, 2 cores,
# 2026-12-16). shade-basic and shade-intel stay, so that this pass too runs
# on all three implementations.
run_pass build-asan asan -E '^(oclgrind|valgrind|(kcache|lanes|mipmap|split|raster|raycast|colour|shadow|ao|methods|stiff|lod|tiles)-(basic|intel))$' ||
    status=1
exit $status
