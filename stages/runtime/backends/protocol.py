"""The serial link's framed binary protocol (host <-> microcontroller owning PWM and encoder).

Frame (all integers little-endian except the CRC)::

    0xA5 0x5A | type u8 | seq u8 | len u8 | payload (len bytes) | CRC-16/CCITT-FALSE, big-endian

The CRC (polynomial 0x1021, initial value 0xFFFF, no reflection; check value 0x29B1 over
``b"123456789"``) covers ``type .. payload``. A receiver scans for the sync bytes, checks the
length and the CRC, and on any mismatch drops one byte and scans on (resynchronisation), counting
the bad frame.

Messages:

* ``COMMAND`` (host -> device, type 0x01, every tick): ``duty i16`` in 1e-4 of full scale
  (-10000..10000, + forward), ``flags u8`` (bit 0 enable, bit 1 brake);
* ``STATUS`` (device -> host, type 0x02, one per command): ``count u32`` (the raw, wrapping
  encoder counter), ``current i16`` [mA], ``flags u8`` (bit 0 driver fault, bit 1 dead-man
  tripped, bit 2 e-stop), ``ack u8`` (sequence number of the command it answers), ``time u32``
  [us] (device clock).

Both sides have a dead-man timeout: the device zeroes the duty when no valid ``COMMAND`` came for
its timeout (50 ms by default) and latches it (flag set in every status, commands ignored) until
a command with ``enable`` off clears it; the host faults when no valid ``STATUS`` came for its own.

Examples
--------
>>> crc16(b"123456789") == 0x29B1
True
>>> f = encode(COMMAND, 7, pack_command(0.5, enable=True))
>>> p = FrameParser(); [(fr.kind, fr.seq, unpack_command(fr.payload)) for fr in p.feed(f)]
[(1, 7, (0.5, True, False))]
>>> p.feed(b"\\xa5\\x5a\\x01\\x07\\x03garbage"), p.bad_frames
([], 1)
"""

from __future__ import annotations

import struct
from dataclasses import dataclass

__all__ = ["SYNC", "COMMAND", "STATUS", "crc16", "encode", "Frame", "FrameParser",
           "pack_command", "unpack_command", "Status", "pack_status", "unpack_status",
           "FLAG_ENABLE", "FLAG_BRAKE", "FLAG_DRIVER_FAULT", "FLAG_DEADMAN", "FLAG_ESTOP"]

SYNC = b"\xa5\x5a"
COMMAND, STATUS = 0x01, 0x02
FLAG_ENABLE, FLAG_BRAKE = 1, 2
FLAG_DRIVER_FAULT, FLAG_DEADMAN, FLAG_ESTOP = 1, 2, 4
MAX_PAYLOAD = 32
_CMD = struct.Struct("<hB")
_STATUS = struct.Struct("<IhBBI")


def _table() -> tuple[int, ...]:
    out = []
    for b in range(256):
        c = b << 8
        for _ in range(8):
            c = ((c << 1) ^ 0x1021) if c & 0x8000 else (c << 1)
        out.append(c & 0xFFFF)
    return tuple(out)


_T = _table()


def crc16(data: bytes, crc: int = 0xFFFF) -> int:
    """CRC-16/CCITT-FALSE of ``data``."""
    for b in data:
        crc = ((crc << 8) & 0xFFFF) ^ _T[((crc >> 8) ^ b) & 0xFF]
    return crc


def encode(kind: int, seq: int, payload: bytes) -> bytes:
    """One frame."""
    if len(payload) > MAX_PAYLOAD:
        raise ValueError(f"payload of {len(payload)} bytes exceeds {MAX_PAYLOAD}")
    body = bytes((kind & 0xFF, seq & 0xFF, len(payload))) + payload
    return SYNC + body + crc16(body).to_bytes(2, "big")


@dataclass(frozen=True)
class Frame:
    kind: int
    seq: int
    payload: bytes


class FrameParser:
    """Incremental frame decoder with resynchronisation and error counters."""

    def __init__(self) -> None:
        self.buf = bytearray()
        self.bad_frames = 0
        self.frames = 0

    def feed(self, data: bytes) -> list[Frame]:
        """Add received bytes; return the complete valid frames."""
        buf = self.buf
        buf.extend(data)
        out: list[Frame] = []
        while True:
            i = buf.find(SYNC)
            if i < 0:
                if buf[-1:] == SYNC[:1]:
                    del buf[:-1]
                else:
                    buf.clear()
                return out
            if i:
                del buf[:i]
            if len(buf) < 5:
                return out
            n = buf[4]
            if n > MAX_PAYLOAD:
                self.bad_frames += 1
                del buf[:1]
                continue
            end = 5 + n + 2
            if len(buf) < end:
                return out
            body = bytes(buf[2:5 + n])
            if crc16(body) != int.from_bytes(buf[5 + n:end], "big"):
                self.bad_frames += 1
                del buf[:1]
                continue
            out.append(Frame(body[0], body[1], body[3:]))
            self.frames += 1
            del buf[:end]


def pack_command(duty: float, *, enable: bool, brake: bool = False) -> bytes:
    d = int(round(min(max(duty, -1.0), 1.0) * 10000))
    return _CMD.pack(d, (FLAG_ENABLE if enable else 0) | (FLAG_BRAKE if brake else 0))


def unpack_command(payload: bytes) -> tuple[float, bool, bool]:
    """``(duty, enable, brake)``."""
    d, flags = _CMD.unpack(payload)
    return d / 10000, bool(flags & FLAG_ENABLE), bool(flags & FLAG_BRAKE)


@dataclass(frozen=True)
class Status:
    """A device status: raw count, current [A], flags, acknowledged sequence, device time [s]."""

    count: int
    current: float
    flags: int
    ack: int
    time: float


def pack_status(count: int, current: float, flags: int, ack: int, time_s: float) -> bytes:
    mA = int(round(min(max(current * 1000, -32768), 32767)))
    return _STATUS.pack(count % (1 << 32), mA, flags & 0xFF, ack & 0xFF,
                        int(time_s * 1e6) % (1 << 32))


def unpack_status(payload: bytes) -> Status:
    c, mA, flags, ack, us = _STATUS.unpack(payload)
    return Status(c, mA / 1000, flags, ack, us * 1e-6)
