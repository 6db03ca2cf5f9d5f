#!/usr/bin/env python3
"""Copies the tables of a run-all log into bench/RESULTS.md.

RESULTS.md marks each block that is a verbatim copy of the log:

    <!-- run-all: SECTION | KIND N -->
    ...the block...
    <!-- /run-all -->

SECTION is the start of one of the log's "## " headings; KIND N picks a
block of that section: "table N" its N-th run of lines starting with "|",
"notes N" its N-th run of lines starting with "- " (peers.sh's ratios under
each table), "rows" every "|" line of the section (tiles.sh prints its
rows between its progress lines). Everything outside the markers is prose,
which stays as it is: whoever regenerates the page rewrites the figures it
quotes.

    usage: results_splice.py LOG RESULTS          rewrite RESULTS in place
           results_splice.py --check LOG RESULTS  exit 1 where RESULTS differs

bench/run-all.sh runs the first form at its end, so that the page's tables
are that run's; the suite (test-bench-tools.sh) runs --check on the
committed page and log.
"""
import os
import re
import sys
import tempfile

MARK = re.compile(r"^<!-- run-all: (.+?) \| (table|notes|rows)(?: (\d+))? -->$")
END = "<!-- /run-all -->"


def sections(log_lines):
    """The log's "## " sections: heading -> its lines."""
    out, cur = {}, None
    for line in log_lines:
        if line.startswith("## "):
            cur = line[3:]
            out[cur] = []
        elif cur is not None:
            out[cur].append(line)
    return out


def runs(lines, prefix):
    """Maximal runs of consecutive lines that start with prefix."""
    out, cur = [], []
    for line in lines:
        if line.startswith(prefix):
            cur.append(line)
        elif cur:
            out.append(cur)
            cur = []
    if cur:
        out.append(cur)
    return out


def block(secs, title, kind, n, where):
    found = [t for t in secs if t.startswith(title)]
    if len(found) != 1:
        raise ValueError(f"{where}: {len(found)} log sections start with {title!r} (need exactly one)")
    lines = secs[found[0]]
    if kind == "rows":
        rows = [l for l in lines if l.startswith("|")]
        if not rows:
            raise ValueError(f"{where}: section {found[0]!r} has no table rows")
        return rows
    if n is None or n < 1:
        raise ValueError(f"{where}: {kind} needs a number from 1")
    blocks = runs(lines, "|" if kind == "table" else "- ")
    if n > len(blocks):
        raise ValueError(f"{where}: section {found[0]!r} has {len(blocks)} {kind} blocks, not {n}")
    return blocks[n - 1]


def splice(log_lines, page_lines, page_name):
    secs = sections(log_lines)
    out, i, count = [], 0, 0
    while i < len(page_lines):
        line = page_lines[i]
        out.append(line)
        m = MARK.match(line)
        i += 1
        if line.startswith("<!-- run-all:") and not m:
            raise ValueError(f"{page_name}:{i}: a run-all marker this tool cannot read: {line}")
        if not m:
            continue
        j = i
        while j < len(page_lines) and page_lines[j] != END:
            if page_lines[j].startswith("<!-- run-all:"):
                raise ValueError(f"{page_name}:{i}: marker without {END} before the next one")
            j += 1
        if j == len(page_lines):
            raise ValueError(f"{page_name}:{i}: marker without {END}")
        out += block(secs, m.group(1), m.group(2), int(m.group(3)) if m.group(3) else None, f"{page_name}:{i}")
        out.append(END)
        i = j + 1
        count += 1
    return out, count


def main(argv):
    check = "--check" in argv
    args = [a for a in argv if a != "--check"]
    if len(args) != 2:
        print("usage: results_splice.py [--check] LOG RESULTS", file=sys.stderr)
        return 2
    log, page = args
    try:
        with open(log, encoding="utf-8") as f:
            log_lines = f.read().splitlines()
        with open(page, encoding="utf-8") as f:
            page_lines = f.read().splitlines()
        new, count = splice(log_lines, page_lines, page)
    except (OSError, ValueError) as e:
        print(f"results_splice: {e}", file=sys.stderr)
        return 1
    if check:
        if new != page_lines:
            k = next(k for k in range(max(len(new), len(page_lines)))
                     if k >= len(new) or k >= len(page_lines) or new[k] != page_lines[k])
            have = page_lines[k] if k < len(page_lines) else "(end of page)"
            want = new[k] if k < len(new) else "(end of page)"
            print(f"results_splice: {page}:{k + 1} differs from {log}: the page has {have!r} "
                  f"where the log gives {want!r}", file=sys.stderr)
            return 1
        print(f"results_splice: {count} blocks of {page} match {log}")
        return 0
    # Written beside the page and renamed over it: never half a page.
    fd, tmp = tempfile.mkstemp(dir=os.path.dirname(os.path.abspath(page)), prefix=".RESULTS.")
    os.chmod(tmp, 0o644)
    with os.fdopen(fd, "w", encoding="utf-8") as f:
        f.write("\n".join(new) + "\n")
    os.replace(tmp, page)
    print(f"results_splice: {count} blocks of {page} from {log}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
