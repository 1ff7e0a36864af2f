"""``report.html`` of ``feeddrive reproduce``: report.md with the paper figures interactive.

Each paper figure (:data:`feeddrive_mj.paper.figures.FIGURES`) is handed to
:func:`feeddrive_mj.viz.html.reports.write_reproduce_page` as the data its PNG draws, cut by the
same rules: each panel's window (:func:`~feeddrive_mj.paper.figures.panel_window`), the time
since the stop after it, and the "after-envelope" panels' peak envelope of
``|x - x_eq(s_end)|`` (:func:`~feeddrive_mj.paper.figures.peak_envelope`) on a log axis.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from feeddrive_mj.paper import figures as paper_figures
from feeddrive_mj.runs.result import RunResult
from feeddrive_mj.viz.html.reports import Panel, write_reproduce_page
from feeddrive_mj.viz.style import drawn_engines


def figure_panels(spec: paper_figures.FigureSpec, results: Mapping[str, RunResult]) -> list[Panel]:
    """The panels of one paper figure as drawn data."""
    panels = []
    for signal, window in spec.panels:
        curves = []
        unit = time_unit = ""
        for k, prog in enumerate(spec.programs):
            result = results[prog.preset]
            T = result.scenario.motion.T
            for engine in drawn_engines(result.responses):
                resp = result.responses[engine]
                unit, time_unit = resp.unit(signal), resp.units.time
                t, mask = paper_figures.panel_window(resp, T, window)
                x = np.asarray(resp.signals[signal])[mask]
                if window.startswith("after"):
                    t = t - T
                if window == "after-envelope":
                    t, x = paper_figures.peak_envelope(t, np.abs(x - resp.equilibrium_end[signal]))
                curves.append((prog.label.replace("$", ""), k, engine, t, x))
        envelope = window == "after-envelope"
        panels.append(
            Panel(
                title=f"{signal}, {window}",
                x_label=f"t - T [{time_unit}]"
                if window.startswith("after")
                else f"t [{time_unit}]",
                y_label=f"peak |{signal} - eq(s_end)| [{unit}]"
                if envelope
                else f"{signal} [{unit}]",
                y_log=envelope,
                curves=curves,
            )
        )
    return panels


class ReportPage:
    """Task: ``out/report.html`` from the paper figures' panels, cut from the runs when the task
    is made (:func:`figure_panels`: a few signals' windows, not every signal of every run, go
    to the worker that writes it), and the report's parameters and provenance."""

    def __init__(self, out: Path, results: Mapping[str, RunResult], report: Mapping[str, Any]):
        self.md = out / "report.md"
        self.figures = {
            f"figures/{spec.name}.png": figure_panels(spec, results)
            for spec in paper_figures.FIGURES
        }
        self.provenance = {
            "parameters": report.get("parameters", {}),
            **report.get("provenance", {}),
        }

    def __call__(self) -> Path:
        return write_reproduce_page(self.md, self.figures, self.provenance)


def write_report_page(
    out: Path, results: Mapping[str, RunResult], report: Mapping[str, Any]
) -> Path:
    """Write ``out/report.html`` beside ``out/report.md``; returns its path."""
    return ReportPage(out, results, report)()
