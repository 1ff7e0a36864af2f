"""The Pinocchio run: SciPy's DOP853 piece by piece between the program's breakpoints.

The state is Pinocchio's ``(q, v)``: the six MJCF joints and their rates, ``s`` included, so
that the table's travel is the engine's own and the tracking error ``|s - s_program|`` is
measurable (the thrust makes ``s'' = a`` exactly at every evaluation, :mod:`.dynamics`).

The integrator is ``scipy.integrate.solve_ivp`` with DOP853 (8th order, dense output of order
7), one call per piece of the program, so that no step straddles a breakpoint; the piece (its
acceleration and its friction sign) is the piece being integrated, never a lookup from the
time. An adaptive library integrator rather than a transcription of MuJoCo's fixed-step RK4: the
project has no engine-neutral RK4 to reuse (MuJoCo's is ``mj_RungeKutta``), a hand-written one
is not wanted, and the error of a tolerance-controlled run is its own, so that the three-way
table separates the engines' step errors from their models (docs/pinocchio.md).

Output at the grid ``k * output_step`` from the dense output; ``a``, ``f_P`` and ``N`` are
evaluated at each grid point with the piece that starts there (right-continuous at
breakpoints, as both other engines).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import pinocchio as pin
from scipy.integrate import solve_ivp

from feeddrive_mj.contract import SIGNALS, EngineOutput
from feeddrive_mj.engines.pinocchio import METHOD, RTOL, model
from feeddrive_mj.engines.pinocchio.dynamics import Dynamics
from feeddrive_mj.engines.pinocchio.statics import HeldMachine
from feeddrive_mj.inputs.scenario import Scenario


class PinocchioSimulationError(RuntimeError):
    """The Pinocchio run failed (solver failure, non-finite state); one-line message."""


def scales(scenario: Scenario, dyn: Dynamics) -> np.ndarray:
    """Characteristic magnitude of each state component (Pinocchio's ``q``, then ``v``).

    Deflections ``x_c = F_c / (k1 + k2 + k3)`` from the largest load
    ``F_c = M (g + a_peak) + m g + |f_cx| + |f_cy|`` (lengths; ``x_c / L`` for the angles);
    ``s``: L; rates: those times the machine's frequency bound, except ``s'``: the program's
    peak speed (or the deflection rate, if larger). From the scenario alone, so any unit
    system fits.
    """
    mc, cut = scenario.machine, scenario.cutting
    prog = scenario.program_scales()
    f_c = mc.M * (mc.g + prog.a_peak) + mc.m * mc.g + abs(cut.f_cx) + abs(cut.f_cy)
    x_c = f_c / (mc.k1 + mc.k2 + mc.k3)
    omega = mc.natural_frequency_bound()
    i = dyn.i
    q = np.empty(dyn.nv)
    for name in ("h5", "h3", "h1"):
        q[i[name]] = x_c
    for name in ("theta_B", "phi"):
        q[i[name]] = x_c / mc.L
    q[i["s"]] = mc.L
    v = q * omega
    v[i["s"]] = max(prog.v_peak, x_c * omega)
    return np.concatenate([q, v])


def _piece_rhs(dyn: Dynamics, series: Any, mu_sgn: float) -> Callable[[float, Any], np.ndarray]:
    nv = dyn.nv

    def rhs(t: float, y: np.ndarray) -> np.ndarray:
        qdd, _, _ = dyn.accelerations(y[:nv], y[nv:], series.at(t), mu_sgn)
        return np.concatenate([y[nv:], qdd])

    return rhs


def integrate(
    scenario: Scenario, dyn: Dynamics, y0: np.ndarray, times: np.ndarray, rtol: float
) -> tuple[np.ndarray, int, int]:
    """The state at ``times`` (rows) from ``y0`` at ``times[0]``, piece by piece.

    Returns
    -------
    tuple
        The states ``(len(times), 2 nv)``, the right-hand-side evaluations and the number of
        pieces integrated.
    """
    program = scenario.program()
    mu = scenario.machine.mu
    atol = rtol * scales(scenario, dyn)
    idx = program.piece_indices(times)
    out = np.empty((times.size, y0.size))
    y, t = y0.copy(), float(times[0])
    t_last = float(times[-1])
    nfev = n_pieces = 0
    for i, piece in enumerate(program.pieces):
        te = times[idx == i]
        t_stop = min(piece.t1, t_last)
        if t_stop > t:
            grid = te if te.size and te[-1] == t_stop else np.append(te, t_stop)
            rhs = _piece_rhs(dyn, piece.acceleration_series(), mu * program.sliding_sign(i))
            sol = solve_ivp(rhs, (t, t_stop), y, method=METHOD, t_eval=grid, rtol=rtol, atol=atol)
            if sol.status != 0 or sol.y.shape[1] != grid.size or not np.isfinite(sol.y).all():
                t_fail = float(sol.t[-1]) if len(sol.t) else t
                raise PinocchioSimulationError(
                    f"scenario {scenario.name!r}: Pinocchio run diverged after t = "
                    f"{t_fail:.6g} (piece {t:.6g}..{t_stop:.6g}): {sol.message}"
                )
            out[idx == i] = sol.y[:, : te.size].T
            y, t = sol.y[:, -1].copy(), t_stop
            nfev += int(sol.nfev)
            n_pieces += 1
        elif te.size:
            out[idx == i] = y
        if t >= t_last:
            break
    return out, nfev, n_pieces


def _signals(
    scenario: Scenario, dyn: Dynamics, times: np.ndarray, Y: np.ndarray
) -> dict[str, np.ndarray]:
    """The contract's signals from the states at the grid (a, f_P, N with the grid's piece)."""
    program = scenario.program()
    mu, nv, i = scenario.machine.mu, dyn.nv, dyn.i
    idx = program.piece_indices(times)
    series = [p.acceleration_series() for p in program.pieces]
    a = np.empty(times.size)
    f_p = np.empty(times.size)
    n_load = np.empty(times.size)
    for k, t in enumerate(times.tolist()):
        j = int(idx[k])
        qdd, f_p[k], n_load[k] = dyn.accelerations(
            Y[k, :nv], Y[k, nv:], series[j].at(t), mu * program.sliding_sign(j)
        )
        a[k] = qdd[i["s"]]

    def col(name: str, rate: bool = False) -> np.ndarray:
        return np.ascontiguousarray(Y[:, nv * rate + i[name]])

    return {
        "s": col("s"),
        "v": col("s", True),
        "a": a,
        "h1": col("h1"),
        "h3": col("h3"),
        "h5": col("h5"),
        "theta_M": col("theta_B") + col("phi"),
        "theta_B": col("theta_B"),
        "f_P": f_p,
        "N": n_load,
        "h1_dot": col("h1", True),
        "h3_dot": col("h3", True),
        "h5_dot": col("h5", True),
        "theta_M_dot": col("theta_B", True) + col("phi", True),
        "theta_B_dot": col("theta_B", True),
    }


def simulate(scenario: Scenario, rtol: float | None = None) -> EngineOutput:
    """Run ``scenario`` on Pinocchio (docs/architecture.md, "The engine contract").

    The table starts at rest in the static equilibrium at ``s_start`` (gravity and cutting
    force) and follows the program exactly (the thrust at every evaluation).

    Parameters
    ----------
    scenario : Scenario
        The run.
    rtol : float, optional
        DOP853's relative tolerance [-]; default ``scenario.simulation.rtol``, else
        :data:`RTOL`.

    Raises
    ------
    PinocchioSimulationError
        Solver failure or a non-finite state (one line naming the scenario and time).
    """
    if rtol is None:
        rtol = scenario.simulation.rtol if scenario.simulation.rtol is not None else RTOL
    parsed = model.build(scenario.machine)
    dyn = Dynamics(scenario, parsed)
    held = HeldMachine(scenario, dyn)
    program = scenario.program()
    q_end, res_end = held.equilibrium(program.s_end)
    eq_end = held.values(q_end)
    q0, res_start = held.equilibrium(program.s_start)
    eq_start = held.values(q0)
    times = scenario.times()
    y0 = np.concatenate([q0, np.zeros(dyn.nv)])
    Y, nfev, n_pieces = integrate(scenario, dyn, y0, times, rtol)
    signals = _signals(scenario, dyn, times, Y)
    assert set(signals) == set(SIGNALS)
    s_prog, _, a_prog = program.evaluate(times)
    L = scenario.machine.L
    return {
        "t": times,
        "signals": signals,
        "equilibrium_start": eq_start,
        "equilibrium_end": eq_end,
        "info": {
            "engine": "pinocchio",
            "pinocchio_version": pin.__version__,
            "model": "models/feeddrive.xml parsed by pinocchio.buildModelFromMJCF",
            "integrator": f"scipy.integrate.solve_ivp({METHOD}), piecewise between breakpoints",
            "rtol": rtol,
            "nfev": nfev,
            "pieces": n_pieces,
            "output_step": scenario.output_step(),
            "tracking_error": float(np.max(np.abs(signals["s"] - s_prog)) / L),
            "acceleration_error": float(np.max(np.abs(signals["a"] - a_prog))),
            "equilibrium_residual_start": res_start,
            "equilibrium_residual_end": res_end,
        },
    }
