#!/usr/bin/env bash
# The test suite and the paper's frames on another machine's OpenCL device
# (an NVIDIA GPU lent for a session): issue 5's "one prepared run".
#
#   scripts/device-suite.sh pack         here: a Release build, its shared
#                                        libraries and the DEMs the tests read,
#                                        all in .device/ (git-ignored)
#   scripts/device-suite.sh run OUTDIR   there, from the repository root with
#                                        .device/ beside it: the C tests on
#                                        the device, then A, B and C on the
#                                        paper's frames; log and summary in
#                                        OUTDIR
#
# The other machine needs nothing installed but its OpenCL driver: the
# binaries come built from here (x86-64, glibc >= Debian 12's), with the ICD
# loader, libtiff and libpng beside them. Where no ICD file names the
# driver, run writes one for libnvidia-opencl. TERRABOX_DEVICE picks the
# device (default: NVIDIA). The shell tests (cli, oclgrind, valgrind) need
# this machine's tools and stay here.
set -uo pipefail
cd "$(dirname "$0")/.."
pack=.device
tests=(reference dem mosaic pyramid tiff-window path geo sunpos fill image-io texture mipmap split raster raycast shade colour shadow ao methods tiles stiff lod portability frames)
# The DEMs the tests and the paper's frames read (../shared/data layout).
dems=(puget_sound/ps_height_1k.png osgearth/mt_everest_90m.tif pyhgtmap/N43E006.hgt pyhgtmap/N43E007.hgt derived/sierra_4096.tif)

do_pack() {
    set -e
    local data=${TERRABOX_DATA:-../shared/data}
    cmake -S . -B build-device -DCMAKE_BUILD_TYPE=Release >/dev/null
    cmake --build build-device -j2 >/dev/null
    rm -rf "$pack"
    mkdir -p "$pack/bin" "$pack/lib" "$pack/data"
    cp build-device/terrabox "$pack/bin/"
    for t in "${tests[@]}"; do cp "build-device/tests/test-$t" "$pack/bin/"; done
    # Every library the binaries load except the C runtime, which the other
    # machine has (and must keep its own of).
    ldd "$pack"/bin/* | awk '$3 ~ /^\// {print $3}' | sort -u | while read -r lib; do
        case $(basename "$lib") in
            libc.so*|libm.so*|libpthread.so*|libdl.so*|librt.so*|ld-linux*|libstdc++.so*|libgcc_s.so*) ;;
            *) cp -L "$lib" "$pack/lib/" ;;
        esac
    done
    for d in "${dems[@]}"; do
        if [ -f "$data/$d" ]; then
            mkdir -p "$pack/data/$(dirname "$d")"
            cp "$data/$d" "$pack/data/$d"
        else
            echo "SKIP: $data/$d not found; the tests that read it will skip there"
        fi
    done
    du -sh "$pack"
    echo "packed: carry .device (with the repository) and run: scripts/device-suite.sh run \$OUT"
}

# An ICD file for the NVIDIA driver when the loader has none to read.
find_icd() {
    if ls /etc/OpenCL/vendors/*.icd >/dev/null 2>&1; then return; fi
    local lib
    lib=$( (ldconfig -p 2>/dev/null | awk '/libnvidia-opencl.so/ {print $NF}';
            find /usr/local/nvidia /usr/lib /usr/lib64 -name 'libnvidia-opencl.so*' 2>/dev/null) | head -1)
    if [ -z "$lib" ]; then
        echo "no ICD file and no libnvidia-opencl found: this machine has no OpenCL driver to test"
        return 1
    fi
    mkdir -p /tmp/tb-icd
    echo "$lib" > /tmp/tb-icd/nvidia.icd
    export OCL_ICD_VENDORS=/tmp/tb-icd
    echo "ICD: $lib (written to /tmp/tb-icd/nvidia.icd)"
}

do_run() {
    local out=$1
    mkdir -p "$out"
    [ -d "$pack/bin" ] || { echo "$pack/bin missing: run 'scripts/device-suite.sh pack' here and carry .device"; exit 1; }
    export LD_LIBRARY_PATH="$PWD/$pack/lib${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}"
    export TERRABOX_DATA="$PWD/$pack/data" TERRABOX_DEVICE=${TERRABOX_DEVICE:-NVIDIA}
    local log="$out/device-suite.log" sum="$out/device-suite-summary.txt"
    : > "$log"
    {
        echo "== $(date -u +%FT%TZ) $(uname -srm)"
        command -v nvidia-smi >/dev/null && nvidia-smi --query-gpu=name,driver_version,memory.total --format=csv
        find_icd || exit 1
        "$pack/bin/terrabox" devices
    } 2>&1 | tee -a "$log"
    [ "${PIPESTATUS[0]}" -eq 0 ] || { echo "no usable OpenCL device" | tee "$sum"; exit 1; }
    {
        echo "device: $TERRABOX_DEVICE"
        for t in "${tests[@]}"; do
            local t0=$SECONDS
            echo "== test-$t" >> "$log"
            timeout 600 "$pack/bin/test-$t" >> "$log" 2>&1
            local rc=$? verdict
            case $rc in
                0) verdict=passed ;;
                77) verdict="skipped (it says why in the log)" ;; # e.g. portability with one device
                *) verdict="FAILED (exit $rc)" ;;
            esac
            echo "test-$t: $verdict in $((SECONDS - t0)) s"
        done
    } | tee "$sum"
    local fails
    fails=$(grep -c FAILED "$sum")
    echo "$fails of ${#tests[@]} tests failed" | tee -a "$sum"
    # The paper's setup (bench/views.sh): medians of 5 frames each.
    local dem="$pack/data/derived/sierra_4096.tif"
    if [ -f "$dem" ]; then
        # shellcheck source=bench/views.sh
        . bench/views.sh
        {
            echo "paper frames, sierra_4096 1600x900 tau 16, 5 frames each (frame_ms is the median):"
            for v in low ground high; do
                for m in boxes plain maxmip; do
                    # shellcheck disable=SC2086
                    echo "$v $m $("$pack/bin/terrabox" render "$dem" $scale ${view[$v]} --size 1600x900 --tau 16 \
                        --method "$m" --frames 5 --stats 2>&1 | tail -1)"
                done
            done
        } | tee -a "$sum"
    fi
    [ "$fails" -eq 0 ]
}

case ${1:-} in
    pack) do_pack ;;
    run) [ $# -eq 2 ] || { echo "usage: $0 run OUTDIR"; exit 2; }; do_run "$2" ;;
    *) sed -n '2,19p' "$0"; exit 2 ;;
esac
