#!/usr/bin/env python3
"""What a ctest run checked, from its JUnit report (ctest --output-junit).

    scripts/ctest-audit.py PASS_NAME REPORT.xml

Prints one line of which devices the tests ran on (from the "device: NAME
(DRIVER) on PLATFORM" line every kernel test prints, and the devices the
portability test compared), and fails (exit 1) when any test skipped: a test
that exited 77, or one that printed "SKIP:" and went on with less. A green
ctest that checked far less than the suite must not pass.

The one skip allowed is Intel's OpenCL runtime refusing this CPU (the tests
print the reason): nothing the project can install changes that. Where the
shared data is missing on purpose, TERRABOX_ALLOW_SKIPS=1 turns the failure
into a warning; CI never sets it. Also fails when no test ran on one of the
three implementations the suite needs: PoCL pthread, PoCL basic and Intel's
runtime.
"""
import os
import re
import sys
import xml.etree.ElementTree as ET

ALLOWED = re.compile(r"SKIP: Intel\(R\) OpenCL needs an x86-64 CPU with SSE4\.2")
DEVICE = re.compile(r"^device: (.*) \((.*)\) on (.*)$", re.M)
COMPARED = re.compile(r"^comparing device \d+ \((.*)\) with device 0 \((.*)\)$", re.M)


def main():
    if len(sys.argv) != 3:
        sys.exit("usage: ctest-audit.py PASS_NAME REPORT.xml")
    name, path = sys.argv[1], sys.argv[2]
    try:
        suite = ET.parse(path).getroot()
    except (OSError, ET.ParseError) as e:
        sys.exit(f"ctest-audit: {path}: {e}")
    skips, allowed, devices, compared = [], [], {}, set()
    for case in suite.iter("testcase"):
        test = case.get("name")
        out = case.findtext("system-out") or ""
        lines = [l for l in out.splitlines() if l.startswith("SKIP:")]
        if case.find("skipped") is not None or case.get("status") == "notrun":
            lines = lines or ["SKIP: exited 77"]
        for l in lines:
            (allowed if ALLOWED.match(l) else skips).append(f"{test}: {l}")
        for dev, drv, plat in DEVICE.findall(out):
            devices.setdefault(f"{dev} [{plat} {drv}]", set()).add(test)
        for a, b in COMPARED.findall(out):
            compared.update((a, b))
    ran = "; ".join(f"{d}: {len(t)} tests" for d, t in sorted(devices.items()))
    print(f"{name}: ran on {ran or 'no device'}"
          + (f"; portability compared {len(compared)} devices" if compared else ""))
    missing = []
    keys = list(devices)
    if not any(k.startswith("pthread") for k in keys):
        missing.append("PoCL pthread")
    if not any(k.startswith("basic") for k in keys):
        missing.append("PoCL basic")
    if not any("Intel(R) OpenCL" in k for k in keys) and not allowed:
        missing.append("Intel(R) OpenCL")
    for l in allowed:
        print(f"{name}: allowed skip: {l}")
    for l in skips:
        print(f"{name}: SKIPPED {l}")
    for m in missing:
        print(f"{name}: no test ran on {m}")
    if missing or (skips and os.environ.get("TERRABOX_ALLOW_SKIPS") != "1"):
        print(f"{name}: FAILED: the suite must run whole"
              + (" (TERRABOX_ALLOW_SKIPS=1 accepts the skips)" if skips else ""))
        return 1
    if skips:
        print(f"{name}: {len(skips)} skips accepted (TERRABOX_ALLOW_SKIPS=1)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
