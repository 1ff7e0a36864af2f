"""``report.html`` of a ``feeddrive modes`` folder: the frequency map and the receptance.

What the page shows (docs/browser.md): each mode's natural frequency against the table's
position s, the engines overlaid (modes.png); the receptance |G| of the cutting point at the
map's receptance positions on log-log axes (frf.png, upper panel) and its phase; the modes at
s_start and s_end as a sortable table; mode_shapes.png itself (a drawing of the machine, not a
plot of data), embedded.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from feeddrive_mj.provenance import provenance
from feeddrive_mj.viz.html.page import Page
from feeddrive_mj.viz.html.plots import Series, engine_order, engine_series, series_color, xy_figure

#: What the page draws: the ``ModesData`` protocol of :mod:`feeddrive_mj.viz.modes` (a
#: ``ModesResult``), named loosely here because that module imports matplotlib.
ModesData = Any


def _frequency_map(data: ModesData) -> object:
    du = data.units
    series = []
    for e in engine_order(list(data.modes)):
        per_s = data.modes[e]
        n = max(len(ms) for ms in per_s)
        for k in range(n):
            s = [p for p, ms in zip(data.positions, per_s, strict=True) if len(ms) > k]
            f = [du.frequency_of(ms[k].frequency) for ms in per_s if len(ms) > k]
            label = f"{e}: mode {k + 1} ({per_s[0][k].label})" if len(per_s[0]) > k else e
            base = engine_series(e, np.asarray(s), np.asarray(f), label)
            series.append(base)
    return xy_figure(
        series,
        title="Natural frequencies along the travel",
        x_label=f"s [{du.length}]",
        y_label=f"frequency [{du.frequency}]",
        markers=True,
    )


def _receptance(data: ModesData) -> tuple[object, object]:
    du = data.units
    f = du.frequency_of(np.asarray(data.omega))
    mag, phase = [], []
    for k, s in enumerate(data.frf_positions):
        for e in engine_order(list(data.frf)):
            g = np.asarray(data.frf[e][k]) * du.displacement_factor
            style = engine_series(e, f, np.abs(g))
            label = f"s = {s:.3g}, {style.label}"
            color = series_color(k)
            width, alpha = style.width, style.alpha
            mag.append(Series(label, f, np.abs(g), color, width, alpha))
            phase.append(Series(label, f, np.degrees(np.angle(g)), color, width, alpha))
    fig_mag = xy_figure(
        mag,
        title="Receptance of the cutting point, |G|",
        x_label=f"frequency [{du.frequency}]",
        y_label=f"|G| [{du.compliance}]",
        x_log=True,
        y_log=True,
    )
    fig_phase = xy_figure(
        phase,
        title="Receptance, phase",
        x_label=f"frequency [{du.frequency}]",
        y_label="phase [deg]",
        x_log=True,
        x_range=fig_mag.x_range,
    )
    return fig_mag, fig_phase


def modes_page(data: ModesData, folder: Path) -> Page:
    """The page of a modes folder (see the module docstring)."""
    from bokeh.layouts import column

    du = data.units
    sc = data.scenario
    page = Page(f"Modes of {sc.name}", provenance(sc))
    page.text(
        f"The machine linearized about its static equilibrium with the table held at "
        f"{len(data.positions)} positions from s = {data.positions[0]:g} to "
        f"{data.positions[-1]:g} {du.length}; engines: {', '.join(data.modes)}."
    )
    page.heading("Frequency map")
    page.bokeh(
        _frequency_map(data),
        "The counterpart of modes.png: each mode's undamped natural frequency against the "
        "table's position, the engines overlaid. Zoom, pan, hover for "
        "values, click a legend entry to hide it.",
    )
    page.heading("Receptance")
    page.bokeh(
        column(*_receptance(data), sizing_mode="stretch_width"),
        "The counterpart of frf.png: |G| and phase of the cutting point's vertical "
        "displacement per vertical force at the cutting point, at each receptance position "
        "(colour), the engines overlaid; log-log axes as in the PNG, the frequency axes linked.",
    )
    rows = []
    for e, by_pos in data.shapes.items():
        for where, modes in by_pos.items():
            s = data.shape_positions()[where]
            for m in modes:
                rows.append(
                    [e, where, s, m.number, du.frequency_of(m.frequency), m.damping_ratio, m.label]
                )
    page.heading("Modes at the travel's ends")
    page.table(
        ["engine", "where", "s", "mode", f"frequency [{du.frequency}]", "damping ratio", "label"],
        rows,
        "Click a header to sort.",
    )
    shapes = folder / "mode_shapes.png"
    if shapes.is_file():
        page.heading("Mode shapes")
        page.image(shapes, "mode_shapes.png: the shapes at s_start and s_end (drawn, not plotted).")
    return page


def write_modes_page(data: ModesData, folder: str | Path) -> Path:
    """Write ``folder/report.html``; returns its path."""
    folder = Path(folder)
    return modes_page(data, folder).write(folder / "report.html")
