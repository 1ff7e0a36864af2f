"""The sections of a scenario besides the machine: motion, cutting, simulation, unit labels.

Engine-neutral (standard library and the motion registry only).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from feeddrive_mj.checks import ScenarioError
from feeddrive_mj.motion import MotionProgram, ShaperSpec, build, family
from feeddrive_mj.motion.shaper import delay

#: Default steps per fastest uncoupled period (docs/convergence.md): output grid and MuJoCo RK4.
OUTPUT_POINTS_PER_PERIOD = 32
RK4_STEPS_PER_PERIOD = 100


@dataclass(frozen=True)
class Motion:
    """The motion program as given in a scenario: the profile, the travel and the family's keys.

    Parameters
    ----------
    profile : str
        A profile of :data:`feeddrive_mj.motion.PROFILES`.
    s_start, s_end : float
        Start and end of the travel of A along the base, from D [length].
    options : tuple of (key, value)
        The family's own validated keys in file order, e.g. ``(("duration", 80.0),)``
        (a tuple so that the scenario stays hashable and frozen).
    shapers : tuple of ShaperSpec
        ``[motion.shaper]`` / ``[[motion.shaper]]``, applied in turn (docs/programs.md). A
        shaper given by ``mode`` is unresolved until the scenario resolves it, when it is built
        (:func:`feeddrive_mj.inputs.scenario.scenario_from_dict` with a modal provider).
    """

    profile: str
    s_start: float
    s_end: float
    options: tuple[tuple[str, Any], ...] = ()
    shapers: tuple[ShaperSpec, ...] = ()

    def option(self, key: str, default: Any = None) -> Any:
        """The value of one of the family's keys, or ``default``."""
        return dict(self.options).get(key, default)

    @property
    def duration(self) -> float | None:
        """The given move time, if the program was given by it [time]."""
        return self.option("duration")

    @property
    def v_max(self) -> float | None:
        """The given peak speed, if the program was given by it [length/time]."""
        return self.option("v_max")

    @property
    def peak_fraction(self) -> float | None:
        """The asymmetric cycloid's r, where the profile has one [-]."""
        return self.option("peak_fraction")

    @property
    def resolved(self) -> bool:
        """Whether every shaper's frequency is known (none given by an unresolved ``mode``)."""
        return all(s.resolved for s in self.shapers)

    @property
    def base_T(self) -> float:
        """Move time of the program before shaping [time]."""
        return family(self.profile).duration(abs(self.s_end - self.s_start), dict(self.options))

    @property
    def T(self) -> float:
        """Move time T: the end of the program, where "after the stop" starts [time]; with
        shapers, the base move time plus their last impulse time."""
        self._check_resolved()
        return self.base_T + delay(self.shapers) if self.shapers else self.base_T

    def program(self) -> MotionProgram:
        """The analytic motion program (the family's, shaped), built once per motion: a
        tabulated move's spline is fitted once, however often the program is asked for."""
        self._check_resolved()
        built = self.__dict__.get("_program")
        if built is None:
            built = build(self.profile, self.s_start, self.s_end, dict(self.options), self.shapers)
            object.__setattr__(self, "_program", built)  # a cache: not a field, not compared
        return built

    def with_program(self, program: MotionProgram) -> Motion:
        """This motion with its program already built (``program`` must be :meth:`program`'s:
        validation builds it once and hands it on)."""
        object.__setattr__(self, "_program", program)
        return self

    def _check_resolved(self) -> None:
        if not self.resolved:
            raise ScenarioError(
                "motion.shaper.mode: not resolved yet; resolve the scenario first "
                "(a scenario built with a modal provider, e.g. feeddrive_mj.load_scenario)"
            )

    def to_dict(self) -> dict[str, Any]:
        """The ``[motion]`` table: profile, s_start, s_end (unless the family's keys give the
        travel), the family's keys, then the shapers as a list of tables."""
        fam = family(self.profile)
        out: dict[str, Any] = {"profile": self.profile}
        if fam.endpoints is None:
            out.update(s_start=self.s_start, s_end=self.s_end)
        out.update((k, v) for k, v in self.options if k not in fam.internal_keys)
        if self.shapers:
            out["shaper"] = [s.to_dict() for s in self.shapers]
        return out


@dataclass(frozen=True)
class Cutting:
    """Constant cutting forces, acting from t = 0 (part of the starting equilibrium).

    Parameters
    ----------
    f_cx : float
        Cutting force along -x [force].
    f_cy : float
        Cutting force along +y, toward the base [force].
    """

    f_cx: float = 0.0
    f_cy: float = 0.0


@dataclass(frozen=True)
class Simulation:
    """Run window and numerical settings.

    Parameters
    ----------
    t_end : float
        End of the observed window [time]; must exceed the travel time.
    output_step : float or None
        Spacing of the uniform output grid [time]. Default: :meth:`Scenario.output_step`.
    timestep : float or None
        MuJoCo RK4 step [time]; must divide ``output_step``. Default: :meth:`Scenario.timestep`.
    rtol : float or None
        Relative tolerance of the reference integrator [-]. Default: the reference's own.
    """

    t_end: float
    output_step: float | None = None
    timestep: float | None = None
    rtol: float | None = None


@dataclass(frozen=True)
class Units:
    """Unit labels for plots and headers (labels only: the numbers are never converted)."""

    length: str = "L"
    time: str = "sqrt(m/k2)"
    force: str = "k2 L"
    mass: str = "m"
