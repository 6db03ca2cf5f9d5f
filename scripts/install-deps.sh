#!/usr/bin/env bash
# Installs what terrabox needs to build, run and test on Debian 12; safe to
# run again. Works as root (no sudo needed) and as a user with sudo, which it
# uses for apt-get alone: Intel's OpenCL runtime goes into the invoking user's
# cache, owned by that user.
#
# 1. Debian packages (apt-get, as root).
# 2. Intel's OpenCL runtime for CPUs, a second OpenCL implementation beside
#    PoCL for the test suite (its own compiler, so the portability test
#    compares two compilers): scripts/intel-opencl.sh install.
set -euo pipefail
cd "$(dirname "$0")/.."
if [ "$(id -u)" -eq 0 ]; then
  as_root=()
elif command -v sudo >/dev/null; then
  as_root=(sudo)
else
  echo "install-deps: not root and no sudo: run it as root to install the Debian packages" >&2
  exit 1
fi
pkgs=(
  build-essential cmake pkg-config
  ocl-icd-opencl-dev opencl-headers opencl-c-headers clinfo   # ICD loader + headers
  pocl-opencl-icd                                             # the CPU device
  oclgrind valgrind                                           # kernel and host memory checks (tests)
  libtiff-dev libpng-dev                                      # DEM and image I/O
  libgdal-dev gdal-bin                                        # the optional GDAL loader; gdalbuildvrt (tests)
  parallel                                                    # GNU parallel: the --frame-range test
  python3 python3-venv                                        # pip, for Intel's OpenCL runtime (PyPI)
)
missing=()
for p in "${pkgs[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q 'install ok installed' || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  "${as_root[@]}" env DEBIAN_FRONTEND=noninteractive apt-get update -qq
  "${as_root[@]}" env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi
./scripts/intel-opencl.sh install
