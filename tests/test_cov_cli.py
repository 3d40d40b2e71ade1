"""The command line's argument checks and failure paths, each with the exit code and the one-line
message that names the argument and the fix: numbers, input files (missing, a folder,
unreadable), output places (a file, read-only, on a pseudo file system), the atomic writes that
leave nothing behind on a failure, the runtime's fault specs, backends, guard and safe stop
against a fake sysfs tree."""

from __future__ import annotations

import contextlib
import io
import json
import math
import os
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path
from types import SimpleNamespace
from typing import Any, Iterator

import pytest

from stages import faults as F
from stages.cli import (EXIT_FAILURE, EXIT_OK, EXIT_USAGE, UsageError, atomic_dir, atomic_file,
                        check_in_file, check_out_dir, check_out_file, main, positive_float,
                        positive_int)
from stages.cli_runtime import _controllers, _printer, _sim_faults
from stages.runtime import RuntimeConfigError
from stages.runtime.backends.faketree import make_fake_tree

NOBODY = 65534
PWM = "sys/class/pwm/pwmchip4/pwm0"
GPIO = "sys/class/gpio"


@contextlib.contextmanager
def unprivileged() -> Iterator[None]:
    """The body as an ordinary user (real and effective uid ``nobody``; the saved uid stays 0
    when the tests run as root, so root returns afterwards); unchanged when not root."""
    if os.geteuid() != 0:
        yield
        return
    os.setresuid(NOBODY, NOBODY, 0)
    try:
        yield
    finally:
        os.setresuid(0, 0, 0)


@pytest.fixture
def public_dir() -> Iterator[Path]:
    d = Path(tempfile.mkdtemp(prefix="s13-cov-cli-"))
    os.chmod(d, 0o755)
    yield d
    shutil.rmtree(d)


def _err_line(capsys: Any) -> str:
    lines = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]
    assert len(lines) == 1, lines
    return lines[0]


# ------------------------------------------------------------------------------ numbers
@pytest.mark.parametrize("text, message", [
    ("abc", "--band [mm/s] must be a number, got 'abc'"),
    ("0", "--band [mm/s] must be a finite number above 0, got '0'"),
    ("-2", "--band [mm/s] must be a finite number above 0, got '-2'"),
    ("nan", "--band [mm/s] must be a finite number above 0, got 'nan'"),
])
def test_positive_float_names_the_argument(text: str, message: str) -> None:
    with pytest.raises(UsageError, match=f"^{re.escape(message)}$"):
        positive_float(text, what="--band [mm/s]")


def test_positive_float_bounds_and_values() -> None:
    assert positive_float("2.5") == 2.5 and positive_float("600", upper=600) == 600.0
    with pytest.raises(UsageError, match=r"^x must be a finite number above 0 and at most 600, "
                                         r"got '600.5'$"):
        positive_float("600.5", upper=600, what="x")


@pytest.mark.parametrize("text", ["1.5", "ten", "0", "-3"])
def test_positive_int_refuses_what_is_not_a_count(text: str) -> None:
    with pytest.raises(UsageError, match=rf"^--max-nfev must be a whole number >= 1, got "
                                         rf"'{text}'$"):
        positive_int(text, what="--max-nfev")
    assert positive_int("40") == 40


# ------------------------------------------------------------------------------ files
def test_input_files_missing_folder_or_unreadable(public_dir: Path) -> None:
    with pytest.raises(UsageError, match=r"log '.*missing.csv' does not exist; check the path"):
        check_in_file(str(public_dir / "missing.csv"), "log")
    with pytest.raises(UsageError, match=r"log '.*' is not a file \(a folder\?\); give a file"):
        check_in_file(str(public_dir), "log")
    secret = public_dir / "secret.csv"
    secret.write_text("time [s]\n")
    os.chmod(secret, 0o000)
    with unprivileged(), pytest.raises(UsageError, match=r"--params '.*secret.csv' is not "
                                                         r"readable; fix its permissions"):
        check_in_file(str(secret), "--params")


def test_output_places_that_cannot_be_written(public_dir: Path) -> None:
    # a pseudo file system refuses new files even to root
    with pytest.raises(UsageError, match=r"^--out '/proc' is read-only; choose a writable "
                                         r"folder$"):
        check_out_dir("/proc")
    with pytest.raises(UsageError, match=r"^--out '/proc/rep/x': cannot write in '/proc' "
                                         r"\(read-only\); choose a writable place$"):
        check_out_dir("/proc/rep/x")
    with pytest.raises(UsageError, match=r"^--out '/proc/c.json': cannot write in '/proc' "
                                         r"\(read-only\); choose a writable place$"):
        check_out_file("/proc/c.json")
    # a read-only file, for an ordinary user
    locked = public_dir / "c.json"
    locked.write_text("{}")
    os.chmod(locked, 0o444)
    with unprivileged(), pytest.raises(UsageError, match=r"--out '.*c.json' is read-only; "
                                                         r"choose another file"):
        check_out_file(str(locked))
    # a folder not there yet, under one that is: accepted, not created
    later = public_dir / "a" / "b"
    assert check_out_dir(str(later)) == later and not later.parent.exists()
    assert check_out_file(str(later / "c.json")) == later / "c.json"
    assert check_out_dir(str(public_dir)) == public_dir


def test_atomic_writes_leave_the_destination_alone_on_failure(tmp_path: Path) -> None:
    dest = tmp_path / "rep"
    dest.mkdir()
    (dest / "old.md").write_text("old")
    with pytest.raises(ZeroDivisionError):
        with atomic_dir(dest) as tmp:
            (tmp / "new.md").write_text("new")
            1 / 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["rep"]        # no temporary left
    assert [p.name for p in dest.iterdir()] == ["old.md"]
    with atomic_dir(dest) as tmp:
        (tmp / "new.md").write_text("new")
    assert sorted(p.name for p in dest.iterdir()) == ["new.md", "old.md"]
    f = tmp_path / "deep" / "c.json"                                     # the folder is made
    with pytest.raises(KeyboardInterrupt):
        with atomic_file(f) as tmp:
            tmp.write_text("half")
            raise KeyboardInterrupt
    assert not f.exists() and list((tmp_path / "deep").iterdir()) == []
    with atomic_file(f) as tmp:
        tmp.write_text("{}")
    assert f.read_text() == "{}" and [p.name for p in f.parent.iterdir()] == ["c.json"]


# ------------------------------------------------------------------------------ main
def test_a_bad_parameter_file_is_a_usage_error(tmp_path: Path, capsys: Any) -> None:
    bad = tmp_path / "p.json"
    bad.write_text("{not json")
    out = tmp_path / "rep"
    assert main(["reproduce", "--out", str(out), "--params", str(bad)]) == EXIT_USAGE
    line = _err_line(capsys)
    assert line.startswith("stage-twin reproduce: error: --params: ") and "p.json" in line
    assert not out.exists()


def test_a_log_that_is_not_text_fails_naming_the_file(tmp_path: Path, capsys: Any) -> None:
    log = tmp_path / "run.csv"
    log.write_bytes(b"\xff\xfe\x00\x01" * 64)
    assert main(["identify", str(log), "--out", str(tmp_path / "id")]) == EXIT_USAGE
    assert _err_line(capsys) == (f"stage-twin identify: error: {log}: not a text file; logs "
                                 "are UTF-8 CSV")
    assert not (tmp_path / "id").exists()


def test_usage_errors_in_a_subprocess_are_one_line(tmp_path: Path) -> None:
    env = {**os.environ, "MPLBACKEND": "Agg"}
    r = subprocess.run([sys.executable, "-m", "stages.cli", "identify", str(tmp_path),
                        "--band", "wide"], cwd=tmp_path, env=env, capture_output=True,
                       text=True, timeout=300)
    assert r.returncode == EXIT_USAGE and r.stdout == ""
    assert r.stderr.strip() == (f"stage-twin identify: error: log {str(tmp_path)!r} is not a "
                                "file (a folder?); give a file")


def test_an_unknown_subcommand_is_one_line(capsys: Any) -> None:
    assert main(["frobnicate"]) == EXIT_USAGE
    line = _err_line(capsys)
    assert line.startswith("stage-twin: error: argument COMMAND: invalid choice: 'frobnicate'")
    assert line.endswith("(see stage-twin --help)")


# ------------------------------------------------------------------------------ runtime CLI
def test_fault_specs_become_the_faults_of_the_simulated_stage() -> None:
    faults, estop = _sim_faults(["load:t=2,force=50", "friction:scale=2,ramp=0.5",
                                 "supply:volts=18,t_off=3", "driver", "direction:sign=-1",
                                 "lost-counts:offset=-7", "encoder-spike:t=0.5,counts=900",
                                 "encoder-stuck:t=4", "wall:position=2e-3,side=-1",
                                 "wall:t=1,gap=1e-3", "estop:t=1.5"])
    load, fric, sag, drv, dirn, lost, spike, stuck, wall_at, wall_gap = faults
    assert load == F.LoadStep(force=50.0, t_on=2.0, t_off=math.inf)
    assert fric == F.FrictionIncrease(scale=2.0, ramp=0.5, t_on=1.0, t_off=math.inf)
    assert sag == F.SupplySag(volts=18.0, t_on=1.0, t_off=3.0)
    assert drv == F.DriverFault(t_on=1.0, t_off=math.inf)
    assert dirn == F.BridgeDirectionFailure(direction=-1, t_on=1.0, t_off=math.inf)
    assert lost == F.LostCounts(offset=-7, t_on=1.0, t_off=math.inf)
    assert spike == F.EncoderSpike.at(0.5, jump=900)
    assert stuck == F.EncoderStuck(t_on=4.0, t_off=math.inf)
    assert (wall_at.wall.position, wall_at.wall.side, wall_at.wall.gap) == (2e-3, -1, None)
    assert (wall_gap.wall.gap, wall_gap.wall.side, wall_gap.wall.t_on) == (1e-3, 1, 1.0)
    assert estop == 1.5
    assert _sim_faults(["wall"])[0][0].wall.gap == 0.0     # neither: at the carriage, at 3.3 s
    with pytest.raises(RuntimeConfigError, match=r"--fault load: 'mass=3' is not one of t=..., "
                                                 r"t_off=..., force=..."):
        _sim_faults(["load:mass=3"])


def test_controller_choice() -> None:
    ctl, auto, first = _controllers("soft")
    assert (auto, first) == (False, "soft") and set(ctl) >= {"stiff", "soft"}
    assert _controllers("auto")[1:] == (True, "stiff")


def test_progress_lines_on_a_terminal_and_in_a_file() -> None:
    p = SimpleNamespace(t=0.5, duration=2.0, mode="stiff", error=1e-4, residual=-2e-5,
                        voltage=3.25, state="running")
    line = ("t   0.50/2.00 s  stiff  error  +0.100 mm  residual  -0.020 mm  V  +3.25  "
            "[running]")
    buf = io.StringIO()
    show = _printer(buf)                 # a file: one line per second of run time at most
    show(p)
    show(SimpleNamespace(**{**vars(p), "t": 1.2}))
    show(SimpleNamespace(**{**vars(p), "t": 1.6}))
    assert buf.getvalue().splitlines() == [line, line.replace("0.50/", "1.60/")]
    master, slave = os.openpty()         # a terminal: every update, over the same line
    try:
        with open(slave, "w", closefd=False) as tty_out:
            show = _printer(tty_out)
            show(p)
            show(p)
        got = b""
        while len(got) < 2 * (len(line) + 1):
            got += os.read(master, 4096)
        assert got.decode() == ("\r" + line) * 2
    finally:
        os.close(master)
        os.close(slave)


@pytest.mark.parametrize("argv, message", [
    (["--backend", "serial", "--no-guard"],
     r"--backend serial needs --port \(or a --hardware file with \"port\"\)"),
    (["--backend", "beaglebone", "--no-guard", "--fault", "driver"],
     r"--fault injects faults into the simulated stage only \(--backend sim\)"),
])
def test_run_backend_usage_errors(tmp_path: Path, capsys: Any, argv: list[str],
                                  message: str) -> None:
    rc = main(["run", "--duration", "0.1", "--log", str(tmp_path / "x.csv"), *argv])
    line = _err_line(capsys)
    assert rc == EXIT_USAGE and re.search(message, line), line


def test_run_on_a_port_that_is_not_there_fails_naming_it(tmp_path: Path, capsys: Any) -> None:
    port = tmp_path / "ttyACM7"
    rc = main(["run", "--backend", "serial", "--no-guard", "--port", str(port), "--duration",
               "0.1", "--log", str(tmp_path / "x.csv")])
    line = _err_line(capsys)
    assert rc == EXIT_FAILURE
    assert line == (f"stage-twin run: error: serial port {port}: cannot open (No such file or "
                    "directory); check the path and that the user is in the 'dialout' group")


def _board(tmp_path: Path) -> Path:
    """A fake board left running: PWM at 80 % duty, INA high; its hardware file."""
    root = make_fake_tree(tmp_path / "root")
    (root / PWM / "period").write_text("50000\n")
    (root / PWM / "duty_cycle").write_text("40000\n")
    (root / PWM / "enable").write_text("1\n")
    (root / GPIO / "gpio48/value").write_text("1\n")
    hw = tmp_path / "hw.json"
    hw.write_text(json.dumps({"root": str(root), "gpio": "sysfs"}))
    return hw


def _outputs(hw: Path) -> tuple[str, str, str]:
    root = Path(json.loads(hw.read_text())["root"])
    return ((root / PWM / "duty_cycle").read_text(), (root / GPIO / "gpio48/value").read_text(),
            (root / GPIO / "gpio49/value").read_text())


def test_safe_stop_on_a_board_left_running(tmp_path: Path, capsys: Any) -> None:
    hw = _board(tmp_path)
    assert main(["safe-stop", "--backend", "beaglebone", "--hardware", str(hw)]) == EXIT_OK
    assert capsys.readouterr().out == "stage-twin safe-stop: beaglebone outputs at zero duty\n"
    assert _outputs(hw) == ("0\n", "0\n", "0\n")
    hw.write_text(json.dumps({"root": str(tmp_path / "nothing"), "gpio": "sysfs"}))
    assert main(["safe-stop", "--backend", "beaglebone", "--hardware", str(hw)]) == EXIT_FAILURE
    line = _err_line(capsys)
    assert line.startswith("stage-twin safe-stop: PWM: no PWM chip with device '48302200.pwm'")
    assert "INA: " in line and "INB: " in line


def test_run_on_a_board_under_the_guard_leaves_the_outputs_safe(tmp_path: Path,
                                                                 capfd: Any) -> None:
    # the loop runs in a child process under the guard; the encoder of the fake board never
    # moves (no emulator), the run is short enough for the following error to stay in bounds
    hw = _board(tmp_path)
    log = tmp_path / "run.csv"
    rc = main(["run", "--backend", "beaglebone", "--hardware", str(hw), "--controller", "stiff",
               "--no-supervisor", "--duration", "0.05", "--max-overruns", "1000",
               "--watchdog", "1.0", "--log", str(log), "--out", str(tmp_path)])
    out = capfd.readouterr().out
    assert rc == EXIT_OK, out
    assert out.startswith("guard: loop pid ") and "stage-twin run: backend beaglebone" in out
    assert "stopped by: duration" in out
    assert _outputs(hw) == ("0\n", "0\n", "0\n")          # the guard's safe state after it


def test_run_serial_under_the_guard_removes_its_port_file(tmp_path: Path, capfd: Any,
                                                          monkeypatch: Any) -> None:
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))   # where the port file is made
    port = tmp_path / "ttyACM3"
    rc = main(["run", "--backend", "serial", "--port", str(port), "--controller", "stiff",
               "--no-supervisor", "--duration", "0.05", "--log", str(tmp_path / "r.csv")])
    err = capfd.readouterr().err
    assert rc == EXIT_FAILURE
    assert f"serial port {port}: cannot open" in err                 # the loop, then the guard
    assert "guard: could not make the outputs safe: HardwareError: serial port" in err
    assert not list(tmp_path.glob("stage-twin-port.*.json"))
