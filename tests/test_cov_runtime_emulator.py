"""The plant emulator in this process, against real file and pseudo-terminal I/O.

``tests/test_runtime_processes.py`` runs the emulator as a separate program (and kills it, so its
lines are never measured). Here its two halves run in the test process: the serial device
answers a :class:`~stages.runtime.backends.serial.SerialLink` over a real pty pair (the framing,
the acknowledged sequence numbers, the dead-man that latches until a disabled command, corrupted
and dropped statuses, a silent peer), and the sysfs coupling reads a fake PWM/GPIO tree and
writes the counter, checked against the same simulated stage driven directly for the same
number of ticks (the emulator's job is the coupling: duty = duty_cycle / period, the sign from
INA/INB, the count offset and its wrap at 2**32)."""

from __future__ import annotations

import os
import select
import threading
import tty
from pathlib import Path
from typing import Any, Callable

import pytest

from bondgraph.codegen import compiler_available
from stages.runtime import HardwareError, RuntimeConfigError
from stages.runtime.backends.faketree import make_fake_tree
from stages.runtime.backends.protocol import (COMMAND, FLAG_DEADMAN, STATUS, FrameParser,
                                              encode, pack_command, unpack_status)
from stages.runtime.backends.serial import SerialConfig, SerialLink, serial_safe_state
from stages.runtime.backends.sim import SimConfig, SimStage
from stages.runtime.emulator import CATCH_UP, _Paced, main, serve_serial, serve_sysfs
from stages.runtime.interfaces import MonotonicClock, VirtualClock

pytestmark = pytest.mark.skipif(not compiler_available(), reason="the emulated stage needs the "
                                "compiled stepper (pip install -e '.[codegen]' and gcc)")

PWM = "sys/class/pwm/pwmchip4/pwm0"
GPIO = "sys/class/gpio"
COUNT = "sys/bus/counter/devices/counter0/count0/count"


def _stage() -> tuple[SimStage, _Paced]:
    paced = _Paced(MonotonicClock(0.0))
    return SimStage(SimConfig(realtime=True, current_noise=0.0), paced.plant), paced


def _device(**kw: Any) -> tuple[str, int, Callable[[], None]]:
    """A pty whose master end is served by ``serve_serial`` in a thread: ``(port, slave fd,
    join)``; the device stops when every slave descriptor is closed (EIO on the master)."""
    master, slave = os.openpty()
    tty.setraw(master)
    stage, paced = _stage()
    th = threading.Thread(target=serve_serial, args=(master, stage),
                          kwargs={"duration": 60.0, "paced": paced, **kw}, daemon=True)
    th.start()

    def join() -> None:
        th.join(timeout=60.0)
        os.close(master)
        assert not th.is_alive()
    return os.ttyname(slave), slave, join


def _link(port: str, **kw: Any) -> SerialLink:
    return SerialLink(SerialConfig(port=port, reply_timeout=kw.pop("reply_timeout", 2.0),
                                   link_timeout=kw.pop("link_timeout", 5.0), **kw),
                      MonotonicClock(0.0))


def test_paced_plant_time_never_leaps() -> None:
    class Wall:                                    # a wall clock that jumps 1 s between reads
        t = 0.0

        def now(self) -> float:
            Wall.t += 1.0
            return Wall.t
    paced = _Paced(Wall())                         # type: ignore[arg-type]
    for _ in range(3):
        paced.step()
    assert paced.plant.now() == pytest.approx(3 * CATCH_UP, abs=1e-15)


def test_serial_device_acknowledges_each_command_and_latches_its_deadman() -> None:
    port, slave, join = _device(deadman=0.15)
    link = _link(port)
    try:
        link.enable()                                   # enable with duty 0
        assert link.read_encoder().counts == 0 and link.status is not None
        assert link.status.ack == link.seq == 1 and link.status.flags == 0
        link.set_duty(1.0)
        link.read_encoder()
        assert link.status.ack == link.seq == 2
        assert link.fault() is None and not link.estop_pressed()
        # quiet for longer than the dead-man (select on the idle port: a bounded wait)
        r, _, _ = select.select([link.port.fd], [], [], 0.4)
        assert not r                                    # the device never talks unasked
        link.set_duty(1.0)
        link.read_encoder()
        assert link.status.flags & FLAG_DEADMAN and link.status.ack == 3
        assert link.fault() == "device dead-man tripped: it had no valid command in time"
        link.set_duty(0.5)                              # still latched: enabled commands ignored
        link.read_encoder()
        assert link.status.flags & FLAG_DEADMAN
        link.enabled = False                            # a disabled command clears the latch
        link.send(0.0)
        link.read_encoder()
        assert not link.status.flags & FLAG_DEADMAN and link.fault() is None
    finally:
        link.close()
        os.close(slave)
        join()


def test_serial_device_ignores_non_commands_and_bad_frames() -> None:
    port, slave, join = _device(deadman=10.0)
    fd = os.open(port, os.O_RDWR | os.O_NOCTTY)
    tty.setraw(fd)
    try:
        os.write(fd, b"noise" + encode(STATUS, 9, b"\x00" * 12)       # a status is not a command
                 + encode(COMMAND, 3, b"\x00\x00")                    # a short payload
                 + encode(COMMAND, 4, pack_command(0.0, enable=False)))
        parser = FrameParser()
        frames: list[Any] = []
        while not frames:
            r, _, _ = select.select([fd], [], [], 5.0)
            assert r, "no answer from the device"
            frames += parser.feed(os.read(fd, 4096))
        assert [(f.kind, unpack_status(f.payload).ack) for f in frames] == [(STATUS, 4)]
    finally:
        os.close(fd)
        os.close(slave)
        join()


def _exchange(fd: int, parser: FrameParser, seq: int, wait: float) -> list[int]:
    """Send a disabled command; read until one more frame (good or bad) came or ``wait`` [s]
    passed; the acknowledged sequence numbers of the good ones."""
    seen = parser.frames + parser.bad_frames
    os.write(fd, encode(COMMAND, seq, pack_command(0.0, enable=False)))
    acks: list[int] = []
    while parser.frames + parser.bad_frames == seen:
        r, _, _ = select.select([fd], [], [], wait)
        if not r:
            break
        acks += [unpack_status(f.payload).ack for f in parser.feed(os.read(fd, 4096))]
    return acks


@pytest.mark.parametrize("kw", [{"corrupt_every": 2}, {"drop_every": 2}])
def test_serial_device_corrupts_or_drops_every_second_status(kw: dict[str, int]) -> None:
    port, slave, join = _device(deadman=10.0, **kw)
    fd = os.open(port, os.O_RDWR | os.O_NOCTTY)
    tty.setraw(fd)
    parser = FrameParser()
    acks: list[int] = []
    try:
        for seq in range(1, 5):       # a dropped answer is waited for 0.2 s, the others 10 s
            acks += _exchange(fd, parser, seq,
                              0.2 if "drop_every" in kw and seq % 2 == 0 else 10.0)
        assert acks == [1, 3]         # every second status lost, corrupted or not sent
        if "corrupt_every" in kw:     # both corrupted statuses arrived and failed their CRC
            assert parser.bad_frames >= 2
        else:
            assert parser.bad_frames == 0
    finally:
        os.close(fd)
        os.close(slave)
        join()


def test_a_silent_device_is_a_watchdog_fault_naming_the_port() -> None:
    port, slave, join = _device(deadman=10.0, silent_after=0.0)
    link = _link(port, reply_timeout=0.005, link_timeout=0.03)
    try:
        with pytest.raises(HardwareError, match=rf"serial port {port}: no valid status from the "
                                                r"device for .* ms \(link timeout 30.0 ms\): "
                                                r"silent or disconnected peer") as ei:
            link.read_encoder()
        assert ei.value.trigger == "watchdog"
        assert link.lost == 1 and link.status is None
    finally:
        link.close()
        os.close(slave)
        join()


def test_serial_safe_state_sends_disabled_zero_commands(tmp_path: Path) -> None:
    master, slave = os.openpty()
    tty.setraw(master)
    try:
        assert serial_safe_state({"port": os.ttyname(slave)}) == ""
        parser, frames = FrameParser(), []
        while len(frames) < 3 and select.select([master], [], [], 5.0)[0]:
            frames += parser.feed(os.read(master, 4096))
        assert [(f.kind, f.seq) for f in frames] == [(COMMAND, 1), (COMMAND, 2), (COMMAND, 3)]
        assert {f.payload for f in frames} == {pack_command(0.0, enable=False)}
    finally:
        os.close(master)
        os.close(slave)
    problem = serial_safe_state({"port": str(tmp_path / "ttyACM9")})
    assert problem.startswith(f"HardwareError: serial port {tmp_path / 'ttyACM9'}: cannot open "
                              "(No such file or directory); check the path and that the user is "
                              "in the 'dialout' group")
    assert serial_safe_state({"port": "x", "speed": 1}).startswith(
        "RuntimeConfigError: SerialConfig: unknown setting(s) speed; known: port, baud")


def test_serial_config_errors_name_the_setting() -> None:
    with pytest.raises(RuntimeConfigError, match=r"SerialConfig: baud 1000 is not one of 9600, "):
        SerialConfig(port="p", baud=1000)
    for name in ("reply_timeout", "link_timeout", "v_supply", "counts_per_metre"):
        with pytest.raises(RuntimeConfigError, match=rf"SerialConfig: {name} must be positive, "
                                                     r"got -1.0"):
            SerialConfig(port="p", **{name: -1.0})
    with pytest.raises(RuntimeConfigError, match="SerialConfig: link_timeout must be positive, "
                                                 "got nan"):
        SerialConfig(port="p", link_timeout=float("nan"))


def test_an_unplugged_device_fails_writes_and_reads_with_the_port_named(tmp_path: Path) -> None:
    master, slave = os.openpty()
    link = _link(os.ttyname(slave))
    os.close(master)                         # the device hung up: writes fail with EIO
    os.close(slave)
    port = link.config.port
    with pytest.raises(HardwareError, match=rf"serial port {port}: write failed \(Input/output "
                                            r"error\)"):
        link.set_duty(0.1)
    assert link._poll(0.0) is False          # a hung-up pty reads as end of file: no status
    # a descriptor that cannot be read (a folder in place of the tty): the read fails
    os.close(link.port.fd)
    link.port.fd = os.open(tmp_path, os.O_RDONLY)
    with pytest.raises(HardwareError, match=rf"serial port {port}: read failed \(Is a "
                                            r"directory\)"):
        link._poll(0.0)
    link.close()                             # the final disabled command fails silently
    assert link.enabled is False


def test_a_port_that_is_not_a_terminal_is_a_hardware_error(tmp_path: Path) -> None:
    not_tty = tmp_path / "ttyUSB0"
    not_tty.write_text("")
    with pytest.raises(HardwareError, match=rf"serial port {not_tty}: not a terminal "
                                            r"\(Inappropriate ioctl for device\); give the "
                                            r"device's tty"):
        _link(str(not_tty))


def _tree(tmp_path: Path, period: int, duty: int, enable: int, ina: int, inb: int) -> Path:
    root = make_fake_tree(tmp_path / "root")
    for name, value in (("period", period), ("duty_cycle", duty), ("enable", enable)):
        (root / PWM / name).write_text(f"{value}\n")
    (root / GPIO / "gpio48/value").write_text(f"{ina}\n")
    (root / GPIO / "gpio49/value").write_text(f"{inb}\n")
    return root


@pytest.mark.parametrize("ina, inb, duty, expect", [
    (1, 0, 25000, "drive", ), (0, 1, 50000, "drive"), (1, 1, 40000, "brake"),
    (0, 0, 0, "coast"), (1, 0, 80000, "drive")])           # duty above the period: clipped to 1
def test_sysfs_coupling_matches_the_stage_driven_directly(tmp_path: Path, ina: int, inb: int,
                                                          duty: int, expect: str) -> None:
    period = 50000
    count0 = 2 ** 32 - 3                       # the written counter wraps as soon as x > 0
    root = _tree(tmp_path, period, duty, 1, ina, inb)
    stage, paced = _stage()
    serve_sysfs(root, stage, duration=0.04, count0=count0, paced=paced)
    ticks = round(paced.plant.now() / 1e-3)
    assert ticks >= 1 and paced.plant.now() == pytest.approx(ticks * 1e-3, abs=1e-9)
    # the same stage, driven directly for the same ticks with the duty the files describe
    ref = SimStage(SimConfig(realtime=False, current_noise=0.0), clock := VirtualClock())
    ref.enabled = True
    d = min(duty / period, 1.0)
    for k in range(1, ticks + 1):
        clock.advance(1e-3)
        if expect == "drive":
            ref.set_duty(d if ina else -d)
        else:
            getattr(ref, expect)()
        counts = ref.read_encoder().counts
    written = int((root / COUNT).read_text())
    assert written == (counts + count0) % 2 ** 32
    if expect == "drive" and ticks >= 30:      # 30 ms from rest: it has broken away (>1000
        assert (counts > 0) == bool(ina) and abs(counts) > 1000     # counts), as the pins say
    elif expect != "drive":
        assert counts == 0                     # coasting or braking from rest: it stays put


def test_sysfs_coupling_reads_a_disabled_or_unset_pwm_as_zero(tmp_path: Path) -> None:
    root = _tree(tmp_path, 0, 25000, 1, 1, 0)                  # period 0: not configured
    (root / PWM / "enable").write_text("garbage\n")           # unparsable: read as 0
    stage, paced = _stage()
    serve_sysfs(root, stage, duration=0.01, count0=7, paced=paced)
    assert stage.duty == 0.0 and stage.braking is False
    assert (root / COUNT).read_text() == "7\n"


def test_sysfs_emulator_without_a_pwm_channel_says_where_it_looked(tmp_path: Path) -> None:
    root = make_fake_tree(tmp_path / "root", exported=False)
    stage, paced = _stage()
    with pytest.raises(SystemExit, match=rf"emulator: no pwmchip\*/pwm0 under {root}"
                                         r"/sys/class/pwm"):
        serve_sysfs(root, stage, duration=0.01, paced=paced)


def test_emulator_main_announces_its_pty_or_readiness(tmp_path: Path, capsys: Any) -> None:
    assert main(["serial", "--duration", "0.01"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("pty: /dev/") and out.count("\n") == 1
    root = make_fake_tree(tmp_path / "root")
    assert main(["sysfs", "--root", str(root), "--duration", "0.01", "--count0", "5"]) == 0
    assert capsys.readouterr().out == "ready\n"
    assert (root / COUNT).read_text() == "5\n"                 # PWM off: the stage never moved
    with pytest.raises(SystemExit) as ei:
        main(["sysfs"])
    assert ei.value.code == 2
    assert "the following arguments are required: --root" in capsys.readouterr().err
