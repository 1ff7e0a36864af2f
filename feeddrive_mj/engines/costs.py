"""What one run of an engine asks for, estimated from the scenario alone, before it starts.

Each registry entry (:class:`feeddrive_mj.engines.Spec`) names one of these hooks;
:mod:`feeddrive_mj.runs.budget` adds them up and refuses a run beyond its budget. A
:class:`Cost` is counted in one of the budget's units (``rk4_steps``, ``reference_fev``).

Nothing here loads MuJoCo; :func:`reference` loads SciPy (the reference's default tolerance),
so the budget calls the hooks with interrupts deferred.
"""

from __future__ import annotations

from dataclasses import dataclass

from feeddrive_mj.inputs.scenario import Scenario

#: The reference's right-hand-side evaluations per radian of the fastest motion at the
#: calibration tolerance (the paper's presets: 8.5 to 9.0 at rtol 1e-10).
REFERENCE_FEV_PER_RADIAN = 10.0
REFERENCE_FEV_RTOL = 1e-10
#: The reference's right-hand-side evaluations per segment: each program piece starts DOP853
#: afresh (its first-step choice and a step or more of 12 stages on a short piece).
REFERENCE_FEV_PER_SEGMENT = 30.0
#: DOP853's steps grow as rtol^(-1/8) (its order).
REFERENCE_ORDER = 8


@dataclass(frozen=True)
class Cost:
    """One engine's estimated work for one run.

    Attributes
    ----------
    unit : str
        The budget it counts against (a key of ``feeddrive_mj.runs.budget.BUDGET``).
    amount : float
        How many of them.
    what : str
        Their name in messages and progress lines (``RK4 steps``).
    """

    unit: str
    amount: float
    what: str


def mujoco(scenario: Scenario) -> Cost:
    """MuJoCo's RK4 steps (exact, from the run's numerics): output samples times substeps plus
    the steps split at breakpoints (:attr:`feeddrive_mj.inputs.numerics.RunNumerics.rk4_steps`)."""
    return Cost("rk4_steps", float(scenario.numerics.rk4_steps), "RK4 steps")


def reference(scenario: Scenario) -> Cost:
    """The reference's right-hand-side evaluations: :data:`REFERENCE_FEV_PER_RADIAN` per radian
    of the fastest motion and :data:`REFERENCE_FEV_PER_SEGMENT` per segment (the run's numerics:
    ``radians``, ``segments``), scaled by the tolerance."""
    from feeddrive_reference import DEFAULT_RTOL

    sc, nu = scenario, scenario.numerics
    rtol = sc.simulation.rtol if sc.simulation.rtol is not None else DEFAULT_RTOL
    tolerance = max(1.0, (REFERENCE_FEV_RTOL / rtol) ** (1.0 / REFERENCE_ORDER))
    work = REFERENCE_FEV_PER_RADIAN * nu.radians + REFERENCE_FEV_PER_SEGMENT * nu.segments
    return Cost("reference_fev", work * tolerance, "right-hand-side evaluations")
