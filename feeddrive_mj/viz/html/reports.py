"""``report.html`` beside ``report.md`` (``feeddrive reproduce``) and ``design.md`` (``design``).

Both pages are the Markdown report itself (:mod:`.markdown`: its text, its tables, sortable
when long, its figures) plus interactive counterparts of the figures:

- the reproduce report: each paper figure's curves (every panel, every program in its colour,
  both engines overlaid; the data cut as the PNG cuts it, by :mod:`feeddrive_mj.paper.page`)
  in place of its PNG, and the videos of ``videos/`` embedded when they were made;
- the design report: the ranking (each candidate's score per engine on a log axis, best at
  the top) and every PNG of ``figures/`` embedded with its name.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from feeddrive_mj.viz.html.markdown import markdown_page, write_markdown_page
from feeddrive_mj.viz.html.plots import Series, engine_series, grid, series_color, xy_figure
from feeddrive_mj.viz.style import HTML_PLOT_HEIGHT, HTML_TABLE_ROW_HEIGHT


@dataclass(frozen=True)
class Panel:
    """One panel of a paper figure, as drawn data: axis labels, log y, and its curves.

    ``curves`` are ``(program label, program index, engine, x, y)``: the colour is the
    program's, the width and opacity the engine's.
    """

    title: str
    x_label: str
    y_label: str
    y_log: bool
    curves: Sequence[tuple[str, int, str, np.ndarray, np.ndarray]]


def paper_figure(panels: Sequence[Panel]) -> Any:
    """The interactive counterpart of one paper figure (see the module docstring)."""
    figs = []
    for p in panels:
        series = []
        for label, k, engine, x, y in p.curves:
            style = engine_series(engine, x, y)
            series.append(
                Series(f"{label}: {style.label}", x, y, series_color(k), style.width, style.alpha)
            )
        figs.append(
            xy_figure(series, title=p.title, x_label=p.x_label, y_label=p.y_label, y_log=p.y_log)
        )
    return grid(figs, 1 if len(figs) == 1 else 2)


def write_reproduce_page(
    report_md: str | Path,
    figures: Mapping[str, Sequence[Panel]],
    provenance: Mapping[str, Any],
) -> Path:
    """``report.html`` beside the reproduce report.

    ``figures`` maps each figure's path in report.md (``figures/fig05.png``) to its panels;
    the videos under ``videos/`` beside the report are embedded.
    """
    md = Path(report_md)
    interactive = {src: paper_figure(panels) for src, panels in figures.items()}
    folder = md.parent / "videos"
    videos = sorted(folder.glob("*.mp4")) if folder.is_dir() else []
    return write_markdown_page(md, interactive=interactive, provenance=provenance, videos=videos)


def ranking_figure(doc: Mapping[str, Any]) -> Any:
    """The ranking: each candidate's score per engine, log axis, the best at the top."""
    from bokeh.models import ColumnDataSource, HoverTool
    from bokeh.plotting import figure

    e = doc["deciding_engine"]
    names = list(doc["ranking"][e])
    by_name = {r["name"]: r for r in doc["candidates"]}
    labels = [n + (" (paper)" if by_name[n].get("paper") else "") for n in names]
    fig = figure(
        y_range=labels[::-1],
        x_axis_type="log",
        height=max(HTML_PLOT_HEIGHT, HTML_TABLE_ROW_HEIGHT * len(names) // 2 + 80),
        sizing_mode="stretch_width",
        tools="pan,box_zoom,wheel_zoom,reset,save",
        title=f"{doc['scenario']}: {len(names)} programs of T_move = {doc['T_move']:g}",
        x_axis_label="score (residual vibration after the stop / the given program's)",
    )
    renderers = []
    for k, engine in enumerate(doc["engines"]):
        scores = [by_name[n]["engines"][engine]["score"] for n in names]
        style = engine_series(engine, np.zeros(0), np.zeros(0))
        src = ColumnDataSource({"x": scores, "y": labels, "engine": [style.label] * len(names)})
        renderers.append(
            fig.scatter(
                "x",
                "y",
                source=src,
                size=8 - 3 * k,
                color=style.color,
                alpha=max(style.alpha, 0.6),
                legend_label=style.label,
            )
        )
    fig.add_tools(
        HoverTool(
            renderers=renderers,
            tooltips=[("program", "@y"), ("engine", "@engine"), ("score", "@x{0.[000]e+0}")],
        )
    )
    fig.legend.click_policy = "hide"
    fig.legend.location = "bottom_right"
    fig.yaxis.major_label_text_font_size = "7pt"
    return fig


def write_design_page(folder: str | Path, doc: Mapping[str, Any]) -> Path:
    """``report.html`` beside design.md: the report, the ranking, the figures embedded."""
    folder = Path(folder)
    page = markdown_page(
        (folder / "design.md").read_text(encoding="utf-8"),
        folder,
        provenance=doc.get("provenance", {}),
    )
    page.heading("Ranking")
    page.bokeh(
        ranking_figure(doc),
        "The counterpart of figures/ranking.png: every candidate's "
        "score on each engine (log axis; the best at the top). Hover for the values, "
        "zoom with the box or the wheel.",
    )
    figures = sorted((folder / "figures").glob("*.png")) if (folder / "figures").is_dir() else []
    if figures:
        page.heading("Figures")
        for png in figures:
            page.image(png, f"figures/{png.name}")
    return page.write(folder / "report.html")
