"""Per-package branch coverage from coverage.py's JSON report, and the modules below a bar.

``make coverage`` writes ``out/coverage.json``; this prints, per package, the statements and
branches covered and coverage.py's combined figure, then a Markdown table of the modules whose
branch coverage is below ``--bar`` (90 %) with their missing branches (the table of
``docs/testing.md``; the missing lines are in coverage.py's own report).

Usage::

    python tools/coverage_summary.py out/coverage.json [--bar 90] [--min-branch 90]

``--min-branch`` makes the exit status 1 when a package's branch coverage is below it.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

PACKAGES = ("bondgraph", "stages")


def _pct(a: int, b: int) -> float:
    return 100.0 * a / b if b else 100.0


def summary(report: dict[str, Any], bar: float) -> tuple[dict[str, dict[str, int]], list[str]]:
    """``({package: totals}, markdown rows of the modules under ``bar`` % branch coverage)``."""
    keys = ("num_statements", "covered_lines", "num_branches", "covered_branches")
    totals = {p: dict.fromkeys(keys, 0) for p in PACKAGES}
    rows: list[tuple[str, str]] = []
    for name, f in sorted(report["files"].items()):
        pkg = Path(name).parts[0]
        if pkg not in totals:
            continue
        s = f["summary"]
        for k in totals[pkg]:
            totals[pkg][k] += s[k]
        nb, cb = s["num_branches"], s["covered_branches"]
        if nb and _pct(cb, nb) < bar:
            missing = ", ".join(f"{a}->{'exit' if b < 0 else b}"
                                for a, b in f.get("missing_branches", []))
            rows.append((name, f"| `{name}` | {cb}/{nb} = {_pct(cb, nb):.1f} % | {missing} |"))
    return totals, [r for _, r in rows]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("report", type=Path)
    ap.add_argument("--bar", type=float, default=90.0,
                    help="list the modules below this branch coverage [%%]")
    ap.add_argument("--min-branch", type=float, default=None,
                    help="exit 1 when a package's branch coverage is below this [%%]")
    args = ap.parse_args(argv)
    report = json.loads(args.report.read_text())
    totals, rows = summary(report, args.bar)
    print("| package | statements | branches | statements + branches |")
    print("| --- | --- | --- | --- |")
    low = False
    for pkg, t in totals.items():
        st, cl, br, cb = (t["num_statements"], t["covered_lines"], t["num_branches"],
                          t["covered_branches"])
        b = _pct(cb, br)
        low |= args.min_branch is not None and b < args.min_branch
        print(f"| `{pkg}` | {cl} / {st} = {_pct(cl, st):.1f} % | {cb} / {br} = **{b:.1f} %** | "
              f"{_pct(cl + cb, st + br):.1f} % |")
    print(f"\nModules below {args.bar:g} % branch coverage:\n")
    print("| module | branches taken | missing branches (line -> line) |")
    print("| --- | --- | --- |")
    print("\n".join(rows))
    return 1 if low else 0


if __name__ == "__main__":
    sys.exit(main())
