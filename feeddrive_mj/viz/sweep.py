"""Figures of a sweep's results table (docs/sweep.md).

- One axis (``sweep.png``): each metric against the axis, one panel per metric, the engines
  overlaid, each with its fitted power law ``y = C x^p`` drawn and its exponent ``p`` printed
  in the legend. An axis (or a metric) whose values span a decade or more is drawn on a log
  scale. A string axis (``motion.profile``) is drawn by category, with no fit.
- Two axes (``sweep_<engine>.png``, one per engine): a heat map per metric; points that do
  not fill a grid (``zip``, ``sample``) are drawn as coloured dots.

The input is the table as columns (``pyarrow.Table.to_pydict()``), rows with status ``ok`` only.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from matplotlib.colors import LogNorm, Normalize

from feeddrive_mj.analysis.powerlaw import fit_power_law, spans_decades, usable
from feeddrive_mj.viz.plots import provenance_metadata, save_figure, subplots
from feeddrive_mj.viz.style import (
    SWEEP_CMAP,
    SWEEP_COLUMNS,
    SWEEP_ENGINE_STYLE,
    SWEEP_FIT_LINE,
    SWEEP_PANEL_SIZE,
    engine_label,
    engine_look,
)
from feeddrive_mj.viz.sweep_rows import Columns, figure_metrics, ok_rows  # noqa: E402

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

_ok = ok_rows


def _panels(n: int) -> tuple[Figure, np.ndarray]:
    ncols = min(SWEEP_COLUMNS, n)
    nrows = (n + ncols - 1) // ncols
    w, h = SWEEP_PANEL_SIZE
    fig, axes = subplots(nrows, ncols, figsize=(w * ncols, h * nrows + 0.6), squeeze=False)
    for ax in axes.flat[n:]:
        ax.set_visible(False)
    return fig, axes


def plot_sweep_1d(data: Columns, axis: str, engines: Sequence[str]) -> Figure:
    """Each metric against the one axis, with a power-law fit per engine; returns the figure."""
    metrics = figure_metrics()
    fig, axes = _panels(len(metrics))
    categorical = any(isinstance(v, str) for v in data[axis])
    cats = list(dict.fromkeys(data[axis])) if categorical else []
    for ax, metric in zip(axes.flat, metrics, strict=False):
        for engine in engines:
            rows = _ok(data, engine)
            label, style = engine_look(engine, SWEEP_ENGINE_STYLE, dict(marker="o"))
            x = [data[axis][i] for i in rows]
            y = [data[metric][i] for i in rows]
            if categorical:
                ax.plot([cats.index(v) for v in x], y, ls="none", label=label, **style)
                continue
            fit = fit_power_law(x, y)
            if fit is not None:
                xs, _ = usable(x, y)
                grid = np.geomspace(xs.min(), xs.max(), 50)
                ax.plot(
                    grid,
                    fit["prefactor"] * grid ** fit["exponent"],
                    color=style.get("color"),
                    **SWEEP_FIT_LINE,
                )
                label = f"{label}: p = {fit['exponent']:.3g}"
            xv = [np.nan if v is None else v for v in x]
            yv = [np.nan if v is None else v for v in y]
            ax.plot(xv, yv, ls="none", label=label, **style)
        _scales(ax, data[axis], data[metric], categorical)
        if categorical:
            ax.set_xticks(range(len(cats)), cats, fontsize=7)
        ax.set_title(metric, fontsize=9)
        ax.set_xlabel(axis, fontsize=8)
        ax.grid(True, lw=0.3, alpha=0.5)
        ax.legend(fontsize=6, loc="best")
    fig.suptitle(f"sweep over {axis} (dashed: fitted power law y = C x^p)", fontsize=10)
    fig.tight_layout()
    return fig


def _scales(ax: Axes, x: Sequence[Any], y: Sequence[Any], categorical: bool) -> None:
    """Log scales where the values span decades."""
    if not categorical and spans_decades(x):
        ax.set_xscale("log")
    if spans_decades([v for v in y if v is not None and v > 0]) and all(
        v is None or v > 0 for v in y
    ):
        ax.set_yscale("log")


def _coords(values: Sequence[Any]) -> tuple[np.ndarray, list[str]]:
    """Numbers for plotting: the values, or category indices for strings (and their names)."""
    if any(isinstance(v, str) for v in values):
        cats = list(dict.fromkeys(values))
        return np.array([cats.index(v) for v in values], dtype=float), cats
    return np.array(values, dtype=float), []


def plot_sweep_2d(data: Columns, axes_keys: Sequence[str], engine: str) -> Figure:
    """Heat maps of each metric over the two axes for one engine; returns the figure."""
    kx, ky = axes_keys
    rows = _ok(data, engine)
    x, xcats = _coords([data[kx][i] for i in rows])
    y, ycats = _coords([data[ky][i] for i in rows])
    xu, yu = np.unique(x), np.unique(y)
    full = len(rows) == xu.size * yu.size and len(set(zip(x, y, strict=True))) == len(rows)
    metrics = figure_metrics()
    fig, axes = _panels(len(metrics))
    for ax, metric in zip(axes.flat, metrics, strict=False):
        z = np.array([np.nan if data[metric][i] is None else data[metric][i] for i in rows])
        pos = z[np.isfinite(z) & (z > 0)]
        log = pos.size == np.isfinite(z).sum() and pos.size > 0 and spans_decades(list(pos))
        norm = LogNorm() if log else Normalize()
        if full and xu.size > 1 and yu.size > 1:
            grid = np.full((yu.size, xu.size), np.nan)
            grid[np.searchsorted(yu, y), np.searchsorted(xu, x)] = z
            mesh = ax.pcolormesh(xu, yu, grid, shading="nearest", cmap=SWEEP_CMAP, norm=norm)
        else:
            mesh = ax.scatter(x, y, c=z, cmap=SWEEP_CMAP, norm=norm, s=18)
        fig.colorbar(mesh, ax=ax)
        for keys, cats, setter, scale in (
            (data[kx], xcats, ax.set_xticks, ax.set_xscale),
            (data[ky], ycats, ax.set_yticks, ax.set_yscale),
        ):
            if cats:
                setter(range(len(cats)), cats, fontsize=7)
            elif spans_decades(keys):
                scale("log")
        ax.set_title(metric, fontsize=9, pad=12)  # clear of the colour bar's scale factor
        ax.set_xlabel(kx, fontsize=8)
        ax.set_ylabel(ky, fontsize=8)
    label = engine_label(engine)
    fig.suptitle(f"sweep over {kx} and {ky}: {label}", fontsize=10)
    fig.tight_layout()
    return fig


def figure_name(engine: str) -> str:
    """File name of a 2-axis sweep's figure for an engine (``sweep_reference-corrected.png``)."""
    return f"sweep_{engine.replace(':', '-')}.png"


def save_sweep_figures(
    data: Columns, axes_keys: Sequence[str], engines: Sequence[str], out_dir: str | Path
) -> list[Path]:
    """Write the figures of a 1- or 2-axis sweep into ``out_dir``; returns their paths."""
    out = Path(out_dir)
    meta = provenance_metadata()
    if len(axes_keys) == 1:
        fig = plot_sweep_1d(data, axes_keys[0], engines)
        return [save_figure(fig, out / "sweep.png", meta)]
    if len(axes_keys) == 2:
        return [
            save_figure(plot_sweep_2d(data, axes_keys, e), out / figure_name(e), meta)
            for e in engines
            if _ok(data, e)
        ]
    return []
