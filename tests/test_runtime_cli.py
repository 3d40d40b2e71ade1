"""`stage-twin run` end to end on the simulated stage (faster than real time), and the errors of
the runtime's settings, each naming the setting and the fix."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from stages.cli import main
from stages.logs import read_log
from stages.runtime import LoopConfig, RuntimeConfigError, SafetyLimits, WrapCounter
from stages.runtime.scenario import parse_trajectory, read_columns


def test_run_sim_writes_log_plot_and_summary(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    log = tmp_path / "run.csv"
    rc = main(["run", "--backend", "sim", "--fast", "--trajectory",
               "sine:amplitude=1e-3,frequency=1", "--controller", "stiff", "--duration", "0.5",
               "--log", str(log), "--out", str(tmp_path), "--fault", "supply:t=0.2,volts=12"])
    out = capsys.readouterr().out
    assert rc == 0, out
    assert f"log: {log}" in out and "stopped by: duration" in out and "|period error|" in out
    assert (tmp_path / "run.png").stat().st_size > 10000
    c = read_columns(log)
    assert read_log(log).n == 501 and c["time"][-1] == pytest.approx(0.5)
    assert c["reference"][250] == pytest.approx(1e-3 * math.sin(2 * math.pi * 0.25))
    # the sag to 12 V: the controller may ask for more, the bridge cannot give it (the log shows
    # the commanded voltage; the plant got at most 12 V, so the tracking error grows)
    assert abs(c["residual"][c["time"] < 0.2]).max() < 0.05e-3


def test_run_estop_is_a_fault_exit_1(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    rc = main(["run", "--fast", "--duration", "0.4", "--controller", "stiff", "--log",
               str(tmp_path / "r.csv"), "--out", str(tmp_path), "--fault", "estop:t=0.1"])
    out = capsys.readouterr().out
    assert rc == 1 and "FAULT at 0.100 s: estop: e-stop input active" in out


@pytest.mark.parametrize("argv, message", [
    (["--trajectory", "saw"], r"trajectory 'saw' is unknown; use one of hold, step, sine"),
    (["--trajectory", "sine:amp=1"], r"'amp=1' is not one of amplitude=..., frequency=..."),
    (["--trajectory", "sine:frequency=fast"], r"frequency='fast' is not a number"),
    (["--fault", "meteor"], r"--fault 'meteor' is unknown; use one of wall, load"),
    (["--no-supervisor"], r"--controller auto needs the supervisor"),
])
def test_run_bad_arguments(tmp_path: Path, capsys, argv: list[str], message: str) -> None:  # type: ignore[no-untyped-def]
    import re
    rc = main(["run", "--fast", "--duration", "0.1", "--log", str(tmp_path / "x.csv"), *argv])
    err = capsys.readouterr().err
    assert rc == 2 and re.search(message, err), err


def test_setting_errors() -> None:
    with pytest.raises(RuntimeConfigError, match=r"LoopConfig: duration must be a positive"):
        LoopConfig(duration=0.0)
    with pytest.raises(RuntimeConfigError, match=r"priority must be 1-99"):
        LoopConfig(duration=1.0, priority=120)
    with pytest.raises(RuntimeConfigError, match=r"SafetyLimits: following_error must be a "
                                                 r"positive number \[m\] or None"):
        SafetyLimits(following_error=-1.0)
    with pytest.raises(RuntimeConfigError, match=r"travel must be \(min, max\) \[m\] with min < "
                                                 r"max"):
        SafetyLimits(travel=(1.0, -1.0))
    with pytest.raises(RuntimeConfigError, match=r"WrapCounter: max_jump must be a positive"):
        WrapCounter(max_jump=0)
    assert parse_trajectory("hold:position=2e-3")(5.0) == 2e-3
