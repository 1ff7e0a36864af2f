"""Labelled results: one engine's time response to one scenario, as data and CSV.

:class:`Response` is modelled on python-control's ``TimeResponseData``: a time vector plus named
signals (:data:`feeddrive_mj.contract.SIGNALS`), each with a description and a unit, with
:meth:`Response.to_csv` and :meth:`Response.from_csv`. The CSV holds each float as the shortest
decimal that reads back as the same float64 (pyarrow's C++ writer, several times faster than
formatting ``%.17g`` in Python), so a CSV read back is bit for bit the run. It computes and
draws nothing: the metrics are in :mod:`feeddrive_mj.analysis`, the figures in
:mod:`feeddrive_mj.viz`, and a scenario run on several engines is
:class:`feeddrive_mj.runs.RunResult`.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from feeddrive_mj.contract import SERVO_SIGNALS, SIGNALS, EngineOutput, signal_names
from feeddrive_mj.inputs.scenario import Units
from feeddrive_mj.provenance import atomic_write_bytes


def unit_label(dimension: str, units: Units) -> str:
    """The unit label of a dimension in the scenario's units, e.g. ``length/time`` -> ``L/T``."""
    if dimension in ("rad", "-"):
        return dimension
    if dimension in ("length", "time", "force", "mass"):
        return getattr(units, dimension)
    out = dimension
    for name in ("length", "time", "force", "mass"):
        label = getattr(units, name)
        if " " in label or "/" in label:
            label = f"({label})"
        out = out.replace(name, label)
    return out


@dataclass
class Response:
    """The time response of one engine to one scenario.

    Attributes
    ----------
    engine : str
        The engine's registry name (``mujoco``, ``reference:corrected``, ...).
    time : ndarray
        Uniform output grid [time].
    signals : dict of ndarray
        Every name of :data:`SIGNALS`, in the paper's frame and the scenario's units.
    units : Units
        Unit labels of the scenario.
    equilibrium_start, equilibrium_end : dict of float
        The engine's static equilibrium with the table held at s_start and at s_end.
    info : dict
        Solver details (JSON-serialisable).
    """

    engine: str
    time: np.ndarray
    signals: dict[str, np.ndarray]
    units: Units = field(default_factory=Units)
    equilibrium_start: dict[str, float] = field(default_factory=dict)
    equilibrium_end: dict[str, float] = field(default_factory=dict)
    info: dict[str, Any] = field(default_factory=dict)

    @classmethod
    def from_engine(cls, engine: str, out: EngineOutput, units: Units) -> Response:
        """Wrap an engine's plain output dict (docs/architecture.md)."""
        servo = all(k in out["signals"] for k in SERVO_SIGNALS)
        signals = {k: np.asarray(out["signals"][k], dtype=float) for k in signal_names(servo)}
        return cls(
            engine=engine,
            time=np.asarray(out["t"], dtype=float),
            signals=signals,
            units=units,
            equilibrium_start={k: float(v) for k, v in out["equilibrium_start"].items()},
            equilibrium_end={k: float(v) for k, v in out["equilibrium_end"].items()},
            info=dict(out.get("info", {})),
        )

    def __getitem__(self, name: str) -> np.ndarray:
        return self.signals[name]

    @property
    def servo(self) -> bool:
        """Whether the response is a servo drive's (it has :data:`SERVO_SIGNALS`)."""
        return all(k in self.signals for k in SERVO_SIGNALS)

    @property
    def names(self) -> tuple[str, ...]:
        """The response's signals in CSV order (:func:`feeddrive_mj.contract.signal_names`)."""
        return signal_names(self.servo)

    def unit(self, name: str) -> str:
        """Unit label of a signal, or of ``t``."""
        if name == "t":
            return self.units.time
        return unit_label({**SIGNALS, **SERVO_SIGNALS}[name][1], self.units)

    # ------------------------------------------------------------------ output
    def csv_bytes(self) -> bytes:
        """The CSV file: a header row (``t`` and the signal names), then one row per sample.

        Each value is the shortest decimal that reads back as the same float64 (``0.005``,
        ``6e-9``, ``-0``; written by pyarrow's C++ CSV writer), so :meth:`from_csv` recovers
        every value bit for bit.
        """
        import pyarrow as pa
        import pyarrow.csv as pa_csv

        names = ["t", *self.names]
        cols = [self.time, *(self.signals[k] for k in self.names)]
        table = pa.table(
            {n: np.asarray(c, dtype=np.float64) for n, c in zip(names, cols, strict=True)}
        )
        sink = pa.BufferOutputStream()
        pa_csv.write_csv(table, sink, write_options=pa_csv.WriteOptions(include_header=False))
        return (",".join(names) + "\n").encode("ascii") + sink.getvalue().to_pybytes()

    def csv_text(self) -> str:
        """:meth:`csv_bytes` as text."""
        return self.csv_bytes().decode("ascii")

    def to_csv(self, path: str | Path) -> Path:
        """Write :meth:`csv_bytes` atomically (a temporary file renamed into place)."""
        return atomic_write_bytes(Path(path), self.csv_bytes())

    @classmethod
    def from_csv(cls, path: str | Path, engine: str, units: Units | None = None) -> Response:
        """Read a CSV written by :meth:`to_csv` (equilibria and info are not in the CSV)."""
        with open(path, encoding="utf-8") as fh:
            header = next(csv.reader(fh))
        data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
        cols = {name: data[:, i] for i, name in enumerate(header)}
        missing = [k for k in ("t", *SIGNALS) if k not in cols]
        if missing:
            raise ValueError(f"{path}: missing column {missing[0]!r}")
        names = signal_names(all(k in cols for k in SERVO_SIGNALS))
        return cls(engine, cols["t"], {k: cols[k] for k in names}, units or Units())
