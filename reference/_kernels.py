"""The numba kernels of :mod:`feeddrive_reference.compiled` (imported on first use: numba).

``register_jitable`` makes the equations' own functions and the program pieces' own ``at``
methods (:class:`~feeddrive_mj.motion.base.Piece`, :class:`~feeddrive_mj.motion.poly.PolyPiece`,
:class:`~feeddrive_mj.motion.shaped.ShapedPiece` and its
:class:`~feeddrive_mj.motion.base.AccelerationSeries`) callable from compiled code while leaving
them plain Python functions; the kernels add nothing but the first-order form ``(y', y'')``
and the reading of one flat float64 buffer (:mod:`feeddrive_reference.compiled`, "The
buffer"). What numba lacks for those definitions is supplied here, each with Python's meaning:
``reversed`` of a 1-D array, ``math.fsum`` of a list of floats (exactly rounded, as CPython's),
``fix_id in record`` (the record's flag of that fix), and the methods ``at`` of the views
(named tuples) that stand for the pieces. The source key enters each kernel's closure, the one
part of numba's cache key beyond this file (:mod:`feeddrive_reference.compiled`, "Cache").

Imports numpy, numba, the equations, the errata's fix ids and the motion pieces.
"""

from __future__ import annotations

import math
import operator
from collections import namedtuple
from collections.abc import Callable

import numpy as np
from feeddrive_reference.equations import STATE_NAMES, as_printed, corrected, table_solve
from feeddrive_reference.errata import FIX_IDS
from numba import carray, cfunc, njit, types
from numba.extending import overload, overload_method, register_jitable

from feeddrive_mj.motion.base import AccelerationSeries, Piece
from feeddrive_mj.motion.poly import PolyPiece, horner
from feeddrive_mj.motion.shaped import ShapedPiece

#: Piece kinds in the buffer (``buffer[PIECE_AT]``).
KIND_PIECE, KIND_POLY, KIND_SHAPED = 0.0, 1.0, 2.0

#: Number of states (:data:`feeddrive_reference.equations.STATE_NAMES`): the kernels read and
#: write that many, so a model with more states changes this length and the first-order form.
N_STATES = len(STATE_NAMES)

#: Views of the pieces for compiled code: named tuples with the fields the ``at`` methods read.
PieceView = namedtuple("PieceView", "t0 s0 v0 A w C")
PolyView = namedtuple("PolyView", "t0 coeffs v_coeffs a_coeffs")
SeriesView = namedtuple("SeriesView", "t0 poly waves")
ShapedView = namedtuple("ShapedView", "s_start copies series")

for _fn in (table_solve, corrected, as_printed, horner):
    register_jitable(_fn)

#: The Python definitions the views' ``at`` methods compile.
_AT = {
    PieceView: Piece.at,
    PolyView: PolyPiece.at,
    SeriesView: AccelerationSeries.at,
    ShapedView: ShapedPiece.at,
}
for _fn in _AT.values():
    register_jitable(_fn)


@overload_method(types.BaseNamedTuple, "at")
def _view_at(self, t):
    """``view.at(t)``: the ``at`` method of the piece the view stands for (compiled only)."""
    fn = _AT.get(getattr(self, "instance_class", None))
    if fn is None:
        return None
    return lambda self, t: fn(self, t)


@overload(reversed)
def _reversed(seq):
    """``reversed(a)`` of a 1-D array: its elements last to first (compiled code only)."""
    if isinstance(seq, types.Array) and seq.ndim == 1:
        return lambda seq: seq[::-1]
    return None


@overload(math.fsum)
def _fsum(values):
    """``math.fsum`` of a list of floats: the exactly rounded sum, by CPython's algorithm
    (Shewchuk's partials, then their sum with the round-half-even correction); finite values
    only (the pieces' positions and speeds)."""
    if not (isinstance(values, types.List) and isinstance(values.dtype, types.Float)):
        return None

    def impl(values):
        partials = np.empty(len(values) + 1)
        n = 0
        for v in values:
            x = v
            i = 0
            for j in range(n):
                y = partials[j]
                if abs(x) < abs(y):
                    x, y = y, x
                hi = x + y
                lo = y - (hi - x)
                if lo != 0.0:
                    partials[i] = lo
                    i += 1
                x = hi
            n = i
            if x != 0.0:
                partials[n] = x
                n += 1
        hi = 0.0
        if n > 0:
            n -= 1
            hi = partials[n]
            lo = 0.0
            while n > 0:
                x = hi
                n -= 1
                y = partials[n]
                hi = x + y
                lo = y - (hi - x)
                if lo != 0.0:
                    break
            below = partials[n - 1] if n > 0 else 0.0
            if n > 0 and ((lo < 0.0 and below < 0.0) or (lo > 0.0 and below > 0.0)):
                y = lo * 2.0
                x = hi + y
                if y == x - hi:
                    hi = x
        return hi

    return impl


@overload(operator.contains, prefer_literal=True)
def _fix_given(flags, fix_id):
    """``"E2-coriolis" in record`` for a kernel's record (compiled code only): its flag field.

    Only for a record and a string constant that is a fix id; for anything else this overload
    declines (returns None) and numba's own ``in`` applies.
    """
    if (
        isinstance(flags, types.Record)
        and isinstance(fix_id, types.StringLiteral)
        and fix_id.literal_value in FIX_IDS
    ):
        name = f"fix_{FIX_IDS.index(fix_id.literal_value)}"
        return lambda flags, fix_id: flags[name] != 0.0
    return None


@register_jitable
def _piece_view(buf, i):
    """The :class:`PieceView` of the six constants at ``buf[i:i + 6]``."""
    return PieceView(buf[i], buf[i + 1], buf[i + 2], buf[i + 3], buf[i + 4], buf[i + 5])


@register_jitable
def _shaped_view(buf, i):
    """The :class:`ShapedView` encoded from ``buf[i]`` on (module docstring of compiled.py)."""
    s_start = buf[i]
    n_copies = int(buf[i + 1])
    j = i + 2
    copies = [
        (buf[j + 8 * k], buf[j + 8 * k + 1], _piece_view(buf, j + 8 * k + 2))
        for k in range(n_copies)
    ]
    j += 8 * n_copies
    t0 = buf[j]
    n_poly = int(buf[j + 1])
    poly = buf[j + 2 : j + 2 + n_poly]
    j += 2 + n_poly
    n_waves = int(buf[j])
    waves = [(buf[j + 1 + 3 * k], buf[j + 2 + 3 * k], buf[j + 3 + 3 * k]) for k in range(n_waves)]
    return ShapedView(s_start, copies, SeriesView(t0, poly, waves))


@register_jitable
def motion(buf, i, t):
    """``(s, V, a)`` at ``t`` of the piece encoded from ``buf[i]`` on: its own ``at``."""
    kind = buf[i]
    if kind == KIND_PIECE:
        return _piece_view(buf, i + 1).at(t)
    if kind == KIND_POLY:
        n = int(buf[i + 2])
        j = i + 3
        coeffs = buf[j : j + n]
        nv = int(buf[j + n])
        v_coeffs = buf[j + n + 1 : j + n + 1 + nv]
        j = j + n + 1 + nv
        na = int(buf[j])
        return PolyView(buf[i + 1], coeffs, v_coeffs, buf[j + 1 : j + 1 + na]).at(t)
    return _shaped_view(buf, i + 1).at(t)


@register_jitable
def first_order(y, h1dd, h3dd, h5dd, thmdd, thbdd):
    """``dy/dt`` from the state and its accelerations, as ``ReferenceModel.rhs`` builds it."""
    out = np.empty(N_STATES)
    out[:5] = y[5:]
    out[5] = h1dd
    out[6] = h3dd
    out[7] = h5dd
    out[8] = thmdd
    out[9] = thbdd
    return out


_RHS_CORRECTED: Callable[..., np.ndarray] | None = None
_RHS_AS_PRINTED: Callable[..., np.ndarray] | None = None

#: A CyRK right-hand side: ``void f(double* dy, double t, double* y, void* args)``.
CFUNC_SIGNATURE = types.void(
    types.CPointer(types.float64), types.float64, types.CPointer(types.float64), types.voidptr
)


def build(
    source_key: str, record_dtype: np.dtype, piece_at: int, count_at: int
) -> tuple[Callable[..., np.ndarray], Callable[..., np.ndarray], int, int]:
    """The cached kernels ``(corrected, as_printed, corrected_address, as_printed_address)``.

    ``corrected(rec, buf, t, y)`` and ``as_printed(rec, buf, t, y)`` return ``dy/dt`` (shape
    ``(N_STATES,)``): ``buf`` is the flat buffer of :mod:`feeddrive_reference.compiled`, ``rec``
    its first fields viewed as one record of ``record_dtype`` (shape (1,)); they lead, so that
    ``functools.partial(kernel, rec, buf)`` is SciPy's ``fun(t, y)``. The addresses are the
    same kernels as C callbacks of :data:`CFUNC_SIGNATURE` for CyRK: ``args`` points at the
    buffer, whose length is the record's ``size`` field; each call adds one to the buffer's
    entry ``count_at`` (the number of evaluations, read back after a solve). ``piece_at`` is
    the index of the piece's encoding.
    """

    @njit(cache=True)
    def rhs_corrected(rec, buf, t, y):
        key = source_key  # noqa: F841  (in the closure: part of numba's cache key)
        d = rec[0]
        s, V, acc = motion(buf, piece_at, t)
        h1dd, h3dd, h5dd, thmdd, thbdd, _, _ = corrected(d, y, s, V, acc, d.sigma, math)
        return first_order(y, h1dd, h3dd, h5dd, thmdd, thbdd)

    @njit(cache=True)
    def rhs_as_printed(rec, buf, t, y):
        key = source_key  # noqa: F841  (in the closure: part of numba's cache key)
        d = rec[0]
        s, V, acc = motion(buf, piece_at, t)
        h1dd, h3dd, h5dd, thmdd, thbdd, _, _ = as_printed(d, y, s, V, acc, d.sigma, math, d)
        return first_order(y, h1dd, h3dd, h5dd, thmdd, thbdd)

    # The callbacks call the kernels as module globals: a dispatcher in a closure would enter
    # numba's cache key (it pickles differently in every process) and defeat the cache.
    global _RHS_CORRECTED, _RHS_AS_PRINTED
    _RHS_CORRECTED, _RHS_AS_PRINTED = rhs_corrected, rhs_as_printed

    @cfunc(CFUNC_SIGNATURE, cache=True)
    def c_corrected(dy, t, y, args):
        key = source_key  # noqa: F841  (in the closure: part of numba's cache key)
        rec = carray(args, 1, dtype=record_dtype)
        buf = carray(args, int(rec[0].size), dtype=np.float64)
        out = _RHS_CORRECTED(rec, buf, t, carray(y, N_STATES))
        dyv = carray(dy, N_STATES)
        for k in range(N_STATES):
            dyv[k] = out[k]
        buf[count_at] += 1.0

    @cfunc(CFUNC_SIGNATURE, cache=True)
    def c_as_printed(dy, t, y, args):
        key = source_key  # noqa: F841  (in the closure: part of numba's cache key)
        rec = carray(args, 1, dtype=record_dtype)
        buf = carray(args, int(rec[0].size), dtype=np.float64)
        out = _RHS_AS_PRINTED(rec, buf, t, carray(y, N_STATES))
        dyv = carray(dy, N_STATES)
        for k in range(N_STATES):
            dyv[k] = out[k]
        buf[count_at] += 1.0

    c_corr, c_printed = c_corrected, c_as_printed
    return rhs_corrected, rhs_as_printed, c_corr.address, c_printed.address
