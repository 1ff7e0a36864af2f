"""Input shapers: impulse sequences that cancel a mode's residual vibration.

A shaper is a sequence of impulses ``A_i`` at times ``t_i`` (``sum A_i = 1``, ``t_1 = 0``);
the shaped program is the base program convolved with it (:mod:`feeddrive_mj.motion.shaped`).
With ``K = exp(-zeta pi / sqrt(1 - zeta^2))`` and ``T_d = 2 pi / (omega sqrt(1 - zeta^2))``:

====  =========================================  ==================================
type  amplitudes (before normalising to sum 1)   times
====  =========================================  ==================================
ZV    1, K                                       0, T_d/2
ZVD   1, 2K, K^2                                 0, T_d/2, T_d
ZVDD  1, 3K, 3K^2, K^3                           0, T_d/2, T_d, 3T_d/2
EI    (1+V)/4, (1-V)/2, (1+V)/4  (zeta = 0)      0, T_d/2, T_d
====  =========================================  ==================================

EI with damping is the extra-insensitive design of Singhose, Seering and Singer: residual
vibration ``V`` (the tolerance) at the design frequency, zero at one frequency below and one
above, the last impulse at ``T_d``; solved here with SciPy from the published curve fit
(docs/programs.md). :func:`residual_vibration` is the textbook measure of a shaper's
robustness. Engine-neutral (numpy, scipy).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from feeddrive_mj.checks import ScenarioError, number

TYPES = ("ZV", "ZVD", "ZVDD", "EI")
KEYS = frozenset({"type", "frequency", "mode", "damping_ratio", "tolerance"})
#: EI's tolerance V by default (the fraction of unshaped vibration allowed) [-].
DEFAULT_TOLERANCE = 0.05
#: The range in which the damped EI design is solved and verified (docs/programs.md).
EI_MAX_DAMPING = 0.3
EI_MAX_TOLERANCE = 0.15


@dataclass(frozen=True)
class ShaperSpec:
    """One ``[motion.shaper]`` table, validated.

    Parameters
    ----------
    type : str
        One of :data:`TYPES`.
    frequency : float or None
        Undamped natural frequency of the mode to cancel [rad/time]; None while ``mode`` is not
        yet resolved (a scenario resolves it when it is built, with its modal provider).
    damping_ratio : float or None
        Its damping ratio [-]; None: 0 with ``frequency``, the mode's own with ``mode``.
    tolerance : float or None
        EI only: the vibration V allowed at the design frequency [-] (default 0.05).
    mode : int or None
        The N-th linear mode at s_end (by frequency, from 1) that the frequency comes from.
    """

    type: str
    frequency: float | None = None
    damping_ratio: float | None = None
    tolerance: float | None = None
    mode: int | None = None

    @property
    def resolved(self) -> bool:
        """Whether the frequency is known (given, or filled in from ``mode``)."""
        return self.frequency is not None

    def to_dict(self) -> dict[str, Any]:
        """The table as a scenario file has it: resolved values, never both frequency and mode
        (a resolved mode is recorded by its frequency and damping ratio)."""
        out: dict[str, Any] = {"type": self.type}
        if self.frequency is not None:
            out["frequency"] = self.frequency
        else:
            out["mode"] = self.mode
        if self.damping_ratio is not None:
            out["damping_ratio"] = self.damping_ratio
        if self.tolerance is not None:
            out["tolerance"] = self.tolerance
        return out


# ---------------------------------------------------------------------------------------------
# Reading
# ---------------------------------------------------------------------------------------------


def parse_shapers(value: Any) -> tuple[ShaperSpec, ...]:
    """``[motion.shaper]`` (one table) or ``[[motion.shaper]]`` (a list, applied in turn)."""
    if isinstance(value, Mapping):
        return (parse_shaper(value, "motion.shaper"),)
    if isinstance(value, list) and value and all(isinstance(v, Mapping) for v in value):
        return tuple(parse_shaper(v, f"motion.shaper[{i + 1}]") for i, v in enumerate(value))
    raise ScenarioError(
        f"motion.shaper: must be a table [motion.shaper] or tables [[motion.shaper]], got {value!r}"
    )


def parse_shaper(table: Mapping[str, Any], where: str = "motion.shaper") -> ShaperSpec:
    """One shaper table, checked (one-line errors naming ``where.key``)."""
    unknown = sorted(set(table) - KEYS)
    if unknown:
        raise ScenarioError(
            f"{where}.{unknown[0]}: unknown key; allowed keys are {', '.join(sorted(KEYS))}"
        )
    kind = table.get("type")
    if kind not in TYPES:
        raise ScenarioError(f"{where}.type: must be one of {', '.join(TYPES)}, got {kind!r}")
    if "frequency" in table and "mode" in table:
        raise ScenarioError(f"{where}.mode: give {where}.frequency or {where}.mode, not both")
    if "frequency" not in table and "mode" not in table:
        raise ScenarioError(f"{where}.frequency: missing; give frequency [rad/time] or mode = N")
    frequency = mode = None
    if "frequency" in table:
        frequency = number(f"{where}.frequency", table["frequency"], "pos")
    else:
        mode = table["mode"]
        if isinstance(mode, bool) or not isinstance(mode, int) or mode < 1:
            raise ScenarioError(f"{where}.mode: must be an integer >= 1, got {mode!r}")
    zeta = None
    if "damping_ratio" in table:
        zeta = check_damping(
            where, kind, number(f"{where}.damping_ratio", table["damping_ratio"], "nonneg")
        )
    tol = None
    if "tolerance" in table:
        if kind != "EI":
            raise ScenarioError(f"{where}.tolerance: only EI takes a tolerance, not {kind}")
        tol = number(f"{where}.tolerance", table["tolerance"], "pos")
        if tol > EI_MAX_TOLERANCE:
            raise ScenarioError(
                f"{where}.tolerance: must lie in (0, {EI_MAX_TOLERANCE:g}], got {tol:g}"
            )
    return ShaperSpec(kind, frequency, zeta, tol, mode)


def check_damping(where: str, kind: str, zeta: float) -> float:
    """A damping ratio in [0, 1) (EI: [0, 0.3]) at which the shaper's impulses do not
    degenerate (:data:`MIN_IMPULSE_WEIGHT`), or a one-line error naming the key."""
    if not 0.0 <= zeta < 1.0:
        raise ScenarioError(f"{where}.damping_ratio: must lie in [0, 1), got {zeta:g}")
    if kind == "EI" and zeta > EI_MAX_DAMPING:
        raise ScenarioError(
            f"{where}.damping_ratio: EI is designed for 0 <= damping_ratio <= "
            f"{EI_MAX_DAMPING:g}, got {zeta:g}"
        )
    order = _ORDER.get(kind)
    if order is not None and _weakest(zeta, order) < MIN_IMPULSE_WEIGHT:
        raise ScenarioError(
            f"{where}.damping_ratio: at {zeta:g} the {kind} shaper's last impulse weighs "
            f"{_weakest(zeta, order):.3g} of the whole (less than {MIN_IMPULSE_WEIGHT:g}): it "
            f"would shape nothing and only delay the stop; give damping_ratio <= "
            f"{max_damping(kind):.6g}"
        )
    return zeta


#: The least weight (fraction of the whole) of a shaper's weakest impulse: below it, the
#: impulse changes the program by less than a part in a million but still sets the move's end
#: (a ZV shaper at damping ratio 0.999999 would stretch a move of 80 to 1190.7).
MIN_IMPULSE_WEIGHT = 1e-6
#: The power of K/(1+K) that is the weakest impulse's weight, per type (module docstring).
_ORDER = {"ZV": 1, "ZVD": 2, "ZVDD": 3}


def _weakest(zeta: float, order: int) -> float:
    """The weight of the last impulse of a ZV-family shaper of ``order`` at ``zeta``."""
    K = math.exp(-zeta * math.pi / math.sqrt(1.0 - zeta * zeta))
    return (K / (1.0 + K)) ** order


def max_damping(kind: str) -> float:
    """The largest damping ratio at which ``kind``'s weakest impulse keeps
    :data:`MIN_IMPULSE_WEIGHT` (EI: :data:`EI_MAX_DAMPING`)."""
    if kind not in _ORDER:
        return EI_MAX_DAMPING
    r = MIN_IMPULSE_WEIGHT ** (1.0 / _ORDER[kind])
    log_k = -math.log(r / (1.0 - r))
    return log_k / math.hypot(math.pi, log_k) * (1.0 - 1e-12)


def with_modes(
    specs: Sequence[ShaperSpec], modes: Sequence[Mapping[str, float]]
) -> tuple[ShaperSpec, ...]:
    """The specs with each ``mode = N`` filled in from ``modes`` (sorted by frequency): its
    frequency and, unless given, its damping ratio. The mode number stays as a record."""
    out = []
    for i, spec in enumerate(specs):
        if spec.resolved:
            out.append(spec)
            continue
        where = "motion.shaper" if len(specs) == 1 else f"motion.shaper[{i + 1}]"
        if spec.mode > len(modes):
            raise ScenarioError(
                f"{where}.mode: the machine has {len(modes)} oscillatory modes at s_end, "
                f"got mode = {spec.mode}"
            )
        m = modes[spec.mode - 1]
        zeta = spec.damping_ratio
        if zeta is None:
            zeta = check_damping(where, spec.type, float(m["damping_ratio"]))
        out.append(ShaperSpec(spec.type, float(m["frequency"]), zeta, spec.tolerance, spec.mode))
    return tuple(out)


# ---------------------------------------------------------------------------------------------
# Designs
# ---------------------------------------------------------------------------------------------


def impulses(spec: ShaperSpec) -> tuple[np.ndarray, np.ndarray]:
    """``(A, t)``: the amplitudes (sum 1) and times [time] of one resolved shaper."""
    if spec.frequency is None:
        raise ScenarioError(_UNRESOLVED)
    zeta = spec.damping_ratio or 0.0
    q = math.sqrt(1.0 - zeta * zeta)
    K = math.exp(-zeta * math.pi / q)
    T_d = 2.0 * math.pi / (spec.frequency * q)
    if spec.type == "ZV":
        A, x = [1.0, K], [0.0, 0.5]
    elif spec.type == "ZVD":
        A, x = [1.0, 2.0 * K, K * K], [0.0, 0.5, 1.0]
    elif spec.type == "ZVDD":
        A, x = [1.0, 3.0 * K, 3.0 * K * K, K**3], [0.0, 0.5, 1.0, 1.5]
    else:
        V = DEFAULT_TOLERANCE if spec.tolerance is None else spec.tolerance
        A, x = ei_design(zeta, V)
    amp = np.asarray(A, dtype=float)
    return amp / math.fsum(amp), np.asarray(x, dtype=float) * T_d


def ei_fit(zeta: float, V: float) -> tuple[list[float], list[float]]:
    """The published curve fit of the damped EI shaper: amplitudes and times / T_d (Singhose,
    Porter, Tuttle and Singer, 1997; docs/programs.md)."""
    A1 = (
        0.24968 + 0.24961 * V + 0.80008 * zeta + 1.23328 * V * zeta
        + 0.49599 * zeta**2 + 3.17316 * V * zeta**2
    )  # fmt: skip
    A3 = (
        0.25149 + 0.21474 * V - 0.83249 * zeta + 1.41498 * V * zeta
        + 0.85181 * zeta**2 - 4.90094 * V * zeta**2
    )  # fmt: skip
    t2 = (
        0.49990 + 0.46159 * V * zeta + 4.26169 * V * zeta**2 + 1.75601 * V * zeta**3
        + 8.57843 * V**2 * zeta - 108.644 * V**2 * zeta**2 + 336.989 * V**2 * zeta**3
    )  # fmt: skip
    return [A1, 1.0 - A1 - A3, A3], [0.0, t2, 1.0]


@functools.lru_cache(maxsize=64)
def ei_design(zeta: float, V: float) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """EI amplitudes and times / T_d: the closed form for zeta = 0; otherwise the defining
    equations (V at the design frequency, zero vibration at a frequency below and one above,
    impulses at 0, t_2, T_d) solved with ``scipy.optimize.root`` from the published fit."""
    if zeta == 0.0:
        return ((1.0 + V) / 4.0, (1.0 - V) / 2.0, (1.0 + V) / 4.0), (0.0, 0.5, 1.0)
    from scipy.optimize import root

    q = math.sqrt(1.0 - zeta * zeta)
    T_d = 2.0 * math.pi / q  # design frequency 1: times in units of 1 / omega

    def equations(x: np.ndarray) -> list[float]:
        a1, a2, a3, t2, w_lo, w_hi = x
        A, t = np.array([a1, a2, a3]), np.array([0.0, t2, T_d])
        c_lo, s_lo = _cs(A, t, w_lo, zeta)
        c_hi, s_hi = _cs(A, t, w_hi, zeta)
        return [c_lo, s_lo, c_hi, s_hi, residual_vibration(A, t, 1.0, zeta) - V, a1 + a2 + a3 - 1]

    A0, x0 = ei_fit(zeta, V)
    # the zeros of the undamped design: cos(pi w) = -(1 - V) / (1 + V)
    w0 = math.acos(-(1.0 - V) / (1.0 + V)) / math.pi
    sol = root(equations, [*A0, x0[1] * T_d, w0, 2.0 - w0], method="hybr", tol=1e-14)
    if max(abs(r) for r in equations(sol.x)) > 1e-10 or not 0.0 < sol.x[3] < T_d:
        raise ScenarioError(
            f"motion.shaper.damping_ratio: the EI design did not converge for damping_ratio = "
            f"{zeta:g}, tolerance = {V:g}"
        )
    a1, a2, a3, t2 = (float(v) for v in sol.x[:4])
    return (a1, a2, a3), (0.0, t2 / T_d, 1.0)


def combined(specs: Sequence[ShaperSpec]) -> tuple[np.ndarray, np.ndarray]:
    """The shapers convolved in turn: one impulse sequence ``(A, t)``, times increasing (equal
    times merged)."""
    A, t = np.array([1.0]), np.array([0.0])
    for spec in specs:
        a2, t2 = impulses(spec)
        A = np.outer(A, a2).ravel()
        t = np.add.outer(t, t2).ravel()
    times, inverse = np.unique(t, return_inverse=True)
    amps = np.array([math.fsum(A[inverse == k]) for k in range(times.size)])
    keep = amps != 0.0  # an impulse of no weight shapes nothing and never sets the stop
    return amps[keep], times[keep]


def delay(specs: Sequence[ShaperSpec]) -> float:
    """The time the shapers add to a move: their combined last impulse time [time]."""
    return float(combined(specs)[1][-1]) if specs else 0.0


# ---------------------------------------------------------------------------------------------
# Robustness
# ---------------------------------------------------------------------------------------------


def _cs(A: np.ndarray, t: np.ndarray, omega: float, zeta: float) -> tuple[float, float]:
    wd = omega * math.sqrt(1.0 - zeta * zeta)
    e = np.exp(zeta * omega * (t - t[-1]))  # scaled by exp(-zeta omega t_n): no overflow
    return float(np.sum(A * e * np.cos(wd * t))), float(np.sum(A * e * np.sin(wd * t)))


def residual_vibration(A: Sequence[float], t: Sequence[float], omega: float, zeta: float) -> float:
    """Residual vibration of a mode ``(omega, zeta)`` after the impulse sequence ``(A, t)``,
    relative to one unit impulse (Singer and Seering, 1990)::

        V = exp(-zeta omega t_n) sqrt(C^2 + S^2),
        C = sum A_i exp(zeta omega t_i) cos(omega_d t_i),  S = the same with sin

    For any move convolved with the shaper it is the ratio of the mode's residual amplitude
    after the shaped move to that after the unshaped move, each measured from its own end.
    """
    c, s = _cs(np.asarray(A, dtype=float), np.asarray(t, dtype=float), omega, zeta)
    return math.hypot(c, s)


_UNRESOLVED = (
    "motion.shaper.mode: not resolved yet; resolve the scenario first "
    "(a scenario built with a modal provider, e.g. feeddrive_mj.load_scenario) to take the "
    "mode's frequency"
)
