"""The program protocol: pieces with a closed form, breakpoints, the sliding sign.

A motion program is the prescribed travel s(t) of the table's left end A along the base. It is
made of *pieces*: time intervals on which s, V = s' and a = s'' are each one closed-form
expression. The piece boundaries are the program's breakpoints, where the acceleration (or the
jerk) jumps or the program ends; the last piece is the hold at ``s_end``. Integrators step
exactly onto every breakpoint and evaluate a piece's formula only on that piece
(:meth:`MotionProgram.evaluate` with ``piece=``), so that no step straddles a discontinuity.

Engine-neutral (numpy only). A program family (one module each, e.g.
:mod:`feeddrive_mj.motion.cycloidal`) builds pieces; :mod:`feeddrive_mj.motion.registry` maps
profile names to families.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

#: ``(s, V, a)``: floats for a scalar time, arrays for an array of times.
SVA = tuple[float | np.ndarray, float | np.ndarray, float | np.ndarray]


@dataclass(frozen=True)
class AccelerationSeries:
    """A piece's acceleration as a flat series, the form engines evaluate at every stage.

    With ``tau = t - t0``::

        a(tau) = sum_j A_j sin(w_j tau + phi_j)  +  sum_k c_k tau^k

    evaluated in this order: the waves in order (each ``A * sin(w * tau + phi)``, summed from
    0.0 left to right), then the polynomial by Horner's rule from the highest power, then their
    sum. An engine's native path and its Python definition follow the same order, so they agree
    bit for bit. Every piece kind must provide one (:meth:`ProgramPiece.acceleration_series`).
    """

    t0: float  # origin of tau [time]
    poly: tuple[float, ...]  # c_0, c_1, ... [length/time^(2+k)]
    waves: tuple[tuple[float, float, float], ...] = ()  # (A, w, phi) [length/time^2, rad/time, rad]

    def at(self, t: float) -> float:
        """The acceleration at a scalar time [length/time^2] (the reference evaluation order)."""
        tau = t - self.t0
        wave = 0.0
        for A, w, phi in self.waves:
            wave += A * math.sin(w * tau + phi)
        poly = 0.0
        for c in reversed(self.poly):
            poly = poly * tau + c
        return wave + poly

    def jerk(self, t: np.ndarray) -> np.ndarray:
        """The derivative of the series, ``a'(t)``, on an array of times [length/time^3]."""
        tau = np.asarray(t, dtype=float) - self.t0
        wave = np.zeros_like(tau)
        for A, w, phi in self.waves:
            wave = wave + A * w * np.cos(w * tau + phi)
        poly = np.zeros_like(tau)
        for k in range(len(self.poly) - 1, 0, -1):
            poly = poly * tau + k * self.poly[k]
        return wave + poly


class ProgramPiece(Protocol):
    """One analytic piece on ``[t0, t1]`` (``t1 = inf`` for the final hold)."""

    t0: float
    t1: float

    def acceleration_series(self) -> AccelerationSeries:
        """The acceleration as an :class:`AccelerationSeries` (what engines evaluate)."""
        ...

    def at(self, t: float) -> tuple[float, float, float]:
        """``(s, V, a)`` at a scalar time [length, length/time, length/time^2]."""
        ...

    def evaluate(self, t: np.ndarray) -> SVA:
        """``(s, V, a)`` on an array of times (the same formula as :meth:`at`)."""
        ...


@dataclass(frozen=True)
class Piece:
    """A piece whose acceleration is a sinusoid plus a constant, in ``tau = t - t0``::

        a(tau) = A sin(w tau) + C
        V(tau) = v0 + C tau + (A / w) (1 - cos(w tau))
        s(tau) = s0 + v0 tau + C tau^2 / 2 + (A / w) (tau - sin(w tau) / w)

    (cosine rise or fall: A != 0, C = 0; constant acceleration: A = 0; hold: all zero but s0).
    """

    t0: float  # start of the piece [time]
    t1: float  # end of the piece [time]
    kind: str  # "cycloid", "cyc-rise", "cyc-fall", "const-acc" or "hold"
    s0: float  # position at t0 [length]
    v0: float  # velocity at t0 [length/time]
    A: float  # amplitude of the sinusoidal acceleration [length/time^2]
    w: float  # its angular frequency (1 where A = 0) [rad/time]
    C: float  # constant acceleration [length/time^2]

    def acceleration_series(self) -> AccelerationSeries:
        """``A sin(w tau) + C`` as a series: one wave, a constant."""
        return AccelerationSeries(self.t0, (self.C,), ((self.A, self.w, 0.0),) if self.A else ())

    def at(self, t: float) -> tuple[float, float, float]:
        """``(s, V, a)`` at a scalar time, with ``math`` (fast; same formula as arrays)."""
        tau = t - self.t0
        A, w, C = self.A, self.w, self.C
        swt = math.sin(w * tau)
        return (
            self.s0 + self.v0 * tau + 0.5 * C * tau * tau + (A / w) * (tau - swt / w),
            self.v0 + C * tau + (A / w) * (1.0 - math.cos(w * tau)),
            A * swt + C,
        )

    def evaluate(self, t: np.ndarray) -> SVA:
        """``(s, V, a)`` on an array of times."""
        tau = np.asarray(t, dtype=float) - self.t0
        A, w, C = self.A, self.w, self.C
        swt = np.sin(w * tau)
        s = self.s0 + self.v0 * tau + 0.5 * C * tau * tau + (A / w) * (tau - swt / w)
        v = self.v0 + C * tau + (A / w) * (1.0 - np.cos(w * tau))
        a = A * swt + C
        return s, v, a


def hold(t0: float, s: float) -> Piece:
    """The final piece: the table held at ``s`` from ``t0`` on."""
    return Piece(t0, math.inf, "hold", s, 0.0, 0.0, 1.0, 0.0)


@dataclass(frozen=True)
class MotionProgram:
    """A built motion program: pieces in time order, the last one the hold at ``s_end``.

    Build one with :func:`feeddrive_mj.motion.program` (by profile name) or from a scenario
    (:meth:`feeddrive_mj.inputs.Scenario.program`).

    Parameters
    ----------
    profile : str
        The family's profile name (a key of :data:`feeddrive_mj.motion.PROFILES`).
    s_start, s_end : float
        Start and end position of A along the base, from D [length].
    pieces : tuple of ProgramPiece
        The pieces; ``pieces[i].t1 == pieces[i + 1].t0``, the last ends at infinity.
    signs : tuple of float
        sgn(V) on the open interior of each piece (0 for the hold) [-].
    v_max : float
        Peak speed of the program [length/time].
    options : mapping
        The family's own parameters (e.g. ``peak_fraction``), for the record.
    """

    profile: str
    s_start: float
    s_end: float
    pieces: tuple[ProgramPiece, ...]
    signs: tuple[float, ...]
    v_max: float
    options: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if len(self.signs) != len(self.pieces):
            raise ValueError("MotionProgram: one sliding sign per piece")

    # ------------------------------------------------------------------ derived quantities
    @property
    def duration(self) -> float:
        """Move time T: the start of the final hold [time]."""
        return self.pieces[-1].t0

    @property
    def travel(self) -> float:
        """Travel distance ``|s_end - s_start|`` [length]."""
        return abs(self.s_end - self.s_start)

    @property
    def direction(self) -> float:
        """+1 for travel to the right (increasing s), -1 to the left [-]."""
        return 1.0 if self.s_end > self.s_start else -1.0

    @property
    def peak_fraction(self) -> float | None:
        """The asymmetric cycloid's r, if this program has one [-]."""
        return self.options.get("peak_fraction")

    @property
    def breakpoints(self) -> tuple[float, ...]:
        """Times at which the formula changes (acceleration or jerk jumps), ending with T [time]."""
        return tuple(p.t1 for p in self.pieces[:-1])

    @property
    def acceleration_jumps(self) -> tuple[float, ...]:
        """Breakpoints at which the acceleration itself is discontinuous [time]."""
        out = []
        pieces = self.pieces
        for left, right in zip(pieces[:-1], pieces[1:], strict=True):
            a_left = left.at(left.t1)[2]
            a_right = right.at(right.t0)[2]
            if abs(a_left - a_right) > 1e-12 * max(1.0, abs(a_left), abs(a_right)):
                out.append(left.t1)
        return tuple(out)

    # ------------------------------------------------------------------ piece lookup
    def piece_index(self, t: float, side: str = "right") -> int:
        """Index of the piece that holds time ``t``.

        At a breakpoint, ``side="right"`` picks the piece that starts there and ``side="left"``
        the one that ends there. Times before 0 belong to the first piece.
        """
        return int(self.piece_indices(np.asarray(t, dtype=float), side))

    def piece_indices(self, t: np.ndarray, side: str = "right") -> np.ndarray:
        """:meth:`piece_index` for an array of times (the one definition of the lookup)."""
        if side not in ("left", "right"):
            raise ValueError(f"side: must be 'left' or 'right', got {side!r}")
        return np.searchsorted(self.edges, t, side=side)

    @functools.cached_property
    def edges(self) -> np.ndarray:
        """The breakpoints as an array (read-only), for the piece lookup [time]."""
        out = np.array(self.breakpoints, dtype=float)
        out.setflags(write=False)
        return out

    def evaluate(self, t: float | np.ndarray, piece: int | None = None) -> SVA:
        """Position, velocity and acceleration ``(s, V, a)`` at time(s) ``t``.

        Parameters
        ----------
        t : float or array
            Time [time].
        piece : int, optional
            Evaluate this piece's formula (one-sided limit at its ends). By default each time
            uses the piece that holds it (right-continuous at breakpoints).

        Returns
        -------
        s, V, a : float or array
            [length], [length/time], [length/time^2].
        """
        pieces = self.pieces
        if np.ndim(t) == 0:
            i = self.piece_index(float(t)) if piece is None else piece
            return pieces[i].at(float(t))
        t = np.asarray(t, dtype=float)
        if piece is not None:
            return pieces[piece].evaluate(t)
        s = np.empty_like(t)
        v = np.empty_like(t)
        a = np.empty_like(t)
        # the times grouped by piece (stable: each group in the order given), only the pieces
        # that hold a time visited: the cost grows with len(t) and the pieces, not their product
        idx = self.piece_indices(t).ravel()
        order = np.argsort(idx, kind="stable")
        present, first = np.unique(idx[order], return_index=True)
        ends = [*first[1:].tolist(), idx.size]
        for i, lo, hi in zip(present.tolist(), first.tolist(), ends, strict=True):
            where = np.unravel_index(order[lo:hi], t.shape)
            s[where], v[where], a[where] = pieces[i].evaluate(t[where])
        return s, v, a

    def sliding_sign(self, piece: int) -> float:
        """sgn(V) on the open interior of a piece: the direction while moving, 0 when held."""
        return self.signs[piece]

    def sliding_signs(self, t: np.ndarray) -> np.ndarray:
        """sgn(V) of the piece that holds each time (right-continuous at breakpoints)."""
        return np.asarray(self.signs, dtype=float)[self.piece_indices(t)]

    def sliding_sign_at(self, t: float | np.ndarray) -> float | np.ndarray:
        """sgn(V(t)) with sgn(0) = 0 (docs/conventions.md): 0 at rest, at t <= 0 and t >= T."""
        t_arr = np.asarray(t, dtype=float)
        inside = self.sliding_signs(t_arr)
        out = np.where((t_arr > 0.0) & (t_arr < self.duration), inside, 0.0)
        return float(out) if np.ndim(t) == 0 else out
