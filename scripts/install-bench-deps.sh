#!/usr/bin/env bash
# Extra Debian packages for the benchmarks only (not needed to build, run or
# test terrabox): matplotlib draws bench/plot_pareto.py's figure.
set -euo pipefail
if [ "$(id -u)" -ne 0 ]; then
  exec sudo "$0" "$@"
fi
export DEBIAN_FRONTEND=noninteractive
if ! dpkg-query -W -f='${Status}' python3-matplotlib 2>/dev/null | grep -q 'install ok installed'; then
  apt-get update -qq
  apt-get install -y -qq --no-install-recommends python3-matplotlib
fi
