"""Labelled results: one engine's time response, and a scenario run on several engines.

:class:`Response` is modelled on python-control's ``TimeResponseData``: a time vector plus named
signals, each with a description and a unit, with :meth:`Response.to_csv` and
:meth:`Response.plot`. :class:`RunResult` bundles the responses of one scenario on several
engines with the agreement metrics between them.
"""

from __future__ import annotations

import csv
import io
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from feeddrive_mj.scenario import Scenario, Units

if TYPE_CHECKING:
    from matplotlib.figure import Figure

#: Signal name -> (description, dimension). Dimensions are turned into the scenario's unit labels
#: by :func:`unit_label`. Order = CSV column order.
SIGNALS: dict[str, tuple[str, str]] = {
    "s": ("travel of A along the base", "length"),
    "v": ("table speed along the base, V_Mt", "length/time"),
    "a": ("table acceleration along the base, a_Mt", "length/time^2"),
    "h1": ("displacement of A normal to the base, + toward the base", "length"),
    "h3": ("vertical displacement of D, + down", "length"),
    "h5": ("horizontal displacement of D, + right", "length"),
    "theta_M": ("table rotation", "rad"),
    "theta_B": ("base rotation", "rad"),
    "f_P": ("ball-screw thrust along x", "force"),
    "N": ("normal load on the guideway, f1+f2+f3+f4", "force"),
    "h1_dot": ("rate of h1", "length/time"),
    "h3_dot": ("rate of h3", "length/time"),
    "h5_dot": ("rate of h5", "length/time"),
    "theta_M_dot": ("rate of theta_M", "rad/time"),
    "theta_B_dot": ("rate of theta_B", "rad/time"),
}

#: Signals with a static equilibrium value (the deflections and the loads).
EQUILIBRIUM_KEYS = ("h1", "h3", "h5", "theta_M", "theta_B", "f_P", "N")

#: Signals of :meth:`Response.plot` and :meth:`RunResult.plot` (``response.png``), in axis order.
PLOT_SIGNALS = ("h1", "h3", "h5", "theta_M", "theta_B", "f_P")

#: Symbols for plot labels (matplotlib mathtext).
SYMBOLS: dict[str, str] = {
    "s": r"$s$",
    "v": r"$V_{Mt}$",
    "a": r"$a_{Mt}$",
    "h1": r"$h_1$",
    "h3": r"$h_3$",
    "h5": r"$h_5$",
    "theta_M": r"$\theta_M$",
    "theta_B": r"$\theta_B$",
    "f_P": r"$f_P$",
    "N": r"$N$",
    "h1_dot": r"$\dot h_1$",
    "h3_dot": r"$\dot h_3$",
    "h5_dot": r"$\dot h_5$",
    "theta_M_dot": r"$\dot\theta_M$",
    "theta_B_dot": r"$\dot\theta_B$",
}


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
        "mujoco", "reference:corrected" or "reference:as-printed".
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
    def from_engine(cls, engine: str, out: dict[str, Any], units: Units) -> Response:
        """Wrap an engine's plain output dict (docs/architecture.md)."""
        signals = {k: np.asarray(out["signals"][k], dtype=float) for k in SIGNALS}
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

    def unit(self, name: str) -> str:
        """Unit label of a signal, or of ``t``."""
        if name == "t":
            return self.units.time
        return unit_label(SIGNALS[name][1], self.units)

    def label(self, name: str) -> str:
        """Axis label: symbol and unit, e.g. ``$h_1$ [L]``."""
        if name == "t":
            return f"$t$ [{self.units.time}]"
        return f"{SYMBOLS[name]} [{self.unit(name)}]"

    # ------------------------------------------------------------------ output
    def csv_text(self) -> str:
        """The CSV text: one header row (``t`` and the signal names), then one row per sample."""
        buf = io.StringIO()
        cols = [self.time, *(self.signals[k] for k in SIGNALS)]
        # %.17g round-trips every float64 exactly.
        np.savetxt(
            buf,
            np.column_stack(cols),
            fmt="%.17g",
            delimiter=",",
            comments="",
            header=",".join(["t", *SIGNALS]),
        )
        return buf.getvalue()

    def to_csv(self, path: str | Path) -> Path:
        """Write :meth:`csv_text` atomically (a temporary file renamed into place)."""
        from feeddrive_mj.provenance import atomic_write_text

        return atomic_write_text(Path(path), self.csv_text())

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
        return cls(engine, cols["t"], {k: cols[k] for k in SIGNALS}, units or Units())

    def plot(self, names: tuple[str, ...] = PLOT_SIGNALS) -> Figure:
        """Plot signals against time, one axis per signal; returns the matplotlib figure."""
        from feeddrive_mj.plots import plot_responses

        return plot_responses({self.engine: self}, names=names)


@dataclass
class RunResult:
    """A scenario run on one or more engines.

    Attributes
    ----------
    scenario : Scenario
        The validated input.
    responses : dict of Response
        By engine name ("mujoco", "reference:corrected", "reference:as-printed").
    timings : dict of float
        Wall time per engine [s]. Not part of any written file (outputs are deterministic).
    """

    scenario: Scenario
    responses: dict[str, Response]
    timings: dict[str, float] = field(default_factory=dict)

    @property
    def mujoco(self) -> Response:
        """The MuJoCo response."""
        return self.responses["mujoco"]

    @property
    def reference(self) -> Response:
        """The reference response (the ``corrected`` variant if it was run)."""
        for key in ("reference:corrected", "reference:as-printed"):
            if key in self.responses:
                return self.responses[key]
        raise KeyError("no reference response in this result")

    def summary(self) -> dict[str, Any]:
        """summary.json content: peaks per engine and signal, agreement, parameters, versions."""
        from feeddrive_mj.compare import summarize

        return summarize(self)

    def write(self, out_dir: str | Path, plot: bool = True) -> dict[str, Path]:
        """Write the CSV files, summary.json, scenario.toml and response.png into ``out_dir``.

        Every file is written to a temporary name and renamed into place, so an interrupted
        run never leaves a truncated file under a final name.
        """
        from feeddrive_mj.provenance import atomic_write_text

        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        written: dict[str, Path] = {}
        n_ref = sum(1 for name in self.responses if name.startswith("reference"))
        for name, resp in self.responses.items():
            fname = (
                "reference.csv" if n_ref == 1 and name.startswith("reference") else csv_name(name)
            )
            written[fname] = resp.to_csv(out / fname)
        written["scenario.toml"] = atomic_write_text(out / "scenario.toml", self.scenario.to_toml())
        summary = self.summary()
        written["summary.json"] = atomic_write_text(
            out / "summary.json", json.dumps(summary, indent=2, sort_keys=False) + "\n"
        )
        if plot:
            from feeddrive_mj.plots import save_response_figure

            written["response.png"] = save_response_figure(self, out / "response.png")
        return written

    def plot(self, names: tuple[str, ...] = PLOT_SIGNALS) -> Figure:
        """Overlay the engines; returns the matplotlib figure."""
        from feeddrive_mj.plots import plot_responses

        return plot_responses(self.responses, names=names, scenario=self.scenario)


def csv_name(engine: str) -> str:
    """File name of an engine's CSV when several reference variants are written side by side.

    mujoco.csv, reference.csv (corrected) and reference-as-printed.csv; with a single reference
    variant, :meth:`RunResult.write` names it reference.csv whatever the variant.
    """
    if engine == "mujoco":
        return "mujoco.csv"
    if engine == "reference:corrected":
        return "reference.csv"
    return "reference-" + engine.split(":", 1)[1] + ".csv"
