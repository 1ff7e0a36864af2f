"""Figures of ``feeddrive modes``: the frequency map, the mode shapes and the receptance.

- ``modes.png``/``.svg`` (:func:`plot_frequency_map`): each mode's undamped natural frequency
  against the table's position, one panel per mode so that a few per cent of variation shows,
  the engines overlaid (the reference a wide light line, MuJoCo a thin dark one with dots);
- ``mode_shapes.png``/``.svg`` (:func:`plot_mode_shapes`): the base and the table drawn in the
  paper's frame (y down) at s_start and s_end, undeformed and displaced along each mode shape;
- ``frf.png``/``.svg`` (:func:`plot_receptance`): |G| and phase of the cutting point's
  receptance at five positions, both engines.

Frequencies and displacements are in the units of
:func:`feeddrive_mj.analysis.modes.display_units`. The functions take the plain data of a
finished map (:class:`ModesData`, e.g. ``feeddrive_mj.runs.modes.ModesResult``) and run no
engine.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np

from feeddrive_mj.analysis import modes as am
from feeddrive_mj.inputs.scenario import Machine, Scenario
from feeddrive_mj.viz.plots import provenance_metadata, save_figure, subplots
from feeddrive_mj.viz.style import (
    FIGURE_ENGINE_LEGEND,
    FIGURE_ENGINES,
    FRF_POSITION_CMAP,
    FRF_POSITION_RANGE,
    MODE_DRAWN_AMPLITUDE,
    MODE_LINE_COLOR,
    MODE_MAP_MARKERS,
    MODE_UNDEFORMED_STYLE,
    drawing_order,
    engine_label,
    engine_look,
    engine_style_key,
)

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

#: Line properties of engines not in FIGURE_ENGINES (e.g. the as-printed reference).
_OTHER_ENGINE = dict(lw=1.2, ls="--", alpha=0.9)


class ModesData(Protocol):
    """What the figures draw: a finished map (see ``feeddrive_mj.runs.modes.ModesResult``)."""

    scenario: Scenario
    positions: tuple[float, ...]
    modes: dict[str, list[list[am.Mode]]]
    shapes: dict[str, dict[str, list[am.Mode]]]
    frf_positions: tuple[float, ...]
    omega: np.ndarray
    frf: dict[str, np.ndarray]
    frf_x: dict[str, np.ndarray]

    @property
    def units(self) -> am.DisplayUnits: ...

    def shape_positions(self) -> dict[str, float]: ...


def _engine_lines(engines: Sequence[str]) -> list[tuple[str, str, dict[str, Any]]]:
    """(engine, label, line properties) in drawing order: the FIGURE_ENGINES styles first."""
    return [
        (e, *engine_look(e, FIGURE_ENGINES, _OTHER_ENGINE))
        for e in drawing_order(engines, FIGURE_ENGINES)
    ]


def _engine_handles(engines: Sequence[str]) -> list[Any]:
    """Legend entries of the engines drawn (program-neutral greys)."""
    from matplotlib.lines import Line2D

    handles = []
    for e, label, props in _engine_lines(engines):
        key = engine_style_key(e)
        if key in FIGURE_ENGINE_LEGEND:
            handles.append(Line2D([], [], label=label, **FIGURE_ENGINE_LEGEND[key]))
        else:
            handles.append(Line2D([], [], color="0.3", label=engine_label(e), **props))
    return handles


# --------------------------------------------------------------------------------------------
# Frequency against position
# --------------------------------------------------------------------------------------------


def plot_frequency_map(data: ModesData) -> Figure:
    """One panel per mode: frequency [shown unit] against s, every engine overlaid."""
    du = data.units
    engines = list(data.modes)
    ranges = am.frequency_ranges(data.positions, data.modes[engines[0]], du)
    n = len(ranges)
    fig, axes = subplots(n, 1, figsize=(8.0, 1.55 * n + 1.1), sharex=True, squeeze=False)
    s = np.asarray(data.positions)
    for k, ax in enumerate(axes[:, 0]):
        for e, _, props in _engine_lines(engines):
            f = du.frequency_of(am.frequencies(data.modes[e]))
            if f.shape[1] <= k:
                continue
            marker = MODE_MAP_MARKERS.get(engine_style_key(e) or "", {})
            ax.plot(s, f[:, k], color=MODE_LINE_COLOR, **props, **marker)
        r = ranges[k]
        real = getattr(data.modes[engines[0]][0][k], "kind", "") == "real" if k < len(
            data.modes[engines[0]][0]) else False  # fmt: skip
        ax.text(
            0.01, 0.92, f"{'real pole' if real else 'mode'} {k + 1}: {r['label']}   "
            f"({r['min']:.4g} .. {r['max']:.4g} "
            f"{du.frequency}, {100.0 * r['variation']:.2g} %)", transform=ax.transAxes,
            va="top", fontsize=8.5,
        )  # fmt: skip
        ax.set_ylabel(f"f [{du.frequency}]", fontsize=8.5)
        ax.grid(True, lw=0.3, alpha=0.5)
        ax.margins(y=0.35)
        ax.ticklabel_format(axis="y", useOffset=False)
    axes[-1, 0].set_xlabel(f"table position s [{du.length}]")
    fig.legend(handles=_engine_handles(engines), loc="upper right", ncol=2, fontsize=7.5,
               frameon=False)  # fmt: skip
    title = (
        "closed-loop poles |lambda| at rest on r = s (real poles: 1 / time constant)"
        if data.scenario.drive is not None
        else "undamped natural frequencies with the table held at s"
    )
    fig.suptitle(f"{data.scenario.name}: {title}", fontsize=10, x=0.02, ha="left")
    fig.tight_layout(rect=(0.0, 0.0, 1.0, 0.975))
    return fig


# --------------------------------------------------------------------------------------------
# Mode shapes
# --------------------------------------------------------------------------------------------


def displaced_outline(machine: Machine, s: float, q: Sequence[float]) -> dict[str, np.ndarray]:
    """The base, the table and the cutting point displaced by ``q``, linearized, paper frame.

    Parameters
    ----------
    machine : Machine
        Geometry [length].
    s : float
        Table position [length].
    q : sequence of 5 (or more) floats
        Displacement in :data:`~feeddrive_mj.contract.MODE_COORDINATES` (h5, h3, theta_B, h1,
        theta_M) [length, rad]; zero draws the undeformed machine. A servo drive's closed loop
        adds the table's travel s (:data:`~feeddrive_mj.analysis.servo_modes.SERVO_COORDINATES`):
        the table moves along the base by it; the drive's w is not drawn.

    Returns
    -------
    dict
        ``base`` and ``table`` (closed outlines, (k, 2)), ``cut`` ((1, 2)): x right, y down.
        A base point at x along it and d below its top line moves by
        ``(h5 - d theta_B, h3 + x theta_B)``; a table point at u along it and z above the
        guideway line by ``(h5 + z theta_M, h3 + s theta_B + h1 + u theta_M)``.
    """
    h5, h3, thb, h1, thm = (float(v) for v in q[:5])
    ds = float(q[5]) if len(q) > 5 else 0.0
    L, l = machine.L, machine.l
    depth = 0.05 * L
    height = max(2.0 * machine.H, 0.1 * l)

    def base(x: float, d: float) -> tuple[float, float]:
        return (x + h5 - d * thb, d + h3 + x * thb)

    def table(u: float, z: float) -> tuple[float, float]:
        return (s + ds + u + h5 + z * thm, -z + h3 + s * thb + h1 + u * thm)

    corners = ((0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0), (0.0, 0.0))
    return {
        "base": np.array([base(L * a, depth * b) for a, b in corners]),
        "table": np.array([table(l * a, height * b) for a, b in corners]),
        "cut": np.array([table(machine.c, machine.H + machine.H_W)]),
    }


def _draw_shape(ax: Axes, machine: Machine, s: float, by_engine: Mapping[str, am.Mode]) -> None:
    zero = displaced_outline(machine, s, np.zeros(5))
    for part in ("base", "table"):
        ax.plot(zero[part][:, 0], zero[part][:, 1], **MODE_UNDEFORMED_STYLE)
    amplitude = MODE_DRAWN_AMPLITUDE * machine.L
    for e, _, props in _engine_lines(list(by_engine)):
        drawn = displaced_outline(machine, s, amplitude * np.asarray(by_engine[e].shape))
        for part in ("base", "table"):
            ax.plot(drawn[part][:, 0], drawn[part][:, 1], color=MODE_LINE_COLOR, **props)
        ax.plot(*drawn["cut"].T, marker="x", ms=4, color=MODE_LINE_COLOR, ls="none")
    ax.set_aspect("equal")
    ax.set_xlim(-0.05 * machine.L, 1.12 * machine.L)
    ax.invert_yaxis()
    ax.tick_params(labelsize=6.5)


def plot_mode_shapes(data: ModesData) -> Figure:
    """One row per mode, at s_start (left) and s_end (right), every engine overlaid."""
    du = data.units
    machine = data.scenario.machine
    engines = list(data.shapes)
    where = data.shape_positions()
    n = max(len(data.shapes[e][k]) for e in engines for k in where)
    fig, axes = subplots(n, 2, figsize=(12.0, 1.2 * n + 1.0), squeeze=False)
    for col, (key, s) in enumerate(where.items()):
        fig.text(0.27 + 0.49 * col, 0.94, f"{key} = {s:g} {du.length}", ha="center", fontsize=9)
        for k in range(n):
            ax = axes[k, col]
            by_engine = {e: data.shapes[e][key][k] for e in engines if k < len(data.shapes[e][key])}
            if not by_engine:
                ax.set_visible(False)
                continue
            _draw_shape(ax, machine, s, by_engine)
            m = next(iter(by_engine.values()))
            ax.set_title(
                f"mode {m.number}: {m.label}, {du.frequency_of(m.frequency):.5g} {du.frequency}, "
                f"ζ = {m.damping_ratio:.3g}", loc="left", fontsize=7.5, pad=2,
            )  # fmt: skip
            ax.set_ylabel(f"y [{du.length}]", fontsize=7)
    fig.legend(handles=_engine_handles(engines), loc="lower center", ncol=4, fontsize=7.5)
    fig.suptitle(
        f"{data.scenario.name}: mode shapes, paper frame (y down; dashed: undeformed; the "
        f"dominant body end moves {MODE_DRAWN_AMPLITUDE:g} L; x: cutting point)",
        fontsize=9.5,
    )
    fig.tight_layout(rect=(0.0, 0.03, 1.0, 0.935))
    return fig


# --------------------------------------------------------------------------------------------
# Receptance
# --------------------------------------------------------------------------------------------


def plot_receptance(data: ModesData) -> Figure:
    """|G| (log-log) and phase of the cutting point's receptance at the FRF positions."""
    from matplotlib.lines import Line2D

    du = data.units
    f = du.frequency_of(np.asarray(data.omega))
    engines = list(data.frf)
    from matplotlib import colormaps

    cmap = colormaps[FRF_POSITION_CMAP]
    colors = cmap(np.linspace(*FRF_POSITION_RANGE, max(len(data.frf_positions), 2)))
    panels = [("vertical (y per f_cy)", data.frf)]
    if data.frf_x:  # a servo drive: the horizontal receptance beside (docs/modes.md)
        panels.append(("horizontal (-x per f_cx: the drive's dynamic stiffness)", data.frf_x))
    fig, axes = subplots(2, len(panels), figsize=(8.0 * len(panels), 6.2), squeeze=False)
    for col, (title, frf) in enumerate(panels):
        ax_m, ax_p = axes[0, col], axes[1, col]
        ax_p.sharex(ax_m)
        for e, _, props in _engine_lines(engines):
            for i, g in enumerate(frf[e]):
                gs = np.asarray(g) * du.displacement_factor
                ax_m.loglog(f, np.abs(gs), color=colors[i], **props)
                ax_p.semilogx(f, np.degrees(np.angle(gs)), color=colors[i], **props)
        if len(panels) > 1:
            ax_m.set_title(title, fontsize=9)
        ax_m.set_ylabel(f"|G| [{du.compliance}]")
        ax_p.set_ylabel("phase [deg]")
        ax_p.set_yticks([-180, -135, -90, -45, 0, 45, 90, 135, 180])
        ax_p.set_xlabel(f"frequency [{du.frequency}]")
        for ax in (ax_m, ax_p):
            ax.grid(True, which="both", lw=0.3, alpha=0.5)
    ax_m, ax_p = axes[0, 0], axes[1, 0]
    handles = [
        Line2D([], [], color=colors[i], lw=1.5, label=f"s = {s:.4g} {du.length}")
        for i, s in enumerate(data.frf_positions)
    ]
    ax_m.legend(handles=handles, loc="lower left", fontsize=7.5)
    ax_p.legend(handles=_engine_handles(engines), loc="lower left", fontsize=7.5)
    what = (
        "vertical displacement per vertical force (y down)"
        if len(panels) == 1
        else "the closed loop's, vertical and horizontal"
    )
    fig.suptitle(f"{data.scenario.name}: receptance of the cutting point, {what}", fontsize=10)
    fig.tight_layout()
    return fig


# --------------------------------------------------------------------------------------------
# Files
# --------------------------------------------------------------------------------------------


def save_both(fig: Figure, folder: Path, stem: str, scenario: Scenario) -> list[Path]:
    """Save ``fig`` as ``stem.png`` and ``stem.svg`` in ``folder`` (atomically); close it."""
    meta = provenance_metadata(scenario)
    paths = [save_figure(fig, folder / f"{stem}.png", meta, close=False)]
    paths.append(save_figure(fig, folder / f"{stem}.svg", meta))
    return paths


def write_figures(data: ModesData, folder: str | Path) -> list[Path]:
    """modes.png/.svg, mode_shapes.png/.svg and frf.png/.svg in ``folder``."""
    folder = Path(folder)
    out = save_both(plot_frequency_map(data), folder, "modes", data.scenario)
    out += save_both(plot_mode_shapes(data), folder, "mode_shapes", data.scenario)
    out += save_both(plot_receptance(data), folder, "frf", data.scenario)
    return out
