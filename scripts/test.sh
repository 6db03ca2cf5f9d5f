#!/usr/bin/env bash
# Builds terrabox and runs the whole test suite (ctest). Installs the Debian
# packages first when any is missing, so it works on a fresh clone.
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/install-deps.sh
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build build -j2
cd build && ctest --output-on-failure -j2
