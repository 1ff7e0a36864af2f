"""Style constants of every figure and video, in one place (as python-control's ``defaults``).

Imports nothing from matplotlib: the values are plain data, read by :mod:`feeddrive_mj.viz.plots`
(``response.png``), the paper's figures (:mod:`feeddrive_mj.paper.figures`) and the video stack
(:mod:`feeddrive_mj.viz.video`). Three looks share one rule: the reference is drawn as a wide,
light line (or a translucent ghost) under a thin MuJoCo line (or the solid machine), so
agreement shows as one line and a disagreement as two.
"""

from __future__ import annotations

from typing import Any

from feeddrive_mj import engines as engine_registry
from feeddrive_mj.contract import COORDINATES
from feeddrive_mj.results import Response

RGB = tuple[float, float, float]

#: Signals of ``response.png`` and :meth:`feeddrive_mj.runs.RunResult.plot`, in axis order.
PLOT_SIGNALS = (*COORDINATES, "f_P")
#: response.png of a servo drive's run: also its following error and motor force.
SERVO_PLOT_SIGNALS = (*PLOT_SIGNALS, "e", "F_m")

#: Symbols for axis labels (matplotlib mathtext).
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
    # a servo drive's (docs/drive.md)
    "s_ref": r"$s_{ref}$",
    "u": r"$u$",
    "F_m": r"$F_m$",
    "e": r"$e = s_{ref} - s$",
}

# --------------------------------------------------------------------------------------------
# Time-response plots (response.png)
# --------------------------------------------------------------------------------------------

#: An engine's style key (its registry entry's ``style``: ``judge``, ``variant``,
#: ``simulator``, ``check``) -> line properties, in drawing order (bottom to top). A simulator
#: is a thin solid line over the judging reference's thicker one, so agreement shows as one
#: line and disagreement as two; the second rigid-body library (``check``, Pinocchio) a dotted
#: line over both. The engine's label is its registry label.
ENGINE_STYLE: dict[str, dict[str, Any]] = {
    "judge": dict(color="0.25", lw=2.6, alpha=0.55),
    "variant": dict(color="tab:orange", lw=1.4, ls="--"),
    "simulator": dict(color="tab:blue", lw=0.9),
    "check": dict(color="tab:green", lw=1.1, ls=":"),
}


def engine_label(engine: str) -> str:
    """An engine's label (its registry label; an unregistered name is its own label)."""
    entry = engine_registry.REGISTRY.get(engine)
    return entry.label if entry is not None else engine


def engine_style_key(engine: str) -> str | None:
    """An engine's style key (None for an unregistered name)."""
    entry = engine_registry.REGISTRY.get(engine)
    return entry.style if entry is not None else None


def drawing_order(engines: Any, table: dict[str, Any]) -> list[str]:
    """``engines`` in the drawing order of a style ``table``: those whose style key is in it,
    by the table's order (bottom to top), then the others in the order given."""
    engines = list(engines)
    keys = list(table)
    known = [e for e in engines if engine_style_key(e) in table]
    known.sort(key=lambda e: keys.index(engine_style_key(e)))
    return known + [e for e in engines if e not in known]


def engine_look(
    engine: str, table: dict[str, dict[str, Any]], default: dict[str, Any] | None = None
) -> tuple[str, dict[str, Any]]:
    """(label, properties) of an engine in a style ``table`` (``default`` if its key is not
    in it)."""
    props = table.get(engine_style_key(engine) or "", default if default is not None else {})
    return engine_label(engine), dict(props)


# --------------------------------------------------------------------------------------------
# The paper's figures (the program sets the colour and dash pattern, the engine the width)
# --------------------------------------------------------------------------------------------

#: Style keys of the engines drawn, bottom to top -> extra line properties (the program's
#: colour and line style come from the figure). Engines of other styles are not drawn.
FIGURE_ENGINES: dict[str, dict[str, Any]] = {
    "judge": dict(lw=2.6, alpha=0.45),
    "simulator": dict(lw=0.8, alpha=1.0),
}


def drawn_engines(engines: Any) -> list[str]:
    """The engines among ``engines`` that the paper's figures draw (a style key of
    :data:`FIGURE_ENGINES`), bottom to top."""
    return [
        e for e in drawing_order(engines, FIGURE_ENGINES) if engine_style_key(e) in FIGURE_ENGINES
    ]


#: Legend entries of the engines (program-neutral greys), by style key.
FIGURE_ENGINE_LEGEND: dict[str, dict[str, Any]] = {
    "judge": dict(color="0.4", lw=2.6, alpha=0.45),
    "simulator": dict(color="0.1", lw=0.8),
}
#: Extra marker of an engine's line in the frequency map, by style key.
MODE_MAP_MARKERS: dict[str, dict[str, Any]] = {
    "simulator": dict(marker=".", ms=3.0),
    "check": dict(marker="x", ms=3.0),
}
#: Matplotlib dash patterns for the paper's line styles.
FIGURE_DASHES: dict[str, Any] = {
    "solid": "-",
    "dashed": (0, (6, 3)),
    "dashdot": (0, (7, 2.5, 1.5, 2.5)),
}
#: Colours of the first, second and third program of a figure (colour-blind safe).
FIGURE_COLORS = ("#0072B2", "#D55E00", "#009E73")

# --------------------------------------------------------------------------------------------
# Modes along the travel and the receptance (feeddrive modes; the engines as in FIGURE_ENGINES)
# --------------------------------------------------------------------------------------------

#: Colour map of the receptance's positions (first position dark, last light).
FRF_POSITION_CMAP = "viridis"
#: The positions' colours are taken from this part of the colour map (its light end is faint).
FRF_POSITION_RANGE = (0.0, 0.85)
#: Colour of the engines' lines in the frequency map and the mode shapes.
MODE_LINE_COLOR = "#0072B2"
#: The undeformed machine under a drawn mode shape.
MODE_UNDEFORMED_STYLE: dict[str, Any] = dict(color="0.72", lw=0.9, ls=(0, (3, 2)))
#: A drawn mode shape moves its dominant body end by this fraction of the base length L.
MODE_DRAWN_AMPLITUDE = 0.08


# --------------------------------------------------------------------------------------------
# Sweep figures (feeddrive_mj.viz.sweep)
# --------------------------------------------------------------------------------------------

#: Style key -> marker properties of a 1-axis sweep; the fitted power law is a line in the
#: same colour.
SWEEP_ENGINE_STYLE: dict[str, dict[str, Any]] = {
    "judge": dict(color="0.3", marker="o", ms=7, alpha=0.5),
    "variant": dict(color="tab:orange", marker="s", ms=4),
    "simulator": dict(color="tab:blue", marker="x", ms=5),
    "check": dict(color="tab:green", marker="+", ms=6),
}
#: Line of a fitted power law.
SWEEP_FIT_LINE: dict[str, Any] = dict(lw=0.9, ls="--")
#: Colour map of 2-axis heat maps, and the size of one panel [inch].
SWEEP_CMAP = "viridis"
SWEEP_PANEL_SIZE = (3.2, 2.5)
#: Panels per row of a sweep figure.
SWEEP_COLUMNS = 4

# --------------------------------------------------------------------------------------------
# The video (RGB 0-1)
# --------------------------------------------------------------------------------------------

#: The reference ghost and its opacity. Green: no part of the machine is green (table blue,
#: base grey, springs orange, workpiece yellow), so the ghost can be told apart by eye and by
#: colour in the tests.
GHOST_RGB: RGB = (0.10, 0.85, 0.30)
GHOST_ALPHA = 0.45
#: The panel's MuJoCo curve and legend swatch (the solid machine keeps the model's colours).
MUJOCO_RGB: RGB = (0.16, 0.42, 0.80)
#: The servo drive's collar on the screw (at the drive coordinate u). Purple: nothing else in
#: the scene is (table blue, ghost green, guideway line red, springs orange, workpiece yellow).
DRIVE_RGB: RGB = (0.62, 0.22, 0.78)
#: The undeformed guideway line.
GUIDEWAY_LINE_RGB: RGB = (0.80, 0.10, 0.10)
#: The render-only backdrop wall.
BACKDROP_RGB: RGB = (0.80, 0.83, 0.87)
#: Panel background, text and time cursor.
PANEL_BG: RGB = (0.97, 0.97, 0.96)
TEXT_COLOR: RGB = (0.10, 0.10, 0.12)
CURSOR_COLOR: RGB = (0.85, 0.10, 0.10)
#: The panel plot's shaded travel 0..T, its "travel" caption and its grid lines.
PANEL_TRAVEL_RGB: RGB = (0.90, 0.92, 0.95)
PANEL_TRAVEL_TEXT_RGB: RGB = (0.45, 0.5, 0.6)
PANEL_GRID_RGB: RGB = (0.85, 0.85, 0.85)
#: The captions of the views: text colour and the translucent box behind it (RGBA).
LABEL_TEXT_COLOR = "white"
LABEL_BOX_RGBA = (0, 0, 0, 0.45)
#: The panel's h1 traces: line width on a 200 px panel [px] and dash pattern. The dashed
#: reference is wider and drawn under the thin MuJoCo line.
PANEL_MUJOCO_LINE: tuple[float, Any] = (1.2, "-")
PANEL_REFERENCE_LINE: tuple[float, Any] = (2.6, (0, (3, 1.5)))


def axis_label(response: Response, name: str) -> str:
    """Axis label of a signal (or of ``t``): symbol and unit, e.g. ``$h_1$ [L]``."""
    if name == "t":
        return f"$t$ [{response.units.time}]"
    return f"{SYMBOLS[name]} [{response.unit(name)}]"


# --------------------------------------------------------------------------------------------
# The motion program (feeddrive program)
# --------------------------------------------------------------------------------------------

#: The program's curves and its breakpoints.
PROGRAM_LINE: dict[str, Any] = dict(color="#0072B2", lw=1.2)
PROGRAM_BREAK_LINE: dict[str, Any] = dict(color="0.55", lw=0.6, ls=":")


# --------------------------------------------------------------------------------------------
# The design's figures (feeddrive design)
# --------------------------------------------------------------------------------------------

#: Colour of a candidate by its shaper (colour-blind safe; unshaped grey-blue).
DESIGN_SHAPER_COLORS: dict[str, str] = {
    "none": "#56606B",
    "ZV": "#E69F00",
    "ZVD": "#0072B2",
    "EI": "#009E73",
    "2-mode": "#CC79A7",
}
#: Marker of each engine in the ranking figure, by style key (the bar is the deciding
#: engine's score).
DESIGN_ENGINE_MARKERS: dict[str, dict[str, Any]] = {
    "judge": dict(marker="|", color="black", ms=9, mew=1.6),
    "variant": dict(marker="s", mfc="none", color="tab:orange", ms=5, mew=1.0),
    "simulator": dict(marker="o", mfc="none", color="tab:blue", ms=5, mew=1.0),
}
#: The friction floor (the best score any program can reach) in the ranking figure.
DESIGN_FLOOR_LINE: dict[str, Any] = dict(color="tab:red", lw=1.0, ls="--")
#: The textbook curve and the measured ratios of the textbook figure.
DESIGN_TEXTBOOK_LINE: dict[str, Any] = dict(color="0.2", lw=1.4)
DESIGN_MODAL_MARKER: dict[str, Any] = dict(marker="o", ls="none", mfc="none", color="tab:red")
DESIGN_SIGNAL_MARKERS: dict[str, str] = {"h1": "^", "h3": "s", "h5": "x", "theta_M": "v"}
#: Colours of the programs drawn in programs.png, in order.
DESIGN_PROGRAM_COLORS = ("#0072B2", "#D55E00", "#009E73", "#56606B")
#: Compare video: the left (A) and right (B) machines' h1 traces and captions.
COMPARE_RGB: tuple[RGB, RGB] = ((0.16, 0.42, 0.80), (0.85, 0.37, 0.0))


# --------------------------------------------------------------------------------------------
# The interactive pages (report.html, feeddrive_mj.viz.html; Bokeh colours and widths in px)
# --------------------------------------------------------------------------------------------

#: An engine's style key (as :data:`ENGINE_STYLE`) -> (line colour, line width [px], alpha),
#: drawn in this order: the judging reference wide and light under the thin simulator line,
#: as in response.png. The label is the engine's registry label.
HTML_ENGINE_STYLE: dict[str, tuple[str, float, float]] = {
    "judge": ("#404040", 4.0, 0.45),
    "variant": ("#ff7f0e", 2.0, 0.8),
    "simulator": ("#1f77b4", 1.3, 1.0),
}
#: Colours of further series (programs, modes, sweep engines not above), colour-blind safe.
HTML_SERIES_COLORS = ("#0072B2", "#D55E00", "#009E73", "#CC79A7", "#E69F00", "#56B4E9", "#000000")
#: The stop (t = T) marked on time histories.
HTML_STOP_LINE: dict[str, Any] = dict(line_color="#808080", line_dash="dotted", line_width=1.2)
#: Height of one time-history or x-y plot [px]; a table's row height [px].
HTML_PLOT_HEIGHT = 260
HTML_TABLE_ROW_HEIGHT = 25
#: Page width limit [px] and the page's style sheet (headings, text, captions, code).
HTML_MAX_WIDTH = 1200
HTML_CSS = """
body { font-family: system-ui, sans-serif; margin: 1.5em auto; max-width: 1200px;
       padding: 0 1em; color: #1a1a1f; }
h1 { font-size: 1.6em; } h2 { font-size: 1.3em; margin-top: 1.6em; } h3 { font-size: 1.1em; }
.caption { font-style: italic; color: #444; margin: 0.2em 0 1.2em 0; }
.note { color: #555; font-size: 0.9em; }
code, pre { background: #f4f4f4; font-size: 0.88em; }
pre { padding: 0.6em; overflow-x: auto; }
table.md { border-collapse: collapse; } table.md td, table.md th { border: 1px solid #ccc;
       padding: 2px 6px; }
img { max-width: 100%; }
"""
