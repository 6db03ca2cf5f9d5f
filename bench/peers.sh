#!/usr/bin/env bash
# terrabox against the renderer a CPU user would pick instead: for every view
# of bench/views.txt, A (default LOD), exact A (--no-lod), B and C, and Embree 3
# (bench/tb-embree: 16-ray packets, and single rays), round by round in one
# run, on PoCL and on Intel's OpenCL runtime where scripts/intel-opencl.sh
# installed it. Reports median frame times, each one's ratio to Embree's
# packets measured in the same run, steps per ray, set-up (terrabox: the
# mipmap's device time; Embree: the BVH build), device memory, and the error
# against exact A (tb-depthcmp: `bad` is the fraction of pixels with the wrong
# hit/miss or a relative depth error above 1e-3).
#   usage: bench/peers.sh [BUILD_DIR]   (env: ROUNDS=3 FRAMES=3 TERRABOX_DATA=...
#                                        IMPLS="pocl intel" RAW=bench/peers.log
#                                        VIEWS_FILE=bench/views.txt
#                                        RENDERERS="A,exact A,B,C,Embree,Embree 1-ray")
# Writes the table to stdout and every measurement, one JSON object a line,
# to RAW. VIEWS_FILE takes the cameras from another file of views.txt's
# format (bench/randviews.py writes one); RENDERERS renders only those named.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
build=${1:-$here/../build}
tb=$build/terrabox
eb=$build/bench/tb-embree
cmp=$build/bench/tb-depthcmp
data=${TERRABOX_DATA:-$here/../../shared/data}
dem=$data/derived/sierra_4096.tif
rounds=${ROUNDS:-3}
frames=${FRAMES:-3}
raw=${RAW:-$here/peers.log}
for x in "$tb" "$eb" "$cmp"; do
    [ -x "$x" ] || { echo "peers: $x is not built (tb-embree needs Embree 3: scripts/install-bench-deps.sh)" >&2; exit 1; }
done
[ -f "$dem" ] || { echo "peers: $dem not found (set TERRABOX_DATA)" >&2; exit 1; }
[ -z "${VIEWS_FILE:-}" ] || TB_VIEWS_FILE=$VIEWS_FILE
# shellcheck source=bench/views.sh
. "$here/views.sh"
IFS=, read -r -a renderers <<< "${RENDERERS:-A,exact A,B,C,Embree,Embree 1-ray}"
wants() { local r; for r in "${renderers[@]}"; do [ "$r" = "$1" ] && return 0; done; return 1; }
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

# Implementations: PoCL's pthread device; Intel's runtime through its ICD
# directory, where installed.
impls=${IMPLS:-pocl intel}
intel_vendors=$("$here/../scripts/intel-opencl.sh" vendors)
: > "$raw"
record() { # impl view renderer json
    printf '{"impl": "%s", "view": "%s", "renderer": "%s", "run": %s}\n' "$1" "$2" "$3" "$4" >> "$raw"
}
for impl in $impls; do
    case $impl in
        pocl) env_=(env); dev=(--device pthread) ;;
        intel)
            if [ ! -f "$intel_vendors/zz-intel-cpu.icd" ]; then
                echo "peers: Intel's OpenCL runtime is not installed (scripts/intel-opencl.sh install); skipped" >&2
                continue
            fi
            env_=(env OCL_ICD_VENDORS="$intel_vendors"); dev=(--device Intel) ;;
        *) echo "peers: unknown implementation $impl (pocl, intel)" >&2; exit 2 ;;
    esac
    for v in "${view_names[@]}"; do
        # shellcheck disable=SC2086
        set -- "$dem" $scale --size 1600x900 --tau 16 ${view[$v]}
        # tb-embree's camera: the same options (it reads --view names from views.txt only)
        # shellcheck disable=SC2206
        cam=(--dem "$dem" $scale ${view[$v]})
        "${env_[@]}" "$tb" render "$@" "${dev[@]}" --no-lod --depth "$tmp/exact.tif" --stats > /dev/null
        "${env_[@]}" "$tb" render "$@" "${dev[@]}" --depth "$tmp/lod.tif" --stats > /dev/null
        record "$impl" "$v" "A error" "$("$cmp" "$tmp/lod.tif" "$tmp/exact.tif")"
        record "$impl" "$v" "Embree error" \
            "$("$eb" "${cam[@]}" --frames 1 --builds 1 --ref "$tmp/exact.tif" --json)"
        for r in $(seq "$rounds"); do
            for m in "A:--method boxes" "exact A:--method boxes --no-lod" "B:--method plain" "C:--method maxmip"; do
                wants "${m%%:*}" || continue
                # shellcheck disable=SC2086
                record "$impl" "$v" "${m%%:*}" \
                    "$("${env_[@]}" "$tb" render "$@" "${dev[@]}" ${m#*:} --frames "$frames" --stats)"
            done
            if wants Embree; then
                record "$impl" "$v" "Embree" "$("$eb" "${cam[@]}" --frames "$frames" --builds 1 --json)"
            fi
            if wants "Embree 1-ray"; then
                record "$impl" "$v" "Embree 1-ray" "$("$eb" "${cam[@]}" --frames "$frames" --builds 1 --single --json)"
            fi
        done
        echo "peers: $impl $v done" >&2
    done
done
python3 "$here/peers_table.py" "$raw"
