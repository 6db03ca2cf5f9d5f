#!/usr/bin/env bash
# Every kernel under Oclgrind (a simulated OpenCL device that checks every
# memory access): out-of-bounds and invalid accesses, data races, API misuse
# and uninitialised values must all be zero. The scene is tests/oclgrind-scene.c.
#
# The uninitialised-value check: Oclgrind 21.10 (Debian 12) has three bugs
# in that plugin, each shown by a probe in tests/oclgrind/:
#   vector-crash.cl   adding two lanes of a vector crashes it (SIGSEGV in
#                     Uninitialized::instructionExecuted);
#   vector-store.cl   a vector built from scalars and stored is reported as
#                     uninitialised (upstream issue 126);
#   partial-write.c   a kernel's write to bytes a host write left out of a
#                     buffer is lost: the next kernel reads them as
#                     uninitialised.
# With any of them present, the check runs on the kernels that use no vector
# types, the mipmap and the prefix sum (`oclgrind-scene scalar`), and the
# rest is said to be unchecked. Once an Oclgrind passes all three probes,
# the full scene runs with the check too.
set -u
scene=${SCENE:?SCENE must name the oclgrind-scene binary}
partial=${PARTIAL_WRITE:?PARTIAL_WRITE must name the oclgrind-partial-write binary}
here=$(cd "$(dirname "$0")" && pwd)
if ! command -v oclgrind >/dev/null; then
    echo "SKIP: oclgrind not installed (scripts/install-deps.sh installs it)"
    exit 77
fi
log=$(mktemp)
trap 'rm -f "$log"' EXIT
fail=0

# run LABEL OCLGRIND-OPTIONS... -- COMMAND...: zero reports and exit 0.
run() {
    local label=$1
    shift
    local opts=()
    while [ "$1" != "--" ]; do opts+=("$1"); shift; done
    shift
    : > "$log"
    # Kernels are built fresh; Oclgrind reports to the log, not to stderr.
    oclgrind "${opts[@]}" --log "$log" "$@"
    local rc=$?
    local reports
    reports=$(grep -cE "Invalid|Uninitialized|Data race|error|Error|warning" "$log")
    echo "oclgrind ($label): exit $rc, $reports reports"
    if [ "$rc" -ne 0 ] || [ "$reports" -ne 0 ]; then
        head -60 "$log"
        fail=1
    fi
}

run "every kernel: memory, data races, API" --check-api --data-races -- "$scene"

# probe SIM: the number of uninitialised-value reports on one kernel (the
# .sim names its .cl relative to the working directory); "crash" if
# Oclgrind dies of a signal.
probe() {
    local out
    out=$(cd "$here/oclgrind" && oclgrind-kernel --uninitialized "$1" 2>&1)
    local rc=$?
    if [ "$rc" -gt 128 ]; then echo crash; return 0; fi
    [ "$rc" -eq 0 ] || { echo "oclgrind-kernel failed on $1: $out" >&2; return 1; }
    grep -c Uninitialized <<< "$out" || true
}
f3=$(probe vector-crash.sim) || exit 1
vec=$(probe vector-store.sim) || exit 1
sca=$(probe scalar-store.sim) || exit 1
probe_bugs=0
if [ "$f3" != 0 ]; then
    echo "NOTE: this Oclgrind's uninitialised-value check fails on vector arithmetic ($f3; tests/oclgrind/vector-crash.cl)"
    probe_bugs=1
fi
if [ "$vec" != 0 ]; then
    echo "NOTE: this Oclgrind reports initialised vector stores as uninitialised (tests/oclgrind/vector-store.cl)"
    probe_bugs=1
fi
if [ "$sca" != 0 ]; then
    echo "the scalar probe must be clean: Oclgrind's uninitialised-value check is broken here"
    fail=1
fi
if oclgrind --uninitialized "$partial" 2>&1 | grep -q Uninitialized; then
    echo "NOTE: this Oclgrind loses kernel writes to bytes the host left unwritten (tests/oclgrind/partial-write.c)"
    probe_bugs=1
fi

if [ "$probe_bugs" -eq 1 ]; then
    run "mipmap and scan: uninitialised values" --check-api --data-races --uninitialized -- "$scene" scalar
    echo "NOT CHECKED for uninitialised values, for the Oclgrind bugs above: split, raster, ray cast"
else
    run "every kernel: uninitialised values" --check-api --data-races --uninitialized -- "$scene"
fi
exit $fail
