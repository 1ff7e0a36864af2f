"""The MuJoCo run: RK4 stepping onto the program's breakpoints, recording, :func:`simulate`.

Entry points (docs/architecture.md, "The engine contract"):

- :func:`simulate` -- one scenario, the contract's dict;
- :func:`free_vibration` -- a held table released from a given deflection (tests).

The stepping (:func:`run`): ``mj_forward`` + ``mj_RungeKutta(m, d, 4)`` (what ``mj_step`` does
with RK4, minus its checks) with the control callback of
:mod:`feeddrive_mj.engines.mujoco.engine` installed. Times are built by multiplication
(``t_k + j h``), never by accumulation. The piece changes only at step boundaries: a breakpoint
inside a step splits that step (:func:`events`), so that no step straddles a
discontinuity of the program.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import mujoco
import numpy as np

from feeddrive_mj.contract import SIGNALS
from feeddrive_mj.engines.mujoco.callback import control_callback
from feeddrive_mj.engines.mujoco.engine import ScenarioEngine
from feeddrive_mj.engines.mujoco.statics import equilibrium, equilibrium_values
from feeddrive_mj.inputs.numerics import Breakpoint, place_breakpoints
from feeddrive_mj.inputs.scenario import Scenario, uniform_grid
from feeddrive_mj.motion import MotionProgram

#: An event of :func:`run`: ``(step, kind, t_break, piece)``; kind 0 switches to ``piece`` at
#: the start of step ``step``, kind 1 splits that step at ``t_break`` and switches there.
Event = tuple[int, int, float | None, int]

#: Keys of the diagnostics (energies and powers at the grid points).
DIAGNOSTICS = (
    "potential",
    "kinetic",
    "power_damping",
    "power_friction",
    "power_thrust",
    "power_cutting",
)


class SimulationError(RuntimeError):
    """The MuJoCo run failed (diverged, non-finite state, MuJoCo warning); one-line message."""


# --------------------------------------------------------------------------------------------
# Events and stepping
# --------------------------------------------------------------------------------------------


def program_events(program: MotionProgram, times: np.ndarray, substeps: int) -> list[Event]:
    """The program's breakpoints as events of :func:`run`: step boundaries or splits.

    The placement is :func:`feeddrive_mj.inputs.numerics.place_breakpoints` (what a
    scenario's numerics hold, :func:`events`); this places them for any grid ``times``.
    """
    placed = place_breakpoints(program, float(times[1] - times[0]), substeps, len(times))
    return events(placed)


def events(breakpoints: Sequence[Breakpoint]) -> list[Event]:
    """Placed breakpoints as events of :func:`run` (kind 1: split the step at the time)."""
    return [(b.step, 1, b.time, b.piece) if b.split else (b.step, 0, None, b.piece)
            for b in breakpoints]  # fmt: skip


# long: the stepping loop in one piece, the definition _native.c transcribes side by side.
def run(
    engine: ScenarioEngine,
    times: np.ndarray,
    substeps: int,
    events: Sequence[Event] | None = None,
    diagnostics: bool = False,
) -> tuple[np.ndarray, dict[str, np.ndarray], int, int]:
    """Step RK4 over the grid ``times`` from the current state; record at every grid point.

    The callback must be installed (:func:`~feeddrive_mj.engines.mujoco.callback.control_callback`).
    ``events`` (time order, several per step allowed) switch the engine's piece; ``None``
    leaves the piece as it is (a held table stays held). At each grid point the record comes
    from the ``mj_forward`` that starts the next step, with the piece that starts there
    (right-continuous at breakpoints); at the final point an ``mj_forward`` alone.

    This loop is the definition; on the native path (``engine.native``) the same loop runs
    compiled, bit-identical, except with ``diagnostics`` (their energies are read here).

    Returns
    -------
    tuple
        The record (columns qpos, qvel, a, f_P, N), the diagnostics (empty without
        ``diagnostics``), the number of RK4 steps taken (sub-steps included) and of
        breakpoints that split a step.

    Raises
    ------
    SimulationError
        On a non-finite recorded value or any MuJoCo warning.
    """
    m, d = engine.model, engine.data
    n_out = len(times)
    # a servo engine (engines/mujoco/servo.py) records its own columns
    rec = np.empty((n_out, getattr(engine, "record_width", m.nq + m.nv + 3)))
    if engine.native is not None and not diagnostics:  # the same loop, compiled
        n_steps, n_split, failed = engine.native.run(times, substeps, events or [], rec)
        if failed >= 0:
            raise _diverged(engine, float(times[failed]))
        if events:  # every event was applied: the Python side follows the last one
            engine.set_piece(events[-1][3])
        return rec, {}, n_steps, n_split
    dt_out = float(times[1] - times[0]) if n_out > 1 else 0.0
    h = dt_out / substeps
    m.opt.timestep = h
    queue = [*(events or ()), (-1, 0, None, 0)]  # sentinel
    diag = _Diagnostics(engine, n_out) if diagnostics else None
    record = (
        engine.recorder(rec, diag) if hasattr(engine, "recorder") else _recorder(engine, rec, diag)
    )
    fwd, rk4 = mujoco.mj_forward, mujoco.mj_RungeKutta
    ev, next_step = 0, queue[0][0]
    n_steps = n_split = 0
    for k in range(n_out - 1):
        tk = float(times[k])
        for j in range(substeps):
            i = k * substeps + j
            splits: list[tuple[float, int]] = []
            while i == next_step:
                _, kind, t_break, piece = queue[ev]
                if kind == 0:
                    engine.set_piece(piece)
                else:
                    splits.append((t_break, piece))
                ev += 1
                next_step = queue[ev][0]
            t = tk + j * h
            d.time = t
            fwd(m, d)
            if j == 0:
                record(k, t)
            if not splits:
                rk4(m, d, 4)
                n_steps += 1
                continue
            _split_step(engine, t, tk + (j + 1) * h, splits)
            m.opt.timestep = h
            n_steps += len(splits) + 1
            n_split += len(splits)
    # the last grid point (events at the final step boundary: right-continuous)
    while (n_out - 1) * substeps == next_step:
        engine.set_piece(queue[ev][3])
        ev += 1
        next_step = queue[ev][0]
    d.time = float(times[-1])
    fwd(m, d)
    record(n_out - 1, float(times[-1]))
    return rec, (diag.arrays() if diag is not None else {}), n_steps, n_split


def _split_step(
    engine: ScenarioEngine, t: float, t_next: float, splits: list[tuple[float, int]]
) -> None:
    """The step from ``t`` (forwarded) to ``t_next``: a sub-step up to each breakpoint, then
    the rest, switching to each breakpoint's piece there."""
    m, d = engine.model, engine.data
    t_a = t
    for t_break, piece in splits:
        m.opt.timestep = t_break - t_a
        mujoco.mj_RungeKutta(m, d, 4)
        engine.set_piece(piece)
        d.time = t_a = t_break
        mujoco.mj_forward(m, d)
    m.opt.timestep = t_next - t_a
    mujoco.mj_RungeKutta(m, d, 4)


def _recorder(
    engine: ScenarioEngine, rec: np.ndarray, diag: _Diagnostics | None
) -> Callable[[int, float], None]:
    """``record(k, t)``: row ``k`` of ``rec`` from the forwarded state; fails on divergence."""
    d, nq, nv = engine.data, engine.model.nq, engine.model.nv
    qpos, qvel, qacc, act, qfrc_passive = d.qpos, d.qvel, d.qacc, d.actuator_force, d.qfrc_passive
    i_sv, i_h1, i_u = engine.v["s"], engine.v["h1"], engine.i_thrust
    warnings, isfinite = engine.warnings, np.isfinite

    def record(k: int, t: float) -> None:
        row = rec[k]
        row[:nq] = qpos
        row[nq : nq + nv] = qvel
        row[nq + nv] = qacc[i_sv]
        row[nq + nv + 1] = act[i_u]
        row[nq + nv + 2] = -qfrc_passive[i_h1]
        if not isfinite(row).all() or warnings.any():
            raise _diverged(engine, t)
        if diag is not None:
            diag.record(k)

    return record


def _diverged(engine: ScenarioEngine, t: float) -> SimulationError:
    names = [mujoco.mjtWarning(i).name for i, n in enumerate(engine.warnings) if n]
    why = f"MuJoCo warning {', '.join(names)}" if names else "non-finite state"
    return SimulationError(
        f"scenario {engine.scenario.name!r}: MuJoCo run diverged at t = {t:.6g} ({why})"
    )


class _Diagnostics:
    """Energies and powers at the grid points (energy balance tests)."""

    def __init__(self, engine: ScenarioEngine, n: int) -> None:
        self.e = engine
        self.out = {k: np.empty(n) for k in DIAGNOSTICS}
        self.buf = np.zeros(engine.model.nv)

    def record(self, k: int) -> None:
        e, m, d, o = self.e, self.e.model, self.e.data, self.out
        o["potential"][k] = d.energy[0]
        o["kinetic"][k] = d.energy[1]
        o["power_damping"][k] = float(d.qfrc_damper @ d.qvel)
        o["power_friction"][k] = float(d.qfrc_applied @ d.qvel)
        o["power_thrust"][k] = float(d.qfrc_actuator @ d.qvel)
        self.buf[:] = 0.0
        mujoco.mj_applyFT(m, d, e.cut_force, np.zeros(3), d.site_xpos[e.i_cut], e.i_table, self.buf)
        o["power_cutting"][k] = float(self.buf @ d.qvel)

    def arrays(self) -> dict[str, np.ndarray]:
        return self.out


def _signals(engine: ScenarioEngine, rec: np.ndarray) -> dict[str, np.ndarray]:
    """The contract's signals from the record of :func:`run`."""
    m, q, v = engine.model, engine.q, engine.v
    nq, nv = m.nq, m.nv

    def col(i: int) -> np.ndarray:
        return np.ascontiguousarray(rec[:, i])

    return {
        "s": col(q["s"]),
        "v": col(nq + v["s"]),
        "a": col(nq + nv),
        "h1": col(q["h1"]),
        "h3": col(q["h3"]),
        "h5": col(q["h5"]),
        "theta_M": rec[:, q["theta_B"]] + rec[:, q["phi"]],
        "theta_B": col(q["theta_B"]),
        "f_P": col(nq + nv + 1),
        "N": col(nq + nv + 2),
        "h1_dot": col(nq + v["h1"]),
        "h3_dot": col(nq + v["h3"]),
        "h5_dot": col(nq + v["h5"]),
        "theta_M_dot": rec[:, nq + v["theta_B"]] + rec[:, nq + v["phi"]],
        "theta_B_dot": col(nq + v["theta_B"]),
    }


# --------------------------------------------------------------------------------------------
# Public API
# --------------------------------------------------------------------------------------------


def simulate(
    scenario: Scenario, diagnostics: bool = False, path: str | None = None
) -> dict[str, Any]:
    """Run ``scenario`` in MuJoCo (docs/architecture.md, "The engine contract").

    The table starts at rest in the static equilibrium at ``s_start`` (gravity and cutting
    force), then follows the motion program exactly (f_P from the callback); fixed-step RK4
    with the scenario's resolved numerics (``scenario.numerics``: substeps RK4 steps per
    output step, the breakpoints placed on the step grid), stepping onto every breakpoint.

    Parameters
    ----------
    scenario : Scenario
        The scenario.
    diagnostics : bool
        Also return ``"diagnostics"``: energies and powers at the grid points (energy balance).
    path : {"auto", "native", "python"}, optional
        The implementation (:func:`feeddrive_mj.engines.mujoco.native.resolve`; default: the
        environment variable ``FEEDDRIVE_MUJOCO_PATH``, else native when it loads).

    Returns
    -------
    dict
        ``t``, ``signals`` (every name of ``contract.SIGNALS``), ``equilibrium_start``,
        ``equilibrium_end``, ``info``; plain, picklable values.

    Raises
    ------
    SimulationError
        On a non-finite state or a MuJoCo warning (one line naming the scenario and time).
    """
    nu = scenario.numerics
    times = nu.times()
    substeps = nu.substeps
    engine = ScenarioEngine(scenario, diagnostics=diagnostics, path=path)
    program = engine.program
    with control_callback(engine.callback):
        _, res_end = equilibrium(engine, scenario.motion.s_end)
        eq_end = equilibrium_values(engine)
        _, res_start = equilibrium(engine, scenario.motion.s_start)
        eq_start = equilibrium_values(engine)
        engine.set_piece(program.piece_index(float(times[0])))
        rec, diag, n_steps, n_split = run(
            engine, times, substeps, events(nu.breakpoints), diagnostics
        )
    signals = _signals(engine, rec)
    assert set(signals) == set(SIGNALS)
    s_prog, _, a_prog = program.evaluate(times)
    L = scenario.machine.L
    out: dict[str, Any] = {
        "t": times,
        "signals": signals,
        "equilibrium_start": eq_start,
        "equilibrium_end": eq_end,
        "info": {
            "engine": "mujoco",
            "mujoco_version": mujoco.__version__,
            "mujoco_path": engine.path,
            "model": "physics only (no geoms, drawing tendons, sensors, cameras)",
            **step_info(scenario, n_steps, n_split),
            "tracking_error": float(np.max(np.abs(signals["s"] - s_prog)) / L),
            "acceleration_error": float(np.max(np.abs(signals["a"] - a_prog))),
            "equilibrium_residual_start": res_start,
            "equilibrium_residual_end": res_end,
        },
    }
    if diagnostics:
        out["diagnostics"] = diag
    return out


def step_info(scenario: Scenario, n_steps: int, n_split: int) -> dict[str, Any]:
    """The stepping's part of a run's ``info``: integrator, steps, sub-steps, output step."""
    return {
        "integrator": "RK4 (fixed step, stepping onto the program's breakpoints)",
        "timestep": scenario.timestep(),
        "substeps": scenario.substeps(),
        "output_step": scenario.output_step(),
        "steps": n_steps,
        "split_steps": n_split,
    }


def free_vibration(
    scenario: Scenario,
    s: float,
    initial: dict[str, float],
    t_end: float,
    output_step: float | None = None,
    diagnostics: bool = False,
) -> dict[str, Any]:
    """Release the held table from its static equilibrium at ``s`` plus ``initial``.

    Parameters
    ----------
    scenario : Scenario
        Machine, cutting force and time step (``scenario.timestep()``).
    s : float
        Position of A, held [length].
    initial : dict
        Offsets added to the equilibrium, by paper name (h1, h3, h5, theta_B, theta_M, phi and
        the rates h1_dot, h3_dot, h5_dot, theta_B_dot, theta_M_dot, phi_dot).
    t_end : float
        End time [time].
    output_step : float, optional
        Output spacing [time], a multiple of the time step; default ``scenario.output_step()``.
    diagnostics : bool
        Also return energies and powers.

    Returns
    -------
    dict
        ``t``, ``signals``, ``equilibrium`` and, with ``diagnostics``, ``diagnostics``.
    """
    dt_out = scenario.output_step() if output_step is None else output_step
    substeps = max(1, round(dt_out / scenario.timestep()))
    times = uniform_grid(t_end, dt_out)
    engine = ScenarioEngine(scenario, diagnostics=diagnostics)
    with control_callback(engine.callback):
        equilibrium(engine, s)
        eq = equilibrium_values(engine)
        fd = engine.fd
        current = fd.paper_state()
        current["phi"] = fd.relative_rotation()
        current["phi_dot"] = fd.relative_rotation_rate()
        # theta_M (theta_M_dot) is converted with the new or current theta_B (its rate)
        fd.set_coordinates(**{key: current[key] + off for key, off in initial.items()})
        engine.set_hold()
        rec, diag, n_steps, _ = run(engine, times, substeps, None, diagnostics)
    out: dict[str, Any] = {
        "t": times,
        "signals": _signals(engine, rec),
        "equilibrium": eq,
        "info": {"timestep": dt_out / substeps, "substeps": substeps, "steps": n_steps},
    }
    if diagnostics:
        out["diagnostics"] = diag
    return out
