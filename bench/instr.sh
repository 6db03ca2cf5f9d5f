#!/usr/bin/env bash
# Instructions each kernel of one frame executes on PoCL, counted by
# valgrind's callgrind: deterministic where frame times on a shared machine
# are not, so that a change of a few percent in a kernel's work can be told
# apart from the noise. It counts work, not time (a load that misses the cache
# counts one), so a change is kept on both figures (bench/RESULTS.md).
# Valgrind has no AVX-512: on a CPU with it, PoCL under valgrind compiles for
# `haswell` and terrabox takes 8 lanes, so the counts are of that build, not
# of the 16-lane one the CPU runs natively; the line names the device and the
# lanes counted.
#
#   bench/instr.sh BUILD VIEW [render options...]
#
# VIEW is a name in bench/views.txt; the frame is 1600x900 at tau 16 unless
# the options say otherwise (--size, --tau, --no-lod, --method ...). Prints
# one line: the view, the options, the device and lanes, then each kernel's
# instructions in millions, largest first (the mipmap's, once per DEM, left
# out). PoCL runs with one thread, so that one process's counts are the whole
# frame's.
# Needs valgrind (scripts/install-deps.sh) and the benchmark DEM
# (derived/sierra_4096.tif in $TERRABOX_DATA, default ../shared/data).
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
if [ $# -lt 2 ]; then
    echo "usage: bench/instr.sh BUILD VIEW [render options...]" >&2
    exit 2
fi
build=$1 name=$2
shift 2
tb=$build/terrabox
data=${TERRABOX_DATA:-$here/../../shared/data}
dem=$data/derived/sierra_4096.tif
[ -x "$tb" ] || { echo "instr: $tb is not built" >&2; exit 1; }
[ -f "$dem" ] || { echo "instr: $dem not found (set TERRABOX_DATA)" >&2; exit 1; }
command -v valgrind > /dev/null || { echo "instr: valgrind is not installed (scripts/install-deps.sh)" >&2; exit 1; }
# shellcheck source=bench/views.sh
. "$here/views.sh"
[ -n "${view[$name]+x}" ] || { echo "instr: no view $name in bench/views.txt" >&2; exit 2; }
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
# shellcheck disable=SC2086
if ! POCL_MAX_PTHREAD_COUNT=1 valgrind --tool=callgrind --callgrind-out-file="$tmp/cg.out" \
    "$tb" render "$dem" $scale --size 1600x900 --tau 16 ${view[$name]} --device pthread --stats "$@" \
    > "$tmp/render.out" 2> "$tmp/render.err"; then
    echo "instr: the render failed:" >&2
    tail -5 "$tmp/render.err" >&2
    exit 1
fi
# callgrind_annotate's lines: "COUNT (PCT)  ???:_pocl_kernel_NAME_workgroup[_fast] [OBJECT]"
counts=$(callgrind_annotate "$tmp/cg.out" 2> /dev/null | awk '
    /_pocl_kernel_/ && !/_pocl_kernel_mip_/ {
        n = $1; gsub(",", "", n)
        k = $0; sub(/.*_pocl_kernel_/, "", k); sub(/_workgroup.*/, "", k)
        s[k] += n
    }
    END { for (k in s) printf "%s %.1f\n", k, s[k] / 1e6 }' | sort -k2 -rn | tr '\n' ' ')
lanes=$(sed -n 's/.*"lanes": \([0-9]*\).*/\1/p' "$tmp/render.out")
device=$(sed -n 's/.*"device": "\([^"]*\)".*/\1/p' "$tmp/render.out")
echo "$name${*:+ $*} ($device, $lanes lanes): $counts"
