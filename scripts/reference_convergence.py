"""Convergence study of the reference integrator (docs/convergence-reference.md): a study
script, not part of the installed reference.

Two independent checks of the numerical error of :func:`feeddrive_reference.simulate`:

1. DOP853 at decreasing ``rtol`` against a much tighter run (``rtol = 3e-14``, just above
   SciPy's floor ``100 * eps``).
2. A fixed-step classical RK4 of our own (:func:`rk4_integrate`) at halving steps, which must
   show its order 4, against the same tight DOP853 run.

Errors are NRMSE (:func:`feeddrive_mj.analysis.metrics.nrmse`, the agreement metric of the
project): RMS of the difference over RMS of the reference's deviation from its t = 0 value;
``None`` (shown as ``-``) for a signal the tight run does not move. Run as a script::

    .venv/bin/python scripts/reference_convergence.py   # prints the tables (Markdown)
"""

from __future__ import annotations

import math
import time

import numpy as np
from feeddrive_reference.integration import ReferenceModel
from feeddrive_reference.segments import Segment, program_segments

from feeddrive_mj.analysis.metrics import nrmse
from feeddrive_mj.contract import STATES as CONTRACT_STATES
from feeddrive_mj.inputs.presets import preset
from feeddrive_mj.inputs.scenario import Scenario

#: State components scored in the study, with their index in the state vector.
STATES = {name: i for i, name in enumerate(CONTRACT_STATES)}
#: Every signal scored: the states and the signed normal load N (the most sensitive output,
#: docs/metrics.md).
SCORED = (*STATES, "N")


def scored_signals(model: ReferenceModel, t: np.ndarray, Y: np.ndarray) -> dict[str, np.ndarray]:
    """The scored signals from states ``Y`` (10, n) on the grid ``t``; N as simulate gives it."""
    prog = model.scenario.program()
    s, v, a = prog.evaluate(t)
    out = {k: Y[i] for k, i in STATES.items()}
    out["N"] = np.asarray(model.solve(Y, s, v, a, prog.sliding_signs(t), np)[6], dtype=float)
    return out


def rk4_integrate(
    model: ReferenceModel,
    y0: np.ndarray,
    t_end: float,
    dt: float,
    every: int = 1,
    segments: tuple[Segment, ...] | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Classical fixed-step RK4 from t = 0, stepping exactly onto every breakpoint.

    Parameters
    ----------
    model : ReferenceModel
        The equations.
    y0 : array_like, shape (10,)
        Initial state.
    t_end : float
        End time [time]; every breakpoint and ``t_end`` must be a whole number of steps.
    dt : float
        Step [time].
    every : int
        Keep every ``every``-th step in the output.
    segments : tuple of Segment, optional
        The motion (default: the scenario's program).

    Returns
    -------
    t, Y : ndarray
        Sample times (``k * every * dt``) and states, shape (10, n).
    """
    segs = program_segments(model.scenario.program()) if segments is None else segments
    y = np.array(y0, dtype=float)
    ts = [0.0]
    ys = [y.copy()]
    k = 0
    t = 0.0
    for seg in segs:
        t1 = min(seg.t1, t_end)
        if t1 <= t:
            continue
        n = round((t1 - t) / dt)
        if abs(n * dt - (t1 - t)) > 1e-9 * max(1.0, t1):
            raise ValueError(f"dt = {dt:g} does not divide the segment [{t:g}, {t1:g}]")
        t_seg0 = t
        fun, args = model.segment_rhs(seg)
        for j in range(n):
            tj = t_seg0 + j * dt
            k1 = fun(tj, y, *args)
            k2 = fun(tj + 0.5 * dt, y + 0.5 * dt * k1, *args)
            k3 = fun(tj + 0.5 * dt, y + 0.5 * dt * k2, *args)
            k4 = fun(tj + dt, y + dt * k3, *args)
            y = y + (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
            k += 1
            if k % every == 0:
                ts.append(k * dt)
                ys.append(y.copy())
        t = t1
        if t >= t_end:
            break
    return np.array(ts), np.array(ys).T


def study(
    names: tuple[str, ...] = ("cycloidal-v0.01", "constant-acceleration-v0.01"),
    variant: str = "corrected",
    rtols: tuple[float, ...] = (1e-6, 1e-8, 1e-10, 1e-11, 1e-12, 3e-13, 1e-13),
    rtol_ref: float = 3e-14,
    rk4_steps: tuple[float, ...] = (0.04, 0.02, 0.01, 0.005, 0.0025),
    compare_every: float = 0.04,
) -> dict:
    """Run the convergence study.

    Parameters
    ----------
    names : tuple of str
        Preset names.
    variant : str
        Equations variant.
    rtols : tuple of float
        DOP853 tolerances to score [-].
    rtol_ref : float
        Tolerance of the tight run everything is scored against [-].
    rk4_steps : tuple of float
        RK4 steps [time], each a divisor of ``compare_every`` and of every breakpoint.
    compare_every : float
        Spacing of the common comparison grid for RK4 [time].

    Returns
    -------
    dict
        ``{name: {"dop853": [...], "rk4": [...]}}`` with per-signal NRMSE, nfev, wall time
        and, for RK4, the observed order between successive steps.
    """
    out: dict = {}
    for name in names:
        sc: Scenario = preset(name)
        model = ReferenceModel(sc, variant)
        y0 = model.static_state(sc.motion.s_start)
        t_grid = sc.times()
        ref_y = model.integrate(y0, t_grid, rtol=rtol_ref)
        ref = scored_signals(model, t_grid, ref_y)
        rows = []
        for rtol in rtols:
            stats: dict = {}
            w0 = time.perf_counter()
            Y = model.integrate(y0, t_grid, rtol=rtol, stats=stats)
            wall = time.perf_counter() - w0
            sig = scored_signals(model, t_grid, Y)
            err = {k: nrmse(sig[k], ref[k]) for k in SCORED}
            rows.append({"rtol": rtol, "nfev": stats["nfev"], "wall_s": wall, "nrmse": err})
        # RK4 on a common grid every `compare_every`
        t_end = sc.simulation.t_end
        stride = round(compare_every / sc.output_step())
        ref_c = {k: x[::stride] for k, x in ref.items()}
        t_c = t_grid[::stride]
        rk_rows = []
        for dt in rk4_steps:
            every = round(compare_every / dt)
            w0 = time.perf_counter()
            t_rk, Y = rk4_integrate(model, y0, t_end, dt, every=every)
            wall = time.perf_counter() - w0
            n = min(t_rk.size, t_c.size)
            if not np.allclose(t_rk[:n], t_c[:n], rtol=0, atol=1e-9):
                raise ValueError(f"rk4 step {dt:g}: its samples miss the comparison grid")
            sig = scored_signals(model, t_rk[:n], Y[:, :n])
            err = {k: nrmse(sig[k], ref_c[k][:n]) for k in SCORED}
            rk_rows.append({"dt": dt, "wall_s": wall, "nrmse": err})
        for prev, cur in zip(rk_rows[:-1], rk_rows[1:], strict=True):
            cur["order"] = {k: _order(prev["nrmse"][k], cur["nrmse"][k]) for k in SCORED}
        out[name] = {"dop853": rows, "rk4": rk_rows, "rtol_ref": rtol_ref}
    return out


def _order(prev: float | None, cur: float | None) -> float | None:
    """Observed order ``log2(prev / cur)`` between two halvings; None where an error is
    undefined (the signal does not move) or zero."""
    if not prev or not cur:
        return None
    return math.log2(prev / cur)


def _fmt(x: float | None) -> str:
    """An NRMSE in three significant digits (``-`` if undefined)."""
    return "-" if x is None else f"{x:.2e}"


def _markdown(res: dict) -> str:
    lines = []
    keys = list(SCORED)
    for name, r in res.items():
        tight = f"rtol = {r['rtol_ref']:.0e}"
        lines.append(f"### {name}\n\nDOP853 vs {tight} (NRMSE):\n")
        lines.append("| rtol | nfev | " + " | ".join(keys) + " |")
        lines.append("|---" * (2 + len(keys)) + "|")
        for row in r["dop853"]:
            errs = " | ".join(_fmt(row["nrmse"][k]) for k in keys)
            lines.append(f"| {row['rtol']:.0e} | {row['nfev']} | {errs} |")
        lines.append(f"\nRK4 (fixed step) vs DOP853 {tight} (NRMSE; observed order):\n")
        lines.append("| dt | " + " | ".join(keys) + " |")
        lines.append("|---" * (1 + len(keys)) + "|")
        for row in r["rk4"]:
            cells = []
            for k in keys:
                o = row.get("order", {}).get(k)
                cells.append(_fmt(row["nrmse"][k]) + (f" ({o:.2f})" if o is not None else ""))
            lines.append(f"| {row['dt']:g} | " + " | ".join(cells) + " |")
        lines.append("")
    return "\n".join(lines)


if __name__ == "__main__":  # pragma: no cover
    print(_markdown(study()))
