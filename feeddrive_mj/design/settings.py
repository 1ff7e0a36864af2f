"""What a design run measures and with which numerics (docs/design.md, "Numerics").

A design runs some hundred engine runs of one machine, so its numerics are chosen for that job
and recorded in design.json:

- the output grid: ``output_step`` = the 1-2-5 value at or below 1/40 of the fastest
  uncoupled period of the stiffest machine the robustness study runs (0.005 on the paper's
  machine: the fastest mode, the table's pitch at 21.7 rad/time, is sampled every 0.109 rad, so
  that a residual peak, which may sit at the stop itself, one step before the first sample
  after it, is read low by at most 1 - cos(0.109) = 0.6 %);
- the MuJoCo RK4 step: ``output_step / n``, the largest that keeps 40 steps per fastest
  uncoupled period of that stiffest machine (n = 1, h = 0.005 on the paper's machine:
  docs/convergence-mujoco.md measures NRMSE <= 8e-9 for smooth programs and 2.6e-6 for the
  constant-acceleration program at that step, far below the residual vibrations ranked here);
- the reference's rtol: 1e-8 for the ranking (atol = rtol times its state scales, ~2e-14 L:
  four orders below the smallest residual vibration ranked), 1e-6 for the robustness study's
  many runs (a third fewer steps; measured on 23 candidates of the paper's machine, residual
  peaks within 0.6 % of those at 1e-7 and the textbook check's modal ratios within 1e-5);
- the window after the stop: two periods of the slowest mode, at least 10 time units (the
  project's "just after the stop"), rounded up to a 1-2-5 value; every run ends there. The
  residual peaks come in the first period: a friction step or a shaper's last impulse leaves
  each mode at its largest at the stop, and the modes decay from there.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from feeddrive_mj.analysis.metrics import AFTER_STOP_SHORT
from feeddrive_mj.checks import ScenarioError
from feeddrive_mj.contract import COORDINATES
from feeddrive_mj.inputs.scenario import Machine, nice_floor

#: Signals whose residual vibration the design ranks (peak |x - x_eq(s_end)| after the stop).
RANKED = ("h1", "h3", "h5", "theta_M")
#: Signals a design run keeps in full (for the engines' agreement and the effect diagnostics).
KEPT = (*COORDINATES, "f_P")
#: The shapers every base program is shaped with; "2-mode" is ZVD on the two dominant modes.
SHAPERS = ("ZV", "ZVD", "EI", "2-mode")

#: Output samples and MuJoCo RK4 steps per fastest uncoupled period of the stiffest machine
#: the robustness study runs (the module docstring; not the scenario defaults of
#: ``feeddrive_mj.inputs.sections``, which count per the program's shortest time scale).
POINTS_PER_STIFFEST_PERIOD = 40
RK4_STEPS_PER_STIFFEST_PERIOD = 40
REFERENCE_RTOL = 1e-8
ROBUSTNESS_RTOL = 1e-6
WINDOW_PERIODS = 2
#: How many of the reference's best MuJoCo reruns to confirm its ranking (``engine="reference"``).
CONFIRM_TOP = 5


@dataclass(frozen=True)
class Settings:
    """The design's choices (the defaults fit the 20 s budget on two cores; docs/design.md).

    Parameters
    ----------
    frequency_errors : tuple of float
        Frequency errors e of the robustness study: every stiffness scaled by (1 + e)^2 [-].
    end_fractions : tuple of float
        Ends of the robustness study's shorter moves, as fractions of the travel [-].
    textbook_errors : tuple of float
        The finer set of frequency errors on which ZV, ZVD and EI are compared with the
        textbook curves [-].
    bases : tuple of str or None
        Base programs to use (names of :data:`feeddrive_mj.design.candidates.BASES`); None:
        all.
    shapers : tuple of str
        Shapers applied to each base (of :data:`SHAPERS`).
    robustness : bool
        Run the robustness study (and the textbook comparison).
    optimize_evaluations : int
        Objective evaluations the optimizer may spend.
    optimize_band : float
        Half-width of the frequency band the optimized program must be good over (0: the
        nominal machine only) [-].
    confirm : int
        With the default engines (``engines=None``: the reference decides alone): MuJoCo reruns
        its top ``confirm``, the given program and the paper's best
        (:mod:`feeddrive_mj.design.confirm`); 0: no confirmation.
    settle_tolerance : float or None
        A servo drive's settling band, a fraction of the travel (None: the run summary's
        default, :data:`feeddrive_mj.analysis.servo.SETTLE_TOLERANCE`) [-].
    """

    frequency_errors: tuple[float, ...] = (-0.2, -0.1, 0.1, 0.2)
    end_fractions: tuple[float, ...] = (0.5,)
    textbook_errors: tuple[float, ...] = (-0.2, -0.15, -0.1, -0.05, 0.05, 0.1, 0.15, 0.2)
    bases: tuple[str, ...] | None = None
    shapers: tuple[str, ...] = SHAPERS
    robustness: bool = True
    optimize_evaluations: int = 40
    optimize_band: float = 0.0
    confirm: int = CONFIRM_TOP
    settle_tolerance: float | None = None

    def __post_init__(self) -> None:
        for e in (*self.frequency_errors, *self.textbook_errors, self.optimize_band):
            if not -0.5 < e < 0.5:
                raise ScenarioError(f"design: frequency errors must lie in (-0.5, 0.5), got {e:g}")
        for f in self.end_fractions:
            if not 0.0 < f < 1.0:
                raise ScenarioError(f"design: end fractions must lie in (0, 1), got {f:g}")
        unknown = [s for s in self.shapers if s not in SHAPERS]
        if unknown:
            raise ScenarioError(
                f"design: unknown shaper {unknown[0]!r}; choose from {', '.join(SHAPERS)}"
            )
        if self.confirm < 0:
            raise ScenarioError(f"design: confirm must be >= 0, got {self.confirm}")
        if self.optimize_evaluations < 1:
            raise ScenarioError("design: optimize_evaluations must be >= 1")
        tol = self.settle_tolerance
        if tol is not None and not (math.isfinite(tol) and tol > 0.0):
            raise ScenarioError(f"design: settle_tolerance must be > 0, got {tol:g}")

    @property
    def stiffest(self) -> float:
        """The largest frequency factor 1 + e the design runs [-]."""
        errors = (*self.frequency_errors, *self.textbook_errors, self.optimize_band, 0.0)
        return 1.0 + max(errors) if self.robustness else 1.0 + max(self.optimize_band, 0.0)


@dataclass(frozen=True)
class Numerics:
    """The numerical settings every run of one design uses (see the module docstring)."""

    output_step: float
    timestep: float
    rtol: float
    window: float
    robust_rtol: float = ROBUSTNESS_RTOL

    def simulation(self, T: float, robust: bool = False) -> dict[str, float]:
        """The ``[simulation]`` table of a design run of a move of time ``T`` (``robust``: a
        robustness study's run)."""
        return {
            "t_end": T + self.window,
            "output_step": self.output_step,
            "timestep": self.timestep,
            "rtol": self.robust_rtol if robust else self.rtol,
        }

    def to_dict(self) -> dict[str, float]:
        """For design.json."""
        return {
            "output_step": self.output_step,
            "mujoco_timestep": self.timestep,
            "reference_rtol": self.rtol,
            "reference_rtol_robustness": self.robust_rtol,
            "window_after_stop": self.window,
        }


def numerics(
    machine: Machine,
    slowest_frequency: float,
    settings: Settings,
    drive_period: float = math.inf,
    settle_time: float = 0.0,
) -> Numerics:
    """The design's numerics for a machine whose slowest mode has this frequency [rad/time];
    with a servo drive, ``drive_period`` its shortest time scale (the robustness study keeps the
    drive as it is) and ``settle_time`` the shortest window that holds its settling [time]."""
    period = 2.0 * math.pi / (machine.natural_frequency_bound() * settings.stiffest)
    period = min(period, drive_period)
    step = nice_floor(period / POINTS_PER_STIFFEST_PERIOD)
    substeps = math.ceil(step / (period / RK4_STEPS_PER_STIFFEST_PERIOD) - 1e-9)
    window = max(AFTER_STOP_SHORT, WINDOW_PERIODS * 2.0 * math.pi / slowest_frequency, settle_time)
    return Numerics(step, step / substeps, REFERENCE_RTOL, _nice_ceil(window))


def _nice_ceil(x: float) -> float:
    """Smallest 1-2-5 x 10^k value >= x."""
    e = math.floor(math.log10(x))
    for k in (e, e + 1):
        for mant in (1.0, 2.0, 5.0):
            v = mant * 10.0**k
            if v >= x * (1 - 1e-12):
                return float(f"{v:.12g}")
    return float(f"{10.0 ** (e + 1):.12g}")
