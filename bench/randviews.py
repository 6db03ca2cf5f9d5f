#!/usr/bin/env python3
"""Random cameras over sierra_4096 (about 300 x 380 km): 3.5 to 20 km up,
looking 3 to 25 degrees down in any direction, fov 60; seeded, so that every
run draws the same. bench/lodcut.py sweeps them; bench/run-all.sh renders
another seed's with bench/peers.sh, as views no kernel was tuned for.

    bench/randviews.py SEED N   prints bench/views.txt's scale line and N
                                cameras named random-0 ... in its format
"""
import math
import os
import random
import sys

HERE = os.path.dirname(os.path.abspath(__file__))


def bench_views(path=os.path.join(HERE, "views.txt")):
    """views.txt's scale options and its (name, camera options) in order."""
    scale, views = [], []
    with open(path) as f:
        for line in f:
            if not line.strip() or line.startswith("#"):
                continue
            name, rest = line.split(None, 1)
            if name == "scale":
                scale = rest.split()
            else:
                views.append((name, rest.split()))
    return scale, views


def random_views(seed, n):
    """n cameras' render options, in the order the seed draws them."""
    rng = random.Random(seed)
    cams = []
    for _ in range(n):
        x, y = rng.uniform(20e3, 280e3), rng.uniform(20e3, 360e3)
        z = rng.choice([3500, 4500, 6000, 10000, 20000])
        az, pitch = rng.uniform(0, 2 * math.pi), math.radians(rng.uniform(-25, -3))
        at = (x + 1e5 * math.cos(pitch) * math.cos(az), y + 1e5 * math.cos(pitch) * math.sin(az),
              z + 1e5 * math.sin(pitch))
        cams.append(["--eye", "%.0f,%.0f,%.0f" % (x, y, z), "--at", "%.0f,%.0f,%.0f" % at, "--fov", "60"])
    return cams


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit("usage: bench/randviews.py SEED N")
    scale, _ = bench_views()
    print("# bench/randviews.py %s %s" % (sys.argv[1], sys.argv[2]))
    print("scale " + " ".join(scale))
    for i, cam in enumerate(random_views(int(sys.argv[1]), int(sys.argv[2]))):
        print("random-%d %s" % (i, " ".join(cam)))
