#!/usr/bin/env bash
# Every kernel under Oclgrind (a simulated OpenCL device that checks every
# memory access): out-of-bounds and invalid accesses, data races and API
# misuse must all be zero. The scene is tests/oclgrind-scene.c.
# Not --uninitialized: Oclgrind 21.10 (Debian 12) crashes in that plugin
# (SIGSEGV in a memcpy in Uninitialized::instructionExecuted) on any kernel
# that takes a vector argument by value: a one-line kernel with a float4
# argument crashes it, the same with a float argument does not. Ours take the
# camera (float16) and the sun (float4) by value. Before crashing it also
# reports the root node that clEnqueueWriteBuffer wrote as uninitialised.
# Passing those vectors in a small constant buffer would let the check run.
set -u
scene=${SCENE:?SCENE must name the oclgrind-scene binary}
if ! command -v oclgrind >/dev/null; then
    echo "SKIP: oclgrind not installed (scripts/install-deps.sh installs it)"
    exit 77
fi
log=$(mktemp)
trap 'rm -f "$log"' EXIT
# Kernels are built fresh; Oclgrind reports to the log, not to stderr.
oclgrind --check-api --data-races --log "$log" "$scene"
rc=$?
reports=$(grep -cE "Invalid|Uninitialized|Data race|error|Error|warning" "$log")
echo "oclgrind: scene exit $rc, $reports reports"
if [ "$reports" -ne 0 ]; then
    head -60 "$log"
fi
[ "$rc" -eq 0 ] && [ "$reports" -eq 0 ]
