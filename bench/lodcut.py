#!/usr/bin/env python3
"""Where the LOD may be left out (renderer.h's lod_exact_below): for the
views of bench/views.txt and VIEWS random ones of sierra_4096 (seeded, so
every run draws the same), A's frame with the default LOD and the same
frame cast at level 0 from its LOD boxes (--lod-exact-below 0 and 1),
alternately, ROUNDS rounds of FRAMES frames; the medians of each round's
median frame time, and the frame's coarse share (the pixels that enter a
box whose first box is cast at a coarse level, --stats' coarse_share).
Prints a Markdown table, sorted by the share.

    bench/lodcut.py BUILD   (env: TERRABOX_DATA, ROUNDS=3, FRAMES=5, VIEWS=20, SEED=7, SIZE=1600x900)
"""
import json
import os
import statistics
import subprocess
import sys

here = os.path.dirname(os.path.abspath(__file__))
if len(sys.argv) != 2:
    sys.exit("usage: bench/lodcut.py BUILD")
tb = os.path.join(sys.argv[1], "terrabox")
data = os.environ.get("TERRABOX_DATA", os.path.join(here, "..", "..", "shared", "data"))
dem = os.path.join(data, "derived", "sierra_4096.tif")
rounds = int(os.environ.get("ROUNDS", "3"))
frames = int(os.environ.get("FRAMES", "5"))
nviews = int(os.environ.get("VIEWS", "20"))
seed = int(os.environ.get("SEED", "7"))
size = os.environ.get("SIZE", "1600x900")
for path, what in ((tb, "terrabox is not built"), (dem, "not found (set TERRABOX_DATA)")):
    if not os.path.exists(path):
        sys.exit("lodcut: %s: %s" % (path, what))

sys.path.insert(0, here)
from randviews import bench_views, random_views  # noqa: E402

scale, views = bench_views()
views += [("random %d" % i, cam) for i, cam in enumerate(random_views(seed, nviews))]


def frame(view, below):
    cmd = [tb, "render", dem] + scale + ["--size", size, "--tau", "16"] + view + \
          ["--lod-exact-below", below, "--frames", str(frames), "--stats"]
    out = subprocess.run(cmd, capture_output=True, text=True)
    if out.returncode != 0:
        sys.exit("lodcut: %s failed: %s" % (" ".join(cmd), out.stderr.strip()))
    j = json.loads(out.stdout.strip().splitlines()[-1])
    return j["frame_ms"], (j["coarse_share"], j["level0_cast"])


rows = []
for name, view in views:
    lod, level0, share = [], [], None
    for _ in range(rounds):
        lod.append(frame(view, "0")[0])
        ms, (share, cast) = frame(view, "1")
        level0.append(ms)
    a, b = statistics.median(lod), statistics.median(level0)
    rows.append((share, name, " ".join(view), a, b, cast))
    print("lodcut: %s done" % name, file=sys.stderr, flush=True)
# A share of 1 (every pixel's first box coarse) is never cast at level 0.
print("| view | camera | coarse share | LOD frame ms | level 0 frame ms | level 0 / LOD |")
print("|---|---|---:|---:|---:|---:|")
for share, name, view, a, b, cast in sorted(rows):
    print("| %s | `%s` | %.3f | %.1f | %s | %s |" % (name, view, share, a, "%.1f" % b if cast else "-",
                                                   "%.2f" % (b / a) if cast else "-"))
