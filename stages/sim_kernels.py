"""Tight loops of :func:`stages.sim.run_closed_loop` for the common case (an internal module).

The runner's general loop builds a :class:`~stages.control.Measurement` and calls the
controller's ``step`` at every tick, which costs about as much as the compiled plant tick itself.
For the loop users run most, a :class:`~stages.control.PDController` alone (no supervisor, no
encoder or bridge faults, no plant changes, inputs ``(V, P)``, a delay of 0 or 1 sample),
:func:`pd_loop` runs the same arithmetic inline, in the same order, so the result is identical
to the last bit (``tests/test_sim_speed.py`` compares the two paths).
"""

from __future__ import annotations

import math
from typing import Any, Callable

from .errors import StageSimulationError

__all__ = ["pd_loop"]


def pd_loop(kp: float, kd: float, dt: float, v_max: float, delayed: bool, x: list[float],
            tick: Callable[..., Any], unpack: Callable[[Any, int], list[float]], xb: Any,
            ix: int, cpm: float, eps: float, tl: list[float], ref: list[float],
            load: list[float], v_supply: float
            ) -> tuple[list[float], list[int], list[float], list[float]]:
    """The PD loop at every tick ``k = 0 .. n``: counts, PD law, delay, saturation, tick.

    Parameters
    ----------
    kp, kd, dt, v_max : float
        The controller's gains [V/m, V*s/m], period [s] and saturation [V].
    delayed : bool
        One sample of delay (``delay_samples == 1``) or none.
    x : list of float
        Initial state (already loaded into the ticker's buffer ``xb``) [each state in its own
        unit].
    tick, unpack, xb
        The compiled ticker's ``tick(V, P)``, ``ffi.unpack`` and its state buffer.
    ix : int
        Index of the carriage position in the state.
    cpm, eps : float
        Encoder counts per metre and the floor's edge tolerance [counts/m] and [counts].
    tl, ref, load : list of float
        Tick times [s], reference [m] and load force [N] per tick.
    v_supply : float
        Bridge saturation [V].

    Returns
    -------
    (states, counts, commanded, applied)
        ``states``: the state of every tick one after the other (a flat list of
        ``(n + 1) * len(x)`` floats); the others one entry per tick, as the general loop
        records them.
    """
    n = len(tl) - 1
    nx = len(x)
    floor = math.floor
    # the states of all ticks in one flat list: a list per tick would be a GC-tracked object
    # that stays alive, and every 700 of them start a collection (a full one traverses the
    # whole heap, sympy's expressions included: 2-6 us per tick in a fresh process)
    states = list(x)
    append = states.extend
    cnt = [0] * (n + 1)
    volt = [0.0] * (n + 1)
    # the controller's saturation within the bridge's: the bridge never clips again
    clip = v_max > v_supply
    appl = [0.0] * (n + 1) if clip else volt
    vs, lo = v_supply, -v_max
    k = 0
    try:
        # tick 0 (no previous error: no derivative term), then ticks 1 .. n - 1 with the
        # plant step, then tick n (recorded, not stepped); per tick the same arithmetic in the
        # same order as PDController.step and the general loop
        c = floor(x[ix] * cpm + eps)
        e = ref[0] - c / cpm
        u = kp * e + kd * 0.0
        u = v_max if u > v_max else (lo if u < lo else u)
        prev = e
        pending = 0.0
        if delayed:
            v, pending = pending, u
        else:
            v = u
        cnt[0] = c
        volt[0] = v
        if clip:
            v = vs if v > vs else (-vs if v < -vs else v)
            appl[0] = v
        if n:
            tick(v, load[0])
            x = unpack(xb, nx)
            append(x)
        for k in range(1, n):
            # floor() of a NaN / inf position raises: caught below (no per-tick finite test)
            c = floor(x[ix] * cpm + eps)
            e = ref[k] - c / cpm
            u = kp * e + kd * ((e - prev) / dt)
            u = v_max if u > v_max else (lo if u < lo else u)
            prev = e
            if delayed:
                v = pending
                pending = u
            else:
                v = u
            cnt[k] = c
            volt[k] = v
            if clip:
                v = vs if v > vs else (-vs if v < -vs else v)
                appl[k] = v
            tick(v, load[k])
            x = unpack(xb, nx)
            append(x)
        if n:
            k = n
            c = floor(x[ix] * cpm + eps)
            e = ref[n] - c / cpm
            u = kp * e + kd * ((e - prev) / dt)
            u = v_max if u > v_max else (lo if u < lo else u)
            v = pending if delayed else u
            cnt[n] = c
            volt[n] = v
            if clip:
                appl[n] = vs if v > vs else (-vs if v < -vs else v)
    except (ValueError, OverflowError):
        raise StageSimulationError(f"run_closed_loop: the state became non-finite at t = "
                                   f"{tl[k]:.6g} s; raise substeps (dt/substeps must "
                                   "resolve the plant's dynamics)") from None
    return states, cnt, volt, appl
