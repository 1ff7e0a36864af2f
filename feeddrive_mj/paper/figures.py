"""The counterparts of the paper's Figures 5-14, drawn from the runs of the paper's presets.

Each figure overlays the paper's programs in the paper's line styles (solid, dashed, dash-dot)
and, for each program, both engines: the corrected reference as a thick, light line in the
program's style and MuJoCo as a thin dark line on top of it (agreement shows as one line).
After-stop figures use the time since the stop, ``t - T``, so programs of different T line up.

Dense lines are rasterized in the SVG files (the axes, text and legend stay vectors) and
min/max-decimated for drawing only when a line has many more samples than the axis has pixels;
every number in the report uses the full data.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from feeddrive_mj.viz.decimation import min_max
from feeddrive_mj.viz.plots import provenance_metadata, save_figure, subplots
from feeddrive_mj.viz.style import (
    FIGURE_COLORS,
    FIGURE_DASHES,
    FIGURE_ENGINE_LEGEND,
    FIGURE_ENGINES,
    axis_label,
    drawn_engines,
    engine_label,
    engine_style_key,
)

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from feeddrive_mj.results import Response
    from feeddrive_mj.runs.result import RunResult

# The engines' line widths, the programs' colours and dash patterns: feeddrive_mj.viz.style
# (FIGURE_ENGINES, FIGURE_ENGINE_LEGEND, FIGURE_COLORS, FIGURE_DASHES).

#: Lines longer than this many times the bucket count are min/max-decimated for drawing.
BUCKETS = 1500
#: Time after the stop shown by the after-stop figures (docs/conventions.md: at least 40).
AFTER_STOP_SPAN = 40.0

#: Bucket of the peak envelope drawn by "after-envelope" panels [time]: longer than the slowest
#: linear-mode period (2 pi / 1.37 = 4.6 time units) would hide the decay; this shows it.
ENVELOPE_BUCKET = 1.0

#: Which figure file is the README's key figure (h1 after the stop, three speeds).
KEY_FIGURE = "fig09"


@dataclass(frozen=True)
class Program:
    """One program drawn in a figure: preset, legend label, the paper's line style."""

    preset: str
    label: str
    style: str


@dataclass(frozen=True)
class FigureSpec:
    """One paper figure.

    ``panels`` is a sequence of ``(signal, window)``; window is "all" (0 .. t_end),
    "motion" (0 .. T), "after" (t - T in 0 .. AFTER_STOP_SPAN) or "after-envelope" (the
    same span, ``|x - x_eq(s_end)|`` as its peak envelope on a log scale, so that ratios
    between programs read as distances).
    """

    name: str
    paper: str
    title: str
    programs: tuple[Program, ...]
    panels: tuple[tuple[str, str], ...]


_CA = (
    Program("constant-acceleration-v0.01", "constant acceleration (type 1 of Fig. 5)", "solid"),
    Program("cycloidal-v0.01", "cycloidal, eq 29", "dashed"),
)
_SPEEDS = (
    Program("cycloidal-v0.01", "$v_{max}$ = 0.01 (T = 80)", "dashdot"),
    Program("cycloidal-v0.02", "$v_{max}$ = 0.02 (T = 40)", "solid"),
    Program("cycloidal-v0.04", "$v_{max}$ = 0.04 (T = 20)", "dashed"),
)
_TYPES = (
    Program("cycloidal-v0.01", "type 1, symmetric (r = 0.5)", "solid"),
    Program("asymmetric-r0.25", "type 2, early peak (r = 0.25)", "dashdot"),
    Program("asymmetric-r0.75", "type 3, late peak (r = 0.75)", "dashed"),
)

FIGURES: tuple[FigureSpec, ...] = (
    FigureSpec(
        "fig05",
        "Fig. 5",
        "velocity programs: constant acceleration vs cycloidal",
        _CA,
        (("v", "all"),),
    ),
    FigureSpec(
        "fig06",
        "Fig. 6",
        "table displacement h1: constant acceleration vs cycloidal",
        _CA,
        (("h1", "all"),),
    ),
    FigureSpec(
        "fig07", "Fig. 7", "velocity programs of three maximum speeds", _SPEEDS, (("v", "all"),)
    ),
    FigureSpec(
        "fig08",
        "Fig. 8",
        "table displacement h1 during the motion, three speeds",
        _SPEEDS,
        (("h1", "motion"),),
    ),
    FigureSpec(
        "fig09",
        "Fig. 9",
        "table displacement h1 after the stop, three speeds",
        _SPEEDS,
        (("h1", "after"), ("h1", "after-envelope")),
    ),
    FigureSpec(
        "fig10", "Fig. 10", "symmetric and asymmetric velocity programs", _TYPES, (("v", "all"),)
    ),
    FigureSpec(
        "fig11",
        "Fig. 11",
        "table displacement h1 during the motion, three types",
        _TYPES,
        (("h1", "motion"),),
    ),
    FigureSpec(
        "fig12",
        "Fig. 12",
        "table displacement h1 after the stop, three types",
        _TYPES,
        (("h1", "after"), ("h1", "after-envelope")),
    ),
    FigureSpec(
        "fig13",
        "Fig. 13",
        "vertical base displacement h3, three types",
        _TYPES,
        (("h3", "motion"), ("h3", "after")),
    ),
    FigureSpec(
        "fig14",
        "Fig. 14",
        "horizontal base displacement h5 after the stop, three types",
        _TYPES,
        (("h5", "after"), ("h5", "after-envelope")),
    ),
)


def decimate(t: np.ndarray, x: np.ndarray, buckets: int = BUCKETS) -> tuple[np.ndarray, np.ndarray]:
    """Min/max decimation for drawing (:func:`feeddrive_mj.viz.decimation.min_max`).

    Keeps every extreme, so the drawn envelope is the data's. Short lines are returned as is.
    """
    return min_max(t, x, buckets)


def peak_envelope(
    t: np.ndarray, x: np.ndarray, bucket: float = ENVELOPE_BUCKET
) -> tuple[np.ndarray, np.ndarray]:
    """Largest ``x`` per time bucket of length ``bucket``, at the bucket centres (drawing only)."""
    k = np.floor((t - t[0]) / bucket).astype(int)
    starts = np.flatnonzero(np.r_[True, k[1:] != k[:-1]])
    tc, peak = t[0] + (k[starts] + 0.5) * bucket, np.maximum.reduceat(x, starts)
    full = t[-1] - (t[0] + k[starts] * bucket) >= bucket * (1 - 1e-9)  # drop a partial last bucket
    full[:-1] = True
    return tc[full], peak[full]


def panel_window(resp: Response, T: float, window: str) -> tuple[np.ndarray, np.ndarray]:
    t = resp.time
    if window == "motion":
        mask = t <= T
    elif window.startswith("after"):
        mask = (t >= T) & (t <= T + AFTER_STOP_SPAN)
    else:
        mask = np.ones_like(t, dtype=bool)
    return t[mask], mask


def draw(spec: FigureSpec, results: Mapping[str, RunResult]) -> Figure:
    """Draw one figure; returns the matplotlib figure."""
    n = len(spec.panels)
    fig, axes = subplots(1, n, figsize=(7.6 if n == 1 else 11.5, 4.6), squeeze=False)
    engines = drawn_engines(sorted({e for r in results.values() for e in r.responses}))
    for ax, (signal, window) in zip(axes[0], spec.panels, strict=True):
        first = None
        for color, prog in zip(FIGURE_COLORS, spec.programs, strict=False):
            result = results[prog.preset]
            T = result.scenario.motion.T
            for engine in engines:
                if engine not in result.responses:
                    continue
                props = FIGURE_ENGINES[engine_style_key(engine)]
                resp = result.responses[engine]
                first = first or resp
                t, mask = panel_window(resp, T, window)
                x = resp.signals[signal][mask]
                if window.startswith("after"):
                    t = t - T
                if window == "after-envelope":
                    td, xd = peak_envelope(t, np.abs(x - resp.equilibrium_end[signal]))
                else:
                    td, xd = decimate(t, x)
                ax.plot(td, xd, color=color, ls=FIGURE_DASHES[prog.style], rasterized=True, **props)
            if window == "all" and signal != "v":
                ax.axvline(T, color=color, lw=0.8, ls=":", alpha=0.8)
        assert first is not None
        xlabel = axis_label(first, "t")
        if window.startswith("after"):
            xlabel = f"time since the stop, $t - T$ [{first.units.time}]"
        ax.set_xlabel(xlabel)
        ax.grid(True, lw=0.3, alpha=0.5)
        ax.margins(x=0)
        if window == "after-envelope":
            sym = axis_label(first, signal).split(" [")[0].strip("$")
            ax.set_yscale("log")
            ax.set_ylabel(f"$|{sym} - {sym}^{{eq}}(s_{{end}})|$ [{first.unit(signal)}]")
            ax.set_title(
                f"peak envelope (max per {ENVELOPE_BUCKET:g} time unit), log scale", fontsize=10
            )
        else:
            ax.set_ylabel(axis_label(first, signal))
            ax.ticklabel_format(axis="y", style="sci", scilimits=(-2, 3), useOffset=False)
            if n > 1:
                ax.set_title(
                    "during the motion" if window == "motion" else "after the stop", fontsize=10
                )
    _legend(axes[0][0], spec, engines)
    note = "thick light line: reference (corrected); thin dark line: MuJoCo"
    if any(w == "all" for s, w in spec.panels if s != "v"):
        note += "; dotted: stop at T"
    fig.suptitle(f"Counterpart of the paper's {spec.paper}: {spec.title}", fontsize=11)
    fig.text(0.5, 0.01, note, ha="center", va="bottom", fontsize=8, color="0.3")
    fig.tight_layout(rect=(0, 0.04, 1, 1))
    return fig


def _legend(ax: Axes, spec: FigureSpec, engines: list[str]) -> None:
    from matplotlib.lines import Line2D

    handles = [
        Line2D([], [], color=c, ls=FIGURE_DASHES[p.style], lw=2.0, label=p.label)
        for c, p in zip(FIGURE_COLORS, spec.programs, strict=False)
    ]
    handles += [
        Line2D([], [], label=engine_label(e), **FIGURE_ENGINE_LEGEND[engine_style_key(e)])
        for e in engines
    ]
    ax.legend(handles=handles, fontsize=8, loc="best", framealpha=0.85, handlelength=4.5)


def write_figures(
    results: Mapping[str, RunResult],
    out_dir: str | Path,
    specs: Sequence[FigureSpec] = FIGURES,
    formats: Sequence[str] = ("png", "svg"),
) -> list[dict[str, str]]:
    """Draw every figure and save it in each format (atomically).

    Returns
    -------
    list of dict
        Per figure: ``name``, ``paper`` figure, ``caption`` and the written ``files``.
    """
    out = Path(out_dir)
    meta = provenance_metadata()
    written = []
    for spec in specs:
        fig = draw(spec, results)
        files = []
        for i, fmt in enumerate(formats):
            path = out / f"{spec.name}.{fmt}"
            last = i == len(formats) - 1
            files.append(save_figure(fig, path, meta, close=last).name)
        written.append({**figure_record(spec), "files": files})
    return written


def figure_record(spec: FigureSpec, formats: Sequence[str] = ("png", "svg")) -> dict[str, Any]:
    """What :func:`write_figures` returns for ``spec``, known before it is drawn: ``name``,
    ``paper`` figure, ``caption`` and the ``files`` it writes in ``formats``."""
    return {
        "name": spec.name,
        "paper": spec.paper,
        "caption": f"Counterpart of the paper's {spec.paper}: {spec.title}",
        "files": [f"{spec.name}.{fmt}" for fmt in formats],
    }
