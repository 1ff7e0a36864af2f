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

import hashlib
import sys
from collections.abc import Callable, Iterable
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

import numpy as np
from feeddrive_reference import equations, errata
from feeddrive_reference.equations import Parameters
from feeddrive_reference.errata import FIX_IDS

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

#: Hash of the other sources compiled into the kernels (module docstring, "Cache"): the
#: equations, the motion pieces and the errata (the fix ids' order is compiled in).
SOURCE_KEY = hashlib.sha256(
    b"".join(
        Path(m.__file__).read_bytes()
        for m in (equations, motion_base, motion_poly, motion_shaped, errata)
    )
).hexdigest()


@dataclass(frozen=True)
class Kernels:
    """The compiled right-hand sides; each returns ``dy/dt``, shape (n_states,).

    ``corrected(rec, buf, t, y)`` and ``as_printed(rec, buf, t, y)``, with ``buf`` from
    :func:`segment_data` and ``rec`` its record view (:func:`record_of`); the addresses are
    the same kernels as CyRK's C callbacks (``args`` = the buffer).
    """

    corrected: Callable[..., np.ndarray]
    as_printed: Callable[..., np.ndarray]
    corrected_address: int
    as_printed_address: int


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
        return [0.0, *_piece_constants(piece)]
    if kind is PolyPiece:
        out = [1.0, float(piece.t0)]
        for c in (piece.coeffs, piece.v_coeffs, piece.a_coeffs):
            out += [float(len(c)), *map(float, c)]
        return out
    if not supports(piece):
        raise ValueError(f"compiled: the kernels do not evaluate a {kind.__name__}")
    out = [2.0, float(piece.s_start), float(len(piece.copies))]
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


def fix_flags(fixes: Iterable[str]) -> np.ndarray:
    """One bool per id of :data:`~feeddrive_reference.errata.FIX_IDS`, True where given."""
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
                "pure-Python right-hand side with SciPy (the same results, slower)",
                file=sys.stderr,
            )
            _STATE["kernels"] = None
        else:
            from feeddrive_reference import _kernels

            built = _kernels.build(SOURCE_KEY, RECORD_DTYPE, PIECE_AT, NFEV_AT)
            corr, printed = built[0], built[1]
            # One call each of every piece kind loads the kernels from the disk cache (or
            # compiles them) now, not in a run; all-ones fields keep every division finite.
            y = np.zeros(len(equations.STATE_NAMES))
            for piece in _PROBES:
                buf = segment_data(_PROBE_PARAMS, piece, 1.0)
                corr(record_of(buf), buf, 0.5, y)
                printed(record_of(buf), buf, 0.5, y)
            _STATE["kernels"] = Kernels(corr, printed, built[2], built[3])
    return _STATE["kernels"]


_PROBE_PARAMS = Parameters(**{f.name: 1.0 for f in fields(Parameters)})
_PROBE_PIECE = Piece(0.0, 1.0, "cycloid", 0.0, 0.0, 1.0, 1.0, 0.0)
#: One piece of each kind the kernels evaluate.
_PROBES = (
    _PROBE_PIECE,
    PolyPiece(0.0, 1.0, "polynomial", (0.0, 0.0, 1.0)),
    ShapedPiece(
        0.0, 1.0, "shaped", 0.0, ((1.0, 0.0, _PROBE_PIECE),), _PROBE_PIECE.acceleration_series()
    ),
)
