"""Mutation testing of the physics modules with mutmut, in a scratch copy of the repository.

mutmut (3.x) makes small changes to the source one at a time (an operator flipped, a constant
changed, an argument dropped) and runs the tests that cover the changed function; a mutant that
no test notices "survives". The score of a module is the share of its non-equivalent mutants that
the suite kills. Mutants that cannot change behaviour (equivalent mutants) are listed, with the
reason, in ``tools/mutation_equivalent.toml`` and left out of the score.

The run happens in a temporary copy of the tracked files, so the working tree is never mutated
(an interrupted run leaves nothing behind).

Usage::

    python tools/mutation.py                 # every physics module, whole suite (slow: hours)
    python tools/mutation.py --preset smoke  # the CI-sized subset (about a minute)
    python tools/mutation.py --module stages/encoder.py --tests tests/test_encoder.py
    python tools/mutation.py --preset smoke --min-score 0.9 --json

Exit status: 0 when every module reaches ``--min-score``, 1 otherwise, 2 for bad arguments.
"""

from __future__ import annotations

import argparse
import json
import re
import shutil
import subprocess
import sys
import tempfile
import tomllib
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

#: The modules whose mistakes are physics (issue 13), mutated by the full run.
PHYSICS_MODULES = (
    "bondgraph/derive.py", "bondgraph/twoports.py", "bondgraph/elements.py",
    "bondgraph/friction.py", "bondgraph/components/", "bondgraph/codegen/cprint.py",
    "bondgraph/codegen/csteps.py", "stages/model.py", "stages/encoder.py", "stages/control/",
    "stages/identify.py", "stages/supervisor/",
)

#: The CI-sized subset: one module with the tests that exercise it.
SMOKE = (("stages/encoder.py",), ("tests/test_encoder.py",))

STATUSES = ("killed", "survived", "timeout", "suspicious", "no tests", "skipped", "segfault")


@dataclass(frozen=True)
class ModuleScore:
    """Mutants of one module by outcome."""

    module: str
    counts: dict[str, int]
    equivalent: int
    survivors: tuple[str, ...]

    @property
    def scored(self) -> int:
        """Non-equivalent mutants that some test covers."""
        return sum(self.counts.values()) - self.counts.get("no tests", 0) \
            - self.counts.get("skipped", 0) - self.equivalent

    @property
    def score(self) -> float:
        """Killed (a timeout or a crash counts as killed) over scored mutants [-]."""
        k = self.counts.get("killed", 0) + self.counts.get("timeout", 0) \
            + self.counts.get("segfault", 0)
        return k / self.scored if self.scored else 1.0


def _tracked_files() -> list[str]:
    out = subprocess.run(["git", "ls-files", "-co", "--exclude-standard"], cwd=ROOT, check=True,
                         capture_output=True, text=True).stdout
    return [f for f in out.splitlines() if f and (ROOT / f).is_file()]


def _scratch_copy(dest: Path) -> None:
    for f in _tracked_files():
        target = dest / f
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(ROOT / f, target)


def _write_config(dest: Path, modules: tuple[str, ...], tests: tuple[str, ...]) -> None:
    text = (dest / "pyproject.toml").read_text()
    text = re.sub(r"\n\[tool\.mutmut\][^\[]*", "\n", text)
    lines = ["", "[tool.mutmut]",
             "paths_to_mutate = [" + ", ".join(json.dumps(m) for m in modules) + "]",
             "also_copy = [\"bondgraph\", \"stages\", \"tests\", \"examples\", \"README.md\"]",
             "pytest_add_cli_args = [\"-p\", \"no:cacheprovider\", \"-p\", \"no:randomly\"]",
             "pytest_add_cli_args_test_selection = ["
             + ", ".join(json.dumps(t) for t in tests) + "]", ""]
    (dest / "pyproject.toml").write_text(text + "\n".join(lines))


def _equivalent() -> dict[str, str]:
    path = ROOT / "tools" / "mutation_equivalent.toml"
    if not path.exists():
        return {}
    data = tomllib.loads(path.read_text())
    return {str(k): str(v) for k, v in data.get("equivalent", {}).items()}


def _module_of(mutant: str, modules: tuple[str, ...]) -> str:
    dotted = mutant.split(".x\u01c1")[0].split("__mutmut_")[0]
    for m in modules:
        stem = m.removesuffix(".py").rstrip("/").replace("/", ".")
        if dotted == stem or dotted.startswith(stem + "."):
            return m
    return dotted


def run(modules: tuple[str, ...], tests: tuple[str, ...], *, children: int,
        keep: Path | None = None) -> list[ModuleScore]:
    """Mutate ``modules`` in a scratch copy, run ``tests``, and score each module.

    ``keep``: run in this (new or empty) folder and leave it, so that ``mutmut show NAME`` run
    there prints a survivor's diff; default: a temporary folder, removed afterwards."""
    with tempfile.TemporaryDirectory(prefix="mutation-") as tmp:
        dest = Path(tmp) if keep is None else keep
        dest.mkdir(parents=True, exist_ok=True)
        _scratch_copy(dest)
        _write_config(dest, modules, tests)
        cmd = [sys.executable, "-m", "mutmut", "run", "--max-children", str(children)]
        proc = subprocess.run(cmd, cwd=dest, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                              text=True)
        if proc.returncode not in (0, 1):
            raise SystemExit(f"mutation: mutmut run failed (exit {proc.returncode}): "
                             f"{proc.stderr.strip().splitlines()[-1:]}")
        return score(dest, modules)


def score(dest: Path, modules: tuple[str, ...]) -> list[ModuleScore]:
    """Score the mutants of a (kept) run folder ``dest`` per module, leaving out the mutants
    listed in ``tools/mutation_equivalent.toml`` now (so a kept run can be scored again after
    that list was edited, without running the mutants again)."""
    res = subprocess.run([sys.executable, "-m", "mutmut", "results", "--all", "true"],
                         cwd=dest, capture_output=True, text=True, check=True).stdout
    equivalent = _equivalent()
    table: dict[str, dict[str, int]] = {}
    eq: dict[str, int] = {}
    surv: dict[str, list[str]] = {}
    for line in res.splitlines():
        name, sep, status = line.strip().rpartition(": ")
        if not sep or status not in STATUSES:
            continue
        mod = _module_of(name, modules)
        if name in equivalent:
            eq[mod] = eq.get(mod, 0) + 1
        elif status == "survived":
            surv.setdefault(mod, []).append(name)
        row = table.setdefault(mod, {})
        row[status] = row.get(status, 0) + 1
    return [ModuleScore(m, table[m], eq.get(m, 0), tuple(surv.get(m, ()))) for m in sorted(table)]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description="Mutation testing of the physics modules (mutmut).")
    ap.add_argument("--preset", choices=("full", "smoke"), default="full",
                    help="full: every physics module against the whole suite; smoke: the "
                         "CI-sized subset (default: full)")
    ap.add_argument("--module", action="append", default=[],
                    help="a module or package path to mutate (repeatable; overrides --preset)")
    ap.add_argument("--tests", action="append", default=[],
                    help="test files or folders to run (repeatable; default: tests/)")
    ap.add_argument("--min-score", type=float, default=0.0,
                    help="fail (exit 1) when a module scores below this share (default: 0)")
    ap.add_argument("--children", type=int, default=2,
                    help="parallel test processes (default: 2, the cores of this machine)")
    ap.add_argument("--json", action="store_true", help="print JSON instead of a table")
    ap.add_argument("--keep", type=Path, default=None,
                    help="run in this folder (outside the repository) and keep it, for "
                         "`mutmut show NAME` there (default: a temporary folder)")
    ap.add_argument("--rescore", type=Path, default=None,
                    help="do not run: score the run kept in this folder again with the "
                         "current equivalents list (give the same --module arguments)")
    args = ap.parse_args(argv)
    if not 0.0 <= args.min_score <= 1.0:
        ap.error("--min-score is a share between 0 and 1")
    if args.children < 1:
        ap.error("--children must be at least 1")
    if args.module:
        modules, tests = tuple(args.module), tuple(args.tests or ["tests/"])
    elif args.preset == "smoke":
        modules, tests = SMOKE
    else:
        modules, tests = PHYSICS_MODULES, tuple(args.tests or ["tests/"])
    missing = [p for p in modules + tests if not (ROOT / p).exists()]
    if missing:
        ap.error(f"not found in the repository: {', '.join(missing)}")
    if args.keep is not None:
        keep = args.keep.resolve()
        if keep.is_relative_to(ROOT) or (keep.exists() and any(keep.iterdir())):
            ap.error(f"--keep {args.keep}: give a new or empty folder outside the repository")
    if args.rescore is not None:
        if not (args.rescore / "mutants").is_dir():
            ap.error(f"--rescore {args.rescore}: not a folder kept by --keep (no mutants/)")
        scores = score(args.rescore.resolve(), modules)
    else:
        scores = run(modules, tests, children=args.children,
                     keep=None if args.keep is None else args.keep.resolve())
    if args.json:
        print(json.dumps([{"module": s.module, "score": s.score, "scored": s.scored,
                           "equivalent": s.equivalent, **s.counts,
                           "survivors": list(s.survivors)} for s in scores], indent=2))
    else:
        print(f"{'module':40s} {'mutants':>8s} {'killed':>7s} {'survived':>9s} "
              f"{'equiv.':>7s} {'score':>7s}")
        for s in scores:
            print(f"{s.module:40s} {sum(s.counts.values()):8d} {s.counts.get('killed', 0):7d} "
                  f"{s.counts.get('survived', 0):9d} {s.equivalent:7d} {s.score:7.1%}")
            for name in s.survivors:
                print(f"    survived: {name}")
    low = [s for s in scores if s.score < args.min_score]
    if not scores:
        print("mutation: no mutant was scored; mutmut stops when a selected test fails on the "
              "unmutated code: run the --tests files with pytest first", file=sys.stderr)
        return 1
    if low:
        print("mutation: below --min-score " + ", ".join(f"{s.module} {s.score:.1%}" for s in low),
              file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
