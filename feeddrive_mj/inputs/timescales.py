"""The time scales a run must resolve and the loads a program puts on the machine.

Two clocks set the time step (docs/scenario.md, "Numerical defaults"; docs/reliability.md):

- the machine's fastest period ``2 pi / Machine.natural_frequency_bound()``;
- the program's own shortest time scale (:func:`program_scales`), taken from what the program
  does, never from the length of its pieces: the period ``2 pi / w`` of each wave of its
  acceleration series, and ``2 pi / w_rms`` with ``w_rms = sqrt(int j^2 dt / int a^2 dt)`` the
  rms angular frequency of its acceleration over the move (the second spectral moment of
  ``a``: the frequency its acceleration and jerk content have together; a sinusoid's own
  frequency). A cycloid of move time T has the scale T; a half-cosine rise over ``r T`` the
  scale ``2 r T`` (its wave); the paper's programs have 40 or more time units. A short piece
  of a smooth program (a tabulated move's interval between two samples, the piece cut off at
  a zero of V) is not a fast time scale: the engines step onto every breakpoint, so a piece's
  length asks nothing of the step, and a feature as short as a sample interval (the spline's
  turn where the samples' acceleration jumps) weighs by its share of the move. Programs whose
  every piece has an acceleration polynomial of degree 2 or less set no scale: RK4 integrates
  ``s'' = a(t)`` exactly for such an ``a`` (its weights are exact to that degree).

:func:`load_deflection` estimates the static deflection the program's acceleration, gravity
and the cutting force would cause on the machine's springs: the bound on it keeps scenarios
within what the model describes (and within the floating-point range).

Engine-neutral (numpy and the motion protocol only).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from feeddrive_mj.inputs.machine import Machine
from feeddrive_mj.inputs.sections import Cutting, Motion
from feeddrive_mj.motion import AccelerationSeries, MotionProgram

#: Samples per piece (odd, for Simpson's rule) at which its acceleration and jerk are evaluated
#: for their peaks and square integrals (polynomial pieces at the same offsets, many at once).
PIECE_SAMPLES = 257
#: Polynomial pieces evaluated together for their peaks (bounds the arrays to a few megabytes).
PIECE_BATCH = 2048
#: The highest degree of an acceleration polynomial that RK4 integrates exactly (no scale).
EXACT_DEGREE = 2
#: A user's ``simulation.timestep`` takes at least this many steps per program time scale
#: (the default takes ``RK4_STEPS_PER_PERIOD``). RK4's tracking error falls as N^-4: measured
#: 3.4e-6 and 4.2e-6 of the travel at 20 steps per scale (a cycloid, an asymmetric cycloid),
#: below the bound of :mod:`feeddrive_mj.runs.acceptance` (docs/reliability.md).
PROGRAM_MIN_STEPS = 20
#: The largest deflection allowed, as a fraction of L: the estimate of :func:`load_deflection`
#: before a run, the deflections themselves after it. Beyond the base's own length the model
#: (a table on a guideway, springs about an equilibrium) describes nothing.
DEFLECTION_BOUND = 1.0
#: The timing keys of the program families; any other key of a family shapes the program.
TIMING_KEYS = ("duration", "v_max")


@dataclass(frozen=True)
class ProgramScales:
    """The program's shortest time scale, its peaks and the key that sets them.

    Attributes
    ----------
    tau : float
        Shortest time scale of the program [time]: its shortest wave period or
        ``2 pi / w_rms`` (module text); ``inf`` when every piece is integrated exactly
        (constant acceleration, constant jerk).
    a_peak : float
        Peak |acceleration| [length/time^2].
    j_peak : float
        Peak |jerk| inside the pieces (jumps at breakpoints excluded) [length/time^3].
    v_peak : float
        Peak speed [length/time].
    key : str
        The ``motion.*`` key that sets them: a shaping key (``motion.peak_fraction``) when
        the time scale is much shorter than the move, else the timing key.
    """

    tau: float
    a_peak: float
    j_peak: float
    v_peak: float
    key: str


def series_values(series: AccelerationSeries, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Acceleration and jerk of an :class:`AccelerationSeries` at the offsets ``tau``."""
    a = np.zeros_like(tau)
    j = np.zeros_like(tau)
    for A, w, phi in series.waves:
        a += A * np.sin(w * tau + phi)
        j += A * w * np.cos(w * tau + phi)
    if series.poly:
        poly = np.polynomial.Polynomial(series.poly)
        a += poly(tau)
        j += poly.deriv()(tau)
    return a, j


@dataclass(frozen=True)
class PieceContent:
    """What the moving pieces of a program do, piece by piece (the final hold left out).

    Attributes
    ----------
    durations : ndarray
        Each piece's length [time].
    a_peak, j_peak : ndarray
        Each piece's peak |acceleration| and |jerk| [length/time^2, length/time^3].
    a_square, j_square : ndarray
        Each piece's integral of ``a^2`` and of ``j^2`` [length^2/time^3, length^2/time^5].
    exact : ndarray of bool
        Whether RK4 integrates the piece exactly (a polynomial acceleration of degree
        :data:`EXACT_DEGREE` or less, no waves).
    periods : tuple of float
        The period ``2 pi / |w|`` of every wave of every piece [time].
    """

    durations: np.ndarray
    a_peak: np.ndarray
    j_peak: np.ndarray
    a_square: np.ndarray
    j_square: np.ndarray
    exact: np.ndarray
    periods: tuple[float, ...]

    @property
    def rms_frequency(self) -> float:
        """The rms angular frequency of the acceleration, ``sqrt(int j^2 / int a^2)`` over the
        move [rad/time]; 0 when RK4 integrates every piece exactly (or nothing accelerates)."""
        if self.exact.all():
            return 0.0
        a2, j2 = float(np.sum(self.a_square)), float(np.sum(self.j_square))
        return math.sqrt(j2 / a2) if a2 > 0.0 else 0.0

    @property
    def tau(self) -> float:
        """The shortest time scale: a wave period or ``2 pi / rms_frequency`` (module text)."""
        scales = list(self.periods)
        if self.rms_frequency > 0.0:
            scales.append(2.0 * math.pi / self.rms_frequency)
        return min(scales, default=math.inf)


def _simpson(n: int) -> np.ndarray:
    """Simpson's weights on ``n`` (odd) equally spaced points of [0, 1]."""
    w = np.ones(n)
    w[1:-1:2], w[2:-1:2] = 4.0, 2.0
    return w / (3.0 * (n - 1))


def piece_content(program: MotionProgram) -> PieceContent:
    """The peaks, square integrals and wave periods of the moving pieces of ``program``
    (:class:`PieceContent`), from :data:`PIECE_SAMPLES` samples per piece.

    Pieces with waves are sampled one by one; polynomial pieces, which a tabulated move has by
    the tens of thousands, in batches of :data:`PIECE_BATCH` with the same offsets, so that the
    cost grows with the number of pieces and no faster.
    """
    moving = [p for p in program.pieces if math.isfinite(p.t1)]
    n = len(moving)
    durations = np.array([p.t1 - p.t0 for p in moving], dtype=float)
    a_peak, j_peak, a_square, j_square = (np.zeros(n) for _ in range(4))
    exact = np.zeros(n, dtype=bool)
    periods: list[float] = []
    unit, weights = np.linspace(0.0, 1.0, PIECE_SAMPLES), _simpson(PIECE_SAMPLES)

    def store(rows: list[int] | int, a: np.ndarray, j: np.ndarray) -> None:
        a_peak[rows] = np.max(np.abs(a), axis=-1)
        j_peak[rows] = np.max(np.abs(j), axis=-1)
        a_square[rows] = (a * a) @ weights * durations[rows]
        j_square[rows] = (j * j) @ weights * durations[rows]

    polys: list[tuple[int, tuple[float, ...]]] = []
    for i, piece in enumerate(moving):
        series = piece.acceleration_series()
        if not series.waves:
            exact[i] = len(series.poly) <= EXACT_DEGREE + 1
            polys.append((i, series.poly))
            continue
        store(i, *series_values(series, unit * durations[i]))
        periods += [2.0 * math.pi / abs(w) for A, w, _ in series.waves if A != 0.0 and w != 0.0]
    for lo in range(0, len(polys), PIECE_BATCH):
        batch = polys[lo : lo + PIECE_BATCH]
        rows = [i for i, _ in batch]
        degree = max(len(c) for _, c in batch)
        coeffs = np.zeros((len(batch), degree))
        for r, (_, c) in enumerate(batch):
            coeffs[r, : len(c)] = c
        tau = durations[rows, None] * unit[None, :]
        a, j = np.zeros_like(tau), np.zeros_like(tau)
        for k in range(degree - 1, -1, -1):  # Horner's rule for a and its derivative
            j = j * tau + a
            a = a * tau + coeffs[:, k, None]
        store(rows, a, j)
    return PieceContent(durations, a_peak, j_peak, a_square, j_square, exact, tuple(periods))


def program_scales(motion: Motion, program: MotionProgram | None = None) -> ProgramScales:
    """The time scale, peak acceleration and jerk of a validated, resolved motion program
    (``program``: the motion's program, when already built)."""
    program = motion.program() if program is None else program
    content = piece_content(program)
    tau = content.tau
    a_peak = float(np.max(content.a_peak, initial=0.0))
    j_peak = float(np.max(content.j_peak, initial=0.0))
    return ProgramScales(tau, a_peak, j_peak, program.v_max, _program_key(motion, tau))


def _program_key(motion: Motion, tau: float) -> str:
    options = dict(motion.options)
    shaping = [k for k in options if k not in TIMING_KEYS]
    if shaping and tau < motion.T / 4.0:
        return f"motion.{shaping[0]}"
    timing = [k for k in TIMING_KEYS if k in options]
    return f"motion.{timing[0]}" if timing else "motion.profile"


def load_deflection(
    machine: Machine, scales: ProgramScales, cutting: Cutting
) -> tuple[float, str, dict[str, float]]:
    """The deflection estimate [length], the key of its largest load, and the loads.

    The program loads the machine with the table's inertia ``M a``, ``a`` the smaller of its
    peak acceleration and ``2 w v_peak`` (w the machine's frequency bound): a pulse shorter than
    a period acts through its impulse ``M v_peak``, which moves an oscillator of frequency w by
    ``M v_peak w / k``, twice over for the speeding up and the slowing down. Each kind of spring
    carries the loads that reach it, each load whole on one spring of the kind: an interface
    (k1) the inertia, the table's weight ``M g`` and the cutting force; a vertical support (k2)
    all that and the base's weight ``m g``; the horizontal support (k3) the inertia and
    ``f_cx``. The estimate is the largest load sum over stiffness, an upper estimate of the
    deflections (the paper's presets: about 4e-4 L).
    """
    m, cu = machine, cutting
    a = min(scales.a_peak, 2.0 * m.natural_frequency_bound() * scales.v_peak)
    inertia, key = m.M * a, scales.key
    loads = {key: inertia, "machine.g": m.M * m.g, "cutting.f_cx": abs(cu.f_cx),
             "cutting.f_cy": abs(cu.f_cy)}  # fmt: skip
    paths = [
        (m.k1, loads),
        (m.k2, {**loads, "machine.g": (m.M + m.m) * m.g}),
        (m.k3, {key: inertia, "cutting.f_cx": abs(cu.f_cx)}),
    ]
    stiffness, worst = max(paths, key=lambda p: sum(p[1].values()) / p[0])
    return sum(worst.values()) / stiffness, max(worst, key=lambda k: worst[k]), worst
