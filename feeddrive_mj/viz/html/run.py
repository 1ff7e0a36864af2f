"""``report.html`` of a run folder: the time histories of response.png, interactive, and tables.

What the page shows (docs/browser.md): the signals of ``response.png`` (h1, h3, h5, theta_M,
theta_B, f_P), every engine of the run overlaid on one linked time axis, the stop marked; the
peaks of summary.json per engine, signal and window; the agreement (NRMSE and peak errors);
the scenario's TOML and the provenance.
"""

from __future__ import annotations

import html
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from feeddrive_mj.inputs.scenario import Scenario
from feeddrive_mj.results import Response
from feeddrive_mj.viz.html.page import Page
from feeddrive_mj.viz.html.plots import (
    MAX_POINTS,
    decimate,
    engine_order,
    grid,
    time_histories,
)
from feeddrive_mj.viz.style import PLOT_SIGNALS

#: Signals of the agreement table, in column order.
AGREEMENT_SIGNALS = ("h1", "h3", "h5", "theta_M", "theta_B", "f_P", "N")


def signal_label(response: Response, name: str) -> str:
    """An axis label with unit, plain text (``h1 [L]``)."""
    if name == "t":
        return f"t [{response.units.time}]"
    return f"{name} [{response.unit(name)}]"


def decimation_note(n_samples: int, max_points: int = MAX_POINTS) -> str:
    """The page's sentence on what it shows of the samples (:func:`.plots.decimate`)."""
    if len(decimate(np.zeros(n_samples), np.zeros(n_samples), max_points)[0]) == n_samples:
        return f"Every curve shows all {n_samples} samples of the run."
    return (
        f"Display only: each curve of {n_samples} samples is thinned to at most {max_points} "
        "points (per bucket its smallest and largest sample, so every peak is kept) and "
        "drawn in single precision; the CSV files hold every sample at full precision."
    )


def run_page(
    scenario: Scenario,
    responses: Mapping[str, Response],
    summary: Mapping[str, Any],
    *,
    figure: str | None = "response.png",
) -> Page:
    """The page of one run (see the module docstring).

    Parameters
    ----------
    scenario : Scenario
        The run's input.
    responses : mapping of Response
        By engine name.
    summary : mapping
        summary.json's content (peaks, agreement, provenance).
    figure : str, optional
        The static figure of the folder the page's plots correspond to (named in the text).
    """
    first = responses[engine_order(list(responses))[-1]]
    m = scenario.motion
    page = Page(f"Run {scenario.name}", summary.get("provenance", {}))
    engines = ", ".join(engine_order(list(responses)))
    page.text(
        f"{m.profile} program, s {m.s_start:g} -> {m.s_end:g} in T = {m.T:g} "
        f"{first.units.time}, run to t = {scenario.simulation.t_end:g}; engines: {engines}."
    )
    curves = {
        name: {e: (r.time, r.signals[name]) for e, r in responses.items()} for name in PLOT_SIGNALS
    }
    labels = {name: signal_label(first, name) for name in PLOT_SIGNALS}
    figs = time_histories(curves, labels, time_label=signal_label(first, "t"), stop=m.T)
    page.heading("Time histories")
    page.bokeh(
        grid(figs),
        f"The signals of {figure or 'response.png'}: every engine overlaid (MuJoCo thin, the "
        "reference wide and light: agreement shows as one line), the stop T dotted. Zoom with "
        "the box or the wheel (the time axes are linked), hover for values, click a legend "
        "entry to hide its engine.",
    )
    page.text(decimation_note(len(first.time)), "note")
    _peak_table(page, summary)
    _agreement_table(page, summary)
    page.heading("Scenario")
    page.html(f"<pre>{html.escape(scenario.to_toml())}</pre>")
    return page


def _peak_table(page: Page, summary: Mapping[str, Any]) -> None:
    rows = []
    for engine, doc in summary.get("engines", {}).items():
        for signal, windows in doc.get("peaks", {}).items():
            for window, p in windows.items():
                rows.append([engine, signal, window, p["peak"], p["t"]])
    if not rows:
        return
    page.heading("Peaks")
    page.table(
        ["engine", "signal", "window", "peak", "t of peak"],
        rows,
        "Largest deviation from the engine's own static equilibrium (s_start during the "
        "motion, s_end after it) in each window (docs/metrics.md); click a header to sort.",
    )


def _agreement_table(page: Page, summary: Mapping[str, Any]) -> None:
    agreement = summary.get("agreement", {})
    if not agreement:
        return
    rows = []
    for pair, by_signal in agreement.items():
        for signal, doc in by_signal.items():
            peak = doc.get("peak_error", {})
            rows.append(
                [
                    pair,
                    signal,
                    doc.get("nrmse"),
                    *(peak.get(w) for w in ("motion", "after_stop_10", "after_stop")),
                ]
            )
    page.heading("Agreement between the engines")
    page.table(
        ["pair", "signal", "NRMSE", "peak error, motion", "just after the stop", "after the stop"],
        rows,
        "NRMSE over the whole run and the relative error of each window's peak (docs/metrics.md).",
    )


def write_run_page(
    folder: str | Path,
    scenario: Scenario,
    responses: Mapping[str, Response],
    summary: Mapping[str, Any],
    figure: str | None = "response.png",
) -> Path:
    """Write ``folder/report.html`` (see :func:`run_page`); returns its path."""
    return run_page(scenario, responses, summary, figure=figure).write(Path(folder) / "report.html")
