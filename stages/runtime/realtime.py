"""Real-time settings of the loop process: SCHED_FIFO, memory locking, garbage collection.

Each is tried and reported, never required: without the privilege (``CAP_SYS_NICE`` /
``CAP_IPC_LOCK``, or ``rtprio``/``memlock`` limits in ``/etc/security/limits.conf``) the loop runs
at normal priority and says so.

Examples
--------
>>> with realtime_section(priority=None, lock_memory=False) as rt:
...     rt.gc_disabled
True
"""

from __future__ import annotations

import ctypes
import ctypes.util
import gc
import os
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Iterator

__all__ = ["RealtimeStatus", "realtime_section"]

_MCL_CURRENT, _MCL_FUTURE = 1, 2


@dataclass
class RealtimeStatus:
    """What the real-time set-up achieved (``detail``: why not, when not)."""

    fifo: bool = False
    locked: bool = False
    gc_disabled: bool = False
    detail: str = ""

    def describe(self) -> str:
        on = [n for n, v in (("SCHED_FIFO", self.fifo), ("mlockall", self.locked),
                             ("gc off", self.gc_disabled)) if v]
        return (", ".join(on) or "none") + (f" ({self.detail})" if self.detail else "")


def _libc() -> ctypes.CDLL | None:
    name = ctypes.util.find_library("c")
    try:
        return ctypes.CDLL(name, use_errno=True) if name else None
    except OSError:
        return None


@contextmanager
def realtime_section(priority: int | None = None, lock_memory: bool = False
                     ) -> Iterator[RealtimeStatus]:
    """Run the body with SCHED_FIFO at ``priority`` (1-99, ``None``: unchanged), memory locked
    (``lock_memory``) and the cyclic garbage collector off; everything is restored after."""
    st = RealtimeStatus()
    notes: list[str] = []
    old_policy: tuple[int, os.sched_param] | None = None
    if priority is not None and hasattr(os, "sched_setscheduler"):
        try:
            old_policy = (os.sched_getscheduler(0), os.sched_getparam(0))
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(int(priority)))
            st.fifo = True
        except (PermissionError, OSError) as exc:
            old_policy = None
            notes.append(f"SCHED_FIFO refused: {exc.strerror or exc}")
    libc = _libc() if lock_memory else None
    if lock_memory:
        if libc is not None and libc.mlockall(_MCL_CURRENT | _MCL_FUTURE) == 0:
            st.locked = True
        else:
            err = ctypes.get_errno()
            notes.append(f"mlockall refused: {os.strerror(err) if err else 'no libc'}")
    was_enabled = gc.isenabled()
    gc.collect()
    gc.freeze()
    gc.disable()
    st.gc_disabled = True
    st.detail = "; ".join(notes)
    try:
        yield st
    finally:
        if was_enabled:
            gc.enable()
        gc.unfreeze()
        if st.locked and libc is not None:
            libc.munlockall()
        if old_policy is not None:
            try:
                os.sched_setscheduler(0, old_policy[0], old_policy[1])
            except OSError:
                pass
