"""The right-hand side compiled with numba, from the very source that defines it.

The integrator's right-hand side is :func:`feeddrive_reference.equations.corrected` or
:func:`~feeddrive_reference.equations.as_printed` (with
:func:`~feeddrive_reference.equations.table_solve`) at the program's ``(s, V, a)`` from
:meth:`feeddrive_mj.motion.base.Piece.at`. numba compiles those functions themselves
(``numba.extending.register_jitable``, in :mod:`feeddrive_reference._kernels`: in Python they
stay the plain functions they are), so the kernels repeat no formula; they only put the result
in first-order form, as :meth:`ReferenceModel.rhs
<feeddrive_reference.integration.ReferenceModel.rhs>` does. Without fast-math, numba keeps
every operation and its order and calls the same libm ``sin`` and ``cos`` as ``math``, so the
kernels return the pure-Python right-hand side bit for bit (tests/test_reference_compiled.py).
SciPy's DOP853 stays the integrator; only the function it calls is compiled.

What a kernel receives: the machine's :class:`~feeddrive_reference.equations.Parameters`, the
piece's closed-form constants and the friction sign ``sigma`` as one numpy record
(:func:`segment_data`), so that ``p.M`` in the equations and ``self.A`` in ``Piece.at`` read
fields by name; the as-printed kernel also the fixes as flags (:func:`fix_flags`), on which
the equations' ``"E2-coriolis" in fixes`` reads one flag (an overload of ``in`` for a fix id
and such an array, :mod:`feeddrive_reference._kernels`).

Cache: the kernels are compiled once and kept on disk (numba's ``cache=True``: in the
package's ``__pycache__``, or in numba's user-wide cache directory where that is not
writable, e.g. a system-wide install), so a later process loads them in a fraction of a second
instead of compiling. numba checks only the freshness of the file that defines a kernel; the
kernels also compile equations.py, motion/base.py and errata.py's fix ids, so their hash
:data:`SOURCE_KEY` is in each kernel's closure, which numba's cache key includes: an edit there
compiles afresh instead of loading a stale kernel.

numba is imported on first use. Without it, :func:`kernels` returns ``None`` after saying so
once on stderr, and the reference runs its pure-Python right-hand side (the same results).
Imports numpy, the equations and the motion pieces; numba when asked for the kernels.
"""

from __future__ import annotations

import hashlib
import sys
from collections.abc import Callable, Iterable
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

import numpy as np
from feeddrive_reference import equations, errata, servo_equations
from feeddrive_reference.equations import Parameters
from feeddrive_reference.errata import FIX_IDS
from feeddrive_reference.servo_equations import DriveParameters

from feeddrive_mj.motion import base as motion_base
from feeddrive_mj.motion.base import Piece

#: The closed-form constants of a :class:`~feeddrive_mj.motion.base.Piece` that ``Piece.at``
#: reads (t1 and kind are the segment's business, not the formula's).
PIECE_FIELDS = ("t0", "s0", "v0", "A", "w", "C")

#: The fields of a kernel's record: the machine, the piece, the friction sign sgn(V) [-].
RECORD_FIELDS = (*(f.name for f in fields(Parameters)), *PIECE_FIELDS, "sigma")
if len(set(RECORD_FIELDS)) != len(RECORD_FIELDS):  # pragma: no cover - a programming error
    raise RuntimeError("feeddrive_reference.compiled: machine and piece field names collide")

#: The record dtype: one float64 field per name of :data:`RECORD_FIELDS`.
RECORD_DTYPE = np.dtype([(name, np.float64) for name in RECORD_FIELDS])

#: The fields of the servo kernel's record: the machine, the piece, the drive and its loops.
SERVO_FIELDS = (
    *(f.name for f in fields(Parameters)),
    *PIECE_FIELDS,
    *(f.name for f in fields(DriveParameters)),
)
if len(set(SERVO_FIELDS)) != len(SERVO_FIELDS):  # pragma: no cover - a programming error
    raise RuntimeError("feeddrive_reference.compiled: machine, piece and drive fields collide")

#: The servo record dtype: one float64 field per name of :data:`SERVO_FIELDS`.
SERVO_DTYPE = np.dtype([(name, np.float64) for name in SERVO_FIELDS])

#: Hash of the other sources compiled into the kernels (module docstring, "Cache"): the
#: equations, the motion pieces and the errata (the fix ids' order is compiled in).
SOURCE_KEY = hashlib.sha256(
    b"".join(
        Path(m.__file__).read_bytes() for m in (equations, motion_base, errata, servo_equations)
    )
).hexdigest()


@dataclass(frozen=True)
class Kernels:
    """The compiled right-hand sides; each returns ``dy/dt``, shape (10,).

    ``corrected(data, t, y)`` and ``as_printed(data, flags, t, y)``, with ``data`` from
    :func:`segment_data` and ``flags`` from :func:`fix_flags`.
    """

    corrected: Callable[..., np.ndarray]
    as_printed: Callable[..., np.ndarray]


def supports(piece: Any) -> bool:
    """Whether the kernels evaluate this program piece: a :class:`Piece` (others: Python)."""
    return type(piece) is Piece


def segment_data(params: Parameters, piece: Piece, sigma: float) -> np.ndarray:
    """The record a kernel reads: machine, piece constants, friction sign; shape (1,)."""
    rec = np.zeros(1, dtype=RECORD_DTYPE)
    for f in fields(Parameters):
        rec[f.name] = getattr(params, f.name)
    for name in PIECE_FIELDS:
        rec[name] = getattr(piece, name)
    rec["sigma"] = sigma
    return rec


def servo_data(params: Parameters, drive: DriveParameters, piece: Piece) -> np.ndarray:
    """The record the servo kernel reads: machine, piece constants, drive; shape (1,)."""
    rec = np.zeros(1, dtype=SERVO_DTYPE)
    for obj in (params, drive):
        for f in fields(obj):
            rec[f.name] = getattr(obj, f.name)
    for name in PIECE_FIELDS:
        rec[name] = getattr(piece, name)
    return rec


def servo_kernel() -> Callable[..., np.ndarray] | None:
    """The compiled servo right-hand side ``kernel(data, t, y)`` (16 states), or ``None``
    without numba (:func:`kernels` says so once)."""
    if kernels() is None:
        return None
    if "servo" not in _STATE:
        from feeddrive_reference import _kernels

        kern = _kernels.build_servo(SOURCE_KEY)
        probe = np.ones(1, dtype=SERVO_DTYPE)  # all ones: every division finite
        kern(probe, 0.0, np.zeros(servo_equations.N_SERVO))
        _STATE["servo"] = kern
    return _STATE["servo"]


def fix_flags(fixes: Iterable[str]) -> np.ndarray:
    """The as-printed kernel's fixes: one bool per id of
    :data:`~feeddrive_reference.errata.FIX_IDS`, True where given."""
    given = frozenset(fixes)
    return np.array([fid in given for fid in FIX_IDS], dtype=np.bool_)


_STATE: dict[str, Any] = {}


def kernels() -> Kernels | None:
    """The compiled kernels, ready to call (loaded from the disk cache when fresh, else
    compiled and cached; on the first call in a process).

    Returns ``None`` if numba cannot be imported, after one line on stderr (once per process).
    """
    if "kernels" not in _STATE:
        try:
            import numba  # noqa: F401  (the import is the availability check)
        except ImportError:
            print(
                "feeddrive_reference: numba is not installed; the reference runs its "
                "pure-Python right-hand side (the same results, slower)",
                file=sys.stderr,
            )
            _STATE["kernels"] = None
        else:
            from feeddrive_reference import _kernels

            corr, printed = _kernels.build(SOURCE_KEY)
            # One call each loads the kernel from the disk cache (or compiles it) now, not in
            # a run; all-ones fields keep every division of the equations finite.
            probe, y = np.ones(1, dtype=RECORD_DTYPE), np.zeros(10)
            corr(probe, 0.0, y)
            printed(probe, fix_flags(()), 0.0, y)
            _STATE["kernels"] = Kernels(corrected=corr, as_printed=printed)
    return _STATE["kernels"]
