"""Piecewise integration of the equations, the statics and the linearization.

:class:`ReferenceModel` holds one machine and one variant of the equations
(:mod:`feeddrive_reference.equations`; ``"as-printed"`` or ``"corrected"``, see
:data:`~feeddrive_reference.errata.VARIANTS`) and integrates them with DOP853 segment by segment
(:mod:`feeddrive_reference.piecewise`: CyRK's compiled one, the default, or SciPy's): a
:class:`~feeddrive_reference.segments.Segment` is an interval on which the motion program is one
analytic expression, so that no step straddles a breakpoint. The right-hand side is the
numba-compiled one
(:mod:`feeddrive_reference.compiled`) or, on the SciPy path and selectable, the pure-Python
:meth:`ReferenceModel.rhs` that defines it.

State vector (paper frame, scenario units; :data:`~feeddrive_reference.equations.STATE_NAMES`)::

    y = (h1, h3, h5, theta_M, theta_B, h1', h3', h5', theta_M', theta_B')

Imports numpy, the contract, the segments and :mod:`feeddrive_mj.linearization`.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Iterable
from types import ModuleType
from typing import Any

import numpy as np
from feeddrive_reference import compiled as compiled_rhs
from feeddrive_reference import piecewise
from feeddrive_reference.equations import Parameters, Solved, as_printed, corrected
from feeddrive_reference.errata import check_fixes, check_variant
from feeddrive_reference.piecewise import (
    DEFAULT_INTEGRATOR,
    INTEGRATORS,
    METHOD,
    ReferenceDivergenceError,
    check_integrator,
    solver_info,
)
from feeddrive_reference.segments import (
    Segment,
    hold_segments,
    program_segments,
    segment_indices,
)
from numpy.typing import ArrayLike

from feeddrive_mj.contract import COORDINATES
from feeddrive_mj.contract import ScenarioLike as Scenario
from feeddrive_mj.linearization import central_jacobian, modes_from_state_matrix

__all__ = [
    "DEFAULT_INTEGRATOR",
    "DEFAULT_RTOL",
    "INTEGRATORS",
    "METHOD",
    "ReferenceDivergenceError",
    "ReferenceModel",
    "Segment",
    "hold_segments",
    "program_segments",
    "segment_indices",
    "solver_info",
]

#: Default relative tolerance of DOP853 (``atol = rtol * ReferenceModel.scales()``). Chosen for
#: the cross-check (docs/metrics.md, "Signals with a small denominator"): MuJoCo against the
#: corrected reference then agrees to NRMSE <= 4e-7 on every contract signal, N and the rates
#: included, on every preset and the scenarios of tests/test_agreement.py, and what is left is
#: MuJoCo's own step error; the reference's own error is <= 2e-7 on N and <= 1e-9 on the
#: positions (docs/convergence-reference.md). 13x SciPy's floor ``100 * eps`` (2.2e-14),
#: below which solve_ivp raises rtol with a warning.
DEFAULT_RTOL = 3e-13


# --------------------------------------------------------------------------------------------
# The model
# --------------------------------------------------------------------------------------------


class ReferenceModel:
    """The paper's feed-drive equations for one machine and one variant.

    Parameters
    ----------
    scenario : feeddrive_mj.inputs.scenario.Scenario
        Machine, motion program and cutting force (scenario units).
    variant : str
        ``"corrected"`` (exact planar rigid-body mechanics, docs/derivation.md) or
        ``"as-printed"`` (eqs 11-21 as the text prints them, OCR mended; docs/errata.md).
    fixes : iterable of str, optional
        Erratum fixes (keys of :data:`~feeddrive_reference.errata.ERRATA_FIXES`) applied to
        ``"as-printed"``: each replaces one printed term by the corrected one. Default none
        (the text as printed).
    compiled : bool, optional
        Integrate (and solve the statics) with the numba-compiled right-hand side
        (:mod:`feeddrive_reference.compiled`: the same functions, compiled; bit-identical
        results) or, ``False``, with the pure-Python :meth:`rhs` (SciPy's integrator only).
        Default: compiled when numba is installed (if not, the Python path, said once on
        stderr).
    integrator : str, optional
        ``"cyrk"`` or ``"scipy"`` (:data:`INTEGRATORS`); default :data:`DEFAULT_INTEGRATOR`
        when CyRK and numba import, else ``"scipy"``. A piece the kernels do not evaluate
        runs on SciPy with the Python right-hand side (``info["rhs"]`` says so).

    Notes
    -----
    The instance holds floats, the (frozen) scenario and the choice of path only: it pickles,
    and every method is a pure function of its arguments.
    """

    #: Length of the state vector (:data:`~feeddrive_reference.equations.STATE_NAMES`); the
    #: servo model (:mod:`feeddrive_reference.servo`) has more.
    n_states = 10

    def __init__(
        self,
        scenario: Scenario,
        variant: str = "corrected",
        fixes: Iterable[str] | None = None,
        compiled: bool | None = None,
        integrator: str | None = None,
    ) -> None:
        self.variant = check_variant(variant)
        self.fixes = check_fixes(variant, fixes)
        self.scenario = scenario
        self.params = Parameters.from_scenario(scenario)
        self.omega_bound = scenario.machine.natural_frequency_bound()
        if variant == "corrected":
            self._solve = functools.partial(corrected, self.params)
        else:
            self._solve = functools.partial(as_printed, self.params, fixes=self.fixes)
        available = compiled_rhs.kernels() is not None if compiled is not False else False
        if compiled and not available:
            raise ValueError("compiled: the compiled right-hand side needs numba (not installed)")
        self.compiled = available
        if compiled is False and integrator == "cyrk":
            raise ValueError("integrator: cyrk calls the compiled right-hand side (compiled=False)")
        self.integrator = check_integrator("scipy" if compiled is False else integrator)

    @staticmethod
    def preload(variant: str, integrator: str | None = None) -> None:
        """Build (or load from the disk cache) what a run of ``variant`` on the default path
        calls for the paper's programs (a :class:`~feeddrive_mj.motion.base.Piece`): in a
        parent process, before workers fork, so that they inherit it."""
        kern = compiled_rhs.kernels()
        if kern is None:
            return
        if check_integrator(integrator) == "cyrk":
            kern.callback(variant, compiled_rhs.KIND_PIECE)
        else:
            kern.function(variant, compiled_rhs.KIND_PIECE)

    @property
    def rhs_path(self) -> str:
        """The right-hand side the integrator calls: ``"numba"`` or ``"python"``."""
        return "numba" if self.compiled else "python"

    @functools.cached_property
    def program(self) -> Any:
        """The scenario's motion program, built once per model (a shaped program's build is
        not cheap) [``feeddrive_mj.motion.MotionProgram``]."""
        return self.scenario.program()

    def scales(self) -> np.ndarray:
        """Characteristic magnitude of each state component, for ``atol`` and FD steps.

        A deflection scale ``x_c = F_c / (k1 + k2 + k3)`` from the largest load
        ``F_c = M (g + a_peak) + m g + |f_cx| + |f_cy|`` (a_peak: the program's peak
        acceleration); angles ``x_c / L``; rates times ``omega_bound``. Built from the
        scenario only, so it follows any consistent unit system.

        Returns
        -------
        ndarray, shape (10,)
            [length] x3, [rad] x2, [length/time] x3, [rad/time] x2.
        """
        return self._scales.copy()

    @functools.cached_property
    def _scales(self) -> np.ndarray:
        p = self.params
        prog = self.program
        tt = np.linspace(0.0, prog.duration, 2001)
        a_peak = float(np.max(np.abs(prog.evaluate(tt)[2])))
        f_c = p.M * (p.g + a_peak) + p.m * p.g + abs(p.f_cx) + abs(p.f_cy)
        x_c = f_c / (p.k1 + p.k2 + p.k3)
        q = np.array([x_c, x_c, x_c, x_c / p.L, x_c / p.L])
        return np.concatenate([q, q * self.omega_bound])

    # ------------------------------------------------------------------ per-instant solve
    def solve(
        self,
        y: ArrayLike,
        s: ArrayLike,
        V: ArrayLike,
        acc: ArrayLike,
        sigma: ArrayLike,
        trig: ModuleType = math,
    ) -> Solved:
        """Accelerations, thrust and normal load at one instant (or at many: arrays).

        Parameters
        ----------
        y : sequence of 10 floats, or array of shape (10, n)
            State (see :data:`~feeddrive_reference.equations.STATE_NAMES`)
            [length, rad, length/time, rad/time].
        s, V, acc : float or array
            Program position, velocity, acceleration of A along the base
            [length, length/time, length/time^2].
        sigma : float or array
            sgn(V) with sgn(0) = 0 [-].
        trig : module
            ``math`` for floats (fast), ``numpy`` for arrays.

        Returns
        -------
        tuple
            ``(h1'', h3'', h5'', theta_M'', theta_B'', f_P, N)``
            [length/time^2 x3, rad/time^2 x2, force, force].
        """
        return self._solve(y, s, V, acc, sigma, trig)

    def rhs(self, t: float, y: np.ndarray, segment: Segment) -> np.ndarray:
        """First-order right-hand side ``dy/dt`` on one segment [state units / time].

        The pure-Python definition; :meth:`segment_rhs` gives what the integrator calls.
        """
        s, V, acc = segment.motion(t)
        yl = y.tolist()
        try:
            h1dd, h3dd, h5dd, thmdd, thbdd, _, _ = self._solve(yl, s, V, acc, segment.sigma, math)
        except ZeroDivisionError:  # a trial stage off the solution: NaN, so the step is rejected
            return np.full(len(yl), np.nan)  # (as the compiled kernels: _kernels.ERROR_MODEL)
        return np.array([yl[5], yl[6], yl[7], yl[8], yl[9], h1dd, h3dd, h5dd, thmdd, thbdd])

    def segment_rhs(self, segment: Segment) -> tuple[Callable[..., np.ndarray], tuple]:
        """``(fun, args)`` with ``fun(t, y, *args) == dy/dt`` on ``segment``, bit for bit
        :meth:`rhs`: the compiled kernel with the segment's data bound (``args`` empty) when
        this model is compiled and the piece is one the kernels evaluate
        (:func:`feeddrive_reference.compiled.supports`), else :meth:`rhs`.
        """
        kern = compiled_rhs.kernels() if self.compiled else None
        if kern is None or not compiled_rhs.supports(segment.piece):
            return self.rhs, (segment,)
        buf = self.segment_buffer(segment)
        return kern.rhs(self.variant, buf, callback=self.integrator == "cyrk"), ()

    def segment_callback(self, segment: Segment) -> tuple[int, np.ndarray, int] | None:
        """What CyRK calls on ``segment``: the C callback's address, its ``args`` (float64) and
        the index of their evaluation counter; ``None`` where the kernels do not evaluate the
        piece (that segment runs on SciPy's path)."""
        if not compiled_rhs.supports(segment.piece):
            return None
        buf = self.segment_buffer(segment)
        callback = compiled_rhs.kernels().callback(self.variant, float(buf[compiled_rhs.PIECE_AT]))
        return int(callback.address), buf, compiled_rhs.NFEV_AT

    def segment_buffer(self, segment: Segment) -> np.ndarray:
        """The compiled kernels' buffer for ``segment`` (:func:`compiled.segment_data`)."""
        fixes = self.fixes if self.variant != "corrected" else ()
        return compiled_rhs.segment_data(self.params, segment.piece, segment.sigma, fixes)

    # ------------------------------------------------------------------ integration
    def integrate(
        self,
        y0: ArrayLike,
        t_eval: ArrayLike,
        *,
        t0: float = 0.0,
        segments: tuple[Segment, ...] | None = None,
        rtol: float | None = None,
        atol: float | ArrayLike | None = None,
        stats: dict[str, Any] | None = None,
    ) -> np.ndarray:
        """Integrate from ``y0`` at ``t0`` and sample the state at ``t_eval``.

        Segment by segment (never across a breakpoint) with :data:`METHOD` (CyRK's or SciPy's,
        :attr:`integrator`) and its dense output at ``t_eval``.

        Parameters
        ----------
        y0 : array_like, shape (10,)
            State at ``t0`` [length, rad, length/time, rad/time].
        t_eval : array_like
            Increasing sample times, all ``>= t0`` [time].
        t0 : float
            Start time [time].
        segments : tuple of Segment, optional
            The motion; default the scenario's program (:func:`program_segments`). Use
            :func:`hold_segments` for free vibration with the table held.
        rtol : float, optional
            Relative tolerance [-]; default :data:`DEFAULT_RTOL`.
        atol : float or array, optional
            Absolute tolerance [state units]; default ``rtol * self.scales()``.
        stats : dict, optional
            If given, receives ``nfev``, ``segments`` (number integrated), and what the
            segments used: ``rhs`` (e.g. ``numba+python``), ``integrator`` (``cyrk+scipy``).

        Returns
        -------
        ndarray, shape (10, len(t_eval))
            The state at ``t_eval``.

        Raises
        ------
        ReferenceDivergenceError
            Solver failure or a non-finite state (message names the scenario and time).
        """
        t_eval = np.asarray(t_eval, dtype=float)
        if t_eval.ndim != 1 or t_eval.size == 0 or t_eval[0] < t0 or np.any(np.diff(t_eval) < 0):
            raise ValueError("t_eval: must be a non-empty 1-D array of increasing times >= t0")
        segs = program_segments(self.program) if segments is None else segments
        rtol = DEFAULT_RTOL if rtol is None else float(rtol)
        atol = rtol * self.scales() if atol is None else atol
        idx = segment_indices(segs, t_eval)
        bounds = np.searchsorted(idx, np.arange(len(segs) + 1))  # each segment's slice of t_eval
        out = np.empty((self.n_states, t_eval.size))
        y = self._initial_state(y0, t0)
        t = float(t0)
        t_last = float(t_eval[-1])
        done: list[tuple[int, str, str]] = []  # (nfev, rhs, integrator) per integrated segment
        for i, seg in enumerate(segs):
            if seg.t1 <= t and i < len(segs) - 1:
                continue  # segment entirely before t0
            mask = slice(int(bounds[i]), int(bounds[i + 1]))
            te = t_eval[mask]
            t_stop = min(seg.t1, t_last)
            if t_stop > t:
                Y, *record = piecewise.segment(self, seg, t, t_stop, y, te, rtol, atol)
                done.append(tuple(record))
                out[:, mask] = Y[:, : te.size]
                y = Y[:, -1].copy()
                t = t_stop
            elif te.size:
                out[:, mask] = y[:, None]
            if t >= t_last:
                break
        if stats is not None:
            stats["nfev"] = int(sum(n for n, _, _ in done))
            stats["segments"] = len(done)
            stats["rhs"] = "+".join(sorted({path for _, path, _ in done})) or self.rhs_path
            stats["integrator"] = "+".join(sorted({i for _, _, i in done})) or self.integrator
        return out

    def _initial_state(self, y0: ArrayLike, t0: float) -> np.ndarray:
        """``y0`` as a fresh float array of shape (n_states,), checked finite."""
        y = np.array(y0, dtype=float)
        if y.shape != (self.n_states,) or not np.isfinite(y).all():
            raise ReferenceDivergenceError(
                f"reference ({self.variant}): scenario {self.scenario.name!r}: non-finite or "
                f"malformed initial state at t = {t0:.6g}"
            )
        return y

    # ------------------------------------------------------------------ statics, modes
    def _held_accel(self, s: float) -> Callable[[ArrayLike], np.ndarray]:
        """``y -> dy/dt`` with the table held at s (V = a_Mt = 0, friction off)."""
        fun, args = self.segment_rhs(hold_segments(s)[0])
        return lambda y: fun(0.0, np.asarray(y, dtype=float), *args)

    def static_state(self, s: float) -> np.ndarray:
        """Static equilibrium with the table held at ``s`` [length]: the state, shape (10,).

        Newton's method on the five accelerations as functions of the five coordinates (rates
        zero, V = a_Mt = 0, sgn(0) = 0: no friction), with a central-difference Jacobian. The
        exact model is nonlinear only through the trigonometry of angles of order 1e-6, so it
        converges in two or three iterations to rounding.
        """
        scale = self.scales()
        y = np.zeros(10)
        step = 1e-2 * scale[:5]
        accel = self._held_accel(s)
        for _ in range(30):
            r = accel(y)[5:]
            jac = central_jacobian(lambda yy: accel(yy)[5:], y, step)
            dq = np.linalg.solve(jac, -r)
            y[:5] += dq
            if np.all(np.abs(dq) <= 1e-14 * scale[:5] + 1e-15 * np.abs(y[:5])):
                break
        else:  # pragma: no cover - a well-posed machine always converges
            raise ReferenceDivergenceError(
                f"reference ({self.variant}): scenario {self.scenario.name!r}: static "
                f"equilibrium at s = {s:g} did not converge"
            )
        return y

    def static_equilibrium(self, s: float) -> dict[str, float]:
        """Static equilibrium at ``s`` [length]: h1, h3, h5, theta_M, theta_B, f_P, N."""
        y = self.static_state(s)
        out = self.solve(y.tolist(), float(s), 0.0, 0.0, 0.0, math)
        keys = COORDINATES
        res = {k: float(v) for k, v in zip(keys, y[:5], strict=True)}
        res["f_P"] = float(out[5])
        res["N"] = float(out[6])
        return res

    def state_matrix(self, s: float) -> np.ndarray:
        """Linearization ``A = d(dy/dt)/dy`` about the static equilibrium at ``s``, (10, 10).

        Central differences with steps 1e-2 of :meth:`scales` (the equations are linear in
        the state at that scale to ~1e-10, and rounding stays below 1e-12 relative).
        """
        y0 = self.static_state(s)
        return central_jacobian(self._held_accel(s), y0, 1e-2 * self.scales())

    def linear_modes(self, s: float) -> list[dict[str, Any]]:
        """Oscillatory modes of the linearization about the static equilibrium at ``s``.

        Returns
        -------
        list of dict, sorted by ``frequency``
            ``frequency``: undamped natural frequency ``|lambda|`` [rad/time];
            ``damped_frequency``: ``Im lambda`` [rad/time]; ``damping_ratio``:
            ``-Re lambda / |lambda|`` [-]. One entry per complex-conjugate pair
            (:func:`feeddrive_mj.linearization.modes_from_state_matrix`).
        """
        return modes_from_state_matrix(self.state_matrix(s))
