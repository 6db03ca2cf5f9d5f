#!/usr/bin/env bash
# Fuzzes every loader with libFuzzer (clang -fsanitize=fuzzer,address,undefined),
# seeded from the stored findings and the folders tests/fuzz/seeds.list names
# (in ../shared/data or the source tree; ctest replays the same seeds),
# SECONDS_EACH seconds per target (default 600), two targets at a time. New
# crashes land in build-fuzz/findings-<target>/; minimise one, fix the bug, and
# copy the input into tests/fuzz/corpus/<target>/ so that ctest replays it
# from then on.
#   usage: scripts/fuzz.sh [target ...]    (targets: tiff hgt png path pyramid gpx)
set -euo pipefail
cd "$(dirname "$0")/.."
secs=${SECONDS_EACH:-600}
data=${TERRABOX_DATA:-$PWD/../shared/data}
targets=("$@")
[ ${#targets[@]} -gt 0 ] || targets=(tiff hgt png path pyramid gpx)
out=build-fuzz
mkdir -p "$out"
# FUZZING_BUILD_MODE_UNSAFE_FOR_PRODUCTION: the pyramid reader skips its
# checksums, so mutations reach the checks behind them.
flags="-g -O1 -fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined -DFUZZING_BUILD_MODE_UNSAFE_FOR_PRODUCTION"
# Without GDAL: the fuzzers aim at terrabox's own readers (GDAL is fuzzed by
# its own project), and the link line below names no GDAL.
cmake -S . -B "$out/lib" -DCMAKE_C_COMPILER=clang -DCMAKE_BUILD_TYPE=Debug -DTERRABOX_TESTS=OFF -DTERRABOX_GDAL=OFF \
      -DCMAKE_C_FLAGS="$flags" >/dev/null
cmake --build "$out/lib" -j2 --target tbcore
libs=("$out/lib/libtbcore.a" -lOpenCL -ltiff -lpng -lm)
declare -A num=([tiff]=1 [hgt]=2 [png]=3 [path]=4 [pyramid]=5 [gpx]=6)
# The seed folders per target, from the list the ctest replay reads too.
declare -A seeds=()
while read -r t dirs; do
    [[ -z $t || $t == \#* ]] || seeds[$t]=$dirs
done < tests/fuzz/seeds.list
run() {
    local t=$1
    local bin=$out/fuzz-$t corpus=$out/corpus-$t
    # shellcheck disable=SC2086 # flags is several words, as CMAKE_C_FLAGS takes it above
    clang $flags -fsanitize=fuzzer -DCL_TARGET_OPENCL_VERSION=120 -Ihost/core -Ihost/data -Ihost/stages -Ihost/app \
          -DTB_FUZZ_TARGET="${num[$t]}" tests/fuzz/fuzz-load.c "${libs[@]}" -o "$bin"
    mkdir -p "$corpus" "$out/findings-$t"
    cp -n tests/fuzz/corpus/"$t"/* "$corpus"/ 2>/dev/null || true
    local names=(-name '*.tif' -o -name '*.tiff' -o -name '*.hgt' -o -name '*.png' -o -name '*.tbpyr')
    [ "$t" = path ] && names=(-name '*.path')
    [ "$t" = gpx ] && names=(-name '*.gpx')
    # shellcheck disable=SC2086 # the seed folders, one word each
    for s in ${seeds[$t]:-}; do
        local dir=$data/$s
        [[ $s == ./* ]] && dir=$s
        # Only seeds small enough to mutate quickly: under 4 MiB (replay.c's SEED_MAX).
        find "$dir" -type f -size -4194304c \( "${names[@]}" \) -exec cp -n {} "$corpus"/ \; 2>/dev/null || true
    done
    "$bin" "$corpus" -max_total_time="$secs" -max_len=1048576 -rss_limit_mb=4096 -malloc_limit_mb=2048 \
        -artifact_prefix="$out/findings-$t/" -print_final_stats=1 > "$out/fuzz-$t.log" 2>&1 || true
    echo "$t: $(grep -E 'stat::number_of_executed_units' "$out/fuzz-$t.log" | tail -1), \
findings $(find "$out/findings-$t" -type f | wc -l)"
}
for ((i = 0; i < ${#targets[@]}; i += 2)); do
    run "${targets[i]}" &
    [ $((i + 1)) -lt ${#targets[@]} ] && run "${targets[i + 1]}" &
    wait
done
