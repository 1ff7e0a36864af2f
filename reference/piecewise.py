"""The integration of one segment: CyRK's compiled DOP853 or SciPy's, and the choice of the two.

:func:`segment` integrates a :class:`~feeddrive_reference.integration.ReferenceModel` on one
segment of its program with the model's integrator (:data:`INTEGRATORS`), sampled on a grid;
:func:`check_integrator` resolves the choice. Both paths have the same method, tolerances, error
norm and dense output (docs/convergence-reference.md, "The two integrators"). Imports numpy,
the compiled kernels and CyRK's binding; SciPy on the SciPy path.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any, NoReturn

import numpy as np
from feeddrive_reference import compiled as compiled_rhs
from feeddrive_reference import cyrk
from feeddrive_reference.segments import Segment

#: Integration method (8th order Dormand-Prince with 7th order dense output).
METHOD = "DOP853"

#: The integrators of :data:`METHOD`: CyRK's compiled one and SciPy's ``solve_ivp``.
INTEGRATORS = ("cyrk", "scipy")

#: The default integrator; SciPy's where CyRK or numba does not import (said once on stderr).
DEFAULT_INTEGRATOR = "cyrk"


class ReferenceDivergenceError(RuntimeError):
    """The reference integration failed or produced a non-finite state (one-line message)."""


#: What ``info["solver"]`` names for each integrator (and their mix, where a piece fell back).
SOLVERS = {
    "cyrk": f"CyRK {METHOD} (compiled)",
    "scipy": f"scipy.integrate.solve_ivp({METHOD})",
    "cyrk+scipy": f"CyRK {METHOD} (compiled) and scipy.integrate.solve_ivp({METHOD})",
}


def solver_info(
    stats: dict[str, Any], rtol: float, atol: np.ndarray, names: Iterable[str], breakpoints: Any
) -> dict[str, Any]:
    """The solver's part of a run's ``info``: method and integrator, right-hand side,
    tolerances (``atol`` by state name), evaluations, segments and the program's breakpoints."""
    return {
        "solver": f"{SOLVERS[stats['integrator']]}, piecewise between breakpoints",
        "integrator": stats["integrator"],
        "rhs": stats["rhs"],
        "rtol": float(rtol),
        "atol": {k: float(x) for k, x in zip(names, atol, strict=True)},
        "nfev": stats["nfev"],
        "segments": stats["segments"],
        "breakpoints": [float(x) for x in breakpoints],
    }


def check_integrator(integrator: str | None) -> str:
    """The integrator to use: ``integrator`` checked, or the default that is available."""
    if integrator is None:
        if compiled_rhs.kernels() is not None and cyrk.available():
            return DEFAULT_INTEGRATOR
        return "scipy"
    if integrator not in INTEGRATORS:
        raise ValueError(f"integrator: must be one of {', '.join(INTEGRATORS)}, got {integrator!r}")
    if integrator == "cyrk" and not (compiled_rhs.kernels() is not None and cyrk.available()):
        raise ValueError("integrator: cyrk needs CyRK and numba (not importable)")
    return integrator


def segment(
    model: Any,
    seg: Segment,
    t: float,
    t_stop: float,
    y: np.ndarray,
    te: np.ndarray,
    rtol: float,
    atol: Any,
) -> tuple[np.ndarray, int, str, str]:
    """One integration on ``[t, t_stop]`` within ``seg``, sampled at ``te``.

    Returns the states at ``te`` followed by the state at ``t_stop`` (once, when ``te``
    ends there), the number of RHS calls, the right-hand side (``numba``, ``python``) and
    the integrator (``cyrk``, ``scipy``).
    """
    grid = te if te.size and te[-1] == t_stop else np.append(te, t_stop)
    callback = model.segment_callback(seg) if model.integrator == "cyrk" else None
    if callback is not None:
        return _cyrk(model, callback, t, t_stop, y, grid, rtol, atol)
    from scipy.integrate import solve_ivp  # the SciPy path only: its import costs a second

    fun, args = model.segment_rhs(seg)
    # A trial stage off the solution may give a NaN derivative (the kernels' error model); its
    # step is rejected, and what is accepted is checked finite below: SciPy's warning about the
    # NaN in that rejected step's error estimate says nothing more.
    with np.errstate(invalid="ignore"):
        sol = solve_ivp(
            fun, (t, t_stop), y, method=METHOD, t_eval=grid, args=args or None, rtol=rtol,
            atol=atol,
        )  # fmt: skip
    if sol.status != 0 or sol.y.shape[1] != grid.size or not np.isfinite(sol.y).all():
        t_fail = float(sol.t[-1]) if len(sol.t) else t  # a list when it fails early
        _diverged(model, t_fail, t, t_stop, sol.message)
    return sol.y, sol.nfev, "python" if fun == model.rhs else "numba", "scipy"


def _cyrk(
    model: Any,
    callback: tuple[int, np.ndarray, int],
    t: float,
    t_stop: float,
    y: np.ndarray,
    grid: np.ndarray,
    rtol: float,
    atol: Any,
) -> tuple[np.ndarray, int, str, str]:
    """:func:`segment` with CyRK's DOP853 and the model's C callback ``(address, args, nfev_at)``
    (:meth:`~feeddrive_reference.integration.ReferenceModel.segment_callback`)."""
    address, buf, nfev_at = callback
    atol_arr = np.broadcast_to(np.asarray(atol, dtype=float), y.shape)
    try:
        Y, _, after = cyrk.solve(address, t, t_stop, y, grid, rtol, atol_arr, buf)
    except cyrk.CyrkError as exc:
        _diverged(model, t, t, t_stop, str(exc))
    if not np.isfinite(Y).all():
        _diverged(model, t, t, t_stop, "non-finite state")
    return Y, int(after[nfev_at]), "numba", "cyrk"


def _diverged(model: Any, t_fail: float, t: float, t_stop: float, message: str) -> NoReturn:
    """Raise the one-line divergence error of a failed segment."""
    raise ReferenceDivergenceError(
        f"reference ({model.variant}): scenario {model.scenario.name!r} diverged "
        f"after t = {t_fail:.6g} (segment {t:.6g}..{t_stop:.6g}): {message}"
    )
