#!/usr/bin/env bash
# bench/results_splice.py, which copies run-all's tables into
# bench/RESULTS.md: on a small log and page, each kind of block lands where
# its marker says and the prose around it stays; a marker that names no
# section, too many blocks or has no end fails with a message naming the
# page's line; and the committed page agrees with the committed log (every
# table between markers is the run's own). No DEM needed.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
splice=$here/../bench/results_splice.py
tmp=$(mktemp -d "${TMPDIR:-/tmp}/results-splice.XXXXXX")
trap 'rm -rf "$tmp"' EXIT
fail=0
cat > "$tmp/log" <<'LOG'
# run-all 2026-12-18T00:00:00Z, commit abc1234
## Peers: A and Embree
peers: pocl v done

| view | ms |
|---|---:|
| v | 1.0 |

- v: A at 0.5
intel: x

| view | ms |
|---|---:|
| v | 2.0 |

- v: A at 0.6
## Heights: every view
| view | ms |
|---|---:|
v round 1: 3 ms
| v | 3.0 |
w round 1: 4 ms
| w | 4.0 |
LOG
cat > "$tmp/page" <<'PAGE'
# Results
Prose before.
<!-- run-all: Peers: | table 2 -->
| stale |
<!-- /run-all -->
Prose between.
<!-- run-all: Peers: | notes 1 -->
<!-- /run-all -->
<!-- run-all: Heights: | rows -->
| old |
| older |
<!-- /run-all -->
Prose after.
PAGE
cat > "$tmp/want" <<'WANT'
# Results
Prose before.
<!-- run-all: Peers: | table 2 -->
| view | ms |
|---|---:|
| v | 2.0 |
<!-- /run-all -->
Prose between.
<!-- run-all: Peers: | notes 1 -->
- v: A at 0.5
<!-- /run-all -->
<!-- run-all: Heights: | rows -->
| view | ms |
|---|---:|
| v | 3.0 |
| w | 4.0 |
<!-- /run-all -->
Prose after.
WANT
if python3 "$splice" "$tmp/log" "$tmp/page" > "$tmp/out" 2>&1 && cmp -s "$tmp/page" "$tmp/want"; then
    echo "splice: 3 blocks as marked, prose kept"
else
    echo "FAIL: the spliced page differs from the expected one:"
    cat "$tmp/out"
    diff "$tmp/want" "$tmp/page" || true
    fail=1
fi
if python3 "$splice" --check "$tmp/log" "$tmp/page" > /dev/null 2>&1; then
    echo "check: the spliced page matches its log"
else
    echo "FAIL: --check rejects the page it just wrote"
    fail=1
fi
sed -i 's/| v | 2.0 |/| v | 2.5 |/' "$tmp/page"
if python3 "$splice" --check "$tmp/log" "$tmp/page" > "$tmp/out" 2>&1; then
    echo "FAIL: --check passed a page whose table differs from the log"
    fail=1
elif grep -q 'page:6 differs' "$tmp/out"; then
    echo "check: a changed figure found at its line"
else
    echo "FAIL: --check named no line: $(cat "$tmp/out")"
    fail=1
fi
bad() { # name page-text expected-message
    printf '%s\n' "$2" > "$tmp/bad"
    cp "$tmp/bad" "$tmp/bad.before"
    if python3 "$splice" "$tmp/log" "$tmp/bad" > "$tmp/out" 2>&1; then
        echo "FAIL: $1 accepted"
        fail=1
    elif ! grep -q "$3" "$tmp/out" || ! cmp -s "$tmp/bad" "$tmp/bad.before"; then
        echo "FAIL: $1: want '$3' and the page untouched, got: $(cat "$tmp/out")"
        fail=1
    else
        echo "error: $1"
    fi
}
bad "no such section" $'x\n<!-- run-all: Table 9 | table 1 -->\n<!-- /run-all -->' 'bad:2: 0 log sections'
bad "too few tables" $'<!-- run-all: Peers: | table 3 -->\n<!-- /run-all -->' 'has 2 table blocks, not 3'
bad "no end" $'<!-- run-all: Peers: | table 1 -->\n| x |' 'bad:1: marker without'
bad "unreadable marker" $'<!-- run-all: Peers: table 1 -->' 'cannot read'
# The committed page and log: every block between markers is the run's.
if out=$(python3 "$splice" --check "$here/../bench/run-all.log" "$here/../bench/RESULTS.md" 2>&1); then
    echo "committed: $out"
else
    echo "FAIL: bench/RESULTS.md disagrees with bench/run-all.log: $out"
    fail=1
fi
exit $fail
