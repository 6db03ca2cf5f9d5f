#!/usr/bin/env python3
"""The table of bench/peers.sh from its raw log (one JSON object a line):
medians over rounds, ratios to Embree's packets of the same implementation's
run, and the errors against exact A. Usage: peers_table.py RAW.log"""
import json
import statistics
import sys
from collections import defaultdict

ORDER = ["A", "exact A", "B", "C", "Embree", "Embree 1-ray"]


def main(path):
    runs = defaultdict(list)
    errors = {}
    impls, views, devices = [], [], {}
    with open(path) as f:
        for line in f:
            rec = json.loads(line)
            key = (rec["impl"], rec["view"])
            if rec["impl"] not in impls:
                impls.append(rec["impl"])
            if rec["view"] not in views:
                views.append(rec["view"])
            if rec["renderer"].endswith(" error"):
                errors[key + (rec["renderer"][:-6],)] = rec["run"]
            else:
                runs[key + (rec["renderer"],)].append(rec["run"])
                if "device" in rec["run"]:
                    devices[rec["impl"]] = "%s (%s)" % (rec["run"]["device"], rec["run"]["driver"])
    for impl in impls:
        print("\n%s: %s\n" % (impl, devices.get(impl, "?")))
        print("| view | renderer | frame ms | x Embree | steps/ray | set-up ms | memory MiB | bad vs exact A |")
        print("|---|---|---:|---:|---:|---:|---:|---:|")
        for v in views:
            med = {}
            for r in ORDER:
                rs = runs.get((impl, v, r))
                if rs:
                    med[r] = statistics.median(x["frame_ms"] for x in rs)
            emb = med.get("Embree")
            for r in ORDER:
                rs = runs.get((impl, v, r))
                if not rs:
                    continue
                last = rs[-1]
                ratio = "%.2f" % (med[r] / emb) if emb else "-"
                if r.startswith("Embree"):
                    steps, setup = "-", "%.0f" % statistics.median(x["build_ms"] for x in rs)
                    mem = "%.0f" % last["memory_mib"]
                    e = errors.get((impl, v, "Embree"))
                else:
                    steps, setup = "%.2f" % last["steps_mean"], "%.0f" % statistics.median(x["mipmap_ms"] for x in rs)
                    mem = "%.0f" % (last["dem_mib"] + last["frame_mib"])
                    e = errors.get((impl, v, "A")) if r == "A" else None
                bad = "%.3f%%" % (100 * e["bad"]) if e else ("0 (exact)" if r in ("exact A", "B", "C") else "-")
                print("| %s | %s | %.1f | %s | %s | %s | %s | %s |" % (v, r, med[r], ratio, steps, setup, mem, bad))
        print()
        for v in views:
            m = {r: statistics.median(x["frame_ms"] for x in runs[(impl, v, r)])
                 for r in ORDER if runs.get((impl, v, r))}
            if not ("A" in m and "exact A" in m and "Embree" in m):
                continue
            # the ratios of the renderers this run has (RENDERERS), A's to each
            parts = ["A:%s %.1fx" % (r, m[r] / m["A"]) for r in ("B", "C") if r in m]
            if "B" in m:
                parts.append("exact A:B %.1fx" % (m["B"] / m["exact A"]))
            last = runs[(impl, v, "A")][-1]
            # the reach is measured only where it decides (-1 otherwise)
            reach = "" if last["column_reach"] < 0 else ", column reach %.2f" % last["column_reach"]
            how = "" if "C" in m else " (coarse share %.3f%s, %s)" % (
                last["coarse_share"], reach, "cast at level 0" if last["level0_cast"] else "its LOD")
            print("- %s: %sA at %.2f of Embree's frame time%s, exact A at %.2f"
                  % (v, ", ".join(parts) + "; " if parts else "", m["A"] / m["Embree"], how,
                     m["exact A"] / m["Embree"]))

if __name__ == "__main__":
    main(sys.argv[1])
