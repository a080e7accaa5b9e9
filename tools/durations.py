"""Per-file test times of a ``tools/test.sh`` run, from its JUnit reports (``.test-report/*.xml``).

    python tools/durations.py [REPORT_DIR]             # one run: a table, slowest file first
    python tools/durations.py BEFORE_DIR AFTER_DIR     # two runs side by side, with the change

A file's time is the sum of its tests' times (setup, call and teardown, as pytest reports them in
the XML); with 2 xdist workers the phase's wall time is about half the sum of its files. The phase
(graph, serial, nograph) is the report's file name.
"""

from __future__ import annotations

import sys
import xml.etree.ElementTree as ET
from collections import defaultdict
from pathlib import Path


def per_file(report: Path) -> dict[tuple[str, str], tuple[int, float]]:
    """``{(phase, test file): (tests, seconds)}`` of the JUnit reports in ``report``."""
    xmls = sorted(report.glob("*.xml"))
    if not xmls:
        raise SystemExit(f"durations: no JUnit report (*.xml) in {report}; run bash tools/test.sh first")
    out: dict[tuple[str, str], list[float]] = defaultdict(lambda: [0, 0.0])
    for xml in xmls:
        try:
            root = ET.parse(xml).getroot()
        except ET.ParseError as exc:
            raise SystemExit(f"durations: {xml} is not a JUnit report: {exc}") from None
        for case in root.iter("testcase"):
            # classname "test.test_core_sim" (a module) or "test.test_x.TestClass" (a class in it)
            parts = case.get("classname", "").split(".")
            module = next((p for p in parts if p.startswith("test_")), parts[-1] if parts else "?")
            entry = out[(xml.stem, f"{module}.py")]
            entry[0] += 1
            entry[1] += float(case.get("time", "0") or 0.0)
    return {k: (int(n), t) for k, (n, t) in out.items()}


def main(argv: list[str]) -> int:
    if len(argv) > 2:
        raise SystemExit("usage: python tools/durations.py [REPORT_DIR] | BEFORE_DIR AFTER_DIR")
    dirs = [Path(a) for a in argv] or [Path(__file__).resolve().parent.parent / ".test-report"]
    runs = [per_file(d) for d in dirs]
    keys = sorted(set().union(*runs), key=lambda k: (k[0], -max(r.get(k, (0, 0.0))[1] for r in runs)))
    if len(runs) == 1:
        print("| phase | file | tests | s |\n|---|---|---:|---:|")
        for k in keys:
            n, t = runs[0][k]
            print(f"| {k[0]} | {k[1]} | {n} | {t:.1f} |")
    else:
        print("| phase | file | tests before | s before | tests after | s after | change s |")
        print("|---|---|---:|---:|---:|---:|---:|")
        for k in keys:
            (n0, t0), (n1, t1) = runs[0].get(k, (0, 0.0)), runs[1].get(k, (0, 0.0))
            print(f"| {k[0]} | {k[1]} | {n0} | {t0:.1f} | {n1} | {t1:.1f} | {t1 - t0:+.1f} |")
    for phase in sorted({k[0] for k in keys}):
        sums = [sum(t for (p, _), (_, t) in r.items() if p == phase) for r in runs]
        print(f"{phase}: " + " -> ".join(f"{s:.0f} s in tests" for s in sums))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
