"""The numba kernels of :mod:`feeddrive_reference.compiled` (imported on first use: numba).

``register_jitable`` makes the equations' own functions and ``Piece.at`` callable from
compiled code while leaving them plain Python functions; the kernels add nothing but the
first-order form ``(y', y'')``. The source key enters each kernel's closure, the one part of
numba's cache key beyond this file (:mod:`feeddrive_reference.compiled`, "Cache"). Imports
numpy, numba, the equations, the errata's fix ids and the motion pieces.
"""

from __future__ import annotations

import math
import operator
from collections.abc import Callable

import numpy as np
from feeddrive_reference.equations import as_printed, corrected, table_solve
from feeddrive_reference.errata import FIX_IDS
from feeddrive_reference.servo_equations import N_SERVO, nut_offset, servo
from numba import njit, types
from numba.extending import overload, register_jitable

from feeddrive_mj.motion.base import Piece

for _fn in (table_solve, corrected, as_printed, Piece.at, nut_offset, servo):
    register_jitable(_fn)

piece_at = Piece.at


@overload(operator.contains, prefer_literal=True)
def _fix_given(flags, fix_id):
    """``"E2-coriolis" in flags`` for the kernels' flags (compiled code only): the fix's flag.

    Only for a 1-D bool array and a string constant that is a fix id; for anything else this
    overload declines (returns None) and numba's own ``in`` applies.
    """
    if (
        isinstance(flags, types.Array)
        and flags.ndim == 1
        and flags.dtype == types.boolean
        and isinstance(fix_id, types.StringLiteral)
        and fix_id.literal_value in FIX_IDS
    ):
        index = FIX_IDS.index(fix_id.literal_value)
        return lambda flags, fix_id: flags[index]
    return None


@register_jitable
def first_order(y, h1dd, h3dd, h5dd, thmdd, thbdd):
    """``dy/dt`` from the state and its accelerations, as ``ReferenceModel.rhs`` builds it."""
    out = np.empty(10)
    out[:5] = y[5:]
    out[5] = h1dd
    out[6] = h3dd
    out[7] = h5dd
    out[8] = thmdd
    out[9] = thbdd
    return out


def build(source_key: str) -> tuple[Callable[..., np.ndarray], Callable[..., np.ndarray]]:
    """The two cached kernels ``(corrected, as_printed)``, keyed by ``source_key``.

    ``corrected(data, t, y)`` and ``as_printed(data, flags, t, y)``: ``data`` is a record of
    :data:`feeddrive_reference.compiled.RECORD_DTYPE`, shape (1,); ``flags`` the fixes
    (:func:`feeddrive_reference.compiled.fix_flags`). Both return ``dy/dt``, shape (10,). The
    data lead, so that ``functools.partial(kernel, data)`` is SciPy's ``fun(t, y)``.
    """

    @njit(cache=True)
    def rhs_corrected(data, t, y):
        key = source_key  # noqa: F841  (in the closure: part of numba's cache key)
        d = data[0]
        s, V, acc = piece_at(d, t)
        h1dd, h3dd, h5dd, thmdd, thbdd, _, _ = corrected(d, y, s, V, acc, d.sigma, math)
        return first_order(y, h1dd, h3dd, h5dd, thmdd, thbdd)

    @njit(cache=True)
    def rhs_as_printed(data, flags, t, y):
        key = source_key  # noqa: F841  (in the closure: part of numba's cache key)
        d = data[0]
        s, V, acc = piece_at(d, t)
        h1dd, h3dd, h5dd, thmdd, thbdd, _, _ = as_printed(d, y, s, V, acc, d.sigma, math, flags)
        return first_order(y, h1dd, h3dd, h5dd, thmdd, thbdd)

    return rhs_corrected, rhs_as_printed


def build_servo(source_key: str) -> Callable[..., np.ndarray]:
    """The cached servo kernel ``servo(data, t, y)``: ``data`` a record of
    :data:`feeddrive_reference.compiled.SERVO_DTYPE`, shape (1,); returns ``dy/dt``, (16,),
    as :meth:`feeddrive_reference.servo.ServoModel.rhs` builds it."""

    @njit(cache=True)
    def rhs_servo(data, t, y):
        key = source_key  # noqa: F841  (in the closure: part of numba's cache key)
        d = data[0]
        r, rd, rdd = piece_at(d, t)
        o = servo(d, d, y, r, rd, rdd, math)
        out = np.empty(N_SERVO)
        out[:7] = y[7:14]
        out[7], out[8], out[9], out[10], out[11] = o[0], o[1], o[2], o[3], o[4]
        out[12], out[13], out[14], out[15] = o[5], o[6], o[7], o[8]
        return out

    return rhs_servo
