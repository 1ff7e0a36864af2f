"""A design's engine runs: one batch of tasks through the runner's executor seam.

Each :class:`Task` is one engine run of one scenario (:class:`feeddrive_mj.runs.jobs.Job`),
reduced in the worker process to what the design needs (:class:`Measured`): the residual
vibration after the stop, the peaks during the motion, the peak thrust, the state at the stop
and, where the task asks for it, the signals of :data:`~feeddrive_mj.design.settings.KEPT`
(for the engines' agreement and the effect diagnostics). The reduction keeps what travels
between processes small.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Hashable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from feeddrive_mj import engines as engine_registry
from feeddrive_mj.contract import EngineOutput
from feeddrive_mj.design.modal import deviation, state_at
from feeddrive_mj.design.settings import KEPT, RANKED
from feeddrive_mj.inputs.scenario import Scenario
from feeddrive_mj.runs.executor import ExecutorLike, map_unordered
from feeddrive_mj.runs.jobs import Job

#: Signals whose peaks are measured (the ranked ones and the base's rotation).
MEASURED = (*RANKED, "theta_B")


@dataclass(frozen=True)
class Task:
    """One engine run of a design, identified by ``key``."""

    key: Hashable
    scenario: Scenario
    engine: str
    keep: bool = False


@dataclass(frozen=True)
class ServoTrack:
    """What a design keeps of a servo run's tracking (docs/drive.md, "Outputs").

    Attributes
    ----------
    t, e : ndarray
        The grid from the first point at or after the stop to the end, and the following error
        ``e = s_ref - s`` there (the settling time is measured on them, at any tolerance:
        :func:`feeddrive_mj.analysis.servo.settling_time`) [time], [length].
    motion_peak, at_stop : float
        Peak ``|e|`` during the motion and ``|e(T)|`` (the grid interpolated) [length].
    motor_peak : float
        Peak ``|F_m|`` over the run [force].
    """

    t: np.ndarray
    e: np.ndarray
    motion_peak: float
    at_stop: float
    motor_peak: float


def _servo_track(t: np.ndarray, sig: Mapping[str, np.ndarray], T: float) -> ServoTrack | None:
    if "e" not in sig:  # the ideal drive: the table is on its program
        return None
    e = np.asarray(sig["e"], dtype=float)
    k = int(np.searchsorted(t, T - 1e-9 * max(1.0, abs(T)), side="left"))
    return ServoTrack(
        t[k:].copy(),
        e[k:].copy(),
        _peak(e[t <= T]),
        float(abs(np.interp(T, t, e))),
        _peak(np.asarray(sig["F_m"], dtype=float)),
    )


@dataclass(frozen=True)
class Measured:
    """What a design keeps of one run.

    Attributes
    ----------
    residual : dict
        Peak ``|x - x_eq(s_end)|`` over the window after the stop, ``T < t <= t_end``, per
        signal of :data:`MEASURED` [signal units].
    during : dict
        Peak ``|x - x_eq(s_start)|`` during the motion, ``0 <= t <= T`` [signal units].
    peak_thrust : float
        Peak ``|f_P|`` during the motion [force].
    t_state, state : float, ndarray
        The first grid time at or after T and the state there (:data:`.modal.STATE`).
    t : ndarray or None
        The output grid, if the signals were kept.
    signals : dict or None
        The signals of :data:`KEPT` as the engine reports them, if kept.
    equilibrium_end : dict
        The engine's static equilibrium at s_end.
    wall : float
        Wall time of the engine run [s] (not written to any deterministic output).
    servo : ServoTrack or None
        A servo drive's following error and motor force (None for the ideal drive).
    """

    residual: dict[str, float]
    during: dict[str, float]
    peak_thrust: float
    t_state: float
    state: np.ndarray
    t: np.ndarray | None
    signals: dict[str, np.ndarray] | None
    equilibrium_end: dict[str, float]
    wall: float
    servo: ServoTrack | None = None

    @property
    def deviation(self) -> np.ndarray:
        """The state at :attr:`t_state` minus the run's own equilibrium at s_end."""
        return deviation(self.state, self.equilibrium_end)


def measure(out: EngineOutput, T: float, keep: bool = False, wall: float = 0.0) -> Measured:
    """Reduce one engine output for a move that stops at ``T`` (every window on the grid)."""
    t = np.asarray(out["t"], dtype=float)
    sig = out["signals"]
    eq0, eq1 = out["equilibrium_start"], out["equilibrium_end"]
    after = t > T
    motion = t <= T
    if not after.any():
        raise ValueError(f"measure: the run ends at {t[-1]:g}, not after the stop T = {T:g}")
    residual = {n: _peak(np.asarray(sig[n])[after] - eq1[n]) for n in MEASURED}
    during = {n: _peak(np.asarray(sig[n])[motion] - eq0[n]) for n in MEASURED}
    thrust = _peak(np.asarray(sig["f_P"])[motion])
    t_state, state = state_at(t, sig, T)
    kept = None
    if keep:
        kept = {n: np.asarray(sig[n], dtype=float) for n in KEPT}
    return Measured(
        residual,
        during,
        thrust,
        t_state,
        state,
        t if keep else None,
        kept,
        {k: float(v) for k, v in eq1.items()},
        wall,
        _servo_track(t, sig, T),
    )


def _peak(x: np.ndarray) -> float:
    return float(np.max(np.abs(x))) if x.size else 0.0


def perform(task: Task) -> Measured:
    """Run one task and reduce it (a module-level function, so executors can pickle it)."""
    out, wall = Job(task.scenario, task.engine)()
    return measure(out, task.scenario.motion.T, keep=task.keep, wall=wall)


def run_tasks(
    tasks: Sequence[Task],
    workers: ExecutorLike = None,
    on_done: Callable[[Task, Measured], None] | None = None,
) -> dict[Hashable, Measured]:
    """Run every task, spread over processes; results by task key.

    The slowest engine's tasks go first (the registry's ``pool_order``), so the pool ends with
    the short ones and no worker waits long for the last.
    """
    keys = [t.key for t in tasks]
    if len(set(keys)) != len(keys):
        raise ValueError("run_tasks: task keys must be unique")
    order = sorted(
        range(len(tasks)), key=lambda i: (engine_registry.spec(tasks[i].engine).pool_order, i)
    )
    ordered = [tasks[i] for i in order]
    results: dict[Hashable, Measured] = {}
    for i, m in map_unordered(perform, ordered, workers):
        results[ordered[i].key] = m
        if on_done is not None:
            on_done(ordered[i], m)
    return results


def difference_peak(a: Measured, b: Measured, name: str, T: float) -> float:
    """Peak over the window after the stop of the difference of two kept runs' signal
    (deviations from each run's own equilibrium at s_end) [signal units]."""
    if a.t is None or b.t is None or a.signals is None or b.signals is None:
        raise ValueError("difference_peak: both runs must keep their signals")
    if a.t.shape != b.t.shape or not np.array_equal(a.t, b.t):
        raise ValueError("difference_peak: the runs are not on the same grid")
    after = a.t > T
    da = a.signals[name][after] - a.equilibrium_end[name]
    db = b.signals[name][after] - b.equilibrium_end[name]
    return _peak(da - db)


def nrmse_kept(x: Measured, ref: Measured, name: str) -> float | None:
    """NRMSE of one kept signal of run ``x`` against ``ref`` (docs/metrics.md)."""
    from feeddrive_mj.analysis.metrics import nrmse

    if x.signals is None or ref.signals is None:
        raise ValueError("nrmse_kept: both runs must keep their signals")
    value = nrmse(x.signals[name], ref.signals[name])
    return None if value is None or not math.isfinite(value) else value
