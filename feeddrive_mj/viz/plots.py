"""Plots of time responses: the engines overlaid (``response.png``); the figure helpers of viz.

Figures are built as ``matplotlib.figure.Figure`` objects (:func:`subplots`), never through
pyplot: no backend is chosen or changed (a user's ``MPLBACKEND`` and a notebook's inline
backend stay as they are), no display is needed, and nothing is left in pyplot's figure list.
Every axis carries a symbol and a unit. The paper's figures are drawn by
:mod:`feeddrive_mj.paper.figures`.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

from matplotlib.figure import Figure

from feeddrive_mj.inputs.scenario import Scenario
from feeddrive_mj.provenance import AtomicPath, provenance
from feeddrive_mj.results import Response
from feeddrive_mj.viz.style import (
    ENGINE_STYLE,
    PLOT_SIGNALS,
    SERVO_PLOT_SIGNALS,
    axis_label,
    drawing_order,
    engine_look,
)

if TYPE_CHECKING:
    from matplotlib.axes import Axes


def subplots(
    nrows: int = 1, ncols: int = 1, *, figsize: tuple[float, float] | None = None, **kw: Any
) -> tuple[Figure, Any]:
    """A figure and its axes, as ``pyplot.subplots`` gives them, without pyplot (module
    docstring); ``kw`` goes to ``Figure.subplots`` (``sharex``, ``squeeze``, ...)."""
    fig = Figure(figsize=figsize)
    axes: Axes | Any = fig.subplots(nrows, ncols, **kw)
    return fig, axes


def plot_responses(
    responses: Mapping[str, Response],
    names: tuple[str, ...] = PLOT_SIGNALS,
    scenario: Scenario | None = None,
) -> Figure:
    """Overlay the responses of several engines, one axis per signal; returns the figure."""
    order = drawing_order(responses, ENGINE_STYLE)
    ncols = 2 if len(names) > 1 else 1
    nrows = (len(names) + ncols - 1) // ncols
    fig, axes = subplots(nrows, ncols, figsize=(11, 2.6 * nrows + 0.8), sharex=True, squeeze=False)
    first = responses[order[0]]
    for ax, name in zip(axes.flat, names, strict=False):
        for eng in order:
            resp = responses[eng]
            label, style = engine_look(eng, ENGINE_STYLE)
            ax.plot(resp.time, resp.signals[name], label=label, **style)
        ax.set_ylabel(axis_label(first, name))
        ax.grid(True, lw=0.3, alpha=0.5)
        ax.ticklabel_format(axis="y", style="sci", scilimits=(-3, 3))
        if scenario is not None:
            ax.axvline(scenario.motion.T, color="0.5", lw=0.8, ls=":")
    for ax in axes.flat[len(names) :]:
        ax.set_visible(False)
    for ax in axes[-1]:
        ax.set_xlabel(axis_label(first, "t"))
    axes.flat[0].legend(loc="best", fontsize=8)
    if scenario is not None:
        fig.suptitle(
            f"{scenario.name}: {scenario.motion.profile}, s {scenario.motion.s_start:g} -> "
            f"{scenario.motion.s_end:g} in T = {scenario.motion.T:g} (dotted line: stop)",
            fontsize=10,
        )
    fig.tight_layout()
    return fig


def save_figure(
    fig: Figure, path: str | Path, metadata: dict[str, str] | None = None, close: bool = True
) -> Path:
    """Save atomically (temporary name, then rename); clear the figure unless ``close=False``
    (it is not in pyplot's list, so nothing else holds it)."""
    path = Path(path)
    fmt = path.suffix.lstrip(".").lower()
    _drop_finished_layout(fig)
    meta = dict(metadata or {})
    if fmt == "svg":
        meta = {"Description": meta.get("Description", "")} if meta else None
    try:
        with AtomicPath(path) as tmp:
            fig.savefig(tmp, format=fmt, dpi=110, metadata=meta)
    finally:  # a failed save must not leak the figure either
        if close:
            fig.clear()
    return path


def _drop_finished_layout(fig: Figure) -> None:
    """Forget the placeholder layout engine that ``Figure.tight_layout`` leaves behind.

    Its layout is already applied, but any engine makes every ``savefig`` first draw the whole
    figure once more (a layout pass whose result the placeholder ignores), which doubles the
    cost of each file; without it the file is drawn once, pixel for pixel the same.
    """
    import matplotlib
    from matplotlib.layout_engine import PlaceHolderLayoutEngine

    if isinstance(fig.get_layout_engine(), PlaceHolderLayoutEngine):
        # None means "as the rc says": pin the rc so that None is no engine at all
        rc = {"figure.autolayout": False, "figure.constrained_layout.use": False}
        with matplotlib.rc_context(rc):
            fig.set_layout_engine(None)


def provenance_metadata(scenario: Scenario | None = None) -> dict[str, str]:
    """PNG text chunks recording what produced a figure."""
    prov = provenance(scenario)
    return {"Software": "feeddrive-mj", "Description": json.dumps(prov, sort_keys=True)}


def save_response_figure(
    responses: Mapping[str, Response], scenario: Scenario, path: str | Path
) -> Path:
    """``response.png``: the engines overlaid, labelled with symbols and units (a servo
    drive's run also its following error e and motor force F_m)."""
    servo = any(r.servo for r in responses.values())
    names = SERVO_PLOT_SIGNALS if servo else PLOT_SIGNALS
    fig = plot_responses(responses, names=names, scenario=scenario)
    return save_figure(fig, path, provenance_metadata(scenario))


def load_drawing() -> None:
    """Import what the figures and the report.html pages draw with: matplotlib's PNG and SVG
    backends and its font list, Bokeh's models, layouts and embedding. A job that forks
    workers calls it first, so that they inherit the modules instead of importing them each."""
    import bokeh.embed  # noqa: F401
    import bokeh.layouts  # noqa: F401
    import bokeh.models  # noqa: F401
    import bokeh.plotting  # noqa: F401
    import bokeh.resources  # noqa: F401
    import matplotlib.backends.backend_agg  # noqa: F401
    import matplotlib.backends.backend_svg  # noqa: F401
    from matplotlib import font_manager

    font_manager.findfont("DejaVu Sans")  # loads the font list
