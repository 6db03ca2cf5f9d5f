#!/usr/bin/env bash
# Builds terrabox and runs the whole test suite (ctest) twice: the Release
# build, then an AddressSanitizer + UndefinedBehaviorSanitizer build of the
# same suite (host-side memory errors and undefined behaviour; the kernels
# are checked by the Oclgrind test). Installs the Debian packages first when
# any is missing, so it works on a fresh clone.
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/install-deps.sh
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build build -j2
(cd build && ctest --output-on-failure -j2)
# Oclgrind and Valgrind run the program under their own runtimes, which
# ASan's cannot share: those two run in the Release pass only.
cmake -S . -B build-asan -DCMAKE_BUILD_TYPE=Debug \
      -DCMAKE_C_FLAGS="-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined" >/dev/null
cmake --build build-asan -j2
(cd build-asan && ctest --output-on-failure -j2 -E '^(oclgrind|valgrind)$')
