#!/usr/bin/env python3
"""Markdown tables for docs/PRECISION.md from the tests' output.

  build/tests/test-stiff | scripts/precision-tables.py stiff
  build/tests/test-lod   | scripts/precision-tables.py lod

stiff: the closing table of test-stiff, one row per case where the three
methods agree (steps listed boxes, plain, maxmip), else one per method.
lod: one row per scene, view and method of test-lod."""
import re
import sys


def stiff(lines):
    rows = {}
    order = []
    pat = re.compile(r"^(\S+)\s+(boxes|plain|maxmip)\s+(\d+)\s+([\d.]+)\s+(\S+)\s+(\S+)\s+(\d+/\d+)\s+(.+)$")
    for line in lines:
        m = pat.match(line.rstrip("\n"))
        if not m:
            continue
        case = m.group(1)
        if case not in rows:
            rows[case] = []
            order.append(case)
        rows[case].append(m.groups()[1:])
    print("| case | method | pixels | hit/miss differ % | p99.9 rel | max rel | max steps / bound | status |")
    print("|---|---|---:|---:|---:|---:|---|---|")
    for case in order:
        r = rows[case]
        same = all(x[1:5] == r[0][1:5] and x[6] == r[0][6] for x in r)
        if same and len(r) == 3:
            steps = " · ".join(x[5] for x in r)
            print(f"| {case} | all 3 | {r[0][1]} | {r[0][2]} | {r[0][3]} | {r[0][4]} | {steps} | {r[0][6]} |")
        else:
            for x in r:
                print(f"| {case} | {x[0]} | {x[1]} | {x[2]} | {x[3]} | {x[4]} | {x[5]} | {x[6]} |")


def lod(lines):
    pat = re.compile(r"^(.+?)\s+(oblique|low|grazing)\s+(boxes|maxmip)\s+levels 0\.\.(\d+)\s+exact hits\s+(\d+)\s+"
                     r"LOD misses them\s+(\d+) \(([\d.]+)%\): silhouette\s+(\d+) reach\s+(\d+) px, coarse void\s+(\d+), "
                     r"under LOD surface (\d+), cracks (\d+) \| LOD hits beyond\s+(\d+) \(([\d.]+)%\)")
    print("| scene | view | method | levels | exact hits | LOD misses them (%) | moved silhouette | reach px "
          "| coarse void | under LOD surface | cracks | LOD hits beyond (%) |")
    print("|---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    found = [m.groups() for m in (pat.match(line.strip()) for line in lines) if m]
    i = 0
    while i < len(found):
        g = list(found[i])
        # A and C cast the same LOD surface: one row when their figures agree.
        if i + 1 < len(found) and found[i + 1][:2] == found[i][:2] and found[i + 1][3:] == found[i][3:]:
            g[2] = "boxes, maxmip"
            i += 1
        i += 1
        print(f"| {g[0]} | {g[1]} | {g[2]} | 0..{g[3]} | {g[4]} | {g[5]} ({g[6]}) | {g[7]} | {g[8]} | {g[9]} "
              f"| {g[10]} | {g[11]} | {g[12]} ({g[13]}) |")


if __name__ == "__main__":
    if len(sys.argv) != 2 or sys.argv[1] not in ("stiff", "lod"):
        sys.exit(__doc__)
    (stiff if sys.argv[1] == "stiff" else lod)(sys.stdin.readlines())
