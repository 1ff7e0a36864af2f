"""The tabulated program: a move given as samples ``(t, s)`` in a CSV file (a CNC export, a
measured move), interpolated by a quintic spline that starts and ends at rest.

The file has the header ``t,s`` and one sample per line: ``t`` from 0, strictly increasing
[time]; ``s`` the position of A along the base [length]. The spline (SciPy's
``make_interp_spline``, degree 5) passes through every sample with ``s' = s'' = 0`` at both
ends; its pieces between samples are quintic polynomials. The travel may reverse: every zero of
V inside a piece splits it, so that each piece has one sliding sign and friction changes sign
at the zeros. ``s_start`` and ``s_end`` are the first and last samples. Details:
docs/programs.md.
"""

from __future__ import annotations

import csv
import io
import math
import re
import stat
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from feeddrive_mj.checks import ScenarioError
from feeddrive_mj.motion.base import hold
from feeddrive_mj.motion.family import Family, own_keys
from feeddrive_mj.motion.poly import PolyPiece, peak_speed, sign_of, split, velocity_zeros_many

#: The header the file must have.
HEADER = ("t", "s")
#: The fewest samples: the start and the end (two samples give the order-5 polynomial).
MIN_SAMPLES = 2
#: The largest move file read [bytes]: about 600 000 rows of ``t,s`` at full precision.
MAX_FILE_BYTES = 16 << 20
#: A number as a move file may write it: decimal, optional sign, fraction and exponent (no
#: ``8_0``, which Python's ``float`` would read as 80, no ``inf``, ``nan`` or hex).
_NUMBER = re.compile(r"\s*[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?\s*", re.ASCII)


def read_samples(path: str | Path) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """The samples of a move file, checked: ``(t, s)`` as tuples of floats.

    Raises
    ------
    ScenarioError
        One line naming ``motion.file``, the file and the line: missing or unreadable file, a
        header other than ``t,s``, fewer than two samples, a value that is not a finite number,
        ``t`` not starting at 0 or not strictly increasing.
    """
    path = Path(path)
    where = f"motion.file: {path}"
    try:
        info = path.stat()
        if not stat.S_ISREG(info.st_mode):
            raise ScenarioError(f"{where}: not a regular file (a folder, pipe or device)")
        if info.st_size > MAX_FILE_BYTES:
            raise ScenarioError(
                f"{where}: {info.st_size} bytes is too large for a move file (at most "
                f"{MAX_FILE_BYTES})"
            )
        with path.open("rb") as fh:
            data = fh.read(MAX_FILE_BYTES + 1)
        if len(data) > MAX_FILE_BYTES:
            raise ScenarioError(f"{where}: too large for a move file (at most {MAX_FILE_BYTES})")
        rows = list(csv.reader(io.StringIO(data.decode("utf-8"), newline="")))
    except OSError as exc:
        raise ScenarioError(f"{where}: cannot read the move file ({exc.strerror})") from None
    except (UnicodeDecodeError, csv.Error) as exc:
        raise ScenarioError(f"{where}: not a CSV text file ({exc})") from None
    lines = [(n, r) for n, r in enumerate(rows, start=1) if any(cell.strip() for cell in r)]
    if not lines or tuple(c.strip() for c in lines[0][1]) != HEADER:
        got = ",".join(lines[0][1]) if lines else "an empty file"
        raise ScenarioError(f"{where}: the first line must be the header t,s, got {got!r}")
    t: list[float] = []
    s: list[float] = []
    for line, row in lines[1:]:
        if len(row) != 2:
            raise ScenarioError(f"{where} line {line}: expected 2 values t,s, got {len(row)}")
        for name, cell, out in (("t", row[0], t), ("s", row[1], s)):
            if _NUMBER.fullmatch(cell) is None:
                if cell.strip().lower().lstrip("+-") in ("inf", "infinity", "nan"):
                    raise ScenarioError(
                        f"{where} line {line}: {name} = {cell.strip()} is not finite"
                    )
                raise ScenarioError(
                    f"{where} line {line}: {name} = {cell!r} is not a number (decimal digits, "
                    "a point and an exponent)"
                )
            value = float(cell)
            if not math.isfinite(value):
                raise ScenarioError(f"{where} line {line}: {name} = {cell.strip()} is not finite")
            out.append(value)
    if len(t) < MIN_SAMPLES:
        raise ScenarioError(
            f"{where}: too short, {len(t)} sample(s); at least {MIN_SAMPLES} (start and end)"
        )
    if t[0] != 0.0:
        raise ScenarioError(
            f"{where} line {lines[1][0]}: the first sample must be at t = 0, got {t[0]:g}"
        )
    for (line, _), lo, hi in zip(lines[2:], t[:-1], t[1:], strict=True):
        if not hi > lo:
            raise ScenarioError(
                f"{where} line {line}: t must increase strictly, got {hi:g} after {lo:g}"
            )
    if len(set(s)) == 1:
        raise ScenarioError(f"{where}: s never changes (no travel)")
    return tuple(t), tuple(s)


def write_samples(path: str | Path, t: Sequence[float], s: Sequence[float]) -> Path:
    """Write a move file (header ``t,s``, each value the shortest decimal that reads back as
    the same float64) that :func:`read_samples` reads back exactly; returns the path."""
    path = Path(path)
    rows = "".join(f"{float(a)!r},{float(b)!r}\n" for a, b in zip(t, s, strict=True))
    path.write_text(",".join(HEADER) + "\n" + rows, encoding="utf-8")
    return path


def _parse(table: Mapping[str, Any]) -> dict[str, Any]:
    t = own_keys("tabulated", table, {"file"})
    if "file" not in t:
        raise ScenarioError("motion.file: required for tabulated (a CSV file with header t,s)")
    if not isinstance(t["file"], str | Path) or not str(t["file"]).strip():
        raise ScenarioError(f"motion.file: must be a path to a CSV file, got {t['file']!r}")
    path = Path(t["file"])
    if not path.is_absolute():
        raise ScenarioError(
            f"motion.file: {path} is relative; it is read relative to the scenario file's "
            "folder, so give an absolute path where there is no scenario file"
        )
    return {"file": str(path), "samples": read_samples(path)}


def _endpoints(options: Mapping[str, Any]) -> tuple[float, float]:
    _, s = options["samples"]
    return s[0], s[-1]


def _duration(D: float, options: Mapping[str, Any]) -> float:
    return options["samples"][0][-1]


def spline_pieces(t: tuple[float, ...], s: tuple[float, ...]) -> list[PolyPiece]:
    """The quintic spline through the samples, at rest at both ends, one piece per interval."""
    from scipy.interpolate import PPoly, make_interp_spline

    rest = [(1, 0.0), (2, 0.0)]
    pp = PPoly.from_spline(make_interp_spline(t, s, k=5, bc_type=(rest, rest)))
    # the PPoly interval of each [lo, hi]: the knots repeat at the ends (intervals of zero
    # length), so interval i starts at the last breakpoint equal to lo (one search, O(n log n))
    starts = np.searchsorted(pp.x, np.asarray(t[:-1]), side="right") - 1
    table = pp.c[::-1].T.tolist()  # one row of coefficients (c_0 first) per interval
    pieces = []
    for lo, hi, i in zip(t[:-1], t[1:], starts.tolist(), strict=True):
        if not (pp.x[i] == lo and pp.x[i + 1] == hi):  # pragma: no cover - SciPy's layout
            raise ValueError(f"spline: no interval [{lo!r}, {hi!r}] in the knots")
        coeffs = list(table[i])
        if lo == t[0]:  # at rest at t = 0 exactly (the solve leaves rounding there)
            coeffs[0], coeffs[1], coeffs[2] = s[0], 0.0, 0.0
        pieces.append(PolyPiece(lo, hi, "spline", tuple(coeffs)))
    return pieces


def _build(s_start: float, s_end: float, T: float, options: Mapping[str, Any]):
    t, s = options["samples"]
    spline = spline_pieces(t, s)
    pieces = []
    for p, zeros in zip(spline, velocity_zeros_many(spline), strict=True):
        pieces.extend(split(p, zeros))
    signs = tuple(sign_of(p) for p in pieces) + (0.0,)
    return (*pieces, hold(T, s_end)), signs, peak_speed(pieces)


TABULATED = Family(
    profile="tabulated",
    description="samples (t, s) from a CSV file, quintic spline at rest at both ends (may reverse)",
    keys={"file": "CSV file with header t,s, relative to the scenario file's folder"},
    parse=_parse,
    duration=_duration,
    build=_build,
    endpoints=_endpoints,
    path_keys=frozenset({"file"}),
    internal_keys=frozenset({"samples"}),
)
