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
from typing import Any

import numpy as np
from feeddrive_reference.equations import STATE_NAMES, as_printed, corrected, table_solve
from feeddrive_reference.errata import FIX_IDS
from feeddrive_reference.servo_equations import N_SERVO, nut_offset, servo
from numba import carray, cfunc, njit, types
from numba.extending import overload, overload_method, register_jitable

from feeddrive_mj.motion.base import AccelerationSeries, Piece
from feeddrive_mj.motion.poly import PolyPiece, horner
from feeddrive_mj.motion.shaped import ShapedPiece

#: numba's error model for every kernel: a division by zero gives inf or NaN, as in C, instead
#: of raising. A trial stage of an oversized step can land on a state where a denominator of
#: the equations vanishes (on si-servo-axis at rtol 1e-6, the servo's ``f_P(a=1) - f_P(a=0)``);
#: a NaN derivative makes that step's error norm NaN and the integrator rejects it and shrinks
#: the step, on both paths. With numba's default ("python") the exception would escape SciPy's
#: loop, and inside CyRK's C loop a C callback cannot raise at all: numba prints it and the
#: derivative written is undefined. Results are unchanged wherever a denominator is non-zero.
ERROR_MODEL = "numpy"

#: Piece kinds in the buffer (``buffer[PIECE_AT]``; :data:`feeddrive_reference.compiled.KINDS`).
KIND_PIECE, KIND_POLY, KIND_SHAPED = 0.0, 1.0, 2.0

#: Number of states (:data:`feeddrive_reference.equations.STATE_NAMES`): the kernels read and
#: write that many, so a model with more states changes this length and the first-order form.
N_STATES = len(STATE_NAMES)

#: Views of the pieces for compiled code: named tuples with the fields the ``at`` methods read.
PieceView = namedtuple("PieceView", "t0 s0 v0 A w C")
PolyView = namedtuple("PolyView", "t0 coeffs v_coeffs a_coeffs")
SeriesView = namedtuple("SeriesView", "t0 poly waves")
ShapedView = namedtuple("ShapedView", "s_start copies series")

for _fn in (table_solve, corrected, as_printed, horner, nut_offset, servo):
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
    item = getattr(values, "dtype", None) if isinstance(values, types.List) else None
    if isinstance(values, types.ListType):  # numba.typed.List
        item = values.item_type
    if not isinstance(item, types.Float):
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
def motion_piece(buf, i, t):
    """``(s, V, a)`` at ``t`` of the :class:`Piece` encoded from ``buf[i]`` on: ``Piece.at``."""
    return _piece_view(buf, i + 1).at(t)


@register_jitable
def motion_poly(buf, i, t):
    """``(s, V, a)`` of the encoded :class:`PolyPiece`: ``PolyPiece.at``."""
    n = int(buf[i + 2])
    j = i + 3
    coeffs = buf[j : j + n]
    nv = int(buf[j + n])
    v_coeffs = buf[j + n + 1 : j + n + 1 + nv]
    j = j + n + 1 + nv
    na = int(buf[j])
    return PolyView(buf[i + 1], coeffs, v_coeffs, buf[j + 1 : j + 1 + na]).at(t)


@register_jitable
def motion_shaped(buf, i, t):
    """``(s, V, a)`` of the encoded :class:`ShapedPiece`: ``ShapedPiece.at``."""
    return _shaped_view(buf, i + 1).at(t)


#: The motion of each piece kind (the kind codes of the buffer).
MOTIONS = {KIND_PIECE: motion_piece, KIND_POLY: motion_poly, KIND_SHAPED: motion_shaped}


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


@register_jitable
def rates_corrected(rec, y, s, V, acc):
    """``dy/dt`` of the corrected equations at ``(s, V, a)``; ``rec[0]`` the record."""
    d = rec[0]
    h1dd, h3dd, h5dd, thmdd, thbdd, _, _ = corrected(d, y, s, V, acc, d.sigma, math)
    return first_order(y, h1dd, h3dd, h5dd, thmdd, thbdd)


@register_jitable
def rates_as_printed(rec, y, s, V, acc):
    """``dy/dt`` of the as-printed equations, the record's fix flags applied."""
    d = rec[0]
    h1dd, h3dd, h5dd, thmdd, thbdd, _, _ = as_printed(d, y, s, V, acc, d.sigma, math, d)
    return first_order(y, h1dd, h3dd, h5dd, thmdd, thbdd)


#: The equations of each variant.
RATES = {"corrected": rates_corrected, "as-printed": rates_as_printed}

#: A CyRK right-hand side: ``void f(double* dy, double t, double* y, void* args)``.
CFUNC_SIGNATURE = types.void(
    types.CPointer(types.float64), types.float64, types.CPointer(types.float64), types.voidptr
)


def _own_name(fn: Callable[..., Any], variant: str, kind: float) -> Callable[..., Any]:
    """``fn`` named after its variant and piece kind, before numba compiles it.

    numba names a compiled function's symbols and its environment after the Python function's
    qualified name and a counter of the compiling process, and keeps one cache index file per
    qualified name. The closures of one builder share a name, so two kernels compiled in two
    processes (pool workers, test workers) can carry the same symbol names: a process that
    loads both from the cache then reads one kernel's environment for the other
    ("'descr' is NULL" when it returns its array), and two processes that compile two of them
    at once write one index file. A name of its own per kernel keeps both apart."""
    name = f"{fn.__name__}_{variant.replace('-', '_')}_{int(kind)}"
    fn.__name__ = name
    fn.__qualname__ = f"{fn.__qualname__.rsplit('.', 1)[0]}.{name}"
    return fn


def build_function(
    variant: str, kind: float, source_key: str, piece_at: int
) -> Callable[..., np.ndarray]:
    """The cached numba kernel ``fun(rec, buf, t, y) -> dy/dt`` of one variant and piece kind.

    ``buf`` is the flat buffer of :mod:`feeddrive_reference.compiled`, ``rec`` its first fields
    viewed as one record (shape (1,)); they lead, so that ``functools.partial(fun, rec, buf)``
    is SciPy's ``fun(t, y)``. Compiled (or loaded from numba's cache) on its first call.
    """
    motion, rates = MOTIONS[kind], RATES[variant]

    def rhs(rec, buf, t, y):
        key = source_key  # noqa: F841  (in the closure: part of numba's cache key)
        s, V, acc = motion(buf, piece_at, t)
        return rates(rec, y, s, V, acc)

    return njit(cache=True, error_model=ERROR_MODEL)(_own_name(rhs, variant, kind))


def build_callback(
    variant: str, kind: float, source_key: str, record_dtype: np.dtype, piece_at: int, count_at: int
) -> Any:
    """The same kernel as a C callback of :data:`CFUNC_SIGNATURE` for CyRK (compiled, or loaded
    from numba's cache, now): ``args`` points at the buffer, whose length is the record's
    ``size`` field; each call adds one to the buffer's entry ``count_at`` (the number of
    evaluations, read back after a solve). Returns numba's ``CFunc`` (``.address``, ``.ctypes``).
    """
    motion, rates = MOTIONS[kind], RATES[variant]

    def c_rhs(dy, t, y, args):
        key = source_key  # noqa: F841  (in the closure: part of numba's cache key)
        rec = carray(args, 1, dtype=record_dtype)
        buf = carray(args, int(rec[0].size), dtype=np.float64)
        s, V, acc = motion(buf, piece_at, t)
        out = rates(rec, carray(y, N_STATES), s, V, acc)
        dyv = carray(dy, N_STATES)
        for k in range(N_STATES):
            dyv[k] = out[k]
        buf[count_at] += 1.0

    return cfunc(CFUNC_SIGNATURE, cache=True, error_model=ERROR_MODEL)(
        _own_name(c_rhs, variant, kind)
    )


piece_at = Piece.at  # compiled by the registration of the views' ``at`` methods (above)


@register_jitable
def servo_rates(data, t, y):
    """``dy/dt`` of the 16 servo states, as :meth:`feeddrive_reference.servo.ServoModel.rhs`
    builds it; ``data`` a record of :data:`feeddrive_reference.compiled.SERVO_DTYPE`, shape (1,)."""
    d = data[0]
    r, rd, rdd = piece_at(d, t)
    o = servo(d, d, y, r, rd, rdd, math)
    out = np.empty(N_SERVO)
    out[:7] = y[7:14]
    out[7], out[8], out[9], out[10], out[11] = o[0], o[1], o[2], o[3], o[4]
    out[12], out[13], out[14], out[15] = o[5], o[6], o[7], o[8]
    return out


def build_servo(source_key: str) -> Callable[..., np.ndarray]:
    """The cached servo kernel ``servo(data, t, y)``: ``data`` a record of
    :data:`feeddrive_reference.compiled.SERVO_DTYPE`, shape (1,); returns ``dy/dt``, (16,)
    (:func:`servo_rates`)."""

    @njit(cache=True, error_model=ERROR_MODEL)
    def rhs_servo(data, t, y):
        key = source_key  # noqa: F841  (in the closure: part of numba's cache key)
        return servo_rates(data, t, y)

    return rhs_servo


def build_servo_callback(source_key: str, servo_dtype: np.dtype, count_at: int) -> Any:
    """The servo kernel as a C callback of :data:`CFUNC_SIGNATURE` for CyRK (compiled, or
    loaded from numba's cache, now): ``args`` points at one record of ``servo_dtype``, whose
    float64 field ``count_at`` counts the calls (as :func:`build_callback`'s buffer does)."""
    n_fields = len(servo_dtype.names)

    @cfunc(CFUNC_SIGNATURE, cache=True, error_model=ERROR_MODEL)
    def c_servo(dy, t, y, args):
        key = source_key  # noqa: F841  (in the closure: part of numba's cache key)
        out = servo_rates(carray(args, 1, dtype=servo_dtype), t, carray(y, N_SERVO))
        dyv = carray(dy, N_SERVO)
        for k in range(N_SERVO):
            dyv[k] = out[k]
        flat = carray(args, n_fields, dtype=np.float64)
        flat[count_at] += 1.0

    return c_servo
