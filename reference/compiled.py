"""The right-hand side compiled with numba, from the very source that defines it.

The integrator's right-hand side is :func:`feeddrive_reference.equations.corrected` or
:func:`~feeddrive_reference.equations.as_printed` (with
:func:`~feeddrive_reference.equations.table_solve`) at the program's ``(s, V, a)`` from the
piece's own ``at``: :meth:`feeddrive_mj.motion.base.Piece.at`,
:meth:`feeddrive_mj.motion.poly.PolyPiece.at` or :meth:`feeddrive_mj.motion.shaped.ShapedPiece.at`
(every program family, shaped or not). numba compiles those functions themselves
(``numba.extending.register_jitable``, in :mod:`feeddrive_reference._kernels`: in Python they
stay the plain functions they are), so the kernels repeat no formula; they only put the result
in first-order form, as :meth:`ReferenceModel.rhs
<feeddrive_reference.integration.ReferenceModel.rhs>` does. Without fast-math, numba keeps
every operation and its order and calls the same libm ``sin`` and ``cos`` as ``math``, so the
kernels return the pure-Python right-hand side bit for bit (tests/test_reference_compiled.py).
Each kernel exists twice: as a numba function that SciPy's ``solve_ivp`` calls, and as a C
callback whose address CyRK's compiled DOP853 calls (:mod:`feeddrive_reference.cyrk`).

The buffer. What a kernel receives is one flat float64 array (:func:`segment_data`): first the
fields of :data:`RECORD_DTYPE`, read by name as one record (the machine's
:class:`~feeddrive_reference.equations.Parameters`, the friction sign ``sigma``, one 0/1 flag per
erratum fix of :data:`~feeddrive_reference.errata.FIX_IDS`, the buffer's length ``size`` and an
evaluation counter ``nfev``), then the piece from index :data:`PIECE_AT` on::

    Piece        0, t0, s0, v0, A, w, C
    PolyPiece    1, t0, n, c_0..c_n-1, nv, v_0.., na, a_0..        (s, V and a coefficients)
    ShapedPiece  2, s_start, n_copies, (A_i, t_i, t0, s0, v0, A, w, C) per copy,
                 series t0, n_poly, poly.., n_waves, (A, w, phi) per wave

so that ``p.M`` in the equations reads a field by name, ``"E2-coriolis" in fixes`` that fix's
flag (an overload of ``in``, :mod:`feeddrive_reference._kernels`), and the piece's ``at`` runs
on a named-tuple view of its constants.

Cache: the kernels are compiled once and kept on disk (numba's ``cache=True``: in the
package's ``__pycache__``, or in numba's user-wide cache directory where that is not
writable, e.g. a system-wide install), so a later process loads them in a fraction of a second
instead of compiling. numba checks only the freshness of the file that defines a kernel; the
kernels also compile equations.py, the motion pieces and errata.py's fix ids, so their hash
:data:`SOURCE_KEY` is in each kernel's closure, which numba's cache key includes: an edit there
compiles afresh instead of loading a stale kernel.

numba is imported on first use. Without it, :func:`kernels` returns ``None`` after saying so
once on stderr, and the reference runs its pure-Python right-hand side with SciPy (the same
results). Imports numpy, the equations and the motion pieces; numba when asked for the kernels.
"""

from __future__ import annotations

import functools
import hashlib
import sys
from collections.abc import Callable, Iterable
from dataclasses import fields
from pathlib import Path
from typing import Any

import numpy as np
from feeddrive_reference import equations, errata, servo_equations
from feeddrive_reference.equations import Parameters
from feeddrive_reference.errata import FIX_IDS
from feeddrive_reference.servo_equations import DriveParameters

from feeddrive_mj.motion import base as motion_base
from feeddrive_mj.motion import poly as motion_poly
from feeddrive_mj.motion import shaped as motion_shaped
from feeddrive_mj.motion.base import Piece
from feeddrive_mj.motion.poly import PolyPiece
from feeddrive_mj.motion.shaped import ShapedPiece

#: The closed-form constants of a :class:`~feeddrive_mj.motion.base.Piece` that ``Piece.at``
#: reads, in the order of the buffer (t1 and kind are the segment's business, not the formula's).
PIECE_FIELDS = ("t0", "s0", "v0", "A", "w", "C")

#: The fields of the buffer's record (module docstring, "The buffer").
RECORD_FIELDS = (
    *(f.name for f in fields(Parameters)),
    "sigma",
    *(f"fix_{i}" for i in range(len(FIX_IDS))),
    "size",
    "nfev",
)
if len(set(RECORD_FIELDS)) != len(RECORD_FIELDS):  # pragma: no cover - a programming error
    raise RuntimeError("feeddrive_reference.compiled: record field names collide")

#: The record dtype: one float64 field per name of :data:`RECORD_FIELDS`.
RECORD_DTYPE = np.dtype([(name, np.float64) for name in RECORD_FIELDS])

#: Index of the piece's encoding in the buffer, and of the evaluation counter.
PIECE_AT = len(RECORD_FIELDS)
NFEV_AT = RECORD_FIELDS.index("nfev")

#: The fields of the servo kernel's record: the machine, the piece, the drive and its loops,
#: and an evaluation counter.
SERVO_FIELDS = (
    *(f.name for f in fields(Parameters)),
    *PIECE_FIELDS,
    *(f.name for f in fields(DriveParameters)),
    "nfev",
)
if len(set(SERVO_FIELDS)) != len(SERVO_FIELDS):  # pragma: no cover - a programming error
    raise RuntimeError("feeddrive_reference.compiled: machine, piece and drive fields collide")

#: The servo record dtype: one float64 field per name of :data:`SERVO_FIELDS`.
SERVO_DTYPE = np.dtype([(name, np.float64) for name in SERVO_FIELDS])
#: Index of the servo record's evaluation counter (its C callback adds one per call).
SERVO_NFEV_AT = SERVO_FIELDS.index("nfev")

#: Hash of the other sources compiled into the kernels (module docstring, "Cache"): the
#: equations, the motion pieces and the errata (the fix ids' order is compiled in).
SOURCE_KEY = hashlib.sha256(
    b"".join(
        Path(m.__file__).read_bytes()
        for m in (equations, motion_base, motion_poly, motion_shaped, errata, servo_equations)
    )
).hexdigest()


def supports(piece: Any) -> bool:
    """Whether the kernels evaluate this program piece: a :class:`Piece`, a :class:`PolyPiece`
    or a :class:`ShapedPiece` whose copies are :class:`Piece` objects (the shaped cycloids;
    shaped polynomial programs are :class:`PolyPiece` objects). Others run on the Python path."""
    kind = type(piece)
    if kind is ShapedPiece:
        return all(type(p) is Piece for _, _, p in piece.copies)
    return kind in (Piece, PolyPiece)


def _piece_constants(piece: Piece) -> list[float]:
    return [float(getattr(piece, name)) for name in PIECE_FIELDS]


def encode_piece(piece: Any) -> list[float]:
    """The piece as the buffer holds it from :data:`PIECE_AT` on (module docstring)."""
    kind = type(piece)
    if kind is Piece:
        return [KIND_PIECE, *_piece_constants(piece)]
    if kind is PolyPiece:
        out = [KIND_POLY, float(piece.t0)]
        for c in (piece.coeffs, piece.v_coeffs, piece.a_coeffs):
            out += [float(len(c)), *map(float, c)]
        return out
    if not supports(piece):
        raise ValueError(f"compiled: the kernels do not evaluate a {kind.__name__}")
    out = [KIND_SHAPED, float(piece.s_start), float(len(piece.copies))]
    for A, ti, p in piece.copies:
        out += [float(A), float(ti), *_piece_constants(p)]
    series = piece.series
    out += [float(series.t0), float(len(series.poly)), *map(float, series.poly)]
    out += [float(len(series.waves)), *(float(x) for wave in series.waves for x in wave)]
    return out


def segment_data(
    params: Parameters, piece: Any, sigma: float, fixes: Iterable[str] = ()
) -> np.ndarray:
    """The flat buffer a kernel reads: machine, friction sign, fixes, piece (1-D float64)."""
    tail = encode_piece(piece)
    buf = np.zeros(PIECE_AT + len(tail))
    rec = record_of(buf)
    for f in fields(Parameters):
        rec[f.name] = getattr(params, f.name)
    rec["sigma"] = sigma
    for i, flag in enumerate(fix_flags(fixes)):
        rec[f"fix_{i}"] = float(flag)
    rec["size"] = float(buf.size)
    buf[PIECE_AT:] = tail
    return buf


def record_of(buf: np.ndarray) -> np.ndarray:
    """The buffer's first fields as one record of :data:`RECORD_DTYPE` (a view, shape (1,))."""
    return buf[:PIECE_AT].view(RECORD_DTYPE)


def servo_supports(piece: Any) -> bool:
    """Whether the servo kernel evaluates this piece: a :class:`Piece` (its record holds the
    piece's constants); others run on the Python path."""
    return type(piece) is Piece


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


def servo_callback() -> Any:
    """The servo kernel as CyRK's C callback (numba's ``CFunc``: ``.address``; ``args`` = the
    record of :func:`servo_data` as float64), or ``None`` without numba."""
    if kernels() is None:
        return None
    if "servo_callback" not in _STATE:
        from feeddrive_reference import _kernels

        _STATE["servo_callback"] = _kernels.build_servo_callback(
            SOURCE_KEY, SERVO_DTYPE, SERVO_NFEV_AT
        )
    return _STATE["servo_callback"]


def fix_flags(fixes: Iterable[str]) -> np.ndarray:
    """One bool per id of :data:`~feeddrive_reference.errata.FIX_IDS`, True where given."""
    given = frozenset(fixes)
    return np.array([fid in given for fid in FIX_IDS], dtype=np.bool_)


class Kernels:
    """The compiled right-hand sides, one per variant and piece kind, each built (compiled, or
    loaded from numba's disk cache) when first asked for and kept for the process.

    :meth:`function` is the numba kernel ``fun(rec, buf, t, y) -> dy/dt`` that SciPy's
    ``solve_ivp`` calls (with ``buf`` from :func:`segment_data` and ``rec`` its record view,
    :func:`record_of`); :meth:`callback` is the same kernel as the C callback that CyRK calls
    (``args`` = the buffer). :meth:`rhs` picks the kernel of a buffer.
    """

    def __init__(self, module: Any) -> None:
        self._module = module
        self._functions: dict[tuple[str, float], Callable[..., np.ndarray]] = {}
        self._callbacks: dict[tuple[str, float], Any] = {}

    def function(self, variant: str, kind: float) -> Callable[..., np.ndarray]:
        """The numba kernel of ``variant`` and piece ``kind`` (:data:`KINDS`)."""
        key = (variant, kind)
        if key not in self._functions:
            fn = self._module.build_function(variant, kind, SOURCE_KEY, PIECE_AT)
            buf = segment_data(_PROBE_PARAMS, _PROBES[kind], 1.0)
            fn(record_of(buf), buf, 0.5, np.zeros(N_STATES))  # compiles or loads it now
            self._functions[key] = fn
        return self._functions[key]

    def callback(self, variant: str, kind: float) -> Any:
        """The C callback of ``variant`` and ``kind`` (numba's ``CFunc``: ``.address``)."""
        key = (variant, kind)
        if key not in self._callbacks:
            self._callbacks[key] = self._module.build_callback(
                variant, kind, SOURCE_KEY, RECORD_DTYPE, PIECE_AT, NFEV_AT
            )
        return self._callbacks[key]

    def rhs(self, variant: str, buf: np.ndarray, callback: bool = False) -> Callable[..., Any]:
        """``fun(t, y) -> dy/dt`` for one buffer: the numba kernel with the buffer bound, or
        (``callback``) the C callback called through ctypes (what the statics use on the CyRK
        path, so that a process compiles one kernel per variant and kind, not two)."""
        kind = float(buf[PIECE_AT])
        if not callback:
            return functools.partial(self.function(variant, kind), record_of(buf), buf)
        return CallbackRHS(self.callback(variant, kind), buf)


class CallbackRHS:
    """A C callback with its buffer bound, callable from Python as ``fun(t, y) -> dy/dt``."""

    def __init__(self, callback: Any, buf: np.ndarray, n_states: int | None = None) -> None:
        self.address = int(callback.address)
        self.buf = buf
        self.n_states = N_STATES if n_states is None else n_states

    def __call__(self, t: float, y: np.ndarray) -> np.ndarray:
        y = np.ascontiguousarray(y, dtype=np.float64)
        dy = np.empty(self.n_states)
        _c_function(self.address)(dy.ctypes.data, float(t), y.ctypes.data, self.buf.ctypes.data)
        return dy

    def __reduce__(self) -> tuple[Any, ...]:  # an address is the process's own: rebuild it
        raise TypeError("CallbackRHS: a C callback does not pickle")


@functools.cache
def _c_function(address: int) -> Any:
    """A ctypes function for a callback's address (``void f(double*, double, double*, void*)``)."""
    import ctypes

    proto = ctypes.CFUNCTYPE(
        None, ctypes.c_void_p, ctypes.c_double, ctypes.c_void_p, ctypes.c_void_p
    )
    return proto(address)


_STATE: dict[str, Any] = {}


def kernels() -> Kernels | None:
    """The compiled kernels (each built on first use), or ``None`` if numba cannot be imported,
    after one line on stderr (once per process)."""
    if "kernels" not in _STATE:
        try:
            import numba  # noqa: F401  (the import is the availability check)
        except ImportError:
            print(
                "feeddrive_reference: numba is not installed; the reference runs its "
                "pure-Python right-hand side with SciPy (the same results, slower)",
                file=sys.stderr,
            )
            _STATE["kernels"] = None
        else:
            from feeddrive_reference import _kernels

            _STATE["kernels"] = Kernels(_kernels)
    return _STATE["kernels"]


#: The number of states the kernels read and write.
N_STATES = len(equations.STATE_NAMES)

#: The piece kinds of the buffer (its entry PIECE_AT).
KIND_PIECE, KIND_POLY, KIND_SHAPED = 0.0, 1.0, 2.0
KINDS = (KIND_PIECE, KIND_POLY, KIND_SHAPED)

_PROBE_PARAMS = Parameters(**{f.name: 1.0 for f in fields(Parameters)})
_PROBE_PIECE = Piece(0.0, 1.0, "cycloid", 0.0, 0.0, 1.0, 1.0, 0.0)
#: One piece of each kind (all-ones fields keep every division of the equations finite).
_PROBES = {
    KIND_PIECE: _PROBE_PIECE,
    KIND_POLY: PolyPiece(0.0, 1.0, "polynomial", (0.0, 0.0, 1.0)),
    KIND_SHAPED: ShapedPiece(
        0.0, 1.0, "shaped", 0.0, ((1.0, 0.0, _PROBE_PIECE),), _PROBE_PIECE.acceleration_series()
    ),
}
