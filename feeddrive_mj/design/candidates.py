"""The candidate programs of a design: the same travel, the same move time T_move.

Bases (:data:`BASES`), each built to take exactly the time it is given:

- the paper's three: the cycloid (eq 29), constant acceleration (Fig. 5), and the asymmetric
  cycloid of Fig. 10 with its peak at 0.25 T and at 0.75 T (types 2 and 3);
- polynomials of order 5 and 7 (``duration`` = the time);
- the trapezoid by the thirds rule (accelerate, cruise, decelerate for T/3 each:
  ``v_max = 1.5 D/T``, ``a_max = 4.5 D/T^2``);
- the S-curve by the thirds rule (acceleration phase T/3, made of jerk, plateau and jerk
  segments of T/9 each: ``v_max = 1.5 D/T``, ``a_max = 6.75 D/T^2``, ``j_max = 60.75 D/T^3``);
- the tuned S-curve: the jerk segments last a whole number k of damped periods of the
  dominant residual mode, ``t_j = k 2 pi / omega_d``, so that each constant-jerk segment, a
  moving average of the jerk over ``t_j``, leaves that mode (nearly) at rest; k is the largest
  that fits two jerk segments into an acceleration phase of T/3 (at least 1, the phase then
  ``2 t_j``). Limits follow from the times: ``v = D / (T - T_a)``, ``a = v / (T_a - t_j)``,
  ``j = a / t_j``.

Each base is also shaped with ZV, ZVD and EI on the dominant mode and with ZVD on the two
dominant modes in turn ("2-mode"), each on a base shortened by the shapers' last impulse time,
so that the shaped move still ends at T_move (docs/programs.md for the shapers). The dominant
modes come from :mod:`feeddrive_mj.design.modal`.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from feeddrive_mj.checks import ScenarioError
from feeddrive_mj.inputs.scenario import Scenario, scenario_from_dict
from feeddrive_mj.motion import MotionProgram, program
from feeddrive_mj.motion.shaper import delay, parse_shapers


@dataclass(frozen=True)
class Mode:
    """A mode a program is tuned to: its number at s_end, frequency and damping ratio."""

    number: int
    frequency: float  # undamped natural frequency [rad/time]
    damping_ratio: float  # [-]

    @property
    def damped_period(self) -> float:
        """``2 pi / (omega sqrt(1 - zeta^2))`` [time]."""
        return 2.0 * math.pi / (self.frequency * math.sqrt(1.0 - self.damping_ratio**2))

    def label(self) -> str:
        """E.g. ``mode 2 (2.141 rad/time)``."""
        return f"mode {self.number} ({self.frequency:.4g} rad/time)"


@dataclass(frozen=True)
class Candidate:
    """One candidate program.

    Attributes
    ----------
    name : str
        ``<base>`` or ``<base>+<shaper>``, e.g. ``polynomial-7+2-mode``.
    base, shaper : str
        The base's name (:data:`BASES`, or ``given``) and the shaper (``none`` or of
        :data:`feeddrive_mj.design.settings.SHAPERS`).
    motion : dict
        The ``[motion]`` table (shapers resolved: frequency and damping ratio).
    paper : bool
        One of the paper's programs, unshaped.
    given : bool
        The scenario's own program (the design's baseline).
    description : str
        One line for the report.
    """

    name: str
    base: str
    shaper: str
    motion: dict[str, Any] = field(compare=False)
    paper: bool = False
    given: bool = False
    description: str = ""

    def program(self) -> MotionProgram:
        """The built program (validated as a scenario file's ``[motion]`` is)."""
        keys = dict(self.motion)
        profile = keys.pop("profile")
        return program(profile, keys.pop("s_start", None), keys.pop("s_end", None), **keys)

    def scenario(self, template: Scenario, simulation: Mapping[str, float], **sections) -> Scenario:
        """The template's machine running this program, with the given ``[simulation]`` table,
        named after the candidate; ``sections`` update single keys (e.g. ``machine={"mu": 0}``)."""
        return replace_sections(
            template,
            motion=dict(self.motion),
            simulation=dict(simulation),
            name=self.name,
            **sections,
        )


def replace_sections(
    template: Scenario,
    motion: Mapping[str, Any] | None = None,
    simulation: Mapping[str, Any] | None = None,
    name: str | None = None,
    **updates: Mapping[str, Any],
) -> Scenario:
    """A validated copy of ``template`` with its ``[motion]`` and ``[simulation]`` tables
    replaced whole and the tables of ``updates`` (``machine``, ``cutting``) updated key by key.
    """
    data = template.to_dict()
    if motion is not None:
        data["motion"] = dict(motion)
    if simulation is not None:
        data["simulation"] = dict(simulation)
    if name is not None:
        data["name"] = name
    for section, table in updates.items():
        data[section] = {**data[section], **table}
    return scenario_from_dict(data)


#: The profiles of the paper's three programs.
PAPER_PROFILES = ("cycloidal", "constant-acceleration", "asymmetric-cycloidal")

#: base builder: (D, T, tuning) -> the family's own [motion] keys, or None where it cannot
#: take that time.
Builder = Callable[[float, float, Sequence[Mode]], dict[str, Any] | None]


def _duration(profile: str, **keys: Any) -> Builder:
    return lambda D, T, modes: {"profile": profile, **keys, "duration": T}


def _trapezoidal(D: float, T: float, modes: Sequence[Mode]) -> dict[str, Any]:
    return {"profile": "trapezoidal", "v_max": 1.5 * D / T, "a_max": 4.5 * D / T**2}


def s_curve_limits(D: float, T: float, t_j: float, T_a: float) -> dict[str, Any] | None:
    """S-curve limits for a move over D in T with jerk segments ``t_j`` and an acceleration
    phase ``T_a`` (``2 t_j <= T_a <= T / 2``), or None if the times do not fit."""
    if not (t_j > 0.0 and 2.0 * t_j <= T_a * (1 + 1e-12) and T_a <= T / 2.0):
        return None
    v = D / (T - T_a)
    a = v / (T_a - t_j)
    return {"profile": "s-curve", "v_max": v, "a_max": a, "j_max": a / t_j}


def _s_curve(D: float, T: float, modes: Sequence[Mode]) -> dict[str, Any] | None:
    return s_curve_limits(D, T, T / 9.0, T / 3.0)


def _s_curve_tuned(D: float, T: float, modes: Sequence[Mode]) -> dict[str, Any] | None:
    period = modes[0].damped_period
    k = max(1, math.floor(T / 3.0 / (2.0 * period)))
    t_j = k * period
    return s_curve_limits(D, T, t_j, max(T / 3.0, 2.0 * t_j))


#: Base programs: name -> (one of the paper's?, builder, description).
BASES: dict[str, tuple[bool, Builder, str]] = {
    "cycloidal": (True, _duration("cycloidal"), "the paper's cycloid (eq 29)"),
    "constant-acceleration": (
        True,
        _duration("constant-acceleration"),
        "the paper's constant acceleration (Fig. 5)",
    ),
    "asymmetric-r0.25": (
        True,
        _duration("asymmetric-cycloidal", peak_fraction=0.25),
        "the paper's asymmetric cycloid, peak at 0.25 T (Fig. 10, type 2)",
    ),
    "asymmetric-r0.75": (
        True,
        _duration("asymmetric-cycloidal", peak_fraction=0.75),
        "the paper's asymmetric cycloid, peak at 0.75 T (Fig. 10, type 3)",
    ),
    "polynomial-5": (False, _duration("polynomial", order=5), "polynomial of order 5"),
    "polynomial-7": (False, _duration("polynomial", order=7), "polynomial of order 7"),
    "trapezoidal": (False, _trapezoidal, "trapezoid, thirds rule"),
    "s-curve": (False, _s_curve, "S-curve, thirds rule"),
    "s-curve-tuned": (
        False,
        _s_curve_tuned,
        "S-curve, jerk time whole periods of the dominant mode",
    ),
}


def shaper_tables(shaper: str, modes: Sequence[Mode]) -> list[dict[str, Any]]:
    """The ``[[motion.shaper]]`` tables of a shaper name, tuned to the dominant modes."""
    if shaper == "none":
        return []
    if shaper == "2-mode":
        if len(modes) < 2:
            raise ScenarioError("design: a two-mode shaper needs two modes of the machine")
        return [_table("ZVD", modes[0]), _table("ZVD", modes[1])]
    return [_table(shaper, modes[0])]


def _table(kind: str, mode: Mode) -> dict[str, Any]:
    return {"type": kind, "frequency": mode.frequency, "damping_ratio": mode.damping_ratio}


def shaper_delay(tables: Sequence[Mapping[str, Any]]) -> float:
    """The time the shapers add: their combined last impulse time [time]."""
    return delay(parse_shapers(list(tables))) if tables else 0.0


def _shaper_text(shaper: str, modes: Sequence[Mode]) -> str:
    if shaper == "none":
        return ""
    if shaper == "2-mode":
        return f", shaped with ZVD on {modes[0].label()} then ZVD on {modes[1].label()}"
    return f", shaped with {shaper} on {modes[0].label()}"


#: Floating-point steps tried, each way, to make a built move end exactly at its time.
EXACT_TRIES = 64


def motion_for(
    base: str,
    s_start: float,
    s_end: float,
    T: float,
    modes: Sequence[Mode],
    tables: Sequence[Mapping[str, Any]] = (),
) -> dict[str, Any] | None:
    """The ``[motion]`` table of a base, shaped with ``tables``, that ends at ``T`` exactly.

    The base is built for ``T`` minus the shapers' delay; rounding can then leave the move's
    end an ulp or two off ``T`` (a sum of segment times), and an end an ulp past an output
    sample would put that sample on the moving side of the stop. So the base's ``duration``
    (or, for the limit-given families, ``v_max``) is moved by single floating-point steps
    until the built move ends at ``T`` itself. None where the base cannot take the time.
    """
    remaining = T - shaper_delay(tables)
    if not remaining > 0.0:  # the shapers alone take the whole move time (a short move)
        return None
    keys = BASES[base][1](abs(s_end - s_start), remaining, modes)
    if keys is None:
        return None
    motion = {"profile": keys.pop("profile"), "s_start": s_start, "s_end": s_end, **keys}
    if tables:
        motion["shaper"] = [dict(t) for t in tables]
    return exact_end(motion, T)


def _end(motion: Mapping[str, Any]) -> float:
    keys = dict(motion)
    profile = keys.pop("profile")
    return program(profile, keys.pop("s_start"), keys.pop("s_end"), **keys).duration


def exact_end(motion: dict[str, Any], T: float) -> dict[str, Any]:
    """``motion`` with its ``duration`` (or ``v_max``) moved by the fewest floating-point steps
    that make the move end at ``T`` exactly (unchanged if none within :data:`EXACT_TRIES`)."""
    key = "duration" if "duration" in motion else "v_max"
    x0 = motion[key]
    for k in range(EXACT_TRIES):
        for towards in (math.inf, -math.inf):
            x = x0
            for _ in range(k):
                x = math.nextafter(x, towards)
            trial = {**motion, key: x}
            if _end(trial) == T:
                return trial
    return motion


def build(
    s_start: float,
    s_end: float,
    T: float,
    modes: Sequence[Mode],
    bases: Sequence[str] | None = None,
    shapers: Sequence[str] = (),
) -> list[Candidate]:
    """Every base (or those named) unshaped and with each shaper, all ending at ``T``.

    ``modes``: the dominant modes, largest share first (one is enough without "2-mode").
    A base that cannot take the time it is given (a tuned S-curve whose jerk time exceeds
    T / 4; a shaped base when the shapers' delay is the whole move time) is left out.
    """
    names = list(BASES) if bases is None else list(bases)
    unknown = [n for n in names if n not in BASES]
    if unknown:
        raise ScenarioError(f"design: unknown base {unknown[0]!r}; choose from {', '.join(BASES)}")
    out = []
    for name in names:
        paper, _, text = BASES[name]
        for shaper in ("none", *shapers):
            motion = motion_for(name, s_start, s_end, T, modes, shaper_tables(shaper, modes))
            if motion is None:
                continue
            out.append(
                Candidate(
                    name=name if shaper == "none" else f"{name}+{shaper}",
                    base=name,
                    shaper=shaper,
                    motion=motion,
                    paper=paper and shaper == "none",
                    description=text + _shaper_text(shaper, modes),
                )
            )
    return out


def with_given(candidates: list[Candidate], scenario: Scenario) -> list[Candidate]:
    """The candidates with the scenario's own program marked (or added first) as ``given``."""
    given = scenario.motion.to_dict()
    out = []
    found = False
    for c in candidates:
        if not found and c.motion == given:
            c = Candidate(c.name, c.base, c.shaper, c.motion, c.paper, True, c.description)
            found = True
        out.append(c)
    if not found:
        # one of the paper's programs (another time or peak fraction) still counts as one
        paper = scenario.motion.profile in PAPER_PROFILES and not scenario.motion.shapers
        text = "the scenario's program"
        out.insert(0, Candidate("given", "given", "none", given, paper, True, text))
    return out


def retarget(candidate: Candidate, s_end: float) -> Candidate | None:
    """The given program moved to end at ``s_end`` (None for a program whose travel comes from
    its own data, a table of samples)."""
    motion = dict(candidate.motion)
    if "s_end" not in motion:
        return None
    motion["s_end"] = s_end
    return Candidate(
        candidate.name,
        candidate.base,
        candidate.shaper,
        motion,
        candidate.paper,
        candidate.given,
        candidate.description,
    )
