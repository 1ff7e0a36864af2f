"""What one run of an engine asks for, estimated from the scenario alone, before it starts.

Each registry entry (:class:`feeddrive_mj.engines.Spec`) names one of these hooks;
:mod:`feeddrive_mj.runs.budget` adds them up and refuses a run beyond its budget. A
:class:`Cost` is counted in one of the budget's units (``rk4_steps``, ``reference_fev``).

Nothing here loads MuJoCo; :func:`reference` loads SciPy (the reference's default tolerance),
so the budget calls the hooks with interrupts deferred.
"""

from __future__ import annotations

from dataclasses import dataclass

from feeddrive_mj.inputs.drive import refuse_servo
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

    sc = scenario
    rtol = sc.simulation.rtol if sc.simulation.rtol is not None else DEFAULT_RTOL
    fev = _servo_fev(sc, rtol) if sc.drive is not None else _dop853_fev(sc, rtol)
    return Cost("reference_fev", fev, "right-hand-side evaluations")


#: A servo drive's reference run (SciPy's DOP853 on the closed loop, docs/drive.md): its
#: right-hand-side evaluations per radian of the fastest motion (the machine's or the drive's
#: axial mode, whichever is faster) at rtol 1e-10, and how they grow as rtol falls, above and
#: below 1e-10. Measured on servo-v0.01 (t_end 120, 4388 radians): 24 892, 47 353, 99 286 and
#: 821 371 evaluations at rtol 1e-6, 1e-8, 1e-10 and 3e-13 (22.6 per radian at 1e-10; the
#: growth rtol^-0.15 above it, rtol^-0.36 below, where atol nears the rounding).
SERVO_FEV_PER_RADIAN = 25.0
SERVO_TOLERANCE_EXPONENTS = (0.15, 0.37)


def _servo_fev(sc: Scenario, rtol: float) -> float:
    """A servo run's evaluations: :data:`SERVO_FEV_PER_RADIAN` per radian (the drive's axial
    mode counted where it is faster than the machine), scaled by the tolerance."""
    nu, mc = sc.numerics, sc.machine
    drive = sc.drive
    assert drive is not None
    faster = max(0.0, drive.axial_frequency(mc.M) - mc.natural_frequency_bound())
    radians = nu.radians + nu.t_end * faster
    above, below = SERVO_TOLERANCE_EXPONENTS
    ratio = REFERENCE_FEV_RTOL / rtol
    factor = ratio**above if ratio <= 1.0 else ratio**below
    work = SERVO_FEV_PER_RADIAN * radians + REFERENCE_FEV_PER_SEGMENT * nu.segments
    return work * factor


def _dop853_fev(sc: Scenario, rtol: float) -> float:
    """DOP853's right-hand-side evaluations on the machine at ``rtol``:
    :data:`REFERENCE_FEV_PER_RADIAN` per radian of the fastest motion and
    :data:`REFERENCE_FEV_PER_SEGMENT` per segment (the run's numerics), scaled by the tolerance."""
    nu = sc.numerics
    tolerance = max(1.0, (REFERENCE_FEV_RTOL / rtol) ** (1.0 / REFERENCE_ORDER))
    work = REFERENCE_FEV_PER_RADIAN * nu.radians + REFERENCE_FEV_PER_SEGMENT * nu.segments
    return work * tolerance


#: The budget unit of one Pinocchio right-hand side: its evaluations count apart from the
#: reference's (each costs about six times as much: Python around two ``aba`` calls).
PINOCCHIO_FEV = "pinocchio_fev"


def pinocchio(scenario: Scenario) -> Cost:
    """Pinocchio's right-hand-side evaluations: DOP853 on the same mechanics as the reference
    takes as many at the same tolerance (measured: 60 541 against 60 001 on cycloidal-v0.01 at
    3e-13), so the reference's estimate at Pinocchio's tolerance."""
    from feeddrive_mj.engines.pinocchio import RTOL

    refuse_servo(scenario, "engine pinocchio")  # before anything runs: the ideal drive only
    rtol = scenario.simulation.rtol if scenario.simulation.rtol is not None else RTOL
    return Cost(PINOCCHIO_FEV, _dop853_fev(scenario, rtol), "Pinocchio right-hand sides")
