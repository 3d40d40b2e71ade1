"""The ``serial`` backend: a microcontroller that owns the PWM and the encoder, over a serial link.

Every tick the host sends a ``COMMAND`` (duty, enable, brake) and the device answers with a
``STATUS`` (raw 32-bit count, current, fault flags, the acknowledged sequence number), in the
framed protocol of :mod:`.protocol` (CRC, sequence numbers, resynchronisation). Corrupted frames
are dropped and counted; a missing answer is a lost frame (the last reading is kept and counted);
no valid answer for ``link_timeout`` is a watchdog fault (a silent peer). The device has its own
dead-man timeout and zeroes the duty when the host goes quiet.

The port is a tty opened raw through ``termios`` (a pseudo-terminal in the tests and demos, see
:mod:`stages.runtime.emulator`), or through pyserial when installed (the ``serial`` extra) and
``use_pyserial`` is set.

Examples
--------
>>> cfg = SerialConfig(port="/dev/ttyACM0", baud=921600)
>>> cfg.link_timeout
0.02
"""

from __future__ import annotations

import math
import os
import select
import termios
import time
import tty
from dataclasses import dataclass
from typing import Any, Mapping

from ..errors import HardwareError, RuntimeConfigError
from ..interfaces import Backend, EncoderReading, MonotonicClock, WrapCounter, WrapState
from .protocol import (COMMAND, FLAG_DEADMAN, FLAG_DRIVER_FAULT, FLAG_ESTOP, STATUS,
                       FrameParser, Status, encode, pack_command, unpack_status)

__all__ = ["SerialConfig", "SerialLink", "serial_backend", "serial_safe_state"]

_BAUD = {9600: termios.B9600, 19200: termios.B19200, 38400: termios.B38400,
         57600: termios.B57600, 115200: termios.B115200, 230400: termios.B230400,
         460800: getattr(termios, "B460800", termios.B230400),
         921600: getattr(termios, "B921600", termios.B230400)}


@dataclass(frozen=True)
class SerialConfig:
    """The serial link.

    Parameters
    ----------
    port : str
        tty path (``/dev/ttyACM0``, or the emulator's ``/dev/pts/N``).
    baud : int
    reply_timeout : float
        How long a read waits for the answer to the last command [s].
    link_timeout : float
        No valid status for this long is a watchdog fault [s].
    counts_per_metre : float
        Encoder scaling [counts/m].
    max_jump : int
        Largest plausible move per tick [counts].
    v_supply : float
        Bridge supply [V].
    use_pyserial : bool
        Open the port with pyserial (the ``serial`` extra) instead of raw termios.
    """

    port: str
    baud: int = 921600
    reply_timeout: float = 0.6e-3
    link_timeout: float = 20e-3
    counts_per_metre: float = 2.1e7
    max_jump: int = 2000
    v_supply: float = 24.0
    use_pyserial: bool = False

    def __post_init__(self) -> None:
        if self.baud not in _BAUD:
            raise RuntimeConfigError(f"SerialConfig: baud {self.baud!r} is not one of "
                                     f"{', '.join(map(str, _BAUD))}")
        for name in ("reply_timeout", "link_timeout", "v_supply", "counts_per_metre"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise RuntimeConfigError(f"SerialConfig: {name} must be positive, got {v!r}")

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any]) -> "SerialConfig":
        bad = sorted(set(data) - set(cls.__dataclass_fields__))
        if bad:
            raise RuntimeConfigError(f"SerialConfig: unknown setting(s) {', '.join(bad)}; known: "
                                     f"{', '.join(cls.__dataclass_fields__)}")
        return cls(**data)


class _FdPort:
    def __init__(self, path: str, baud: int) -> None:
        try:
            self.fd = os.open(path, os.O_RDWR | os.O_NOCTTY | os.O_NONBLOCK)
        except OSError as exc:
            raise HardwareError(f"serial port {path}: cannot open ({exc.strerror}); check the "
                                "path and that the user is in the 'dialout' group") from None
        try:
            tty.setraw(self.fd)
            attrs = termios.tcgetattr(self.fd)
            attrs[4] = attrs[5] = _BAUD[baud]
            termios.tcsetattr(self.fd, termios.TCSANOW, attrs)
        except termios.error as exc:          # a regular file, /dev/null, a socket, ...
            os.close(self.fd)
            raise HardwareError(f"serial port {path}: not a terminal ({exc.args[-1]}); give the "
                                "device's tty (/dev/ttyACM0, /dev/ttyUSB0, the emulator's "
                                "/dev/pts/N)") from None

    def write(self, data: bytes) -> None:
        os.write(self.fd, data)

    def read(self, timeout: float) -> bytes:
        r, _, _ = select.select([self.fd], [], [], max(timeout, 0.0))
        if not r:
            return b""
        try:
            return os.read(self.fd, 4096)
        except BlockingIOError:
            return b""

    def close(self) -> None:
        os.close(self.fd)


class _PySerialPort:                            # pragma: no cover - needs the serial extra
    def __init__(self, path: str, baud: int) -> None:
        try:
            import serial as pyserial  # type: ignore[import-not-found]
        except ImportError:
            raise RuntimeConfigError("use_pyserial needs pyserial (pip install "
                                     "'bondgraph-twin[serial]')") from None
        self.s = pyserial.Serial(path, baud, timeout=0)

    def write(self, data: bytes) -> None:
        self.s.write(data)

    def read(self, timeout: float) -> bytes:
        self.s.timeout = max(timeout, 0.0)
        return bytes(self.s.read(max(1, self.s.in_waiting)))

    def close(self) -> None:
        self.s.close()


class SerialLink:
    """Host side of the link: the drive, the encoder and the current sense of the device."""

    def __init__(self, config: SerialConfig, clock: MonotonicClock) -> None:
        self.config = config
        self.clock = clock
        self.v_supply = config.v_supply
        self.port: Any = (_PySerialPort if config.use_pyserial else _FdPort)(config.port,
                                                                            config.baud)
        self.parser = FrameParser()
        self.seq = 0
        self.enabled = False
        self.duty = 0.0
        self.status: Status | None = None
        self.t_status = clock.now()
        self.lost = 0
        self.wrap = WrapCounter(32, config.max_jump)
        self.wstate: WrapState | None = None
        self._sent_seq: int | None = None
        self._t_dev = 0.0

    # ------------------------------------------------------------------ link
    def send(self, duty: float, brake: bool = False) -> None:
        self.seq = (self.seq + 1) & 0xFF
        try:
            self.port.write(encode(COMMAND, self.seq, pack_command(
                duty, enable=self.enabled, brake=brake)))
        except OSError as exc:
            raise HardwareError(f"serial port {self.config.port}: write failed "
                                f"({exc.strerror})") from None
        self._sent_seq = self.seq

    def _poll(self, timeout: float) -> bool:
        """Receive; True when a status answering the last command arrived."""
        deadline = self.clock.now() + timeout
        got = False
        while True:
            try:
                data = self.port.read(max(0.0, deadline - self.clock.now()))
            except OSError as exc:
                raise HardwareError(f"serial port {self.config.port}: read failed "
                                    f"({exc.strerror})") from None
            for fr in self.parser.feed(data):
                if fr.kind == STATUS and len(fr.payload) == 12:
                    self.status = unpack_status(fr.payload)
                    self.t_status = self.clock.now()
                    if self._sent_seq is None or self.status.ack == self._sent_seq:
                        got = True
            if got or self.clock.now() >= deadline:
                return got

    # ------------------------------------------------------------------ drive
    def enable(self) -> None:
        self.enabled = True
        self.send(0.0)

    def set_duty(self, duty: float) -> None:
        self.duty = min(max(float(duty), -1.0), 1.0)
        self.send(self.duty)

    def set_voltage(self, volts: float) -> None:
        self.set_duty(volts / self.v_supply)

    def coast(self) -> None:
        self.duty = 0.0
        self.send(0.0)

    def brake(self) -> None:
        self.duty = 0.0
        self.send(0.0, brake=True)

    def fault(self) -> str | None:
        s = self.status
        if s is None:
            return None
        if s.flags & FLAG_DRIVER_FAULT:
            return "device reports a driver fault (EN/DIAG low)"
        if s.flags & FLAG_DEADMAN and self.enabled and self._sent_seq is not None:
            return "device dead-man tripped: it had no valid command in time"
        return None

    def estop_pressed(self) -> bool:
        return bool(self.status is not None and self.status.flags & FLAG_ESTOP)

    # ------------------------------------------------------------------ encoder
    def read_encoder(self) -> EncoderReading:
        if self._sent_seq is None:
            self.send(0.0)
        if not self._poll(self.config.reply_timeout):
            self.lost += 1
            # no status yet: the first command may have been lost in line noise (a partial
            # frame swallows it); keep asking until the link timeout, then it is a silent peer
            while self.status is None and self.clock.now() - self.t_status \
                    <= self.config.link_timeout:
                self.send(self.duty if self.enabled else 0.0)
                self._poll(self.config.reply_timeout)
        now = self.clock.now()
        if self.status is None or now - self.t_status > self.config.link_timeout:
            raise HardwareError(f"serial port {self.config.port}: no valid status from the "
                                f"device for {(now - self.t_status) * 1e3:.1f} ms (link timeout "
                                f"{self.config.link_timeout * 1e3:.1f} ms): silent or "
                                "disconnected peer", "watchdog")
        raw = self.status.count
        t_dev = self.status.time
        if self.wstate is None:
            self.wstate, self._t_dev = self.wrap.start(raw), t_dev
            return EncoderReading(now, 0)
        before = self.wstate.counts
        # the plausible move scales with the device time between the two readings
        elapsed = (t_dev - self._t_dev) % 4294.967296
        ticks = max(1, int(round(elapsed / 1e-3)))
        self._t_dev = t_dev
        counts, jump, self.wstate = self.wrap.update(self.wstate, raw, ticks)
        return EncoderReading(now, counts, f"encoder jumped {counts - before:+d} counts in "
                              f"{ticks} tick(s)" if jump else None)

    def read_current(self) -> float:
        return self.status.current if self.status is not None else 0.0

    def close(self) -> None:
        try:
            self.enabled = False
            self.send(0.0)
        except HardwareError:
            pass
        self.port.close()


class _Face:
    def __init__(self, fn: Any) -> None:
        self.fn = fn

    def read(self) -> Any:
        return self.fn()

    def pressed(self) -> bool:
        return bool(self.fn())


def serial_backend(config: SerialConfig, *, homed: bool = False, spin: float = 100e-6
                   ) -> Backend:
    """Connect to the device (or the emulator) on ``config.port``."""
    if not isinstance(config, SerialConfig):
        raise RuntimeConfigError(f"serial_backend: config must be a SerialConfig, got "
                                 f"{config!r}")
    clock = MonotonicClock(spin)
    link = SerialLink(config, clock)
    return Backend("serial", link, _Face(link.read_encoder), clock, config.counts_per_metre,
                   _Face(link.read_current), _Face(link.estop_pressed), homed, link.close)


def serial_safe_state(data: Mapping[str, Any]) -> str:
    """Send zero-duty, disabled commands from a fresh process (the guard)."""
    try:
        link = SerialLink(SerialConfig.from_mapping(data), MonotonicClock(0.0))
        for _ in range(3):
            link.send(0.0)
            time.sleep(1e-3)
        link.port.close()
        return ""
    except Exception as exc:           # noqa: BLE001 - the device's dead-man still acts
        return f"{type(exc).__name__}: {exc}"
