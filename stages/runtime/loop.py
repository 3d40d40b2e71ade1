"""The 1 kHz control loop: absolute deadlines, the twin and the supervisor in lockstep, safety.

Every tick ``k`` (deadline ``t0 + k dt`` on the backend's monotonic clock):

1. sleep to the deadline; a deadline already missed is *skipped*, never caught up in a burst
   (the skipped slots are counted as overruns);
2. read the encoder, the current sense, the e-stop and the driver's fault pin;
3. run the active controller (``stiff`` or ``soft``) on the measurement and the reference;
4. check every safety trigger (:mod:`stages.runtime.safety`); a trigger, an I/O error or any
   exception latches a fault and drives the outputs to the safe state *in this tick*;
5. command the drive; step the twin (its own controller copy, same reference) and, every
   ``supervisor_every`` ticks, the supervisor, whose verdict picks the mode of the next tick
   (``--controller auto``) or stops the axis (``Mode.STOP``);
6. append the tick to the crash-safe log (:class:`~stages.runtime.logwriter.LogWriter`).

The wake-up lateness, the period error, the tick's own work and the overruns are measured
(:class:`JitterStats`); too many overruns within a window is a fault.

Examples
--------
>>> from stages import PDController
>>> from stages.runtime.backends.sim import SimConfig, sim_backend
>>> be = sim_backend(SimConfig(realtime=False))
>>> res = run_loop(be, {"stiff": PDController(kp=1e5, kd=3800.0)}, lambda t: 0.5e-3,
...                LoopConfig(duration=0.3))
>>> res.ticks, res.lifecycle.state.value
(301, 'configured')
>>> abs(res.final_position - 0.5e-3) < 20e-6
True
"""

from __future__ import annotations

import math
import signal
import time
from collections import deque
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, Callable, Mapping

import numpy as np

from ..control import ModeSwitch
from ..control.base import Controller, Measurement
from ..supervisor.base import Mode, Supervisor, SupervisorEvent
from .errors import HardwareError, RuntimeConfigError
from .interfaces import Backend
from .logwriter import MODE_CODES, LogWriter
from .realtime import RealtimeStatus, realtime_section
from .safety import (TRIGGER_BITS, Lifecycle, SafeAction, SafetyLimits, SafetyMonitor,
                     TickSignals, Trigger)
from .twin import Twin

__all__ = ["LoopConfig", "JitterStats", "RunResult", "Progress", "run_loop", "make_safe"]


@dataclass(frozen=True)
class LoopConfig:
    """Settings of :func:`run_loop`.

    Parameters
    ----------
    duration : float
        Length of the run [s].
    dt : float
        Control period [s] (1 ms: 1 kHz).
    supervisor_every : int
        Supervisor step every so many ticks (1: every tick; 20: the paper's 50 Hz).
    limits : SafetyLimits
    safe_action : SafeAction
        The safe state's bridge configuration (coast by default).
    auto : bool
        True: the supervisor's verdict picks the controller mode; False: the initial mode
        stays (a ``stop`` verdict still stops the axis).
    initial_mode : str
        ``"stiff"`` or ``"soft"``.
    stop_on_fault : bool
        End the run at the first fault (the outputs stay safe); False: keep ticking (and
        logging) in the safe state until ``duration``.
    log_chunk : int
        Rows per log write.
    priority : int or None
        SCHED_FIFO priority (1-99) when permitted; ``None``: normal scheduling.
    lock_memory : bool
        ``mlockall`` when permitted.
    progress_every : int
        Ticks between progress callbacks.
    """

    duration: float
    dt: float = 1e-3
    supervisor_every: int = 1
    limits: SafetyLimits = SafetyLimits()
    safe_action: SafeAction = SafeAction.COAST
    auto: bool = True
    initial_mode: str = "stiff"
    stop_on_fault: bool = True
    log_chunk: int = 100
    priority: int | None = None
    lock_memory: bool = False
    progress_every: int = 100

    def __post_init__(self) -> None:
        for name in ("duration", "dt"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise RuntimeConfigError(f"LoopConfig: {name} must be a positive number [s], "
                                         f"got {v!r}")
        for name in ("supervisor_every", "log_chunk", "progress_every"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise RuntimeConfigError(f"LoopConfig: {name} must be a positive integer, got "
                                         f"{v!r}")
        if self.initial_mode not in ("stiff", "soft"):
            raise RuntimeConfigError(f"LoopConfig: initial_mode must be 'stiff' or 'soft', got "
                                     f"{self.initial_mode!r}")
        if self.priority is not None and not 1 <= self.priority <= 99:
            raise RuntimeConfigError(f"LoopConfig: priority must be 1-99 (SCHED_FIFO) or None, "
                                     f"got {self.priority!r}")


def _pct(a: np.ndarray, q: float) -> float:
    return float(np.percentile(a, q)) if a.size else 0.0


@dataclass(frozen=True)
class JitterStats:
    """Timing of a run [s]: |period error| and lateness percentiles, the tick's work, overruns.

    ``work_*`` is the whole tick (I/O, controller, twin, supervisor, safety, log); ``core_*``
    the tick's own computation (twin + controller + supervisor).
    """

    ticks: int
    overruns: int
    period_p50: float
    period_p99: float
    period_max: float
    late_p50: float
    late_p99: float
    late_max: float
    work_p50: float
    work_p99: float
    core_p50: float
    core_p99: float
    realtime: str

    @staticmethod
    def from_samples(period_err: list[float], late: list[float], work: list[float],
                     core: list[float], overruns: int, rt: RealtimeStatus) -> "JitterStats":
        p, la, w, c = (np.abs(np.asarray(v, dtype=float)) for v in (period_err, late, work, core))
        return JitterStats(len(late), overruns, _pct(p, 50), _pct(p, 99),
                           float(p.max()) if p.size else 0.0, _pct(la, 50), _pct(la, 99),
                           float(la.max()) if la.size else 0.0, _pct(w, 50), _pct(w, 99),
                           _pct(c, 50), _pct(c, 99), rt.describe())

    def table(self) -> str:
        us = 1e6
        return (f"ticks {self.ticks}, overruns {self.overruns}, real-time: {self.realtime}\n"
                f"|period error| p50 {self.period_p50 * us:.1f} us, p99 "
                f"{self.period_p99 * us:.1f} us, max {self.period_max * us:.1f} us\n"
                f"tick work p50 {self.work_p50 * us:.1f} us, p99 {self.work_p99 * us:.1f} us; "
                f"twin + controller + supervisor p50 {self.core_p50 * us:.1f} us, p99 "
                f"{self.core_p99 * us:.1f} us")


@dataclass(frozen=True)
class Progress:
    """Passed to the progress callback every ``progress_every`` ticks."""

    t: float
    duration: float
    mode: str
    error: float
    residual: float
    voltage: float
    state: str


@dataclass(frozen=True)
class RunResult:
    """What a run did.

    Attributes
    ----------
    ticks : int
        Ticks executed (skipped slots not included).
    lifecycle : Lifecycle
        The final lifecycle (``FAULTED`` with the trigger, or ``CONFIGURED``).
    faults : tuple of (t, Trigger, str)
        The latched fault, if any.
    events : tuple of SupervisorEvent
    switches : tuple of (t, str)
        Mode changes (time [s], new mode).
    jitter : JitterStats
    log_path : Path or None
    stopped_by : str
        ``"duration"``, ``"fault"``, ``"SIGINT"`` or ``"SIGTERM"``.
    final_position : float
        Last measured position [m].
    exception : str
        The exception's text when one ended the run, else ``""``.
    """

    ticks: int
    lifecycle: Lifecycle
    faults: tuple[tuple[float, Trigger, str], ...]
    events: tuple[SupervisorEvent, ...]
    switches: tuple[tuple[float, str], ...]
    jitter: JitterStats
    log_path: Path | None
    stopped_by: str
    final_position: float
    exception: str = ""


class _Stop(BaseException):
    def __init__(self, why: str) -> None:
        super().__init__(why)
        self.why = why


def make_safe(backend: Backend, action: SafeAction = SafeAction.COAST) -> str:
    """Drive the outputs to the safe state: zero duty, then coast or brake.

    Returns ``""`` when done, else why it could not be done (the guard then tries again from
    outside the process).
    """
    drive = backend.drive
    try:
        if action is SafeAction.BRAKE:
            try:
                drive.brake()
                return ""
            except Exception:          # noqa: BLE001 - fall back to coasting
                pass
        drive.coast()
        return ""
    except Exception as exc:           # noqa: BLE001 - the caller latches the fault anyway
        return f"{type(exc).__name__}: {exc}"


def _controllers(controllers: Mapping[Any, Any]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, c in controllers.items():
        name = k.value if isinstance(k, Mode) else str(k)
        if name not in ("stiff", "soft"):
            raise RuntimeConfigError(f"run_loop: controllers are keyed 'stiff' and 'soft', got "
                                     f"{k!r}")
        if not isinstance(c, Controller):
            raise RuntimeConfigError(f"run_loop: controller {name!r} does not follow the "
                                     "Controller protocol (init(), step(state, t, measurement, "
                                     "reference), dt, v_max)")
        out[name] = c
    if "stiff" not in out and "soft" not in out:
        raise RuntimeConfigError("run_loop: give at least one controller ('stiff' or 'soft')")
    return out


def _columns(has_current: bool, has_twin: bool) -> tuple[str, ...]:
    cols = ["time", "reference", "command", "voltage", "counts"]
    if has_current:
        cols.append("current")
    if has_twin:
        cols += ["twin_current", "twin_speed", "twin_position", "residual"]
    return tuple(cols + ["mode", "faults"])


def _reference_table(reference: Callable[[Any], Any], n: int, dt: float) -> list[float] | None:
    """The reference at every tick in one vectorised call, when the reference allows it."""
    tk = np.arange(n) * dt
    try:
        r = np.asarray(reference(tk), dtype=float)
    except Exception:                    # noqa: BLE001 - a scalar-only callable
        return None
    if r.shape != tk.shape or not np.all(np.isfinite(r)):
        return None
    return r.tolist()


def _trigger(name: str) -> Trigger:
    try:
        return Trigger(name)
    except ValueError:
        return Trigger.IO_ERROR


def _latch(life: Lifecycle, faults: list[tuple[float, Trigger, str]], trig: Trigger, detail: str,
           t: float) -> Lifecycle:
    if life.state.value == "faulted":
        return life
    faults.append((t, trig, detail))
    return life.fault(trig, detail, t)


def run_loop(backend: Backend, controllers: Mapping[Any, Any],
             reference: Callable[[float], float], config: LoopConfig, *,
             supervisor: Supervisor | None = None, twin: Twin | None = None,
             log_path: str | Path | None = None, metadata: Mapping[str, str] | None = None,
             progress: Callable[[Progress], None] | None = None) -> RunResult:
    """Run the stage under the controllers, the twin and the supervisor, safely.

    Parameters
    ----------
    backend : Backend
        From :func:`~stages.runtime.backends.sim.sim_backend`,
        :func:`~stages.runtime.backends.beaglebone.beaglebone_backend` or
        :func:`~stages.runtime.backends.serial.serial_backend`.
    controllers : mapping
        ``{"stiff": ..., "soft": ...}`` (keys may be :class:`~stages.supervisor.base.Mode`).
    reference : callable
        Reference position ``r(t)`` [m].
    config : LoopConfig
    supervisor : Supervisor, optional
        Stepped every ``config.supervisor_every`` ticks.
    twin : Twin, optional
        Stepped every tick beside the stage (its residual is logged).
    log_path : path-like, optional
        The ``stage-twin log v1`` CSV to write.
    metadata : mapping, optional
        Extra ``# key: value`` header lines of the log.
    progress : callable, optional
        Called with a :class:`Progress` every ``config.progress_every`` ticks.

    Returns
    -------
    RunResult
    """
    ctls = _controllers(controllers)
    mode = config.initial_mode if config.initial_mode in ctls else next(iter(ctls))
    dt = config.dt
    n_ticks = int(round(config.duration / dt)) + 1
    cpm = backend.counts_per_metre
    drive, enc, cur, estop, clock = (backend.drive, backend.encoder, backend.current,
                                     backend.estop, backend.clock)
    monitor = SafetyMonitor(config.limits)
    mstate = monitor.init()
    life = Lifecycle().configure()
    writer = None
    if log_path is not None:
        meta = {"backend": backend.name, "dt": f"{dt} s", "mode codes": "0 stiff, 1 soft, 2 stop",
                "fault bits": ", ".join(f"{b} {t.value}" for t, b in TRIGGER_BITS.items())}
        meta.update(metadata or {})
        writer = LogWriter(log_path, _columns(cur is not None, twin is not None), meta,
                           chunk=config.log_chunk)
    sw = ModeSwitch.of({Mode(name): c for name, c in ctls.items()}, initial=Mode(mode))
    cstate = sw.init()
    sstate = supervisor.init() if supervisor is not None else None
    sup_last: tuple[int, int, float] | None = None   # (tick, counts, applied) of its last step
    tstate = twin.init(sw) if twin is not None else None
    refs = _reference_table(reference, n_ticks, dt)
    faults: list[tuple[float, Trigger, str]] = []
    events: list[SupervisorEvent] = []
    switches: list[tuple[float, str]] = []
    period_err: list[float] = []
    late_l: list[float] = []
    work_l: list[float] = []
    core_l: list[float] = []
    missed: deque[tuple[int, int]] = deque()
    missed_sum = 0
    twin_row: tuple[float, ...] = (0.0, 0.0, 0.0, 0.0)
    prev_deadline = 0.0
    overruns = 0
    stopped_by = "duration"
    exc_text = ""
    position = math.nan
    prev_counts: int | None = None
    hist: deque[tuple[float, int]] = deque(maxlen=max(2, int(round(0.01 / dt)) + 1))
    applied = 0.0
    last_cmd = None
    fault_bits = 0
    perf = time.perf_counter
    ticks = 0

    def on_signal(signum: int, frame: Any) -> None:
        raise _Stop(signal.Signals(signum).name)

    old_term = None
    try:
        old_term = signal.signal(signal.SIGTERM, on_signal)
    except ValueError:               # not the main thread: no signal handling here
        old_term = None
    with realtime_section(config.priority, config.lock_memory) as rt:
        try:
            drive.set_duty(0.0)
            drive.enable()
            life = life.arm()
            prev_deadline = 0.0
            t0 = clock.now()
            k = 0
            prev_wake: float | None = None
            while k < n_ticks:
                deadline = t0 + k * dt
                clock.sleep_until(deadline)
                wake = clock.now()
                late = wake - deadline
                if late >= dt:                       # missed slots: skip them, never burst
                    skip = int(late / dt)
                    overruns += skip
                    missed.append((k, skip))
                    missed_sum += skip
                    k += skip
                    if k >= n_ticks:
                        break
                    deadline = t0 + k * dt
                if prev_wake is not None:
                    period_err.append(wake - prev_wake - (deadline - prev_deadline))
                prev_wake, prev_deadline = wake, deadline
                late_l.append(late)
                while missed and missed[0][0] <= k - config.limits.overrun_window:
                    missed_sum -= missed.popleft()[1]
                t = deadline - t0
                # the voltage the drive held over the tick that ends now (the Supervisor
                # protocol's ``applied``; ``applied`` below becomes this tick's new command)
                held = applied
                trig: Trigger | None = None
                detail = ""
                command = 0.0
                current: float | None = None
                counts = prev_counts if prev_counts is not None else 0
                r = math.nan
                core = 0.0
                try:
                    reading = enc.read()
                    counts = reading.counts
                    position = counts / cpm
                    current = cur.read() if cur is not None else None
                    pressed = estop.pressed() if estop is not None else False
                    drv_fault = drive.fault()
                    hist.append((t, counts))           # speed over the last 10 ms
                    t_a, c_a = hist[0]
                    speed = 0.0 if t <= t_a else (counts - c_a) / cpm / (t - t_a)
                    prev_counts = counts
                    r = refs[k] if refs is not None else float(reference(t))
                    if life.armed:
                        c0 = perf()
                        command, cstate = sw.step(cstate, t, Measurement(t, counts, position,
                                                                         current), r)
                        core = perf() - c0
                        trig, detail, mstate = monitor.check(mstate, TickSignals(
                            t, position, r, speed, command, current, drv_fault, reading.fault,
                            pressed, missed_sum, 0.0 if last_cmd is None else wake - last_cmd),
                            homed=backend.homed)
                        if trig is None:
                            drive.set_voltage(command)
                            applied = max(-drive.v_supply, min(drive.v_supply, command))
                            last_cmd = wake
                except HardwareError as exc:
                    trig, detail = _trigger(exc.trigger), str(exc)
                except OSError as exc:
                    trig, detail = Trigger.IO_ERROR, f"{type(exc).__name__}: {exc}"
                except Exception as exc:             # noqa: BLE001 - every exception is a fault
                    trig, detail = Trigger.EXCEPTION, f"{type(exc).__name__}: {exc}"
                if trig is not None and life.armed:
                    life = _latch(life, faults, trig, detail, t)
                    fault_bits |= TRIGGER_BITS[trig]
                    make_safe(backend, config.safe_action)
                if not life.armed:
                    applied = 0.0
                row_mode = MODE_CODES[mode] if life.armed else MODE_CODES["stop"]
                c0 = perf()
                try:
                    if tstate is not None and twin is not None:
                        twin_row = (tstate.current, tstate.speed, tstate.position,
                                    position - tstate.position)
                        tstate = twin.step(tstate, t, r)
                    if supervisor is not None and life.armed \
                            and k % config.supervisor_every == 0:
                        if sup_last is not None and config.supervisor_every == 1 \
                                and k - sup_last[0] > 1:
                            # skipped slots: the drive held its voltage and the carriage moved
                            # on; step the supervisor through them (counts interpolated) so
                            # its fixed-rate observer and encoder checks see no jump
                            k_l, c_l, v_l = sup_last
                            for kj in range(k_l + 1, k):
                                tj = kj * dt
                                cj = int(round(c_l + (counts - c_l) * (kj - k_l) / (k - k_l)))
                                rj = refs[kj] if refs is not None else float(reference(tj))
                                vj, sstate = supervisor.step(
                                    sstate, tj, Measurement(tj, cj, cj / cpm, current), rj, v_l)
                                events.extend(vj.events)
                        verdict, sstate = supervisor.step(
                            sstate, t, Measurement(t, counts, position, current), r, held)
                        sup_last = (k, counts, applied)
                        if verdict.events:
                            events.extend(verdict.events)
                        want = verdict.mode.value
                        if want == "stop":
                            life = _latch(life, faults, Trigger.SUPERVISOR, "; ".join(
                                e.detail for e in verdict.events) or "supervisor stop", t)
                            fault_bits |= TRIGGER_BITS[Trigger.SUPERVISOR]
                            make_safe(backend, config.safe_action)
                            applied = 0.0
                        elif config.auto and want != mode and want in ctls:
                            mode = want
                            cstate = sw.request(cstate, verdict.mode)      # bumpless
                            switches.append((t, mode))
                            if tstate is not None:
                                tstate = replace(tstate, ctl_state=sw.request(
                                    tstate.ctl_state, verdict.mode))
                except Exception as exc:             # noqa: BLE001 - every exception is a fault
                    if life.armed:
                        life = _latch(life, faults, Trigger.EXCEPTION,
                                      f"{type(exc).__name__}: {exc}", t)
                        fault_bits |= TRIGGER_BITS[Trigger.EXCEPTION]
                        make_safe(backend, config.safe_action)
                        applied = 0.0
                core += perf() - c0
                if writer is not None:
                    row: list[float | int] = [t, r if math.isfinite(r) else 0.0, command,
                                              applied, counts]
                    if cur is not None:
                        row.append(current if current is not None else 0.0)
                    if tstate is not None:
                        row.extend(twin_row)
                    row.append(row_mode if life.armed else MODE_CODES["stop"])
                    row.append(fault_bits)
                    writer.row(row)
                ticks += 1
                if progress is not None and ticks % config.progress_every == 0:
                    progress(Progress(t, config.duration, mode if life.armed else "stop",
                                      r - position, twin_row[3], applied, life.state.value))
                core_l.append(core)
                work_l.append(clock.now() - wake)
                if not life.armed and config.stop_on_fault:
                    stopped_by = "fault"
                    break
                k += 1
        except _Stop as stop:
            stopped_by = stop.why
            make_safe(backend, config.safe_action)
        except KeyboardInterrupt:
            stopped_by = "SIGINT"
            make_safe(backend, config.safe_action)
        except Exception as exc:                     # noqa: BLE001 - every exception is a fault
            exc_text = f"{type(exc).__name__}: {exc}"
            life = _latch(life, faults, Trigger.EXCEPTION, exc_text, ticks * dt)
            make_safe(backend, config.safe_action)
            stopped_by = "fault"
        finally:
            make_safe(backend, config.safe_action)
            if writer is not None:
                writer.close()
            if old_term is not None:
                signal.signal(signal.SIGTERM, old_term)
    if life.armed:
        life = life.disarm()
    jit = JitterStats.from_samples(period_err, late_l, work_l, core_l, overruns, rt)
    return RunResult(ticks, life, tuple(faults), tuple(events), tuple(switches), jit,
                     None if writer is None else writer.path, stopped_by, position, exc_text)
