#!/usr/bin/env python3
"""Random cameras over sierra_4096 (about 300 x 380 km), seeded, so that
every run draws the same. From the air: 3.5 to 20 km up, looking 3 to 25
degrees down in any direction, fov 60; bench/lodcut.py sweeps them,
bench/run-all.sh renders another seed's with bench/peers.sh, as views no
kernel was tuned for. On the ground (--ground): 50 to 600 m above the
surface at the camera's feet (bench/tb-height reads it from the DEM),
looking 4 degrees down to 1 up, fov 60: a walker's or a low flight's view,
the eye often among boxes taller than itself.

    bench/randviews.py SEED N   prints bench/views.txt's scale line and N
                                cameras named random-0 ... in its format
    bench/randviews.py SEED N --ground TB_HEIGHT DEM
                                the same for N ground cameras, ground-0 ...
"""
import math
import os
import random
import subprocess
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


def camera(x, y, z, az, pitch):
    """Render options of a camera at (x, y, z) looking along azimuth az and
    pitch (radians), its look-at point 100 km away, fov 60."""
    at = (x + 1e5 * math.cos(pitch) * math.cos(az), y + 1e5 * math.cos(pitch) * math.sin(az),
          z + 1e5 * math.sin(pitch))
    return ["--eye", "%.0f,%.0f,%.0f" % (x, y, z), "--at", "%.0f,%.0f,%.0f" % at, "--fov", "60"]


def random_views(seed, n):
    """n cameras' render options, in the order the seed draws them."""
    rng = random.Random(seed)
    cams = []
    for _ in range(n):
        x, y = rng.uniform(20e3, 280e3), rng.uniform(20e3, 360e3)
        z = rng.choice([3500, 4500, 6000, 10000, 20000])
        az, pitch = rng.uniform(0, 2 * math.pi), math.radians(rng.uniform(-25, -3))
        cams.append(camera(x, y, z, az, pitch))
    return cams


def ground_views(seed, n, heights):
    """n ground cameras' render options in the seed's order; heights maps a
    list of (x, y) to the surface's heights there (NaN off the DEM)."""
    rng = random.Random(seed)
    draws = []
    for _ in range(n):
        x, y = rng.uniform(20e3, 280e3), rng.uniform(20e3, 360e3)
        agl = rng.uniform(50, 600)
        az, pitch = rng.uniform(0, 2 * math.pi), math.radians(rng.uniform(-4, 1))
        draws.append((x, y, agl, az, pitch))
    ground = heights([(d[0], d[1]) for d in draws])
    cams = []
    for (x, y, agl, az, pitch), g in zip(draws, ground):
        if math.isnan(g):
            sys.exit("randviews: no surface under the camera at %.0f,%.0f" % (x, y))
        cams.append(camera(x, y, g + agl, az, pitch))
    return cams


def tb_heights(tool, dem, scale):
    """heights() for ground_views: bench/tb-height on dem at the scale options."""
    def heights(points):
        out = subprocess.run([tool, dem] + scale + ["%.3f,%.3f" % p for p in points],
                             capture_output=True, text=True)
        if out.returncode:
            sys.exit("randviews: %s failed (exit status %d): %s" % (tool, out.returncode, out.stderr.strip()))
        return [float(v) for v in out.stdout.split()]
    return heights


if __name__ == "__main__":
    ground = len(sys.argv) == 6 and sys.argv[3] == "--ground"
    if len(sys.argv) != 3 and not ground:
        sys.exit("usage: bench/randviews.py SEED N [--ground TB_HEIGHT DEM]")
    seed, n = int(sys.argv[1]), int(sys.argv[2])
    scale, _ = bench_views()
    if ground:
        cams, name = ground_views(seed, n, tb_heights(sys.argv[4], sys.argv[5], scale)), "ground"
    else:
        cams, name = random_views(seed, n), "random"
    print("# bench/randviews.py " + " ".join(sys.argv[1:3] + (["--ground"] if ground else [])))
    print("scale " + " ".join(scale))
    for i, cam in enumerate(cams):
        print("%s-%d %s" % (name, i, " ".join(cam)))
