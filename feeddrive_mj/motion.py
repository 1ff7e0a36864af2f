"""Motion programs: the prescribed travel s(t) of the table along the base.

Engine-neutral input shared by both engines (imports numpy only).

Every program moves the table from ``s_start`` to ``s_end`` in ``duration`` and then holds it
at ``s_end``. It is made of *pieces*: time intervals on which s, V = s' and a = s'' are each one
closed-form analytic expression. The piece boundaries are the program's breakpoints, where the
acceleration (or the jerk) jumps or the program ends. Integrators step exactly onto every
breakpoint, and evaluate a piece's formula only on that piece (:meth:`MotionProgram.evaluate` with
``piece=``), so that no step straddles a discontinuity.

The programs (conventions.md, "Motion programs"; ``D = |s_end - s_start|``, direction
``sigma = sign(s_end - s_start)``, all travel ``D = v_max T / 2``):

- ``cycloidal`` (paper eq 29): ``V = sigma (v_max / 2)(1 - cos(2 pi t / T))``.
- ``constant-acceleration`` (Fig. 5, "type 1" of that figure): ``a = +-2 v_max / T``, switching
  sign at ``T/2``; triangular velocity with the same peak time as the cycloid.
- ``asymmetric-cycloidal`` (Fig. 10): a half-cosine rise to ``v_max`` over ``r T`` and a
  half-cosine fall to rest over ``(1 - r) T``; ``r = 0.5`` is the cycloid.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

PROFILES = ("cycloidal", "constant-acceleration", "asymmetric-cycloidal")


@dataclass(frozen=True)
class Piece:
    """One analytic piece of a program on ``[t0, t1]`` (``t1 = inf`` for the final hold)."""

    t0: float
    t1: float
    kind: str  # "cycloid", "cyc-rise", "cyc-fall", "const-acc" or "hold"
    s0: float  # position at t0 [length]
    v_peak: float  # v_max for the cosine pieces, unused otherwise [length/time]
    acc: float  # constant acceleration for "const-acc" (signed) [length/time^2]
    v0: float  # velocity at t0 for "const-acc" [length/time]
    span: float  # cosine half-period for cyc-rise / cyc-fall (the rise or fall time) [time]


@dataclass(frozen=True)
class MotionProgram:
    """A prescribed travel s(t) made of analytic pieces.

    Parameters
    ----------
    profile : str
        One of :data:`PROFILES`.
    s_start, s_end : float
        Start and end position of the table's left end A along the base, from D [length].
    duration : float
        Travel time T [time].
    peak_fraction : float
        r, the fraction of T at which the speed peaks (0.5 for symmetric programs) [-].
    """

    profile: str
    s_start: float
    s_end: float
    duration: float
    peak_fraction: float = 0.5

    def __post_init__(self) -> None:
        if self.profile not in PROFILES:
            raise ValueError(
                f"motion.profile: {self.profile!r} is not one of {', '.join(PROFILES)}"
            )
        if not (math.isfinite(self.duration) and self.duration > 0):
            raise ValueError(f"motion.duration: must be a finite number > 0, got {self.duration}")
        if not 0.0 < self.peak_fraction < 1.0:
            raise ValueError(f"motion.peak_fraction: must lie in (0, 1), got {self.peak_fraction}")
        if self.s_end == self.s_start:
            raise ValueError("motion.s_end: must differ from motion.s_start")

    # ------------------------------------------------------------------ derived quantities
    @property
    def travel(self) -> float:
        """Travel distance ``|s_end - s_start|`` [length]."""
        return abs(self.s_end - self.s_start)

    @property
    def direction(self) -> float:
        """+1 for travel to the right (increasing s), -1 to the left [-]."""
        return 1.0 if self.s_end > self.s_start else -1.0

    @property
    def v_max(self) -> float:
        """Peak speed ``2 D / T`` (same for every profile) [length/time]."""
        return 2.0 * self.travel / self.duration

    @functools.cached_property
    def pieces(self) -> tuple[Piece, ...]:
        """The analytic pieces, in time order; the last one is the hold after the stop."""
        return _build_pieces(self)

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
            a_left = _eval_piece(left, left.t1, self.direction)[2]
            a_right = _eval_piece(right, right.t0, self.direction)[2]
            if abs(a_left - a_right) > 1e-12 * max(1.0, abs(a_left), abs(a_right)):
                out.append(left.t1)
        return tuple(out)

    def piece_index(self, t: float, side: str = "right") -> int:
        """Index of the piece that holds time ``t``.

        At a breakpoint, ``side="right"`` picks the piece that starts there and ``side="left"``
        the one that ends there. Times before 0 belong to the first piece.
        """
        pieces = self.pieces
        for i, p in enumerate(pieces):
            if side == "right" and t < p.t1:
                return i
            if side == "left" and t <= p.t1:
                return i
        return len(pieces) - 1

    def evaluate(self, t: float | np.ndarray, piece: int | None = None):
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
        sigma = self.direction
        if piece is not None:
            return _eval_piece(pieces[piece], t, sigma)
        if np.ndim(t) == 0:
            return _eval_piece(pieces[self.piece_index(float(t))], float(t), sigma)
        t = np.asarray(t, dtype=float)
        s = np.empty_like(t)
        v = np.empty_like(t)
        a = np.empty_like(t)
        edges = np.array([p.t1 for p in pieces[:-1]])
        idx = np.searchsorted(edges, t, side="right")
        for i, p in enumerate(pieces):
            mask = idx == i
            if mask.any():
                s[mask], v[mask], a[mask] = _eval_piece(p, t[mask], sigma)
        return s, v, a

    def sliding_sign(self, piece: int) -> float:
        """sgn(V) on the open interior of a piece: the direction while moving, 0 when held."""
        return 0.0 if self.pieces[piece].kind == "hold" else self.direction

    def sliding_sign_at(self, t: float | np.ndarray) -> float | np.ndarray:
        """sgn(V(t)) with sgn(0) = 0 (conventions.md): 0 at t <= 0 and t >= T."""
        t_arr = np.asarray(t, dtype=float)
        out = np.where((t_arr > 0.0) & (t_arr < self.duration), self.direction, 0.0)
        return float(out) if np.ndim(t) == 0 else out


def _build_pieces(p: MotionProgram) -> tuple[Piece, ...]:
    T, vmax, sig = p.duration, p.v_max, p.direction
    s0 = p.s_start
    if p.profile == "cycloidal":
        pieces = [Piece(0.0, T, "cycloid", s0, vmax, 0.0, 0.0, T)]
    elif p.profile == "constant-acceleration":
        acc = 2.0 * vmax / T  # reach v_max at T/2 [length/time^2]
        s_mid = s0 + sig * 0.5 * acc * (T / 2) ** 2
        pieces = [
            Piece(0.0, T / 2, "const-acc", s0, vmax, sig * acc, 0.0, T / 2),
            Piece(T / 2, T, "const-acc", s_mid, vmax, -sig * acc, sig * vmax, T / 2),
        ]
    else:  # asymmetric-cycloidal
        t_r = p.peak_fraction * T
        s_mid = s0 + sig * vmax * t_r / 2.0  # area under the half-cosine rise
        pieces = [
            Piece(0.0, t_r, "cyc-rise", s0, vmax, 0.0, 0.0, t_r),
            Piece(t_r, T, "cyc-fall", s_mid, vmax, 0.0, sig * vmax, T - t_r),
        ]
    pieces.append(Piece(T, math.inf, "hold", p.s_end, 0.0, 0.0, 0.0, 0.0))
    return tuple(pieces)


def _eval_piece(p: Piece, t, sig: float):
    """Closed-form (s, V, a) of one piece; ``t`` may be a float or an array."""
    tau = np.asarray(t, dtype=float) - p.t0
    scalar = np.ndim(t) == 0
    if p.kind == "cycloid":
        w = 2.0 * math.pi / p.span
        s = p.s0 + sig * 0.5 * p.v_peak * (tau - np.sin(w * tau) / w)
        v = sig * 0.5 * p.v_peak * (1.0 - np.cos(w * tau))
        a = sig * 0.5 * p.v_peak * w * np.sin(w * tau)
    elif p.kind == "cyc-rise":
        w = math.pi / p.span
        s = p.s0 + sig * 0.5 * p.v_peak * (tau - np.sin(w * tau) / w)
        v = sig * 0.5 * p.v_peak * (1.0 - np.cos(w * tau))
        a = sig * 0.5 * p.v_peak * w * np.sin(w * tau)
    elif p.kind == "cyc-fall":
        w = math.pi / p.span
        s = p.s0 + sig * 0.5 * p.v_peak * (tau + np.sin(w * tau) / w)
        v = sig * 0.5 * p.v_peak * (1.0 + np.cos(w * tau))
        a = -sig * 0.5 * p.v_peak * w * np.sin(w * tau)
    elif p.kind == "const-acc":
        s = p.s0 + p.v0 * tau + 0.5 * p.acc * tau**2
        v = p.v0 + p.acc * tau
        a = p.acc + 0.0 * tau
    else:  # hold
        s = p.s0 + 0.0 * tau
        v = 0.0 * tau
        a = 0.0 * tau
    if scalar:
        return float(s), float(v), float(a)
    return s, v, a
