#!/usr/bin/env bash
# Extra Debian packages for the benchmarks only (not needed to build, run or
# test terrabox): matplotlib draws bench/plot_pareto.py's figure; Embree 3
# (libembree-dev) is tb-embree's (bench/embree.c), which CMake builds only
# where it finds it.
set -euo pipefail
if [ "$(id -u)" -ne 0 ]; then
  exec sudo "$0" "$@"
fi
export DEBIAN_FRONTEND=noninteractive
missing=()
for p in python3-matplotlib libembree-dev; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q 'install ok installed' || missing+=("$p")
done
if [ "${#missing[@]}" -gt 0 ]; then
  apt-get update -qq
  apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi
