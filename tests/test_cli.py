"""The stage-twin command line: every expected failure is one line on stderr with a documented
exit code (2 usage, 1 failure, 130 interrupted), checked before any work, and nothing is
written. Subprocess tests run the installed entry point as a user would."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from stages.cli import EXIT_FAILURE, EXIT_INTERRUPTED, EXIT_USAGE, main

EXE = [sys.executable, "-m", "stages.cli"]


def _run(args: list[str], cwd: Path) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "MPLBACKEND": "Agg"}
    return subprocess.run([*EXE, *args], cwd=cwd, env=env, capture_output=True, text=True,
                          timeout=300)


def _one_line(err: str) -> str:
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1, err
    assert "Traceback" not in err
    return lines[0]


def test_version_and_help(tmp_path: Path) -> None:
    r = _run(["--version"], tmp_path)
    assert r.returncode == 0 and r.stdout.startswith("stage-twin ")
    r = _run(["reproduce", "--help"], tmp_path)
    assert r.returncode == 0 and "(default: 25)" in r.stdout and ":func:" not in r.stdout
    # one default per option, and none that says nothing
    assert "(default: None)" not in r.stdout
    assert "(default: the packaged calibrated set)" in r.stdout
    params_help = r.stdout.split("\n  --params PARAMS", 1)[1].split("\n  --sweep", 1)[0]
    assert params_help.count("(default:") == 1, params_help


@pytest.mark.parametrize("value", ["0", "nan", "inf", "1e7", "-1"])
def test_bad_sweep_duration_is_refused_before_any_work(tmp_path: Path, capsys, value) -> None:  # type: ignore[no-untyped-def]
    out = tmp_path / "rep"
    assert main(["reproduce", "--out", str(out), "--sweep-duration", value]) == EXIT_USAGE
    line = _one_line(capsys.readouterr().err)
    assert "--sweep-duration" in line and "at most 600" in line
    assert not out.exists() and list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("args", [["--step-gain", "0"], ["--step-gain", "nan"],
                                  ["--stiff-kd", "-1"], ["--bridge", "full"]])
def test_bad_bridge_and_gains_are_refused_before_any_work(tmp_path: Path, capsys, args) -> None:  # type: ignore[no-untyped-def]
    out = tmp_path / "rep"
    assert main(["reproduce", "--out", str(out), *args]) == EXIT_USAGE
    assert not out.exists()
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and args[0] in err[0]


def test_bad_outputs_and_budgets(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    a_file = tmp_path / "f.txt"
    a_file.write_text("x")
    cases = [
        (["calibrate", "--out", str(tmp_path)], "is a folder; give a file name"),
        (["calibrate", "--out", str(a_file / "c.json")], "is a file, not a folder"),
        (["calibrate", "--out", str(tmp_path / "c.json"), "--max-nfev", "0"],
         "--max-nfev must be a whole number >= 1"),
        (["calibrate", "--out", str(tmp_path / "c.json"), "--free", "Kb,foo"],
         "--free: cannot fit foo"),
        (["reproduce", "--out", str(a_file)], "is a file; give a folder"),
        (["reproduce", "--out", "/proc/stage-twin-out"], "read-only"),
        (["identify", str(tmp_path / "missing.csv")], "does not exist"),
        (["identify", str(a_file), "--columns", "speed=v"], "'speed' is not a log column"),
        (["calibrate"], "the following arguments are required: --out"),
    ]
    for args, msg in cases:
        assert main(args) == EXIT_USAGE, args
        assert msg in _one_line(capsys.readouterr().err), args
    assert sorted(p.name for p in tmp_path.iterdir()) == ["f.txt"]   # nothing written


def _logs(tmp_path: Path, volts: list[float]) -> list[str]:
    from stages.logs import StageLog, write_log
    t = np.arange(0, 0.3, 1e-3)
    paths = []
    for k, V in enumerate(volts):
        v = 5e-4 * V
        x = v * (t - 0.03 * (1 - np.exp(-t / 0.03)))
        paths.append(str(write_log(tmp_path / f"run{k}.csv",
                                   StageLog(t, np.full(t.size, V), np.floor(x * 2.1e7)))))
    return paths


def test_identify_cli_with_column_mapping_and_failures(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    paths = _logs(tmp_path, [12.0, 24.0, -12.0, -24.0])
    # the same data under the user's own column names, without units
    mine = []
    for p in paths:
        body = Path(p).read_text().splitlines()
        rows = [ln for ln in body if not ln.startswith("#")]
        rows[0] = "t,u,enc"
        q = Path(p).with_suffix(".user.csv")
        q.write_text("\n".join(rows) + "\n")
        mine.append(str(q))
    out = tmp_path / "id"
    assert main(["identify", *mine, "--columns", "time=t,voltage=u,counts=enc",
                 "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "| positive |" in text and "breakaway not determined" in text
    assert (out / "friction.png").exists() and (out / "friction.md").exists()
    # one distinct voltage per direction: a failure (exit 1) naming the fix, nothing written
    out2 = tmp_path / "id2"
    assert main(["identify", paths[1], paths[3], "--out", str(out2)]) == EXIT_FAILURE
    assert "distinct voltages" in _one_line(capsys.readouterr().err)
    assert not out2.exists()
    bad = tmp_path / "bad.csv"
    bad.write_text("time [s],voltage [V]\n0,1\n")
    assert main(["identify", str(bad)]) == EXIT_USAGE
    assert "missing column(s) counts [-]" in _one_line(capsys.readouterr().err)


def test_failures_are_one_line_in_a_subprocess(tmp_path: Path) -> None:
    r = _run(["reproduce", "--out", str(tmp_path / "r"), "--sweep-duration", "nan"], tmp_path)
    assert r.returncode == EXIT_USAGE
    assert "--sweep-duration" in _one_line(r.stderr)
    r = _run(["calibrate"], tmp_path)
    assert r.returncode == EXIT_USAGE and "--out" in _one_line(r.stderr)
    assert list(tmp_path.iterdir()) == []


def _sigint_disposition(pid: int) -> str:
    """``"caught"``, ``"ignored"`` or ``"default"``: how process ``pid`` takes SIGINT now (Linux
    /proc; ``"caught"`` where there is no /proc, the readiness then rests on the work folder)."""
    try:
        status = Path(f"/proc/{pid}/status").read_text()
    except OSError:
        return "caught"
    masks = {k: int(v, 16) for k, v in (ln.split(":") for ln in status.splitlines()
                                         if ln.startswith(("SigCgt", "SigIgn")))}
    bit = 1 << (signal.SIGINT - 1)
    return "caught" if masks["SigCgt"] & bit else "ignored" if masks["SigIgn"] & bit else \
        "default"


def test_ctrl_c_leaves_nothing_half_written(tmp_path: Path) -> None:
    out = tmp_path / "rep"
    # without the compiled plant (base-only install) a CodegenWarning goes to stderr too
    env = {**os.environ, "MPLBACKEND": "Agg", "PYTHONWARNINGS": "ignore"}
    # A shell's background job (``make test &``, nohup, some CI runners) starts with SIGINT
    # ignored, which the child would inherit: Python then installs no handler and Ctrl-C does
    # nothing. The child gets the default disposition back, as a terminal's foreground job has.
    proc = subprocess.Popen([*EXE, "reproduce", "--out", str(out), "--quiet"], cwd=tmp_path,
                            env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    try:
        # Ready when the command is inside its work: its temporary output folder exists (made
        # inside main(), whose handlers turn Ctrl-C into exit 130) and the process catches
        # SIGINT. Before that, a SIGINT lands in the interpreter's start-up or the package
        # imports, where no handler can answer it and the process dies by the signal (-2):
        # never send it there; a start-up slower than the limit fails the test by name.
        deadline = time.monotonic() + 300
        while not (any(p.name.startswith(".rep.") for p in tmp_path.iterdir())
                   and _sigint_disposition(proc.pid) == "caught"):
            if proc.poll() is not None or time.monotonic() > deadline:
                pytest.fail(f"stage-twin reproduce did not start its work (exit "
                            f"{proc.poll()}, SIGINT {_sigint_disposition(proc.pid)}) within "
                            f"300 s")
            time.sleep(0.05)
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=300)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == EXIT_INTERRUPTED, (proc.returncode, err)
    assert "interrupted; nothing was written" in _one_line(err)
    assert list(tmp_path.iterdir()) == []


def test_debug_shows_the_traceback(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    bad = tmp_path / "bad.csv"
    bad.write_text("time [s],voltage [V]\n0,1\n")
    assert main(["identify", str(bad), "--debug"]) == EXIT_USAGE
    err = capsys.readouterr().err
    assert "Traceback" in err and "missing column(s)" in err.splitlines()[-1]
