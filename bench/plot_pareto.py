#!/usr/bin/env python3
"""Draws error against frame time from bench/pareto's CSV, log scales, the
Pareto front joined by a line. Needs matplotlib (Debian: python3-matplotlib;
bench only, not needed to build or test terrabox).

usage: bench/plot_pareto.py bench/pareto_low.csv [out.png [embree.json]]
embree.json: tb-embree --json --ref EXACT.tif of the same view, drawn as its
own point (its error against the exact surface: it intersects triangles)."""
import csv
import json
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

FLOOR = 1e-6  # exact settings have bad = 0; drawn on this floor


def main():
    src = sys.argv[1]
    out = sys.argv[2] if len(sys.argv) > 2 else src.rsplit(".", 1)[0] + ".png"
    with open(src) as f:
        text = f.read().splitlines()
    head = [l.strip("# ") for l in text if l.startswith("#")]
    lines = [l for l in text if not l.startswith("#")]
    rows = list(csv.DictReader(lines))
    style = {"boxes": ("o", "tab:blue", "A boxes"), "maxmip": ("s", "tab:orange", "C maxmip"),
             "march": ("^", "tab:green", "march"), "plain": ("*", "black", "B plain (reference)")}
    def cut(r):  # --lod-exact-below (CSVs before the column: 0)
        return float(r.get("lod_exact_below") or 0) > 0

    for r in rows:  # A with the command line's cut: a style of its own
        if r["method"] == "boxes" and cut(r):
            r["method"] = "boxes cut"
    style["boxes cut"] = ("P", "tab:cyan", "A boxes with the command line's cut (--lod-exact-below)")
    fig, ax = plt.subplots(figsize=(9, 6), dpi=110)
    for method, (marker, colour, label) in style.items():
        pts = [r for r in rows if r["method"] == method]
        ax.scatter([float(r["frame_ms"]) for r in pts], [max(float(r["bad"]), FLOOR) for r in pts],
                   marker=marker, color=colour, label=label, s=36, alpha=0.8)
    if len(sys.argv) > 3:
        with open(sys.argv[3]) as f:
            e = json.load(f)
        ax.scatter([e["frame_ms"]], [max(e["bad"], FLOOR)], marker="D", color="tab:purple", s=48,
                   label="Embree %s, %s (triangles)" % (e["embree"], e["mode"]))
    front = sorted((r for r in rows if r["pareto"] == "1"), key=lambda r: float(r["frame_ms"]))
    ax.plot([float(r["frame_ms"]) for r in front], [max(float(r["bad"]), FLOOR) for r in front],
            color="red", lw=1, label="Pareto front")
    default = [r for r in rows if r["method"] == "boxes cut" and r["tau"] == "16" and float(r["lod_factor"]) == 4]
    for r in default:  # what `terrabox render` does with no option
        ax.annotate("default" + (" (level 0)" if r.get("level0_cast") == "1" else ""),
                    (float(r["frame_ms"]), max(float(r["bad"]), FLOOR)), fontsize=7, xytext=(4, -10),
                    textcoords="offset points", color="tab:cyan")
    for r in front:
        if r["method"] in ("boxes", "boxes cut", "maxmip"):
            tag = "no-lod" if r["no_lod"] == "1" else f"t{r['tau']} f{r['lod_factor']}" + (" cut" if cut(r) else "")
        elif r["method"] == "march":
            tag = f"step {r['step']}"
        else:
            tag = ""
        ax.annotate(tag, (float(r["frame_ms"]), max(float(r["bad"]), FLOOR)), fontsize=7,
                    xytext=(4, 4), textcoords="offset points")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("median frame time (ms)")
    ax.set_ylabel("fraction of pixels wrong (hit/miss, or depth off by > 0.1%)")
    ax.set_title("\n".join(head[:2]), fontsize=8)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out)
    print(out)


if __name__ == "__main__":
    main()
