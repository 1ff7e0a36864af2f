"""Reference solution: Cheng & Shiu's feed-drive equations (eqs 12-21) as an ODE (DOP853).

In the style of Drake's analytic benchmarks (``multibody/benchmarks/mass_damper_spring``):
the machine, its coordinates, positive directions and units, then the equations' source.

::

            x (right) ------>            table: mass M, inertia I_M about P, length l = a + b
            |                      c                              cutting point (c from A,
            | y (down)          |<---->| x f_cy (down), f_cx (left)     H_W above P)
            v                 +----------------+
                              |        P (M)   |  <- P: a right of A, H above the guideway
           nut: H_P below P ->|  f_P ->  o     |     thrust f_P along world x (reaction: ground)
        guideway line ======= A ============== + ==================== (base top line, t_B)
                       k1,c1 [/]            [/] k1,c1    interfaces at A and at A + l t_B
      D ------------------------------- Q -------------------------------+
      | base: mass m, inertia I_B about Q (L/2 from D on the top line)   |  length L
      +------------------------------------------------------------------+
     [/] k2,c2 (at D)     k3,c3 (at D, horizontal) ==[/]=   [/] k2,c2 (at the right end)
    /////////////////////////////////  ground  ////////////////////////////////////////

Coordinates (paper frame: x right, **y down**, angles positive from x toward y, so
theta_B > 0 lowers the base's right end):

============  ===================================================================  ==========
name          meaning                                                              unit
============  ===================================================================  ==========
s             position of the table's left end A along the base from D (program)   length
h1            A normal to the base, relative to it, + toward the base              length
h3            vertical displacement of D, + down                                   length
h5            horizontal displacement of D, + right                                length
theta_M       absolute table rotation (phi = theta_M - theta_B relative)           rad
theta_B       base rotation about D                                                rad
f_P           ball-screw thrust along +x on the table at the nut (an output)       force
N             signed normal load f1 + f2 + f3 + f4 (eq 17)                         force
============  ===================================================================  ==========

Any consistent units (the paper's presets use eq 22's dimensionless set, m = k2 = L = 1).

Two variants (:data:`VARIANTS`): ``"corrected"`` is exact planar rigid-body mechanics of the
machine above (no small-angle approximation; docs/derivation.md), ``"as-printed"`` is the
text's equations with only OCR defects mended (docs/errata.md lists every difference).
``fixes`` (:data:`ERRATA_FIXES`) applies single errata to ``"as-printed"``, to attribute the
difference between the variants row by row (scripts/errata_attribution.py).

Public API (this module): :func:`simulate`, :func:`static_equilibrium`, :func:`linear_modes`,
:func:`linear_systems`, :class:`ReferenceModel` (the per-instant solve and a piecewise integrator),
:class:`ReferenceDivergenceError`. The rooms:

=====================  =====================================================================
module                 holds
=====================  =====================================================================
``equations``          the right-hand side: :func:`~.equations.corrected`,
                       :func:`~.equations.as_printed`, the per-instant table solve (the
                       definition, pure Python)
``errata``             :data:`VARIANTS`, :data:`ERRATA_FIXES` and its groups, ``check_fixes``
``segments``           the program's pieces as integration segments, the held table
``compiled``           the same right-hand side compiled with numba (bit-identical; cached on
                       disk), and the pure-Python fallback when numba is missing
``_kernels``           the numba kernels themselves (imported on first use)
``cyrk``               CyRK's compiled DOP853 on one segment (the default integrator)
``piecewise``          one segment on the model's integrator (CyRK or SciPy), the choice
``integration``        :class:`ReferenceModel` (DOP853 piecewise with CyRK or SciPy, statics,
                       state matrix, modes), :data:`DEFAULT_RTOL`, :data:`INTEGRATORS`
``convergence``        the convergence study of docs/convergence-reference.md
``linear``             the held machine's linear system (A, B, C) for the modes and the
                       cutting point's receptance (docs/modes.md)
=====================  =====================================================================

Imports numpy, scipy, numba and CyRK (for the compiled right-hand side and integrator, on first
use) and
``feeddrive_mj.contract`` / ``.inputs`` / ``.motion`` / ``.analysis`` only (never MuJoCo or
matplotlib).
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

import numpy as np
from feeddrive_reference.equations import STATE_NAMES
from feeddrive_reference.errata import (
    ALL_FIXES,
    ERRATA_FIXES,
    FIRST_ORDER_FIXES,
    SECOND_ORDER_FIXES,
    VARIANTS,
    check_fixes,
)
from feeddrive_reference.integration import (
    DEFAULT_INTEGRATOR,
    DEFAULT_RTOL,
    INTEGRATORS,
    METHOD,
    ReferenceDivergenceError,
    ReferenceModel,
    solver_info,
)
from feeddrive_reference.linear import linear_systems
from feeddrive_reference.segments import Segment, hold_segments, program_segments
from feeddrive_reference.servo import ServoModel, simulate_servo

# SIGNALS and EQUILIBRIUM_KEYS are the contract's (one definition), re-exported for callers.
from feeddrive_mj.contract import (
    EQUILIBRIUM_KEYS,
    RTOL_RANGE,
    SIGNALS,
    EngineOutput,
)
from feeddrive_mj.contract import ScenarioLike as Scenario

__all__ = [
    "ALL_FIXES",
    "DEFAULT_INTEGRATOR",
    "DEFAULT_RTOL",
    "EQUILIBRIUM_KEYS",
    "ERRATA_FIXES",
    "FIRST_ORDER_FIXES",
    "INTEGRATORS",
    "METHOD",
    "SECOND_ORDER_FIXES",
    "SIGNALS",
    "STATE_NAMES",
    "VARIANTS",
    "ReferenceDivergenceError",
    "ReferenceModel",
    "Segment",
    "ServoModel",
    "check_fixes",
    "hold_segments",
    "linear_modes",
    "linear_systems",
    "program_segments",
    "simulate",
    "static_equilibrium",
]


def static_equilibrium(
    scenario: Scenario, s: float, variant: str = "corrected", fixes: Iterable[str] | None = None
) -> dict[str, float]:
    """Static equilibrium with the table held at ``s``.

    Gravity and the constant cutting force act; V = a_Mt = 0 and friction is off (sgn(0) = 0).

    Parameters
    ----------
    scenario : Scenario
        Machine and cutting force.
    s : float
        Position of A along the base from D [length].
    variant : str
        One of :data:`VARIANTS`.
    fixes : iterable of str, optional
        Erratum fixes for ``"as-printed"`` (keys of :data:`ERRATA_FIXES`); default none.

    Returns
    -------
    dict
        :data:`EQUILIBRIUM_KEYS`: h1, h3, h5 [length], theta_M, theta_B [rad], f_P, N [force].
    """
    return ReferenceModel(scenario, variant, fixes).static_equilibrium(s)


def linear_modes(
    scenario: Scenario, s: float, variant: str = "corrected", fixes: Iterable[str] | None = None
) -> list[dict[str, Any]]:
    """Oscillatory modes of the linearization about the static equilibrium at ``s``.

    Parameters
    ----------
    scenario : Scenario
        Machine.
    s : float
        Table position [length], held.
    variant : str
        One of :data:`VARIANTS`.
    fixes : iterable of str, optional
        Erratum fixes for ``"as-printed"`` (keys of :data:`ERRATA_FIXES`); default none.

    Returns
    -------
    list of dict, sorted by frequency
        ``frequency`` (undamped natural frequency ``|lambda|``) [rad/time],
        ``damped_frequency`` (``Im lambda``) [rad/time], ``damping_ratio`` [-]; five modes
        (h1, h3, h5, theta_M, theta_B) for an underdamped machine.
    """
    return ReferenceModel(scenario, variant, fixes).linear_modes(s)


def simulate(
    scenario: Scenario,
    variant: str = "corrected",
    rtol: float | None = None,
    fixes: Iterable[str] | None = None,
    compiled: bool | None = None,
    integrator: str | None = None,
) -> EngineOutput:
    """Run the reference on a scenario: the engine contract of :mod:`feeddrive_mj.contract`.

    From the static equilibrium at ``s_start``, piecewise between breakpoints with DOP853.

    Parameters
    ----------
    scenario : Scenario
        The run.
    variant : str
        One of :data:`VARIANTS`.
    rtol : float, optional
        DOP853 relative tolerance [-]; default ``scenario.simulation.rtol`` or
        :data:`DEFAULT_RTOL`. ``atol = rtol * ReferenceModel.scales()``.
    fixes : iterable of str, optional
        Erratum fixes for ``"as-printed"`` (keys of :data:`ERRATA_FIXES`, docs/errata.md);
        default none. When given, ``info["fixes"]`` lists them (sorted).
    compiled : bool, optional
        The right-hand side the integrator calls: numba-compiled (``True``) or pure Python
        (``False``); bit-identical results. Default: compiled when numba is installed
        (:class:`ReferenceModel`). ``info["rhs"]`` records which the segments used (a program
        piece the kernels do not evaluate runs on the Python path: ``"numba+python"``).
    integrator : str, optional
        One of :data:`INTEGRATORS` (``info["integrator"]`` records it); default
        ``scenario.simulation.reference_integrator``, else :data:`DEFAULT_INTEGRATOR`.

    Returns
    -------
    dict
        ``t`` (== ``scenario.numerics.times()``), ``signals`` (:data:`SIGNALS`),
        ``equilibrium_start``, ``equilibrium_end``, ``info`` (JSON-serialisable).

    Raises
    ------
    ReferenceDivergenceError
        If the integration fails or the state becomes non-finite.
    ValueError
        Unknown variant or fix id, fixes with ``variant="corrected"`` (or a servo drive),
        or an ``rtol`` below ``100 eps`` (which SciPy would replace).
    """
    if rtol is None:
        rtol = DEFAULT_RTOL if scenario.simulation.rtol is None else scenario.simulation.rtol
    if not RTOL_RANGE[0] <= rtol:  # SciPy would silently use 100 eps instead
        raise ValueError(f"rtol: must be at least {RTOL_RANGE[0]:.6g} (100 eps), got {rtol!r}")
    integrator = integrator or scenario.simulation.reference_integrator
    if getattr(scenario, "drive", None) is not None:  # docs/drive.md
        return _simulate_servo(scenario, variant, fixes, rtol, compiled, integrator)
    model = ReferenceModel(scenario, variant, fixes, compiled=compiled, integrator=integrator)
    prog = model.program
    y0 = model.static_state(prog.s_start)
    eq_start = model.static_equilibrium(prog.s_start)
    eq_end = model.static_equilibrium(prog.s_end)
    t = scenario.numerics.times()  # the run's output grid, resolved once
    atol = rtol * model.scales()
    stats: dict[str, Any] = {}
    Y = model.integrate(y0, t, rtol=rtol, atol=atol, stats=stats)
    signals = _signals(model, t, Y)
    return {
        "t": t,
        "signals": signals,
        "equilibrium_start": eq_start,
        "equilibrium_end": eq_end,
        "info": _info(model, stats, rtol, atol),
    }


def _info(model: ReferenceModel, stats: dict[str, Any], rtol: float, atol: Any) -> dict:
    """A run's ``info``: the solver, its settings and what it did (JSON-serialisable)."""
    info = {
        "engine": "reference",
        "variant": model.variant,
        **solver_info(stats, rtol, atol, STATE_NAMES, model.program.breakpoints),
        "friction_sign": "sgn(V) of the piece; right-continuous at breakpoints, sgn(0) = 0",
    }
    if model.fixes:
        info["fixes"] = sorted(model.fixes)
    return info


def _simulate_servo(
    scenario: Scenario,
    variant: str,
    fixes: Iterable[str] | None,
    rtol: float,
    compiled: bool | None,
    integrator: str | None = None,
) -> EngineOutput:
    """A servo drive's run: the corrected equations only."""
    if variant != "corrected" or fixes:
        raise ValueError(
            f"drive: a servo drive runs on the corrected equations only, not {variant!r}"
        )
    return simulate_servo(scenario, rtol, compiled=compiled, integrator=integrator)


def _signals(model: ReferenceModel, t: np.ndarray, Y: np.ndarray) -> dict[str, np.ndarray]:
    """The contract's signals from the integrated states ``Y`` (10, n) on the grid ``t``.

    The program's s, V, a and the friction sign (``MotionProgram.sliding_signs``: sgn(V) of
    the piece) are right-continuous at breakpoints, as the integration: at t = 0 the moving
    piece's sign (the right limit, although V(0) = 0), at t = T the hold's 0. f_P and N are the
    per-instant solve on the whole grid at once (``trig=numpy``).
    """
    prog = model.program
    s, v, a = prog.evaluate(t)
    out = model.solve(Y, s, v, a, prog.sliding_signs(t), np)
    sig = {
        "s": s,
        "v": v,
        "a": a,
        **dict(zip(STATE_NAMES, Y, strict=True)),
        "f_P": np.asarray(out[5], dtype=float),
        "N": np.asarray(out[6], dtype=float),
    }
    return {k: np.ascontiguousarray(sig[k], dtype=float) for k in SIGNALS}
