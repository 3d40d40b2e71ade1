"""The learned isolation: decision forests on the isolation window's features.

The signature table of :mod:`.isolation` reads a few hand-picked sums of the 60 ms window; a
classifier trained on simulated faults reads all of :data:`~.isolation.FEATURES` (the
disturbance at detection, mid-window and end, its regression on the drive force and on the
velocity, the travel, the share of ticks with frozen counts, the largest count jump, with
current sensing the electrical residual against ``V/R``). Training needs scikit-learn (the
optional extra ``learn``: ``pip install bondgraph-twin[learn]``); the trained forests are plain
numbers (:class:`Forests`, JSON in the supervisor file and in the shipped
``stages/supervisor/classifier.json``) evaluated here in Python or numpy, so running a
supervisor never needs scikit-learn. Without a trained model the signature table decides.

Training data (:func:`training_set`): units drawn 10-20 % away from the calibrated set (seeds
apart from the benchmark's), each fitted on its own nominal running, the fault catalogue of
:mod:`.benchmark` injected at random onsets, with and without current sensing; a sample is the
feature vector at the end of the first isolation window after the onset, its label the class
of the injected fault. ``python -m stages.supervisor.learn --out FILE`` trains and writes the
model (the defaults, 6 units x 10 runs per fault, size, wall side and sensing, seed 101, 25
trees of depth 12, give the shipped ``classifier.json``; the batches run on two forked
processes and come back in job order, so the file does not depend on the scheduling).

Examples
--------
>>> f = Forest.from_arrays(feature=[0, -1, -1], threshold=[0.5, 0.0, 0.0], left=[1, -1, -1],
...                        right=[2, -1, -1], value=[0, 1, 3], roots=[0])
>>> f.predict_one((0.2,)), f.predict_one((0.9,))
(1.0, 3.0)
>>> Forest.from_dict(f.to_dict()) == f
True
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from ..errors import StageError

__all__ = ["Forest", "Forests", "shipped_forests", "train_forest", "LearnError",
           "MODEL_FORMAT"]

MODEL_FORMAT = "stage-twin isolation forests v1"


class LearnError(StageError, RuntimeError):
    """Training needs scikit-learn, or a model file is malformed."""


def _ints(v: Any, what: str, where: str) -> tuple[int, ...]:
    if not isinstance(v, (list, tuple)) or not all(isinstance(x, int) for x in v):
        raise LearnError(f"{where}: forest field '{what}' must be a list of integers")
    return tuple(v)


@dataclass(frozen=True)
class Forest:
    """Decision trees as flat node arrays (all trees concatenated).

    Attributes
    ----------
    feature, threshold : tuple
        Split of each node: go left when ``x[feature] <= threshold`` (leaves: ``-1``).
    left, right : tuple of int
        Children (``-1`` at a leaf).
    value : tuple of int
        Class code at each leaf (1..7 of :data:`~.kernel.FAULT_CODES`).
    roots : tuple of int
        Root node of each tree; the forest's answer is the most voted class.
    """

    feature: tuple[int, ...]
    threshold: tuple[float, ...]
    left: tuple[int, ...]
    right: tuple[int, ...]
    value: tuple[int, ...]
    roots: tuple[int, ...]

    @classmethod
    def from_arrays(cls, **a: Any) -> "Forest":
        """From sequences (lists or arrays) of the fields."""
        return cls(tuple(int(x) for x in a["feature"]),
                   tuple(float(x) for x in a["threshold"]),
                   tuple(int(x) for x in a["left"]), tuple(int(x) for x in a["right"]),
                   tuple(int(x) for x in a["value"]), tuple(int(x) for x in a["roots"]))

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON data."""
        return {"feature": list(self.feature), "threshold": list(self.threshold),
                "left": list(self.left), "right": list(self.right), "value": list(self.value),
                "roots": list(self.roots)}

    @classmethod
    def from_dict(cls, d: Mapping[str, Any], where: str = "forest") -> "Forest":
        """Inverse of :meth:`to_dict` (checks the shapes)."""
        if not isinstance(d, Mapping):
            raise LearnError(f"{where}: a forest must be a JSON object")
        ints = {k: _ints(d.get(k), k, where) for k in ("feature", "left", "right", "value",
                                                       "roots")}
        thr = d.get("threshold")
        if not isinstance(thr, (list, tuple)) or not all(
                isinstance(x, (int, float)) and math.isfinite(x) for x in thr):
            raise LearnError(f"{where}: forest field 'threshold' must be a list of numbers")
        n = len(thr)
        if any(len(ints[k]) != n for k in ("feature", "left", "right", "value")) or any(
                not 0 <= r < n for r in ints["roots"]) or not ints["roots"]:
            raise LearnError(f"{where}: forest arrays of different lengths or a root outside "
                             "them; retrain with 'python -m stages.supervisor.learn'")
        return cls(ints["feature"], tuple(float(x) for x in thr), ints["left"], ints["right"],
                   ints["value"], ints["roots"])

    def predict_one(self, x: Sequence[float]) -> float:
        """The voted class code of one feature vector (Python floats)."""
        feat, thr, lft, rgt, val = self.feature, self.threshold, self.left, self.right, self.value
        votes: dict[int, int] = {}
        for node in self.roots:
            while lft[node] >= 0:
                node = lft[node] if x[feat[node]] <= thr[node] else rgt[node]
            c = val[node]
            votes[c] = votes.get(c, 0) + 1
        return float(max(sorted(votes), key=lambda c: votes[c]))

    def predict_rows(self, X: np.ndarray) -> np.ndarray:
        """Voted class codes of the rows of ``X`` (numpy, all trees at once)."""
        feat, thr = np.asarray(self.feature), np.asarray(self.threshold)
        lft, rgt, val = np.asarray(self.left), np.asarray(self.right), np.asarray(self.value)
        R = X.shape[0]
        node = np.tile(np.asarray(self.roots), (R, 1))
        rows = np.arange(R)[:, None]
        while True:
            inner = lft[node] >= 0
            if not inner.any():
                break
            f = np.where(inner, feat[node], 0)
            go_left = X[rows, f] <= thr[node]
            node = np.where(inner, np.where(go_left, lft[node], rgt[node]), node)
        cls = val[node]                                   # (R, trees)
        votes = np.stack([(cls == c).sum(axis=1) for c in range(8)], axis=1)
        return np.argmax(votes, axis=1).astype(float)


@dataclass(frozen=True)
class Forests:
    """The learned isolation of a supervisor: one forest without, one with current sensing.

    ``predict`` is what :func:`~stages.supervisor.kernel.tick` calls at the end of an isolation
    window (floats for one run, arrays for a batch).
    """

    no_current: Forest
    current: Forest
    features: tuple[str, ...]
    notes: Mapping[str, Any] | None = None

    def predict(self, ns: Any, feats: tuple[Any, ...], decide: Any, has_i: bool, t_det: Any,
                table: Any) -> Any:
        """Class codes where ``decide`` (elsewhere 0; the ``table`` codes are not used)."""
        f = self.current if has_i else self.no_current
        if isinstance(decide, (bool, np.bool_)):
            return f.predict_one([float(v) for v in feats])
        rows = np.flatnonzero(decide)
        out = np.zeros(np.shape(decide))
        if rows.size:
            X = np.column_stack([np.broadcast_to(np.asarray(v, dtype=float), out.shape)[rows]
                                 for v in feats])
            out[rows] = f.predict_rows(X)
        return out

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON data."""
        return {"format": MODEL_FORMAT, "features": list(self.features),
                "no_current": self.no_current.to_dict(), "current": self.current.to_dict(),
                "notes": dict(self.notes or {})}

    @classmethod
    def from_dict(cls, d: Mapping[str, Any], where: str = "classifier") -> "Forests":
        """Inverse of :meth:`to_dict` (checks the format tag and the feature names)."""
        from .isolation import FEATURES
        if not isinstance(d, Mapping) or d.get("format") != MODEL_FORMAT:
            raise LearnError(f"{where}: the classifier is not '{MODEL_FORMAT}'; retrain with "
                             "'python -m stages.supervisor.learn'")
        if tuple(d.get("features", ())) != FEATURES:
            raise LearnError(f"{where}: the classifier was trained on other features than "
                             f"{', '.join(FEATURES)} (a file of an earlier version); refit the "
                             "supervisor with 'stage-twin supervisor fit' (it copies the shipped "
                             "forests) or retrain with 'python -m stages.supervisor.learn'")
        return cls(Forest.from_dict(d.get("no_current", {}), where + " (no current)"),
                   Forest.from_dict(d.get("current", {}), where + " (current)"), FEATURES,
                   d.get("notes"))


def shipped_forests() -> Forests | None:
    """The forests shipped with the package (``stages/supervisor/classifier.json``), or
    ``None`` when there is none (the signature table decides)."""
    try:
        text = resources.files("stages.supervisor").joinpath("classifier.json").read_text()
    except (FileNotFoundError, OSError):
        return None
    return Forests.from_dict(json.loads(text), "stages/supervisor/classifier.json")


def train_forest(X: np.ndarray, y: np.ndarray, *, trees: int = 25, depth: int = 10,
                 seed: int = 0) -> Forest:
    """A random forest of ``X`` (samples x features) -> class codes ``y`` (scikit-learn).

    Raises
    ------
    LearnError
        scikit-learn is not installed.
    """
    try:
        from sklearn.ensemble import RandomForestClassifier
    except ImportError:
        raise LearnError("training the isolation classifier needs scikit-learn: pip install "
                         "'bondgraph-twin[learn]' (or scikit-learn); without it the signature "
                         "table isolates") from None
    rf = RandomForestClassifier(n_estimators=trees, max_depth=depth, min_samples_leaf=2,
                                class_weight="balanced", random_state=seed, n_jobs=1)
    rf.fit(X, y)
    feature: list[int] = []
    threshold: list[float] = []
    left: list[int] = []
    right: list[int] = []
    value: list[int] = []
    roots: list[int] = []
    for est in rf.estimators_:
        t = est.tree_
        off = len(feature)
        roots.append(off)
        leaf = t.children_left < 0
        feature += [int(f) if not lf else -1 for f, lf in zip(t.feature, leaf)]
        threshold += [float(v) if not lf else 0.0 for v, lf in zip(t.threshold, leaf)]
        left += [int(c) + off if c >= 0 else -1 for c in t.children_left]
        right += [int(c) + off if c >= 0 else -1 for c in t.children_right]
        value += [int(rf.classes_[int(np.argmax(v))]) for v in t.value[:, 0, :]]
    return Forest.from_arrays(feature=feature, threshold=threshold, left=left, right=right,
                              value=value, roots=roots)


class _Recorder:
    """A stand-in classifier that records the feature vectors of the decided rows (training
    data collection) and answers with the signature table."""

    def __init__(self) -> None:
        self.rows: list[np.ndarray] = []
        self.t_det: list[np.ndarray] = []
        self.X: list[np.ndarray] = []

    def predict(self, ns: Any, feats: tuple[Any, ...], decide: Any, has_i: bool, t_det: Any,
                table: Any) -> Any:
        rows = np.flatnonzero(decide)
        shape = np.shape(decide)
        self.rows.append(rows)
        self.t_det.append(np.broadcast_to(np.asarray(t_det, dtype=float), shape)[rows])
        self.X.append(np.column_stack([np.broadcast_to(np.asarray(v, dtype=float), shape)[rows]
                                       for v in feats]))
        return table


def training_set(units: int = 3, runs: int = 6, *, duration: float = 2.5, seed: int = 101,
                 progress: bool = False, workers: int = 2
                 ) -> dict[bool, tuple[np.ndarray, np.ndarray]]:
    """Features and labels of simulated faults, by current sensing (see the module doc); the
    batches (one per unit, wall side and sensing) run on ``workers`` forked processes."""
    from .batch import BatchSupervisor
    from .batchsim import _plant, simulate_batch
    from .benchmark import ABRUPT, CATALOGUE, EXPECTED, draw_unit, fault_specs, fit_units
    from .isolation import FEATURES
    from .kernel import FAULT_CODES
    from .parallel import fork_map
    rng = np.random.default_rng(seed)
    params = [draw_unit(rng) for _ in range(units)]
    _plant(1)                        # compiled once, before the workers fork
    cfgs = fit_units(params, seed=seed)
    kinds = [k for k in CATALOGUE if k in ABRUPT or k == "friction_drift"]
    cases = [(k, si) for k in kinds for si in range(3)]
    jobs = [(cur, side, u, seed * 7919 + done) for done, (cur, side, u) in enumerate(
        (c, sd, u) for c in (False, True) for sd in (1, -1) for u in range(units))]
    n = int(round(duration / 1e-3))

    def batch(job: tuple[bool, int, int, int], prog: Any) -> tuple[bool, list[Any], list[Any]]:
        cur, side, u, s = job
        ref, faults = fault_specs(np.random.default_rng(s), cases, runs, duration, side)
        rec = _Recorder()
        simulate_batch([params[u]] * len(faults), ref, faults=faults, side=side,
                       supervisor=BatchSupervisor(cfgs[(u, cur)], recorder=rec),
                       closed_loop=True, has_current=cur, seed=s, store=False,
                       progress=lambda k: prog(k * len(faults)))
        rows = np.concatenate(rec.rows) if rec.rows else np.zeros(0, int)
        td = np.concatenate(rec.t_det) if rec.t_det else np.zeros(0)
        X = np.concatenate(rec.X) if rec.X else np.zeros((0, len(FEATURES)))
        seen: set[int] = set()
        xs, ys = [], []
        for j in np.argsort(td, kind="stable"):
            r = int(rows[j])
            kind = cases[r // runs][0]
            if r in seen or td[j] < faults[r].t_on:
                continue
            seen.add(r)
            xs.append(X[j])
            ys.append(np.array(FAULT_CODES.index(EXPECTED[kind]) + 1))
        return cur, xs, ys

    out = fork_map(batch, jobs, workers=workers, total=len(jobs) * len(cases) * runs * n,
                   desc="training batches", show=progress)
    data: dict[bool, tuple[list[np.ndarray], list[np.ndarray]]] = {False: ([], []),
                                                                   True: ([], [])}
    for cur, xs, ys in out:
        data[cur][0].extend(xs)
        data[cur][1].extend(ys)
    return {c: (np.array(x), np.array(y)) for c, (x, y) in data.items()}


def train(units: int = 6, runs: int = 10, *, seed: int = 101, trees: int = 25, depth: int = 12,
          progress: bool = False, workers: int = 2) -> Forests:
    """Simulate the training set and fit both forests (needs scikit-learn)."""
    from .isolation import FEATURES
    data = training_set(units, runs, seed=seed, progress=progress, workers=workers)
    forests = {c: train_forest(X, y, trees=trees, depth=depth, seed=seed)
               for c, (X, y) in data.items()}
    notes = {"units": units, "runs": runs, "seed": seed, "trees": trees, "depth": depth,
             "samples": {"no current": int(data[False][1].size),
                         "current": int(data[True][1].size)}}
    return Forests(forests[False], forests[True], FEATURES, notes)


def main(argv: list[str] | None = None) -> int:
    """``python -m stages.supervisor.learn --out FILE``: train and write the forests."""
    ap = argparse.ArgumentParser(description="train the supervisor's isolation forests on "
                                 "simulated faults (needs scikit-learn)")
    ap.add_argument("--out", default=str(Path(__file__).with_name("classifier.json")))
    ap.add_argument("--units", type=int, default=6)
    ap.add_argument("--runs", type=int, default=10, help="runs per fault, size, side, sensing")
    ap.add_argument("--seed", type=int, default=101)
    ap.add_argument("--trees", type=int, default=25)
    ap.add_argument("--depth", type=int, default=12)
    ap.add_argument("--workers", type=int, default=2, help="processes")
    a = ap.parse_args(argv)
    try:
        f = train(a.units, a.runs, seed=a.seed, trees=a.trees, depth=a.depth, progress=True,
                  workers=a.workers)
    except LearnError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    Path(a.out).write_text(json.dumps(f.to_dict(), separators=(",", ":")) + "\n")
    print(f"wrote {a.out}: {f.notes}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
