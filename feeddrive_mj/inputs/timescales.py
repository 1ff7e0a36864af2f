"""The time scales a run must resolve and the loads a program puts on the machine.

Two clocks set the time step (docs/scenario.md, "Numerical defaults"; docs/reliability.md):

- the machine's fastest period ``2 pi / Machine.natural_frequency_bound()``;
- the program's own shortest time scale (:func:`program_scales`): per moving piece, the
  shortest of its duration, the period ``2 pi / w`` of each wave of its acceleration series
  and ``2 pi a_peak / j_peak`` from its peak acceleration and jerk. A half-cosine rise over
  ``r T`` has the scale ``r T``; the paper's programs have 20 or more time units. A piece whose
  acceleration is a polynomial of degree 2 or less sets no scale: RK4 integrates ``s'' = a(t)``
  exactly for such an ``a`` (its weights are exact to that degree), and the engines step onto
  every breakpoint, so its length does not matter.

:func:`load_deflection` estimates the static deflection the program's acceleration, gravity
and the cutting force would cause on the machine's springs: the bound on it keeps scenarios
within what the model describes (and within the floating-point range).

Engine-neutral (numpy and the motion protocol only).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from feeddrive_mj.inputs.machine import Machine
from feeddrive_mj.inputs.sections import Cutting, Motion
from feeddrive_mj.motion import AccelerationSeries, MotionProgram

#: Samples per piece at which its acceleration and jerk are evaluated for their peaks.
PIECE_SAMPLES = 257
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
        Shortest time scale of the moving pieces [time]; ``inf`` when every piece is
        integrated exactly (constant acceleration).
    a_peak : float
        Peak |acceleration| [length/time^2].
    j_peak : float
        Peak |jerk| inside the pieces (jumps at breakpoints excluded) [length/time^3].
    v_peak : float
        Peak speed [length/time].
    key : str
        The ``motion.*`` key that sets them: a shaping key (``motion.peak_fraction``) when
        the shortest piece is much shorter than the move, else the timing key.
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


def piece_scales(program: MotionProgram) -> list[tuple[float, float, float, float]]:
    """Per moving piece: its duration, time scale, peak |acceleration| and peak |jerk|."""
    out = []
    for piece in program.pieces:
        if not math.isfinite(piece.t1):
            continue  # the final hold
        duration = piece.t1 - piece.t0
        series = piece.acceleration_series()
        a, j = series_values(series, np.linspace(0.0, duration, PIECE_SAMPLES))
        a_i, j_i = float(np.max(np.abs(a))), float(np.max(np.abs(j)))
        if not series.waves and len(series.poly) <= 3:  # integrated exactly: no scale
            out.append((duration, math.inf, a_i, j_i))
            continue
        scales = [duration]
        scales += [2.0 * math.pi / abs(w) for A, w, _ in series.waves if A != 0.0 and w != 0.0]
        if a_i > 0.0 and j_i > 0.0:
            scales.append(2.0 * math.pi * a_i / j_i)
        out.append((duration, min(scales), a_i, j_i))
    return out


def program_scales(motion: Motion) -> ProgramScales:
    """The time scale, peak acceleration and jerk of a validated motion program.

    A shaper given by an unresolved ``mode`` has no frequency yet: the base program's scales
    stand in until :func:`feeddrive_mj.engines.resolve` validates the shaped program again.
    """
    if not motion.resolved:
        motion = dataclasses.replace(motion, shapers=())
    program = motion.program()
    pieces = piece_scales(program)
    tau = min(p[1] for p in pieces)
    a_peak = max(p[2] for p in pieces)
    j_peak = max(p[3] for p in pieces)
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
