"""``report.html`` of a ``feeddrive modes`` folder: the frequency map and the receptance.

What the page shows (docs/browser.md): each mode's natural frequency against the table's
position s, the engines overlaid (modes.png); the receptance |G| of the cutting point at the
map's receptance positions on log-log axes (frf.png, upper panel) and its phase, and for a servo
drive the horizontal one beside (frf.png, right); the modes at s_start and s_end as a sortable
table (a servo drive's poles with their kind); mode_shapes.png itself (a drawing of the machine,
not a plot of data), embedded.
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


def _receptance(data: ModesData, horizontal: bool = False) -> tuple[object, object]:
    du = data.units
    f = du.frequency_of(np.asarray(data.omega))
    frf = data.frf_x if horizontal else data.frf
    what = "horizontal (-x per f_cx)" if horizontal else "vertical"
    mag, phase = [], []
    for k, s in enumerate(data.frf_positions):
        for e in engine_order(list(frf)):
            g = np.asarray(frf[e][k]) * du.displacement_factor
            style = engine_series(e, f, np.abs(g))
            label = f"s = {s:.3g}, {style.label}"
            color = series_color(k)
            width, alpha = style.width, style.alpha
            mag.append(Series(label, f, np.abs(g), color, width, alpha))
            phase.append(Series(label, f, np.degrees(np.angle(g)), color, width, alpha))
    fig_mag = xy_figure(
        mag,
        title=f"Receptance of the cutting point, {what}, |G|",
        x_label=f"frequency [{du.frequency}]",
        y_label=f"|G| [{du.compliance}]",
        x_log=True,
        y_log=True,
    )
    fig_phase = xy_figure(
        phase,
        title=f"Receptance, {what}, phase",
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
    held = (
        "The closed loop (servo drive) linearized about its rest on the reference r = s at "
        if sc.drive is not None
        else "The machine linearized about its static equilibrium with the table held at "
    )
    page.text(
        f"{held}"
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
    if data.frf_x:
        page.bokeh(
            column(*_receptance(data, True), sizing_mode="stretch_width"),
            "The counterpart of frf.png's right column: the closed loop's horizontal "
            "receptance, the cutting point's displacement along -x per force along -x (the way "
            "f_cx acts): the servo drive's dynamic stiffness seen at the tool.",
        )
    servo = data.scenario.drive is not None
    rows = []
    for e, by_pos in data.shapes.items():
        for where, modes in by_pos.items():
            s = data.shape_positions()[where]
            for m in modes:
                row = [e, where, s, m.number, du.frequency_of(m.frequency), m.damping_ratio]
                rows.append([*row, m.label, *([getattr(m, "kind", "")] if servo else [])])
    page.heading(
        "Poles of the closed loop at the travel's ends" if servo else "Modes at the travel's ends"
    )
    head = ["engine", "where", "s", "mode", f"frequency [{du.frequency}]", "damping ratio"]
    page.table(
        [*head, "label", *(["kind"] if servo else [])],
        rows,
        "Click a header to sort."
        + (" Real poles: frequency |lambda|, damping ratio 1 (docs/modes.md)." if servo else ""),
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
