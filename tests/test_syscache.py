"""The persistent cache of derived systems (bondgraph.syscache) and its JSON expression format.

A loaded system must be the derived one exactly: the same expression trees, so the same generated
C (byte for byte) and the same numbers (bit for bit) from every backend; a corrupt, tampered or
unwritable entry costs a rebuild and a warning, never an error; any change of the model-defining
code or of the structural key gives another entry.
"""

from __future__ import annotations

import dataclasses
import json
import pickle
import subprocess
import sys
import threading
import warnings
from pathlib import Path

import numpy as np
import pytest
import sympy

import stages
from bondgraph.codegen import emit_c
from bondgraph.exprjson import ExprFormatError, decode, encode
from bondgraph.numeric import BoundModel
from bondgraph.syscache import (SystemCacheWarning, cached_system, system_cache_dir,
                                system_key)
from stages import CALIBRATED, FrictionModel, Obstruction, StageModelError, Wall, build_stage


def _stage_builder(friction: FrictionModel = FrictionModel.SMOOTH, obstruction=None):
    return lambda: build_stage(CALIBRATED, friction=friction, obstruction=obstruction,
                               cache=False).system


def _entry(d: Path) -> Path:
    (entry,) = d.glob("system-*.json")
    return entry


def _numbers(system, jacobian: bool = True) -> bytes:
    bm = BoundModel(system)
    rng = np.random.default_rng(7)
    scale = np.array([5.0, 300.0, 0.02, 0.02][:system.n_states])
    out = []
    for _ in range(25):
        x = rng.normal(size=system.n_states) * scale
        u = rng.normal(size=len(system.inputs)) * 10
        out += [bm.rhs(x, u).tobytes(), bm.outputs(x, u).tobytes()]
        if jacobian:
            out.append(bm.jacobian(x, u).tobytes())
    return b"".join(out)


@pytest.mark.parametrize("friction, obstruction", [
    (FrictionModel.SMOOTH, None), (FrictionModel.STICK_SLIP, None)])
def test_loaded_stage_is_the_derived_one_bit_for_bit(tmp_path: Path, friction,
                                                     obstruction) -> None:
    build = _stage_builder(friction, obstruction)
    derived = cached_system({"t": "stage"}, build, cache=tmp_path)  # a miss: derived, stored
    loaded = cached_system({"t": "stage"}, build, cache=tmp_path)   # a hit: read back
    assert loaded is not derived and loaded.causality is None
    for field in ("states", "rhs", "outputs", "variables", "bond_values", "loops"):
        assert getattr(loaded, field) == getattr(derived, field), field
    assert [sympy.srepr(e) for e in loaded.rhs] == [sympy.srepr(e) for e in derived.rhs]
    assert [p.value for p in loaded.parameters] == [p.value for p in derived.parameters]
    # every number of the numpy/Python backend, bit for bit, and (for the default stage: it
    # takes seconds of sympy) the generated C, byte for byte
    assert _numbers(loaded, obstruction is None) == _numbers(derived, obstruction is None)
    if friction is FrictionModel.SMOOTH and obstruction is None:
        # one of the two is generated, the other read back from the artifact stored beside
        # the entry: the round trip is byte for byte
        assert dataclasses.asdict(emit_c(loaded)) == dataclasses.asdict(emit_c(derived))
        assert len(list(tmp_path.glob("emit_c-*.json"))) == 1


def test_a_system_with_foreign_symbols_is_not_stored(tmp_path: Path) -> None:
    # the wall stage's component variables still read the contact input that close_contact
    # substituted away from rhs and outputs: such a system is derived every time
    build = _stage_builder(obstruction=Obstruction(wall=Wall(position=0.01)))
    s = cached_system({"t": "wall"}, build, cache=tmp_path)
    assert not list(tmp_path.glob("*.json"))
    assert "wall.force" in s.output_names


def test_the_stage_from_the_cache_drives_the_same_closed_loop(tmp_path: Path) -> None:
    fresh = build_stage(CALIBRATED, cache=False)
    cold = build_stage(CALIBRATED, cache=tmp_path / "c")
    assert _entry(tmp_path / "c").stat().st_size > 0
    loaded = cached_system({"t": "stage"}, _stage_builder(), cache=tmp_path / "c2")
    loaded = cached_system({"t": "stage"}, _stage_builder(), cache=tmp_path / "c2")
    ctl = stages.PDController.stiff()
    runs = [stages.run_closed_loop(dataclasses.replace(fresh, system=s), 1e-3, 0.05, ctl,
                                   backend=stages.sim.Backend.NUMPY)
            for s in (fresh.system, cold.system, loaded)]
    for r in runs[1:]:
        assert np.array_equal(r.position, runs[0].position)
        assert np.array_equal(r.current, runs[0].current)


def test_a_loaded_stage_rebuilds_its_causal_graph_on_first_read(tmp_path: Path) -> None:
    build_stage(CALIBRATED, cache=tmp_path)      # stores the entry
    fresh = build_stage(CALIBRATED, cache=False).system
    out = subprocess.run(
        [sys.executable, "-c",
         "import json, pickle, stages.model as sm; "
         f"s = sm.build_stage(sm.CALIBRATED, cache={str(tmp_path)!r}).system; "
         "lazy = type(s.__dict__['_causality_value']).__name__; "
         "t = pickle.loads(pickle.dumps(s)); c = s.causality; "
         "print(json.dumps([lazy, t.rhs == s.rhs, list(t.causality.setter), list(c.setter), "
         "sorted(e.name for e in c.topology.elements)]))"],
        capture_output=True, text=True)
    assert out.returncode == 0, out.stderr[-3000:]
    lazy, unpickled, setter_unpickled, setter, names = json.loads(out.stdout)
    assert lazy == "Deferred" and unpickled is True
    assert setter == setter_unpickled == list(fresh.causality.setter)
    assert names == sorted(e.name for e in fresh.causality.topology.elements)


def test_a_corrupt_entry_is_rebuilt_with_a_warning(tmp_path: Path) -> None:
    from bondgraph.library import rc_circuit
    first = cached_system({"m": "rc"}, lambda: rc_circuit().compile(), cache=tmp_path)
    entry = _entry(tmp_path)
    for garbage in ("{not json", json.dumps({"format": 1, "key": "0" * 64, "system": {}}), ""):
        entry.write_text(garbage)
        with pytest.warns(SystemCacheWarning, match=r"system cache entry .* is unreadable"):
            again = cached_system({"m": "rc"}, lambda: rc_circuit().compile(), cache=tmp_path)
        assert again.rhs == first.rhs
        with warnings.catch_warnings():
            warnings.simplefilter("error")  # rewritten: a clean hit now
            hit = cached_system({"m": "rc"}, lambda: pytest.fail("rebuilt"), cache=tmp_path)
        assert hit.rhs == first.rhs


def test_an_entry_with_a_stray_symbol_is_rejected(tmp_path: Path) -> None:
    # lambdify prints a symbol that is not one of its arguments by its name: a name in the
    # file must never reach a printer, so any symbol besides the system's own is refused
    from bondgraph.library import rc_circuit
    cached_system({"m": "rc"}, lambda: rc_circuit().compile(), cache=tmp_path)
    entry = _entry(tmp_path)
    doc = json.loads(entry.read_text())
    table = doc["system"]["expressions"]
    table["nodes"].append(["S", "__import__('os').getcwd()", {"real": True}])
    table["roots"][1] = len(table["nodes"]) - 1      # the first rhs
    entry.write_text(json.dumps(doc))
    with pytest.warns(SystemCacheWarning, match=r"uses \[\"__import__"):
        got = cached_system({"m": "rc"}, lambda: rc_circuit().compile(), cache=tmp_path)
    assert got.rhs == rc_circuit().compile().rhs


def test_the_generated_c_is_kept_beside_the_entry(tmp_path: Path) -> None:
    from bondgraph.library import rc_circuit
    plain = emit_c(rc_circuit().compile())
    s = cached_system({"m": "rc"}, lambda: rc_circuit().compile(), cache=tmp_path)
    assert emit_c(s.with_parameters({})) == plain   # generated and stored (parameters: p[])
    (art,) = tmp_path.glob("emit_c-*.json")
    again = cached_system({"m": "rc"}, lambda: pytest.fail("rebuilt"), cache=tmp_path)
    assert emit_c(again) == plain                    # read back
    art.write_text("[1, 2")
    again = cached_system({"m": "rc"}, lambda: pytest.fail("rebuilt"), cache=tmp_path)
    with pytest.warns(SystemCacheWarning, match="artifact .* is unreadable"):
        assert emit_c(again) == plain                # corrupt: generated again
    assert json.loads(art.read_text())["system"]["rhs_body"] == plain.rhs_body


def test_a_tampered_entry_never_becomes_code(tmp_path: Path) -> None:
    from bondgraph.library import rc_circuit
    cached_system({"m": "rc"}, lambda: rc_circuit().compile(), cache=tmp_path)
    entry = _entry(tmp_path)
    doc = json.loads(entry.read_text())
    doc["system"]["expressions"]["nodes"].append(["A", "eval", [0]])
    doc["system"]["expressions"]["roots"][1] = len(doc["system"]["expressions"]["nodes"]) - 1
    entry.write_text(json.dumps(doc))
    with pytest.warns(SystemCacheWarning, match="'eval' is not in the table"):
        got = cached_system({"m": "rc"}, lambda: rc_circuit().compile(), cache=tmp_path)
    assert got.rhs == rc_circuit().compile().rhs


@pytest.mark.parametrize("doc, message", [
    ({"nodes": [["A", "exec", []]], "roots": [0]}, "'exec' is not in the table"),
    ({"nodes": [["S", "x", {"real": "yes"}]], "roots": [0]}, "bad symbol node"),
    ({"nodes": [["I", 1.5]], "roots": [0]}, "expected an integer, got 1.5"),
    ({"nodes": [["I", 1], ["A", "Add", [0, 1]]], "roots": [1]}, "node reference 1 out of range"),
    ({"nodes": [["I", 1]], "roots": [-1]}, "node reference -1 out of range"),
    ({"nodes": [["Z"]], "roots": [0]}, "unknown node kind 'Z'"),
    ({"roots": [0]}, "invalid expression table: KeyError"),
])
def test_decode_rejects_anything_but_the_table(doc, message) -> None:
    with pytest.raises(ExprFormatError, match=message):
        decode(doc)


def test_encode_refuses_what_it_cannot_rebuild() -> None:
    x = sympy.Symbol("x", real=True)
    with pytest.raises(ExprFormatError, match=r"besselj .* not in the table"):
        encode([sympy.besselj(0, x)])
    with pytest.raises(ExprFormatError, match="dummy symbol"):
        encode([sympy.Dummy("d") + x])


def test_unevaluated_trees_and_floats_survive_exactly() -> None:
    x, y = sympy.Symbol("x", real=True), sympy.Symbol("y", positive=True)
    with sympy.evaluate(False):
        raw = sympy.Add(x, sympy.Add(x, y), sympy.Max(-x, sympy.Integer(0)))
    exprs = [raw, sympy.Float("0.1", 30) * x, sympy.Rational(-7, 3) * y ** sympy.Rational(1, 2),
             sympy.pi * sympy.tanh(x / y) + sympy.Abs(x) - sympy.oo * 0 + sympy.exp(-x)]
    back = decode(json.loads(json.dumps(encode(exprs))))
    assert [sympy.srepr(e) for e in back] == [sympy.srepr(e) for e in exprs]
    assert back[1].args[0]._prec == exprs[1].args[0]._prec


def test_the_key_follows_the_code_and_the_structure(tmp_path: Path) -> None:
    src = tmp_path / "model_source.py"
    src.write_text("R = 1\n")
    k1 = system_key({"n": 1}, [src])
    assert system_key({"n": 1}, [src]) == k1
    assert system_key({"n": 2}, [src]) != k1
    src2 = tmp_path / "model_source2.py"
    src2.write_text("R = 2\n")
    assert system_key({"n": 1}, [src2]) != k1


def test_two_writers_leave_one_complete_entry(tmp_path: Path) -> None:
    from bondgraph.library import rc_circuit
    gate = threading.Barrier(2)

    def build():
        gate.wait()  # both miss, both derive, both write the same entry
        return rc_circuit().compile()
    got: list = []
    threads = [threading.Thread(target=lambda: got.append(
        cached_system({"m": "rc2"}, build, cache=tmp_path))) for _ in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert len(got) == 2 and got[0].rhs == got[1].rhs
    assert [p.name for p in tmp_path.iterdir()] == [_entry(tmp_path).name]  # no temp file left
    assert cached_system({"m": "rc2"}, lambda: pytest.fail("rebuilt"),
                         cache=tmp_path).rhs == got[0].rhs


def test_an_unwritable_cache_costs_only_the_rebuild(tmp_path: Path) -> None:
    from bondgraph.library import rc_circuit
    blocker = tmp_path / "a-file"
    blocker.write_text("")
    with pytest.warns(SystemCacheWarning, match="cannot write the system cache entry"):
        s = cached_system({"m": "rc"}, lambda: rc_circuit().compile(), cache=blocker / "sub")
    assert s.state_names == ("C.v",)


def test_cache_off(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from bondgraph.library import rc_circuit
    monkeypatch.setenv("BONDGRAPH_SYSTEM_CACHE", "off")
    assert system_cache_dir() is None
    monkeypatch.setenv("BONDGRAPH_SYSTEM_CACHE", str(tmp_path / "here"))
    assert system_cache_dir() == tmp_path / "here"
    monkeypatch.delenv("BONDGRAPH_SYSTEM_CACHE")
    monkeypatch.delenv("BONDGRAPH_CACHE", raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert system_cache_dir() == tmp_path / "xdg" / "bondgraph" / "systems"
    monkeypatch.setenv("BONDGRAPH_CACHE", str(tmp_path / "root"))
    assert system_cache_dir() == tmp_path / "root" / "systems"
    cached_system({"m": "rc"}, lambda: rc_circuit().compile(), cache=False)
    assert not (tmp_path / "root").exists()


def test_build_stage_rejects_a_bad_cache_argument() -> None:
    with pytest.raises(StageModelError, match="cache must be a directory, True or False"):
        build_stage(CALIBRATED, cache=3)  # type: ignore[arg-type]


def test_lazy_stages_package_exports_every_name() -> None:
    assert set(stages.__all__) <= set(dir(stages))
    for name in stages.__all__:
        assert getattr(stages, name) is not None
    with pytest.raises(AttributeError, match="has no attribute 'nothing_here'"):
        stages.nothing_here  # noqa: B018
    out = subprocess.run([sys.executable, "-c",
                          "import sys, stages.model; print('stages.sim' in sys.modules, "
                          "'stages.study' in sys.modules)"],
                         capture_output=True, text=True)
    assert out.returncode == 0, out.stderr[-3000:]
    assert out.stdout.split() == ["False", "False"]
