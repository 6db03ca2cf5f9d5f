#!/usr/bin/env bash
# bench/'s tools that otherwise run only in bench/run-all.sh or by hand, once
# each on a small image: tb-table1 (fps against tau), tb-fig8 (the steps
# image), tb-pareto (error against time), tb-steps (where the steps go),
# bench/lodcut.py (the LOD against the level-0 cast) and bench/instr.sh
# (instruction counts), tb-height and randviews.py --ground (ground cameras),
# and peers_table.py's summary. Each must finish and write what it promises,
# so that a change to the renderer's interface cannot
# leave one broken until the next run-all (as tb-micro once was). Times are
# not checked: speed is measured in bench/, not asserted here.
# Needs the benchmark DEM (derived/sierra_4096.tif in $TERRABOX_DATA); skips
# (77) without it. env: TABLE1 FIG8 PARETO STEPS (the binaries), TB_BUILD (the
# build folder holding terrabox), TERRABOX_DATA or
# TB_DEFAULT_DATA (CMake's default).
set -euo pipefail
data=${TERRABOX_DATA:-${TB_DEFAULT_DATA:-$(dirname "$0")/../../shared/data}}
dem=$data/derived/sierra_4096.tif
if [ ! -f "$dem" ]; then
    echo "SKIP: $dem not found (set TERRABOX_DATA to the shared data folder)"
    exit 77
fi
tmp=$(mktemp -d "${TMPDIR:-/tmp}/bench-tools.XXXXXX")
trap 'rm -rf "$tmp"' EXIT
fail=0
run() { # name binary args...
    local name=$1
    shift
    local rc=0
    "$@" --dem "$dem" --size 160x90 --rounds 1 --frames 1 --out "$tmp/$name" > "$tmp/$name.out" 2>&1 || rc=$?
    if [ $rc -ne 0 ]; then
        echo "FAIL: $name exited with $rc:"
        cat "$tmp/$name.out"
        fail=1
    fi
    return $rc
}
rows() { # file: its data lines (not comments, not the header)
    grep -v '^#' "$1" | tail -n +2 | wc -l
}
if run table1 "$TABLE1"; then
    # one row per tau from 4 to 4096
    n=$(rows "$tmp/table1_low.csv")
    if [ "$n" -eq 11 ]; then echo "table1: 11 rows"; else echo "FAIL: table1 wrote $n rows, want 11"; fail=1; fi
fi
if run fig8 "$FIG8"; then
    if [ -s "$tmp/fig8_low.png" ]; then echo "fig8: the steps image written"; else echo "FAIL: fig8 wrote no image"; fail=1; fi
fi
if run pareto "$PARETO"; then
    # every setting measured, and at least one on the front
    n=$(rows "$tmp/pareto_low.csv")
    front=$(grep -v '^#' "$tmp/pareto_low.csv" | tail -n +2 | awk -F, '$NF == 1' | wc -l)
    # and A's settings with the command line's cut (column 6, lod_exact_below), the default among them
    cut=$(grep -v '^#' "$tmp/pareto_low.csv" | awk -F, '$1 == "boxes" && $6 > 0' | wc -l)
    default=$(grep -v '^#' "$tmp/pareto_low.csv" | awk -F, '$1 == "boxes" && $2 == 16 && $3 == 4 && $6 > 0' | wc -l)
    if [ "$n" -ge 10 ] && [ "$front" -ge 1 ] && [ "$cut" -ge 35 ] && [ "$default" -eq 1 ]; then
        echo "pareto: $n settings, $front on the front, $cut with the cut"
    else echo "FAIL: pareto wrote $n settings ($front on the front, $cut with the cut, $default default)"; fail=1; fi
fi
# bench/lodcut.py: a table row per view (views.txt's four and one random)
if out=$(TERRABOX_DATA=$data VIEWS=1 ROUNDS=1 FRAMES=1 SIZE=160x90 python3 "$(dirname "$0")/../bench/lodcut.py" \
    "$TB_BUILD" 2> "$tmp/lodcut.err"); then
    echo "$out" > "$tmp/lodcut.md"
    n=$(echo "$out" | grep -c '^| [a-z]' || true)
    if [ "$n" -eq 6 ]; then echo "lodcut: $((n - 1)) views"; else echo "FAIL: lodcut printed $n rows: $out"; fail=1; fi
else
    echo "FAIL: lodcut failed: $(cat "$tmp/lodcut.err")"
    fail=1
fi
# terrabox render --steps FILE.tif, the counts themselves, read back by
# tb-steps: the mean and the longest walk that --stats sums from the same
# buffer, and a lane use no walk can beat (every group at least as long as
# its longest ray: efficiency at most 1)
if "$TB_BUILD/terrabox" render "$dem" --size 160x90 --steps "$tmp/steps.tif" --stats > "$tmp/steps.json" \
    2> "$tmp/steps.err" && out=$("$STEPS" "$tmp/steps.tif" 2>&1); then
    want=$(sed -n 's/.*"steps_mean": \([0-9.]*\), "steps_max": \([0-9]*\).*/\1 \2/p' "$tmp/steps.json")
    got=$(echo "$out" | sed -n 's/.*"steps_mean": \([0-9.]*\),.*"steps_max": \([0-9]*\),.*"lane_efficiency": \([0-9.]*\).*/\1 \2 \3/p')
    if [ -n "$want" ] && [ -n "$got" ] && awk -v w="$want" -v g="$got" 'BEGIN { split(w, a, " "); split(g, b, " ");
        exit !(b[1] - a[1] < 0.0006 && a[1] - b[1] < 0.0006 && a[2] == b[2] && a[2] > 0 && b[3] > 0 && b[3] <= 1) }'; then
        echo "steps: tb-steps reads the counts --stats sums ($got)"
    else
        echo "FAIL: tb-steps read $got from the counts, --stats said $want: $out"
        fail=1
    fi
else
    echo "FAIL: render --steps FILE.tif or tb-steps failed: $(cat "$tmp/steps.err") $out"
    fail=1
fi
# tb-steps' pricing of idle-lane fills, by identities of the same counts:
# work-items of one row are today's groups (own rows = lane iterations);
# the own rows never take more; a cap at the longest walk defers nothing
# and leaves the first pass today's; a cap of 0 defers every walking ray,
# whose steps all go to the second pass.
field() { echo "$1" | sed -n "s/.*\"$2\": \([0-9.]*\).*/\1/p"; }
if r1=$("$STEPS" "$tmp/steps.tif" --lanes 4 --rows 1 --cap 0 2>&1) &&
   r64=$("$STEPS" "$tmp/steps.tif" --lanes 4 --cap "$(field "$out" steps_max)" 2>&1); then
    it=$(field "$r1" lane_iterations)
    if [ -n "$it" ] && [ "$(field "$r1" own_rows_iterations)" = "$it" ] && [ "$(field "$r1" cap_pass1)" = 0 ] &&
       [ "$(field "$r1" cap_deferred)" = "$(field "$r1" walking)" ] &&
       awk -v a="$(field "$r1" cap_pass2_ideal)" -v t="$(field "$r1" steps_total)" 'BEGIN { exit !(a > 0 && a * 4 - t < 0.5 && t - a * 4 < 0.5) }' &&
       awk -v o="$(field "$r64" own_rows_iterations)" -v i="$(field "$r64" lane_iterations)" 'BEGIN { exit !(o > 0 && o <= i) }' &&
       [ "$(field "$r64" cap_pass1)" = "$(field "$r64" lane_iterations)" ] && [ "$(field "$r64" cap_deferred)" = 0 ]; then
        echo "steps: own rows and the cap price the same counts ($it iterations of 4 lanes)"
    else
        echo "FAIL: tb-steps' own rows or cap broke an identity: $r1 / $r64"
        fail=1
    fi
else
    echo "FAIL: tb-steps --rows/--cap failed: $r1 $r64"
    fail=1
fi
# bench/randviews.py: a views file that bench/views.sh reads in place of
# views.txt (run-all's views not tuned for), with the camera lodcut drew above
# from the same seed (7, its default) and bench/RESULTS.md lists, whose views
# render
bench=$(dirname "$0")/../bench
python3 "$bench/randviews.py" 7 3 > "$tmp/views.txt"
if ! out=$(TB_VIEWS_FILE=$tmp/views.txt bash -c '. "$1/views.sh" && echo "${#view_names[@]} ${view_names[2]} $scale" &&
    echo "${view[random-0]}"' _ "$bench" 2>&1); then
    echo "FAIL: bench/views.sh cannot read randviews.py's file: $out"
    fail=1
elif [ "$(echo "$out" | head -1)" != "3 random-2 --sx 73.4 --sy 92.6 --sz 1" ]; then
    echo "FAIL: bench/views.sh read randviews.py's file as: $out"
    fail=1
elif [ "$(echo "$out" | tail -1)" != "--eye 104197,71289,3500 --at 191640,114083,-19353 --fov 60" ] ||
    ! grep -qF -- "| random 0 | \`$(echo "$out" | tail -1)\` |" "$tmp/lodcut.md" 2> /dev/null; then
    echo "FAIL: randviews.py's random-0 of seed 7 is not lodcut's random 0 of bench/RESULTS.md ($(echo "$out" | tail -1))"
    fail=1
else
    # shellcheck disable=SC2046
    if "$TB_BUILD/terrabox" render "$dem" $(sed -n 's/^scale //p' "$tmp/views.txt") \
        $(sed -n 's/^random-1 //p' "$tmp/views.txt") --size 160x90 --stats > /dev/null 2> "$tmp/rv.err"; then
        echo "randviews: 3 views, as views.sh reads them and lodcut draws them"
    else
        echo "FAIL: randviews.py's random-1 does not render: $(cat "$tmp/rv.err")"
        fail=1
    fi
fi
# bench/tb-height (randviews.py --ground's ground) against the exact ray
# cast: straight down from 10 km through a point, the one pixel's depth is
# 10 km less the surface there (the depth TIFF is terrabox's own: one deflate
# strip, read with zlib). Then a ground camera of seed 17, as run-all draws
# them, 50 to 600 m above the surface under it.
depth1() { # x y: the surface's height under (x, y) from a 1x1 exact render
    "$TB_BUILD/terrabox" render "$dem" --sx 73.4 --sy 92.6 --sz 1 --eye "$1,$2,10000" --at "$1,$2,0" --up 0,1,0 \
        --size 1x1 --fov 1 --no-lod --depth "$tmp/one.tif" -q &&
        python3 -c '
import struct, sys, zlib
b = open(sys.argv[1], "rb").read()
off = struct.unpack("<I", b[4:8])[0]
tags = {}
for i in range(struct.unpack("<H", b[off:off + 2])[0]):
    t, ty, c, v = struct.unpack("<HHII", b[off + 2 + 12 * i:off + 14 + 12 * i])
    tags[t] = v if ty == 4 else v & 0xffff
assert tags[259] == 8 and tags.get(317, 1) == 1, "not one deflate strip without a predictor"
print("%.3f" % (10000 - struct.unpack("<f", zlib.decompress(b[tags[273]:tags[273] + tags[279]]))[0]))' "$tmp/one.tif"
}
hb=$TB_BUILD/bench/tb-height
if ! got=$("$hb" "$dem" --sx 73.4 --sy 92.6 --sz 1 155716.3,294275.7 30000.5,200000.25 250123.4,41234.8 -5,3 2>&1); then
    echo "FAIL: tb-height failed: $got"
    fail=1
else
    want=""
    for p in "155716.3 294275.7" "30000.5 200000.25" "250123.4 41234.8"; do
        # shellcheck disable=SC2086
        want="$want $(depth1 $p)"
    done
    if ! python3 -c '
import sys
got, want = sys.argv[1].split(), [float(x) for x in sys.argv[2].split()]
sys.exit(not (len(got) == 4 and len(want) == 3 and got[3] == "nan" and
              all(abs(float(g) - w) < 0.01 for g, w in zip(got, want))))' "$got" "$want"; then
        echo "FAIL: tb-height gave ${got//$'\n'/ }; the exact ray cast straight down:$want, and nan off the DEM"
        fail=1
    else
        python3 "$bench/randviews.py" 17 1 --ground "$hb" "$dem" > "$tmp/ground.txt"
        eye=$(sed -n 's/^ground-0 --eye \([^ ]*\) .*/\1/p' "$tmp/ground.txt")
        g=$("$hb" "$dem" --sx 73.4 --sy 92.6 --sz 1 "${eye%,*}")
        if python3 -c 'import sys; sys.exit(not 50 <= float(sys.argv[1]) - float(sys.argv[2]) <= 601)' "${eye##*,}" "$g"; then
            echo "tb-height: as the exact ray cast at 3 points; randviews --ground's ground-0 at $eye, over $g"
        else
            echo "FAIL: randviews --ground put ground-0 at $eye, over ground at $g"
            fail=1
        fi
    fi
fi
# bench/peers_table.py: the summary line of a run with A, exact A, B and
# Embree but no C (run-all's ground cameras) gives A:B too, from the medians
# (planted: the line printed only where C ran)
for r in "A 10" "A 14" "A 12" "exact A 16" "B 240" "Embree 48"; do
    printf '{"impl": "pocl", "view": "v", "renderer": "%s", "run": {"frame_ms": %s, "steps_mean": 1, "mipmap_ms": 1, "dem_mib": 1, "frame_mib": 1, "coarse_share": 0, "column_reach": 1, "level0_cast": true, "build_ms": 1, "memory_mib": 1}}\n' "${r% *}" "${r##* }"
done > "$tmp/peers.log"
if out=$(python3 "$(dirname "$0")/../bench/peers_table.py" "$tmp/peers.log" 2>&1) &&
    echo "$out" | grep -q '^- v: A:B 20.0x, exact A:B 15.0x; A at 0.25 of Embree'; then
    echo "peers_table: $(echo "$out" | grep '^- v:')"
else
    echo "FAIL: peers_table printed no A:B for a run without C: $out"
    fail=1
fi
# bench/instr.sh: a frame's kernels counted by callgrind, the ray cast among
# them with a positive count (valgrind: scripts/install-deps.sh). Valgrind
# cannot run an AddressSanitizer build: scripts/test.sh's Release pass checks
# it, its ASan pass says so here. ldd's list is read whole first: under
# pipefail, grep -q leaving at the first match could kill ldd mid-write and
# fail the test at random (it did once, 2026-12-17).
libs=$(ldd "$TB_BUILD/terrabox" 2> /dev/null || true)
if [[ $libs == *libasan* ]]; then
    echo "instr: not run on this AddressSanitizer build (valgrind cannot run it; the Release build's run checks it)"
elif out=$(TERRABOX_DATA=$data "$(dirname "$0")/../bench/instr.sh" "$TB_BUILD" low --size 160x90 2>&1); then
    if echo "$out" | grep -Eq ' raycast_lanes [0-9]*\.[0-9]' && ! echo "$out" | grep -q ' raycast_lanes 0\.0 '; then
        echo "instr: $out"
    else
        echo "FAIL: instr printed no count for the ray cast: $out"
        fail=1
    fi
else
    echo "FAIL: instr failed: $out"
    fail=1
fi
exit $fail
