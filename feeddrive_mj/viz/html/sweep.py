"""``report.html`` of a sweep folder: the results table, sortable, and the sweep's figures.

What the page shows (docs/browser.md): one axis, each metric against it with the engines
overlaid and the fitted power law dashed (sweep.png), log axes where the values span a decade
or more, as in the PNG; two axes, each metric as coloured points over the two axes per engine
(sweep_<engine>.png); every row of results.csv in a sortable table.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from feeddrive_mj.analysis.powerlaw import fit_power_law, spans_decades, usable
from feeddrive_mj.provenance import provenance
from feeddrive_mj.viz.html.page import Page, data_table
from feeddrive_mj.viz.html.plots import Series, engine_order, engine_series, grid, xy_figure
from feeddrive_mj.viz.style import HTML_PLOT_HEIGHT
from feeddrive_mj.viz.sweep_rows import Columns, figure_metrics, ok_rows

#: Points in a fitted power law's drawn line.
FIT_POINTS = 50


def _positive_log(values: Sequence[Any]) -> bool:
    vals = [v for v in values if v is not None]
    return bool(vals) and all(v > 0 for v in vals) and spans_decades(vals)


def one_axis_figures(data: Columns, axis: str, engines: Sequence[str]) -> list[Any]:
    """Each metric against ``axis``, the engines overlaid with their power-law fits."""
    figs = []
    numeric = not any(isinstance(v, str) for v in data[axis])
    for metric in figure_metrics():
        series = []
        for e in engine_order(list(engines)):
            rows = ok_rows(data, e)
            x = [data[axis][i] for i in rows]
            y = [data[metric][i] for i in rows]
            if not numeric or not rows:
                continue
            base = engine_series(
                e, np.asarray(x, float), np.asarray([np.nan if v is None else v for v in y], float)
            )
            fit = fit_power_law(x, y)
            label = base.label
            if fit is not None:
                xs, _ = usable(x, y)
                g = np.geomspace(xs.min(), xs.max(), FIT_POINTS)
                label = f"{base.label}: p = {fit['exponent']:.3g}"
                series.append(
                    Series(
                        f"{label} (fit)",
                        g,
                        fit["prefactor"] * g ** fit["exponent"],
                        base.color,
                        1.0,
                        base.alpha,
                        "dashed",
                    )
                )
            series.append(Series(label, base.x, base.y, base.color, base.width, base.alpha, "none"))
        figs.append(
            xy_figure(
                series,
                title=metric,
                x_label=axis,
                y_label=metric,
                x_log=numeric and spans_decades(data[axis]),
                y_log=_positive_log(data[metric]),
            )
        )
    return figs


def two_axis_figures(data: Columns, axes: Sequence[str], engine: str) -> list[Any]:
    """Each metric as coloured points over the two axes for one engine (colour bar beside)."""
    from bokeh.models import ColorBar, ColumnDataSource, HoverTool
    from bokeh.plotting import figure
    from bokeh.transform import linear_cmap, log_cmap

    kx, ky = axes
    rows = ok_rows(data, engine)
    figs = []
    for metric in figure_metrics():
        z = np.array([np.nan if data[metric][i] is None else data[metric][i] for i in rows], float)
        src = ColumnDataSource(
            {"x": [data[kx][i] for i in rows], "y": [data[ky][i] for i in rows], "z": z}
        )
        finite = z[np.isfinite(z)]
        lo, hi = (float(finite.min()), float(finite.max())) if finite.size else (0.0, 1.0)
        log = finite.size > 0 and lo > 0 and spans_decades(list(finite))
        cmap = (log_cmap if log else linear_cmap)("z", "Viridis256", lo, hi)
        fig = figure(
            title=f"{metric}: {engine}",
            height=HTML_PLOT_HEIGHT,
            sizing_mode="stretch_width",
            tools="pan,box_zoom,wheel_zoom,reset,save",
            x_axis_label=kx,
            y_axis_label=ky,
            x_axis_type="log" if spans_decades(data[kx]) else "linear",
            y_axis_type="log" if spans_decades(data[ky]) else "linear",
        )
        r = fig.scatter("x", "y", source=src, size=9, color=cmap)
        fig.add_layout(ColorBar(color_mapper=cmap["transform"], width=8), "right")
        fig.add_tools(
            HoverTool(renderers=[r], tooltips=[(kx, "@x"), (ky, "@y"), (metric, "@z{0.[000]e+0}")])
        )
        figs.append(fig)
    return figs


def sweep_page(data: Columns, axes: Sequence[str], engines: Sequence[str], folder: Path) -> Page:
    """The page of a sweep folder (see the module docstring)."""
    n_runs = len(set(data.get("run_id", [])))
    page = Page(f"Sweep {folder.name}", provenance())
    page.text(
        f"{n_runs} runs over {', '.join(axes)} on {', '.join(engines)}; "
        f"{len(data['engine'])} rows in results.csv."
    )
    numeric = len(axes) == 1 and not any(isinstance(v, str) for v in data[axes[0]])
    if numeric:
        page.heading("Metrics against the axis")
        page.bokeh(
            grid(one_axis_figures(data, axes[0], engines), 3),
            "The counterpart of sweep.png: each metric against the axis, the engines "
            "overlaid, the fitted power law y = C x^p dashed with its exponent in the "
            "legend; log axes where the values span a decade or more.",
        )
    elif len(axes) == 2:
        for e in engines:
            if ok_rows(data, e):
                page.heading(f"Metrics over the two axes: {e}")
                page.bokeh(
                    grid(two_axis_figures(data, axes, e), 3),
                    f"The counterpart of the 2-axis sweep figure of {e}: each run a "
                    "point coloured by the metric (log colour scale where it spans "
                    "decades).",
                )
    page.heading("Results")
    headers = list(data)
    rows = [[data[h][i] for h in headers] for i in range(len(data[headers[0]]))]
    page.bokeh(
        data_table(headers, rows),
        "Every row of results.csv (one per run and engine); click a header to sort.",
    )
    return page


def write_sweep_page(
    data: Columns, axes: Sequence[str], engines: Sequence[str], folder: str | Path
) -> Path:
    """Write ``folder/report.html``; returns its path."""
    folder = Path(folder)
    return sweep_page(data, axes, engines, folder).write(folder / "report.html")
