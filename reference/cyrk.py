"""CyRK's compiled DOP853 on one segment: the stepping loop in C++, the right-hand side in C.

CyRK (``CyRK``, a maintained library of Runge-Kutta integrators) ports SciPy's ``solve_ivp``
Runge-Kutta methods to C++. Its DOP853 is SciPy's: the same Butcher tableau, the same
initial-step selection, the same step-size control (safety 0.9, factors 0.2 .. 10, exponent
-1/8) and the same error norm, SciPy's

    err = |h| ||e5||^2 / sqrt(n (||e5||^2 + 0.01 ||e3||^2)),   e_i = (K^T E_i)_i / sc_i,
    sc_i = atol_i + rtol max(|y_i|, |y_new,i|)

(docs/convergence-reference.md, "The two integrators"), with ``rtol`` and the per-state
``atol`` passed as they are (both raise an ``rtol`` below ``100 eps`` to it; the reference
refuses one). A sample time inside a step is the step's 7th-order dense output, as in SciPy,
so the output grid is exact. What differs is rounding only: the tableau's sums are unrolled
in another order, so the two paths agree to NRMSE ~1e-12 rather than bit for bit.

The call is CyRK's own C entry point (``CyRK.nb.numba_solver.c_numba_cysolve_ivp``, the
function behind ``nbsolve2_ivp``) made through its ctypes binding from Python: the solve runs
in C++ and calls the numba C callback of :mod:`feeddrive_reference._kernels` with the
segment's buffer, and nothing needs a JIT compilation at run time (``nbsolve2_ivp`` itself is
a numba function compiled on first use in every process, which costs seconds).

CyRK is imported on first use; :func:`available` says whether it imports (the reference then
runs SciPy's DOP853, said once on stderr). Imports numpy and, on first use, CyRK.
"""

from __future__ import annotations

import ctypes
import sys
from typing import Any

import numpy as np

#: The method, by CyRK's name.
METHOD = "DOP853"

_STATE: dict[str, Any] = {}


def _api() -> dict[str, Any] | None:
    """CyRK's ctypes bindings and constants, or None if CyRK does not import (said once)."""
    if "api" not in _STATE:
        try:
            from CyRK.cy.common import DBL_SIZE, MAX_SIZE
            from CyRK.cy.pyhelpers import find_ode_method_int
            from CyRK.nb import numba_solver as ns
        except ImportError as exc:
            print(
                f"feeddrive_reference: CyRK does not import ({exc}); the reference integrates "
                "with SciPy's DOP853 (the same method, slower)",
                file=sys.stderr,
            )
            _STATE["api"] = None
        else:
            _STATE["api"] = {
                "ns": ns,
                "method": find_ode_method_int(METHOD),
                "dbl": DBL_SIZE,
                "max_step": MAX_SIZE,
            }
    return _STATE["api"]


def available() -> bool:
    """Whether CyRK imports (the first call imports it)."""
    return _api() is not None


def version() -> str:
    """CyRK's version, for the run's record."""
    import CyRK

    return str(CyRK.__version__)


class CyrkError(RuntimeError):
    """CyRK reported a failed solve: its status and message."""


def solve(
    address: int,
    t0: float,
    t1: float,
    y0: np.ndarray,
    t_eval: np.ndarray,
    rtol: float,
    atol: np.ndarray,
    args: np.ndarray,
) -> tuple[np.ndarray, int, int]:
    """Integrate ``y' = f(t, y)`` from ``t0`` to ``t1`` with CyRK's DOP853 and sample at ``t_eval``.

    Parameters
    ----------
    address : int
        The right-hand side: a C callback ``void f(double* dy, double t, double* y, void* args)``.
    t0, t1 : float
        The interval (``t1 > t0``) [time].
    y0 : ndarray, shape (n,)
        The state at ``t0``.
    t_eval : ndarray
        Increasing times in ``[t0, t1]``, non-empty [time].
    rtol : float
        Relative tolerance [-].
    atol : ndarray, shape (n,)
        Absolute tolerance per state [state units].
    args : ndarray of float64
        The callback's ``args`` (CyRK passes a copy); its copy after the solve is read back.

    Returns
    -------
    y, steps, nfev
        The states at ``t_eval`` (shape (n, len(t_eval))), the accepted steps, and the
        callback's calls as counted in the copy of ``args`` (entry ``nfev_at`` of the
        caller's layout is for the caller to read: see :func:`solve_counted`).

    Raises
    ------
    CyrkError
        CyRK's status was not success, or it returned fewer samples than asked.
    """
    api = _api()
    if api is None:  # pragma: no cover - the caller checks available() first
        raise CyrkError("CyRK is not available")
    ns = api["ns"]
    y0 = np.ascontiguousarray(y0, dtype=np.float64)
    t_eval = np.ascontiguousarray(t_eval, dtype=np.float64)
    atol = np.ascontiguousarray(atol, dtype=np.float64)
    args = np.ascontiguousarray(args, dtype=np.float64)
    rtols = np.array([rtol], dtype=np.float64)
    ptr = ns.c_numba_cysolve_ivp(
        address, float(t0), float(t1), y0.ctypes.data, y0.size, api["method"],
        t_eval.size + 16, 0, args.ctypes.data, args.size * api["dbl"], 0, 2000, False,
        t_eval.ctypes.data, t_eval.size, None, None, 0, rtols.ctypes.data, 1,
        atol.ctypes.data, atol.size, api["max_step"], 0.0, False,
    )  # fmt: skip
    if not ptr:  # pragma: no cover - CyRK could not allocate its solver
        raise CyrkError("CyRK returned no solution")
    try:
        size = ns.c_get_size(ptr)
        if not ns.c_get_success(ptr) or size != t_eval.size:
            status = ns.c_get_status(ptr)
            raise CyrkError(
                f"CyRK DOP853 failed (status {status}, {size} of {t_eval.size} samples)"
            )
        n_dy = ns.c_get_num_dy(ptr)
        y = _copy(ns.c_get_y_ptr(ptr), size * n_dy).reshape(size, n_dy)[:, : y0.size].T.copy()
        steps = int(ns.c_get_steps(ptr))
        copy = _copy(ns.c_get_args_ptr(ptr), args.size * api["dbl"], ctypes.c_uint8)
        args_after = copy.view(np.float64)
    finally:
        ns.c_free(ptr)
    return y, steps, args_after


def _copy(ptr: Any, n: int, ctype: Any = ctypes.c_double) -> np.ndarray:
    """A numpy copy of ``n`` items at a ctypes pointer."""
    buf = (ctype * n).from_address(ctypes.addressof(ptr.contents))
    return np.frombuffer(buf, dtype=np.uint8 if ctype is ctypes.c_uint8 else np.float64).copy()
