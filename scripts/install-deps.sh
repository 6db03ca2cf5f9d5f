#!/usr/bin/env bash
# Installs the Debian 12 packages terrabox needs to build, run and test.
# Run as root or through sudo; safe to run again.
set -euo pipefail
if [ "$(id -u)" -ne 0 ]; then
  exec sudo "$0" "$@"
fi
export DEBIAN_FRONTEND=noninteractive
pkgs=(
  build-essential cmake pkg-config
  ocl-icd-opencl-dev opencl-headers opencl-c-headers clinfo   # ICD loader + headers
  pocl-opencl-icd                                             # the CPU device
  oclgrind valgrind                                           # kernel and host memory checks (tests)
  libtiff-dev libpng-dev                                      # DEM and image I/O
)
missing=()
for p in "${pkgs[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q 'install ok installed' || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  apt-get update -qq
  apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi
