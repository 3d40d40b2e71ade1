"""The twin supervisor: the twin's physics, the observer design, the CUSUM design against
Siegmund's approximation, batch = scalar, fitting to a unit that differs from the twin, the
detections and classes on simulated faults, the run-time NaN latch, and the error paths."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from stages import CALIBRATED, Measurement, PDController, build_stage, run_closed_loop
from stages.obstruction import Wall
from stages.errors import StageParameterError, StageSignalError
from stages.logs import LogFormatError
from stages.supervisor import (BatchSupervisor, Mode, SupervisorConfig, SupervisorFileError,
                               SupervisorLog, TwinModel, TwinSupervisor, detect, fit_supervisor,
                               load_supervisor, read_supervisor_log, save_supervisor,
                               write_supervisor_log)
from stages.supervisor.batchsim import FaultSpec, simulate_batch
from stages.supervisor.fitting import cusum_threshold
from stages.supervisor.loop import run_supervised
from stages.supervisor.twin import observer_gains

#: a unit 15 % away from the twin's parameter set
UNIT = CALIBRATED.with_values({"R": CALIBRATED.R * 1.15, "Kb": CALIBRATED.Kb * 0.87,
                               "Ka": CALIBRATED.Kb * 0.87, "b_pos": CALIBRATED.b_pos * 1.15,
                               "Fc_neg": CALIBRATED.Fc_neg * 0.85,
                               "Fs_neg": CALIBRATED.Fs_neg * 0.85})
CPM = TwinModel.from_params(CALIBRATED).counts_per_metre
STIFF = PDController(kp=1e5)
SOFT = PDController(kp=3e4)


def _ref(t: float) -> float:
    return 0.4e-3 * (1 - math.cos(2 * math.pi * 0.5 * t)) + 0.2e-3 * math.sin(2 * math.pi * 1.3 * t)


def _log(run, name: str, current: bool = False) -> SupervisorLog:  # type: ignore[no-untyped-def]
    return SupervisorLog(run.t, run.voltage, run.counts, run.reference,
                         run.current if current else None, name=name)


@pytest.fixture(scope="module")
def nominal() -> SupervisorLog:
    return _log(run_supervised(UNIT, _ref, 25.0, stiff=STIFF, soft=SOFT), "nominal.csv")


@pytest.fixture(scope="module")
def fitted(nominal: SupervisorLog) -> SupervisorConfig:
    return fit_supervisor([nominal])


def test_twin_terminal_velocity_matches_the_compiled_stage() -> None:
    # (T1) at steady state: G V = F(v); the compiled 3-state stage under 24 V settles there too
    tw = TwinModel.from_params(CALIBRATED)
    lo, hi = 0.0, 0.05
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if tw.G * 24.0 > tw.friction(mid) else (lo, mid)
    stage = build_stage(CALIBRATED)
    from stages.sim import make_plant_stepper
    step = make_plant_stepper(stage, 1e-3, 8, CALIBRATED).step_list
    x = stage.initial_state(0.0).tolist()
    for _ in range(600):
        x1 = step(x, [24.0, 0.0])
        v = (x1[2] - x[2]) / 1e-3
        x = x1
    assert v == pytest.approx(lo, rel=0.01)


def test_observer_poles_are_where_ackermann_put_them() -> None:
    M, dt, w = 16000.0, 1e-3, 250.0
    lx, lv, ld = observer_gains(M, dt, w)
    A = np.array([[1.0, dt, -dt * dt / (2 * M)], [0.0, 1.0, -dt / M], [0.0, 0.0, 1.0]])
    L = np.array([[lx], [lv], [ld]])   # the kernel corrects x, v, d by L e (e in metres)
    E = (np.eye(3) - L @ np.array([[1.0, 0.0, 0.0]])) @ A
    assert np.allclose(np.abs(np.linalg.eigvals(E)), math.exp(-w * dt), atol=2e-3)


def test_cusum_threshold_agrees_with_siegmund_for_white_noise() -> None:
    rng = np.random.default_rng(7)
    k, arl0 = 0.5, 50.0       # [sigma], [s] at 1 kHz: 50 000 samples between false alarms
    h, _ = cusum_threshold(rng.standard_normal(200_000), k, 1e-3, arl0, safety=0.0, h_min=0.0)
    # Siegmund: one-sided ARL0 = (exp(2k b) - 2k b - 1) / (2 k^2), b = h + 1.166; two sides halve
    b = h + 1.166
    arl_two = 0.5 * (math.exp(2 * k * b) - 2 * k * b - 1) / (2 * k * k) * 1e-3
    assert arl0 / 3 < arl_two < arl0 * 3


def test_batch_supervisor_agrees_with_the_scalar_one_tick_by_tick() -> None:
    n = 1000
    t = np.arange(n) * 1e-3
    ref = np.vstack([0.3e-3 * (1 - np.cos(2 * np.pi * 0.5 * t))] * 3)
    cfg = SupervisorConfig.from_params(CALIBRATED, fitted=True)
    faults = [FaultSpec(), FaultSpec("wall", 0.6, 1e8), FaultSpec("load", 0.6, -600.0)]
    out = simulate_batch([UNIT] * 3, ref, faults=faults, supervisor=BatchSupervisor(cfg))
    last = out.extra["supervisor_state"]
    sup = TwinSupervisor(cfg)
    cpm = cfg.twin.counts_per_metre
    for r in range(3):
        s = sup.init()
        applied = 0.0
        for k in range(n):
            c = int(out.counts[r, k])
            _, s = sup.step(s, t[k], Measurement(t[k], c, c / cpm), ref[r, k],
                            applied)
            applied = out.voltage[r, k]
        assert s.dh == pytest.approx(last.dh[r], rel=1e-9, abs=1e-6)
        assert s.fault == last.fault[r] and s.t_det == last.t_det[r]
    assert last.fault[0] == 0.0 and last.fault[1] == 1.0      # nominal quiet; the wall found


def test_fit_calibrates_the_twin_to_the_unit(fitted: SupervisorConfig) -> None:
    true = TwinModel.from_params(UNIT)
    nominal = TwinModel.from_params(CALIBRATED)
    scale = nominal.M / true.M                   # M is kept: forces come out in its scale
    assert fitted.twin.G == pytest.approx(true.G * scale, rel=0.05)
    assert fitted.twin.B_pos == pytest.approx(true.B_pos * scale, rel=0.08)
    for tag in ("pos", "neg"):                   # the breakaway level Fs = Fc + dS of the unit
        fs = getattr(fitted.twin, f"Fc_{tag}") + getattr(fitted.twin, f"dS_{tag}")
        assert fs == pytest.approx(getattr(UNIT, f"Fs_{tag}") * scale, rel=0.03)
    assert fitted.fitted and fitted.cusum_h > 0 and fitted.notes["seconds"] >= 24.9


@pytest.mark.parametrize("kind, expect", [("wall", "obstruction"), ("load", "load")])
def test_detect_finds_and_names_abrupt_faults(fitted: SupervisorConfig, kind: str,
                                              expect: str) -> None:
    t_on = 2.2
    if kind == "wall":
        probe = run_supervised(UNIT, _ref, t_on + 0.01, stiff=STIFF, soft=SOFT)
        side = 1 if probe.position[-1] > probe.position[-5] else -1
        run = run_supervised(UNIT, _ref, 3.0, stiff=STIFF, soft=SOFT,
                             wall=Wall(position=float(probe.position[2200]), side=side,
                                       stiffness=1e8, t_on=t_on))
    else:
        model = build_stage(UNIT)
        res = run_closed_loop(model, np.array([_ref(k * 1e-3) for k in range(3001)]), 3.0,
                              STIFF, load=lambda t: -700.0 if t >= t_on else 0.0)
        run = res
    found = detect(fitted, [_log(run, f"{kind}.csv")])
    assert len(found) >= 1
    assert found[0].fault == expect
    assert 0.0 <= found[0].time - t_on <= 0.02


def test_nominal_log_of_the_unit_gives_no_detection(fitted: SupervisorConfig) -> None:
    nom = run_supervised(UNIT, lambda t: 0.5e-3 * math.sin(2 * math.pi * 0.8 * t), 8.0,
                         stiff=STIFF, soft=SOFT)
    assert detect(fitted, [_log(nom, "other.csv")]) == []


def test_nan_measurement_latches_a_safe_stop(fitted: SupervisorConfig) -> None:
    sup = TwinSupervisor(fitted)
    s = sup.init()
    v, s = sup.step(s, 0.001, Measurement(0.001, 0, 0.0), 0.0, 0.0)
    v, s = sup.step(s, 0.002, Measurement(0.002, 0, 0.0, current=math.nan), 0.0, 0.0)
    assert v.mode is Mode.STOP
    assert any(e.fault is not None and e.fault.value == "encoder" for e in v.events)
    for k in range(3, 400):
        v, s = sup.step(s, k * 1e-3, Measurement(k * 1e-3, 0, 0.0), 0.0, 0.0)
    assert v.mode is Mode.STOP                           # latched


def test_unfitted_supervisor_is_refused() -> None:
    cfg = SupervisorConfig.from_params(CALIBRATED)
    with pytest.raises(SupervisorFileError, match="not fitted; fit it first"):
        TwinSupervisor(cfg)
    log = SupervisorLog(np.arange(10) * 1e-3, np.zeros(10), np.zeros(10), np.zeros(10))
    with pytest.raises(SupervisorFileError, match="not fitted"):
        detect(cfg, [log])


def test_threshold_of_the_wrong_sign_is_refused() -> None:
    with pytest.raises(StageParameterError, match="cusum_h = -3.0 .* wrong sign"):
        SupervisorConfig.from_params(CALIBRATED, cusum_h=-3.0)


def test_fit_errors_name_the_log_and_the_fix() -> None:
    t = np.arange(5000) * 1e-3
    short = SupervisorLog(t, np.zeros_like(t), np.zeros_like(t), np.zeros_like(t), name="s.csv")
    with pytest.raises(StageSignalError, match="s.csv.*too short to fit"):
        fit_supervisor([short])
    t2 = np.arange(5000) * 2e-3
    slow = SupervisorLog(t2, np.zeros_like(t2), np.zeros_like(t2), np.zeros_like(t2),
                         name="slow.csv")
    with pytest.raises(StageSignalError, match="slow.csv.*every 2 ms.*1 ms control tick"):
        fit_supervisor([slow])
    with pytest.raises(StageSignalError, match="no logs"):
        fit_supervisor([])


def test_log_reader_errors(tmp_path) -> None:  # type: ignore[no-untyped-def]
    p = tmp_path / "noref.csv"
    p.write_text("# stage-twin log v1\ntime [s],voltage [V],counts [-]\n0,0,0\n0.001,0,0\n")
    with pytest.raises(LogFormatError, match=r"noref.csv:2: no 'reference \[m\]' column"):
        read_supervisor_log(p)
    q = tmp_path / "nan.csv"
    q.write_text("time [s],voltage [V],counts [-],reference [m]\n0,0,0,0\n0.001,nan,0,0\n")
    with pytest.raises(LogFormatError, match=r"nan.csv:3: column 2 \(voltage\) is nan"):
        read_supervisor_log(q)


def test_supervisor_file_round_trip_and_errors(fitted: SupervisorConfig, tmp_path) -> None:  # type: ignore[no-untyped-def]
    p = save_supervisor(fitted, tmp_path / "sup.json")
    assert load_supervisor(p) == fitted
    bad = tmp_path / "bad.json"
    bad.write_text('{"format": "something else"}')
    with pytest.raises(SupervisorFileError, match="not a supervisor file"):
        load_supervisor(bad)
    log = SupervisorLog(np.arange(3) * 1e-3, [0.0, 1.0, 2.0], [0, 1, 2], [0.0, 0.0, 1e-6],
                        mode=[0, 0, 1])
    back = read_supervisor_log(write_supervisor_log(tmp_path / "l.csv", log))
    assert back.mode.tolist() == [0.0, 0.0, 1.0] and back.counts.tolist() == [0.0, 1.0, 2.0]


# ---------------------------------------------------------------- the command line
def _cli(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "stages.cli", "supervisor", *args],
                          capture_output=True, text=True, timeout=300)


def _write(run, path: Path) -> Path:  # type: ignore[no-untyped-def]
    return write_supervisor_log(path, SupervisorLog(run.t, run.voltage, run.counts,
                                                    run.reference, name=path.name))


@pytest.fixture(scope="module")
def files(tmp_path_factory, nominal: SupervisorLog) -> dict[str, Any]:  # type: ignore[no-untyped-def]
    from stages.cli import main
    d = tmp_path_factory.mktemp("sup")
    # the wall meets the carriage where it slides: the first tick after 3.3 s at which the
    # nominal run leaves the static friction band (|v| > vs; inside it the stage creeps at
    # hundredths of a mm/s and a wall would build its force over tens of milliseconds)
    c = nominal.counts
    k = 3300
    while abs(c[k + 5] - c[k - 5]) / (10e-3 * CPM) < CALIBRATED.vs_pos:
        k += 1
    side = 1 if c[k + 1] > c[k] else -1
    hit = run_supervised(UNIT, _ref, 4.0, stiff=STIFF, soft=SOFT,
                         wall=Wall(position=float(c[k]) / CPM, side=side, t_on=k * 1e-3))
    quiet = run_supervised(UNIT, _ref, 3.0, stiff=STIFF, soft=SOFT)
    out = {"nominal": write_supervisor_log(d / "nominal.csv", nominal),
           "hit": _write(hit, d / "hit.csv"), "quiet": _write(quiet, d / "quiet.csv"), "dir": d,
           "t_hit": k * 1e-3}
    assert main(["supervisor", "fit", str(out["nominal"]), "--out", str(d / "sup.json")]) == 0
    out["sup"] = d / "sup.json"
    return out


def test_fit_then_detect_writes_one_json_line_per_detection(files) -> None:  # type: ignore[no-untyped-def]
    ev = files["dir"] / "events.jsonl"
    r = _cli("detect", str(files["hit"]), str(files["quiet"]), "--supervisor",
             str(files["sup"]), "--events", str(ev))
    assert r.returncode == 0, r.stderr
    lines = [json.loads(s) for s in ev.read_text().splitlines()]
    assert lines, "the obstruction was not detected"
    first = lines[0]
    assert set(first) == {"log", "time", "class"}
    assert first["log"] == "hit.csv" and first["class"] == "obstruction"
    assert files["t_hit"] <= first["time"] <= files["t_hit"] + 0.02
    assert all(d["log"] == "hit.csv" for d in lines)          # no line for the quiet log


def _err(r: subprocess.CompletedProcess[str]) -> str:
    assert r.returncode != 0
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in r.stderr
    return lines[0]


def test_a_log_without_reference_fails_with_one_line(tmp_path) -> None:  # type: ignore[no-untyped-def]
    noref = tmp_path / "noref.csv"
    noref.write_text("time [s],voltage [V],counts [-]\n0,0,0\n0.001,0,0\n")
    assert "no 'reference [m]' column" in _err(_cli("fit", str(noref), "--out",
                                                    str(tmp_path / "s.json")))


def _main(capsys, *args: str) -> subprocess.CompletedProcess[str]:  # type: ignore[no-untyped-def]
    # the same entry point in-process (a subprocess per case would cost seconds of imports)
    from stages.cli import main
    code = main(["supervisor", *args])
    cap = capsys.readouterr()
    return subprocess.CompletedProcess(args, code, cap.out, cap.err)


def test_bad_inputs_give_a_one_line_error(files, tmp_path, capsys) -> None:  # type: ignore[no-untyped-def]
    _cli = lambda *a: _main(capsys, *a)  # noqa: E731
    assert "too short to fit" in _err(_cli("fit", str(files["quiet"]), "--out",
                                          str(tmp_path / "s.json")))
    t = np.arange(0, 30, 2e-3)
    slow = write_supervisor_log(tmp_path / "slow.csv", SupervisorLog(
        t, np.zeros_like(t), np.zeros_like(t), np.zeros_like(t), name="slow.csv"))
    assert "1 ms control tick" in _err(_cli("fit", str(slow), "--out", str(tmp_path / "s.json")))
    nan = tmp_path / "nan.csv"
    nan.write_text("time [s],voltage [V],counts [-],reference [m]\n0,0,0,0\n0.001,0,nan,0\n")
    assert "nan.csv:3: column 3 (counts)" in _err(_cli(
        "detect", str(nan), "--supervisor", str(files["sup"]), "--events",
        str(tmp_path / "e.jsonl")))
    data = json.loads(files["sup"].read_text())
    data["cusum_h"] = -1.0
    neg = tmp_path / "neg.json"
    neg.write_text(json.dumps(data))
    assert "wrong sign" in _err(_cli("detect", str(files["quiet"]), "--supervisor", str(neg),
                                     "--events", str(tmp_path / "e.jsonl")))
    data["cusum_h"] = 12.0
    data["fitted"] = False
    unf = tmp_path / "unfitted.json"
    unf.write_text(json.dumps(data))
    assert "not fitted" in _err(_cli("detect", str(files["quiet"]), "--supervisor", str(unf),
                                     "--events", str(tmp_path / "e.jsonl")))


# ---------------------------------------------------------------- CI-sized benchmark subset
def test_benchmark_subset_detects_classifies_and_stays_quiet(fitted: SupervisorConfig) -> None:
    from stages.supervisor.benchmark import fault_runs, nominal_runs
    hard = fault_runs(fitted, UNIT, "wall_hard", 2, 4, has_current=False, duration=2.5, seed=5)
    assert np.all(np.isfinite(hard.delay)) and np.all(hard.delay <= 0.05)
    assert hard.klass.count("obstruction") >= 3
    assert np.all(hard.early == 0)
    spike = fault_runs(fitted, UNIT, "encoder_spike", 2, 4, has_current=False, duration=2.5,
                       seed=6)
    assert spike.klass == ["encoder"] * 4 and np.all(spike.delay <= 0.002)
    seconds, alarms = nominal_runs(fitted, UNIT, 4, 6.0, seed=7)
    assert seconds == 24.0 and alarms == 0


def test_a_dead_bridge_direction_counts_from_its_first_command(fitted: SupervisorConfig) -> None:
    # the failure acts only when the controller commands the dead direction beyond the
    # breakaway voltage; once it acts it is caught (the carriage stops, the twin expects it to
    # move) and named, and the delay counts from then
    from stages.supervisor.benchmark import NO_EFFECT, fault_runs
    dead = fault_runs(fitted, UNIT, "driver", 1, 6, has_current=True, duration=2.5, seed=8)
    acted = [k != NO_EFFECT for k in dead.klass]
    assert sum(acted) >= 3
    assert np.all(np.isfinite(dead.delay[acted])) and np.all(dead.delay[acted] <= 0.5)
    assert [k for k in dead.klass if k != NO_EFFECT].count("driver") >= sum(acted) - 1
    assert np.all(np.isnan(dead.delay[[not a for a in acted]]))


def test_the_runner_of_stages_sim_obeys_the_supervisor(fitted: SupervisorConfig) -> None:
    # the one closed-loop runner, its WallFault and its mode switching, driven by this supervisor
    from stages.faults import WallFault
    from stages.supervisor import EventKind
    model = build_stage(UNIT, obstruction=None)
    wall = Wall(gap=2e-6, side=1, stiffness=1e8, t_on=0.8)
    res = run_closed_loop(model, lambda t: 0.4e-3 * (1 - math.cos(2 * math.pi * 0.5 * t)), 1.2,
                          {Mode.STIFF: STIFF, Mode.SOFT: SOFT}, faults=WallFault(wall),
                          supervisor=TwinSupervisor(fitted))
    iso = [e for e in res.events if e.kind is EventKind.ISOLATION]
    assert iso and iso[0].fault is not None and iso[0].fault.value == "obstruction"
    det = next(e.t for e in res.events if e.kind is EventKind.DETECTION)
    assert 0.8 <= det <= 0.83
    assert "soft" in list(res.mode)
