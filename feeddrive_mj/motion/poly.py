"""Polynomial pieces: s(tau) a polynomial in ``tau = t - t0``, and the helpers that build them.

The polynomial, trapezoidal, S-curve and tabulated programs are made of :class:`PolyPiece`
objects. A piece's acceleration is the polynomial ``s''`` in ``tau``, which is an
:class:`~feeddrive_mj.motion.base.AccelerationSeries` with no waves, evaluated by the same
Horner rule in :meth:`PolyPiece.at`, so that the series and ``at`` agree bit for bit.

Engine-neutral (numpy only).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from feeddrive_mj.motion.base import SVA, AccelerationSeries


def horner(coeffs: Sequence[float], tau: float) -> float:
    """``sum_k coeffs[k] tau^k`` by Horner's rule from the highest power, starting from 0.0 (the
    order of :meth:`AccelerationSeries.at`)."""
    out = 0.0
    for c in reversed(coeffs):
        out = out * tau + c
    return out


def derivative(coeffs: Sequence[float]) -> tuple[float, ...]:
    """Coefficients of the derivative of ``sum_k c_k tau^k`` (``(0.0,)`` for a constant)."""
    return tuple(k * float(coeffs[k]) for k in range(1, len(coeffs))) or (0.0,)


@dataclass(frozen=True)
class PolyPiece:
    """A piece on which the position is a polynomial in ``tau = t - t0``::

        s(tau) = sum_k c_k tau^k,   V = s',   a = s''

    Parameters
    ----------
    t0, t1 : float
        Start and end of the piece [time].
    kind : str
        A label (``"polynomial"``, ``"jerk+"``, ``"cruise"``, ``"spline"``, ...).
    coeffs : tuple of float
        ``c_0, c_1, ...`` [length/time^k].
    """

    t0: float
    t1: float
    kind: str
    coeffs: tuple[float, ...]
    v_coeffs: tuple[float, ...] = field(init=False, repr=False, compare=False)
    a_coeffs: tuple[float, ...] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        c = tuple(float(x) for x in self.coeffs)
        object.__setattr__(self, "coeffs", c)
        object.__setattr__(self, "v_coeffs", derivative(c))
        object.__setattr__(self, "a_coeffs", derivative(self.v_coeffs))

    def acceleration_series(self) -> AccelerationSeries:
        """``s''`` as a series: no waves, the polynomial's second derivative."""
        return AccelerationSeries(self.t0, self.a_coeffs)

    def at(self, t: float) -> tuple[float, float, float]:
        """``(s, V, a)`` at a scalar time (Horner's rule, the order of the series)."""
        tau = t - self.t0
        a = 0.0 + horner(self.a_coeffs, tau)  # "waves (none) + polynomial", as the series sums
        return horner(self.coeffs, tau), horner(self.v_coeffs, tau), a

    def evaluate(self, t: np.ndarray) -> SVA:
        """``(s, V, a)`` on an array of times (the same Horner rule, elementwise)."""
        tau = np.asarray(t, dtype=float) - self.t0
        out = []
        for c in (self.coeffs, self.v_coeffs, self.a_coeffs):
            acc = np.zeros_like(tau)
            for x in reversed(c):
                acc = acc * tau + x
            out.append(acc)
        return out[0], out[1], out[2]


def shifted(coeffs: Sequence[float], d: float) -> tuple[float, ...]:
    """Coefficients of ``p(tau + d)`` in ``tau``, for ``p(x) = sum_k c_k x^k`` (binomial
    re-expansion: ``c'_j = sum_{k >= j} c_k C(k, j) d^(k - j)``)."""
    n = len(coeffs)
    return tuple(
        math.fsum(float(coeffs[k]) * math.comb(k, j) * d ** (k - j) for k in range(j, n))
        for j in range(n)
    )


def jerk_segments(
    t0: float, s0: float, v0: float, a0: float, segments: Sequence[tuple[float, float, str]]
) -> tuple[list[PolyPiece], tuple[float, float, float]]:
    """Pieces of constant jerk, one after another, from the state ``(s0, v0, a0)`` at ``t0``.

    Parameters
    ----------
    t0, s0, v0, a0 : float
        Start time and state [time, length, length/time, length/time^2].
    segments : sequence of (t_end, jerk, kind)
        Each segment's end time (increasing) [time], jerk [length/time^3] and label; a segment
        that ends where it starts is left out.

    Returns
    -------
    pieces, (s, v, a)
        The pieces, and the state at the end of the last one.
    """
    pieces = []
    t, s, v, a = t0, s0, v0, a0
    for t_end, jerk, kind in segments:
        if t_end <= t:
            continue
        piece = PolyPiece(t, t_end, kind, (s, v, a / 2.0, jerk / 6.0))
        pieces.append(piece)
        s, v, a = piece.at(t_end)
        t = t_end
    return pieces, (s, v, a)


def real_roots(polys: Sequence[Sequence[float]]) -> list[list[complex]]:
    """The roots of each polynomial ``sum_k c_k x^k`` (trailing zero coefficients dropped), as
    ``numpy.polynomial.polynomial.polyroots`` finds them (the same scaled companion matrix and
    eigenvalue routine, sorted), the polynomials of one degree solved together: the cost grows
    with the number of polynomials, not faster. A constant has no roots.
    """
    trimmed = []
    for coeffs in polys:
        c = [float(x) for x in coeffs]
        while c and c[-1] == 0.0:
            c.pop()
        trimmed.append(c)
    out: list[list[complex]] = [[] for _ in trimmed]
    by_degree: dict[int, list[int]] = {}
    for i, c in enumerate(trimmed):
        if len(c) >= 2:
            by_degree.setdefault(len(c) - 1, []).append(i)
    for n, rows in by_degree.items():
        c = np.array([trimmed[i] for i in rows])
        if n == 1:
            roots = (-c[:, 0] / c[:, 1])[:, None].astype(complex)
        else:  # polycompanion(c)[::-1, ::-1], as polyroots builds it
            mat = np.zeros((len(rows), n, n))
            mat.reshape(len(rows), -1)[:, n :: n + 1] = 1.0
            mat[:, :, -1] -= c[:, :-1] / c[:, -1:]
            roots = np.linalg.eigvals(mat[:, ::-1, ::-1])
        roots = np.sort(roots, axis=1) if n > 1 else roots
        for r, i in zip(roots.tolist(), rows, strict=True):
            out[i] = r
    return out


def _real_inside(roots: list[complex], lo: float, hi: float) -> list[float]:
    """The real parts of the roots that are real (to 1e-9) and lie in (lo, hi)."""
    return [
        r.real for r in roots if abs(r.imag) <= 1e-9 * max(1.0, abs(r.real)) and lo < r.real < hi
    ]


def velocity_zeros(piece: PolyPiece) -> list[float]:
    """Times strictly inside ``piece`` where its velocity changes sign, sorted
    (:func:`velocity_zeros_many` of one piece)."""
    return velocity_zeros_many([piece])[0]


def velocity_zeros_many(pieces: Sequence[PolyPiece]) -> list[list[float]]:
    """Per piece, the times strictly inside it where its velocity changes sign, sorted.

    A real root of V counts when V has opposite signs just before and just after it (a millionth
    of the piece away) and is there larger than 1e-9 of the piece's speed scale: a root that
    rounding makes of a V that only touches zero (at a program's rest ends) does not count.
    The roots of all pieces are found together (:func:`real_roots`).
    """
    out: list[list[float]] = [[] for _ in pieces]
    for k, (piece, roots) in enumerate(
        zip(pieces, real_roots([p.v_coeffs for p in pieces]), strict=True)
    ):
        length = piece.t1 - piece.t0
        h = 1e-6 * length
        inside = _real_inside(roots, h, length - h)
        if not inside:
            continue
        scale = max(abs(horner(piece.v_coeffs, x)) for x in np.linspace(0.0, length, 9))
        for tau in inside:
            before, after = horner(piece.v_coeffs, tau - h), horner(piece.v_coeffs, tau + h)
            if before * after < 0.0 and min(abs(before), abs(after)) > 1e-9 * scale:
                out[k].append(piece.t0 + tau)
        out[k].sort()
    return out


def split(piece: PolyPiece, times: Sequence[float]) -> list[PolyPiece]:
    """``piece`` cut at ``times`` (inside it, increasing): the same polynomial re-expanded about
    each new start."""
    if not times:
        return [piece]
    edges = [piece.t0, *times, piece.t1]
    return [
        PolyPiece(lo, hi, piece.kind, shifted(piece.coeffs, lo - piece.t0))
        for lo, hi in zip(edges[:-1], edges[1:], strict=True)
    ]


def peak_speed(pieces: Sequence[PolyPiece]) -> float:
    """Largest |V| over polynomial pieces: at their ends or at a zero of the acceleration (the
    zeros of all pieces found together, :func:`real_roots`)."""
    best = 0.0
    for p, roots in zip(pieces, real_roots([p.a_coeffs for p in pieces]), strict=True):
        length = p.t1 - p.t0
        taus = [0.0, length, *_real_inside(roots, 0.0, length)]
        best = max(best, *(abs(horner(p.v_coeffs, tau)) for tau in taus))
    return best


def sign_of(piece: PolyPiece) -> float:
    """sgn(V) inside a piece on which V keeps its sign (from the midpoint) [-]."""
    v = piece.at(0.5 * (piece.t0 + piece.t1))[1]
    return float(np.sign(v))
