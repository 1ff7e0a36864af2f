"""Bokeh figures of the pages: time histories with the engines overlaid, x-y plots.

Every figure pans, zooms (box, wheel) and resets, shows values on hover and hides a series
when its legend entry is clicked. Time histories of one page share their time axis, so a zoom
on one zooms all. Curves longer than :data:`MAX_POINTS` are thinned for display only by
:func:`decimate` (the bucket's first, smallest, largest and last sample, so every peak stays);
the data files keep every sample, and the page says so.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from feeddrive_mj.viz.decimation import min_max
from feeddrive_mj.viz.style import (
    HTML_ENGINE_STYLE,
    HTML_PLOT_HEIGHT,
    HTML_SERIES_COLORS,
    HTML_STOP_LINE,
    drawing_order,
    engine_label,
    engine_style_key,
)

#: A displayed curve keeps at most this many points (a 120-time-unit run has 24 001 samples:
#: 6 signals x 3 engines at full length would put 2.3 MB of data on a run page; thinned, the
#: page stays well under its 5 MB budget).
MAX_POINTS = 4000
#: A plot is tall enough for its legend: this many pixels per entry (and 60 for the axes).
LEGEND_ROW_PX = 21
#: A legend of more entries than this is drawn beside the plot.
LEGEND_INSIDE = 3
#: Tools of every figure.
TOOLS = "pan,box_zoom,wheel_zoom,reset,save"


def decimate(
    x: np.ndarray, y: np.ndarray, max_points: int = MAX_POINTS
) -> tuple[np.ndarray, np.ndarray]:
    """Thin a curve for display to at most ``max_points`` points, every extreme kept.

    The min/max rule of the static figures (:func:`feeddrive_mj.viz.decimation.min_max`).
    """
    return min_max(np.asarray(x), np.asarray(y), max(1, max_points // 2))


@dataclass(frozen=True)
class Series:
    """One curve: its legend label, data and look (colour, width [px], alpha, dash).

    ``dash`` is a Bokeh dash pattern ("solid", "dashed", ...) or "none": markers only.
    """

    label: str
    x: np.ndarray
    y: np.ndarray
    color: str
    width: float = 1.5
    alpha: float = 1.0
    dash: str = "solid"


def engine_series(engine: str, x: np.ndarray, y: np.ndarray, label: str | None = None) -> Series:
    """A curve of one engine in its page style (``HTML_ENGINE_STYLE`` of viz/style.py)."""
    color, width, alpha = HTML_ENGINE_STYLE.get(
        engine_style_key(engine) or "", (HTML_SERIES_COLORS[-1], 1.5, 1.0)
    )
    return Series(label or engine_label(engine), x, y, color, width, alpha)


def engine_order(engines: Sequence[str]) -> list[str]:
    """The engines in drawing order: the styled ones bottom to top, then the rest."""
    return drawing_order(engines, HTML_ENGINE_STYLE)


def xy_figure(
    series: Sequence[Series],
    *,
    title: str,
    x_label: str,
    y_label: str,
    x_log: bool = False,
    y_log: bool = False,
    x_range: Any = None,
    markers: bool = False,
    vlines: Sequence[float] = (),
    max_points: int = MAX_POINTS,
    height: int | None = None,
) -> Any:
    """A Bokeh figure of the series, hover showing x and y.

    Each series is a line in its dash pattern, or markers where its dash is "none"; with
    ``markers`` every line gets markers too.
    """
    from bokeh.models import ColumnDataSource, HoverTool, Span
    from bokeh.plotting import figure

    kw: dict[str, Any] = {}
    if x_range is not None:
        kw["x_range"] = x_range
    fig = figure(
        title=title,
        height=height or max(HTML_PLOT_HEIGHT, LEGEND_ROW_PX * len(series) + 60),
        sizing_mode="stretch_width",
        tools=TOOLS,
        active_scroll="wheel_zoom",
        x_axis_type="log" if x_log else "linear",
        y_axis_type="log" if y_log else "linear",
        x_axis_label=x_label,
        y_axis_label=y_label,
        **kw,
    )
    renderers = []
    for s in series:
        x, y = decimate(np.asarray(s.x, dtype=float), np.asarray(s.y, dtype=float), max_points)
        if x_log or y_log:  # a log axis draws no zero or negative value
            ok = np.ones(len(x), dtype=bool)
            if x_log:
                ok &= x > 0
            if y_log:
                ok &= y > 0
            x, y = x[ok], y[ok]
        # float32 for display: 7 significant digits, half the bytes (the data files are exact)
        src = ColumnDataSource({"x": x.astype(np.float32), "y": y.astype(np.float32)})
        # the renderer's name is the hover's label ($name): no per-point label column
        style = dict(color=s.color, alpha=s.alpha, legend_label=s.label, name=s.label)
        if s.dash == "none" or markers:
            renderers.append(fig.scatter("x", "y", source=src, size=3 + 1.5 * s.width, **style))
        if s.dash != "none":
            renderers.append(
                fig.line("x", "y", source=src, line_dash=s.dash, line_width=s.width, **style)
            )
    for r in renderers:  # no selection tool, no muting legend: BokehJS derives them if asked
        r.nonselection_glyph = r.muted_glyph = "auto"
    for v in vlines:
        fig.add_layout(Span(location=v, dimension="height", **HTML_STOP_LINE))
    fig.add_tools(
        HoverTool(
            renderers=renderers,
            tooltips=[("", "$name"), (x_label, "@x{0.[000]e+0}"), (y_label, "@y{0.[0000]e+0}")],
            mode="mouse",
        )
    )
    if series:
        fig.legend.click_policy = "hide"
        fig.legend.label_text_font_size = "8pt"
        fig.legend.background_fill_alpha = 0.6
        if len(series) > LEGEND_INSIDE:  # a long legend goes beside the plot, not over it
            fig.add_layout(fig.legend[0], "right")
        else:
            fig.legend.location = "top_left"
    return fig


def time_histories(
    curves: Mapping[str, Mapping[str, tuple[np.ndarray, np.ndarray]]],
    labels: Mapping[str, str],
    *,
    time_label: str,
    stop: float | None = None,
    max_points: int = MAX_POINTS,
) -> list[Any]:
    """One figure per signal, the engines overlaid, one shared (linked) time axis.

    Parameters
    ----------
    curves : mapping
        Signal -> engine -> (t, y).
    labels : mapping
        Signal -> its axis label with unit.
    time_label : str
        The time axis label with unit.
    stop : float, optional
        The stop time T, marked by a dotted line.
    """
    figs: list[Any] = []
    x_range = None
    for signal, by_engine in curves.items():
        series = [engine_series(e, *by_engine[e]) for e in engine_order(list(by_engine))]
        fig = xy_figure(
            series,
            title=labels.get(signal, signal),
            x_label=time_label,
            y_label=labels.get(signal, signal),
            x_range=x_range,
            vlines=() if stop is None else (stop,),
            max_points=max_points,
        )
        fig.name = f"time-history:{signal}"  # the tests find the plot by this name
        x_range = fig.x_range
        figs.append(fig)
    return figs


def grid(figs: Sequence[Any], columns: int = 2) -> Any:
    """The figures in a grid of ``columns``, stretched to the page width."""
    from bokeh.layouts import gridplot

    rows = [list(figs[k : k + columns]) for k in range(0, len(figs), columns)]
    if rows and len(rows[-1]) < columns:
        rows[-1] += [None] * (columns - len(rows[-1]))
    return gridplot(rows, sizing_mode="stretch_width", toolbar_location="right")


def series_color(k: int) -> str:
    """The k-th colour of :data:`~feeddrive_mj.viz.style.HTML_SERIES_COLORS` (cycling)."""
    return HTML_SERIES_COLORS[k % len(HTML_SERIES_COLORS)]
