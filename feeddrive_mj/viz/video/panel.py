"""The information panel under the 3D view: text, legend and the h1 time plot with a cursor
(and beside it a servo run's following error e).

Everything static (scenario name, magnification, legend, the curves, axes) is drawn once with
matplotlib's Agg canvas into an RGB array. Per frame only the cursor (a vertical line and one
dot per engine) and the time digits change; they are drawn with numpy slicing from a glyph
atlas pre-rendered on the panel's background colour, so a frame costs one ~1 MB copy and a
few small blits.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from feeddrive_mj.viz.style import (
    CURSOR_COLOR,
    PANEL_BG,
    PANEL_GRID_RGB,
    PANEL_MUJOCO_LINE,
    PANEL_REFERENCE_LINE,
    PANEL_TRAVEL_RGB,
    PANEL_TRAVEL_TEXT_RGB,
    TEXT_COLOR,
)

#: Fraction of the panel's width taken by the text column (the plot fills the rest).
TEXT_COLUMN = 0.30

#: Gap between two plots side by side, room for the second's y-axis label [fraction of width].
PLOT_GAP = 0.06

#: Characters of the time read-out (monospace glyph atlas).
TIME_CHARS = "0123456789.-+e "


@dataclass(frozen=True)
class Curve:
    """One engine's h1 trace in the panel.

    Parameters
    ----------
    label : str
        Legend text.
    t : ndarray
        Times [time].
    y : ndarray
        Values [length].
    color : tuple of float
        RGB in 0-1.
    dashed : bool
        Dashed line (the reference).
    """

    label: str
    t: np.ndarray
    y: np.ndarray
    color: tuple[float, float, float]
    dashed: bool = False


def _to_u8(color: Sequence[float]) -> np.ndarray:
    return np.round(np.asarray(color[:3], dtype=float) * 255).astype(np.uint8)


def _canvas_rgb(fig) -> np.ndarray:
    fig.canvas.draw()
    return np.asarray(fig.canvas.buffer_rgba())[..., :3].copy()


class GlyphAtlas:
    """Monospace digits rendered once on a fixed background; strings are blitted per frame.

    Parameters
    ----------
    size_px : float
        Font size [px].
    background, color : tuple of float
        RGB in 0-1.
    """

    def __init__(self, size_px: float, background=PANEL_BG, color=TEXT_COLOR) -> None:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure

        dpi = 100.0
        self.height = int(np.ceil(size_px * 1.35))
        self.width = int(np.ceil(size_px * 0.62))  # DejaVu Sans Mono advance is 0.602 em
        fig = Figure(figsize=(self.width / dpi, self.height / dpi), dpi=dpi, facecolor=background)
        FigureCanvasAgg(fig)
        text = fig.text(
            0.5,
            0.27,
            "0",
            ha="center",
            va="baseline",
            color=color,
            family="DejaVu Sans Mono",
            fontsize=size_px * 72.0 / dpi,
        )
        self.glyphs: dict[str, np.ndarray] = {}
        for ch in TIME_CHARS:
            text.set_text(ch)
            self.glyphs[ch] = _canvas_rgb(fig)

    def draw(self, out: np.ndarray, x: int, y: int, s: str) -> None:
        """Blit ``s`` with its top-left corner at pixel (x, y) of ``out`` (clipped on the right)."""
        for i, ch in enumerate(s):
            x0 = x + i * self.width
            if x0 + self.width > out.shape[1]:
                break
            out[y : y + self.height, x0 : x0 + self.width] = self.glyphs[ch]


class Panel:
    """Pre-rendered panel with a per-frame cursor and time read-out.

    Parameters
    ----------
    width, height : int
        Panel size [px].
    curves : sequence of Curve
        The traces to plot (h1 of each engine).
    t_end : float
        Right end of the time axis [time].
    lines : sequence of str
        Static text lines in the left column (scenario name, magnification, ...).
    legend : sequence of (str, color, alpha)
        Colour swatches for the 3D view's solid and ghost.
    t_unit, y_label : str
        Time unit label and the plot's y-axis label.
    t_travel : float, optional
        End of the travel [time]; shaded in the plot.
    second : (sequence of Curve, str), optional
        A second plot beside the first, its curves and y-axis label (a servo run's following
        error e); the two plots share the time axis, the cursor and the legend's colours.
    """

    def __init__(
        self,
        width: int,
        height: int,
        curves: Sequence[Curve],
        t_end: float,
        lines: Sequence[str],
        legend: Sequence[tuple[str, tuple[float, float, float], float]],
        t_unit: str,
        y_label: str,
        t_travel: float | None = None,
        second: tuple[Sequence[Curve], str] | None = None,
    ) -> None:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure

        self.width, self.height = width, height
        self.curves = list(curves)
        self.second_curves = list(second[0]) if second is not None else []
        self.legend = list(legend)  # (text, colour, alpha) per entry, as drawn
        dpi = 100.0
        scale = height / 200.0  # font sizes are tuned for a 200 px panel (1280x720 video)
        fig = Figure(figsize=(width / dpi, height / dpi), dpi=dpi, facecolor=PANEL_BG)
        FigureCanvasAgg(fig)
        self._draw_text(fig, lines, legend, t_unit, scale)
        plots = [(self.curves, y_label)] + ([(self.second_curves, second[1])] if second else [])
        self._axes = [
            _AxesPixels(
                self._draw_plot(fig, t_end, t_unit, label, t_travel, scale, curves, i, len(plots)),
                height,
                curves,
            )
            for i, (curves, label) in enumerate(plots)
        ]
        self.background = _canvas_rgb(fig)
        self._cursor = _to_u8(CURSOR_COLOR)
        self._cursor_w = max(1, int(round(2 * scale)))
        self._dot_r = max(2, int(round(4 * scale)))

    def _draw_text(
        self,
        fig: Any,
        lines: Sequence[str],
        legend: Sequence[tuple[str, tuple[float, float, float], float]],
        t_unit: str,
        scale: float,
    ) -> None:
        """The left column: the text lines, "t =" and its unit (digits per frame), the legend."""
        from matplotlib.patches import Rectangle

        width, height = self.width, self.height
        pt = 72.0 / fig.dpi * scale  # 1 px of a 200 px panel, in points
        line_px = 21.0 * scale
        y_px = height - 12.0 * scale
        for i, line in enumerate(lines):
            fig.text(
                10 * scale / width,
                (y_px - i * line_px) / height,
                line,
                ha="left",
                va="top",
                color=TEXT_COLOR,
                fontsize=(15 if i == 0 else 12.5) * pt,
                fontweight="bold" if i == 0 else "normal",
            )
        # time read-out placeholder: "t = " drawn here, the digits per frame
        y_time = y_px - len(lines) * line_px - 4 * scale
        time_size = 15.0 * scale
        fig.text(
            10 * scale / width,
            y_time / height,
            "t =",
            ha="left",
            va="top",
            color=TEXT_COLOR,
            family="DejaVu Sans Mono",
            fontsize=time_size * 72.0 / fig.dpi,
        )
        self.glyphs = GlyphAtlas(time_size)
        self.time_xy = (
            int(round(10 * scale + 4.2 * self.glyphs.width)),
            int(round(height - y_time - 0.2 * time_size)),
        )
        fig.text(
            (10 * scale + 4.2 * self.glyphs.width + 9.5 * self.glyphs.width) / width,
            y_time / height,
            t_unit,
            ha="left",
            va="top",
            color=TEXT_COLOR,
            fontsize=12.5 * pt,
        )
        # legend swatches
        y_leg = y_time - 30 * scale
        sw = 22 * scale
        x_leg = 10 * scale
        for label, color, alpha in legend:
            txt = fig.text(
                0, 0, label, ha="left", va="center", color=TEXT_COLOR, fontsize=12.0 * pt
            )
            fig.canvas.draw()
            text_w = txt.get_window_extent().width
            if x_leg > 10 * scale and x_leg + sw + 5 * scale + text_w > TEXT_COLUMN * width:
                x_leg = 10 * scale  # wrap to the next legend row
                y_leg -= 22 * scale
            txt.set_position(((x_leg + sw + 5 * scale) / width, (y_leg - 6.5 * scale) / height))
            fig.patches.append(
                Rectangle(
                    (x_leg / width, (y_leg - 13 * scale) / height),
                    sw / width,
                    13 * scale / height,
                    transform=fig.transFigure,
                    facecolor=color,
                    alpha=alpha,
                    edgecolor=TEXT_COLOR,
                    linewidth=0.6,
                )
            )
            x_leg += sw + 5 * scale + text_w + 16 * scale

    def _draw_plot(
        self,
        fig: Any,
        t_end: float,
        t_unit: str,
        y_label: str,
        t_travel: float | None,
        scale: float,
        curves: Sequence[Curve],
        index: int = 0,
        count: int = 1,
    ) -> Any:
        """Plot ``index`` of ``count`` side by side right of the text column (the first has
        the legend); returns its axes."""
        pt = 72.0 / fig.dpi * scale
        left, width = TEXT_COLUMN + 0.045, 1.0 - TEXT_COLUMN - 0.06
        if count > 1:  # side by side, a y-label's gap between them
            width = (width - (count - 1) * PLOT_GAP) / count
            left += index * (width + PLOT_GAP)
        ax = fig.add_axes((left, 0.24, width, 0.66))
        ax.set_facecolor("white")
        if t_travel is not None:
            ax.axvspan(0.0, t_travel, color=PANEL_TRAVEL_RGB, zorder=0, lw=0)
        for c in curves:
            # The dashed reference is wider and drawn under the thin MuJoCo line, so agreement
            # shows as one line with a halo and a disagreement as two.
            lw, ls = PANEL_REFERENCE_LINE if c.dashed else PANEL_MUJOCO_LINE
            ax.plot(
                c.t,
                c.y,
                color=c.color,
                lw=max(1.0, lw * scale),
                label=c.label,
                ls=ls,
                zorder=2 if c.dashed else 3,
            )
        ax.set_xlim(0.0, t_end)
        ax.set_xlabel(f"t [{t_unit}]", fontsize=11 * pt, labelpad=1)
        ax.set_ylabel(y_label, fontsize=11 * pt, labelpad=2)
        ax.tick_params(labelsize=10 * pt, length=3 * scale, pad=2)
        ax.yaxis.get_offset_text().set_fontsize(9 * pt)
        if index == 0:
            ax.legend(
                loc="upper right", fontsize=10 * pt, frameon=True, framealpha=0.85,
                handlelength=2.5,
            )  # fmt: skip
        if t_travel is not None:
            ax.text(
                0.5 * t_travel,
                0.04,
                "travel",
                transform=ax.get_xaxis_transform(),
                ha="center",
                va="bottom",
                fontsize=9.5 * pt,
                color=PANEL_TRAVEL_TEXT_RGB,
            )
        ax.grid(True, lw=0.4, color=PANEL_GRID_RGB, zorder=1)
        return ax

    def t_to_col(self, t: float, plot: int = 0) -> int:
        """Pixel column of time ``t`` in plot ``plot`` (0: the first, 1: the second)."""
        return self._axes[plot].t_to_col(t)

    def y_to_row(self, y: float, plot: int = 0) -> int:
        """Pixel row (from the top) of value ``y`` in plot ``plot``."""
        return self._axes[plot].y_to_row(y)

    def draw(self, out: np.ndarray, t: float) -> None:
        """Fill ``out`` (height, width, 3) with the panel at time ``t`` [time]."""
        out[...] = self.background
        for axes in self._axes:
            axes.draw_cursor(out, t, self._cursor, self._cursor_w, self._dot_r)
        self.glyphs.draw(out, *self.time_xy, format_time(t))


class _AxesPixels:
    """The pixel geometry of one plot of the panel (image rows count from the top), its
    curves, and its per-frame cursor: a vertical line and one dot per curve."""

    def __init__(self, ax: Any, height: int, curves: Sequence[Curve]) -> None:
        bbox = ax.get_window_extent()
        self.height = height
        self._x0, self._x1 = bbox.x0, bbox.x1
        self._row_top = int(np.ceil(height - bbox.y1)) + 1
        self._row_bot = int(np.floor(height - bbox.y0)) - 1
        self._t0, self._t1 = ax.get_xlim()
        self._y0, self._y1 = ax.get_ylim()
        self._ybox = (bbox.y0, bbox.y1)
        self.curves = list(curves)
        self._dots = [_to_u8(c.color) for c in self.curves]

    def t_to_col(self, t: float) -> int:
        f = (t - self._t0) / (self._t1 - self._t0)
        return int(round(self._x0 + f * (self._x1 - self._x0)))

    def y_to_row(self, y: float) -> int:
        f = (y - self._y0) / (self._y1 - self._y0)
        return int(round(self.height - (self._ybox[0] + f * (self._ybox[1] - self._ybox[0]))))

    def draw_cursor(self, out: np.ndarray, t: float, rgb: np.ndarray, w: int, r: int) -> None:
        col = self.t_to_col(t)
        out[self._row_top : self._row_bot, max(col - w // 2, 0) : col - w // 2 + w] = rgb
        for c, dot in zip(self.curves, self._dots, strict=True):
            row = self.y_to_row(float(np.interp(t, c.t, c.y)))
            row = min(max(row, self._row_top + r), self._row_bot - r)
            out[row - r : row + r + 1, max(col - r, 0) : col + r + 1] = dot


def format_time(t: float) -> str:
    """The time read-out, fixed width (8 characters)."""
    return (f"{t:.2f}" if abs(t) < 1e5 else f"{t:.1e}").ljust(8)
