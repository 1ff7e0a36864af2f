"""``report.html`` of ``feeddrive reproduce``: report.md with the paper figures interactive.

Hands the runs each paper figure draws (:data:`feeddrive_mj.paper.figures.FIGURES`: panels,
programs and their presets) to :func:`feeddrive_mj.viz.html.reports.write_reproduce_page` as
plain data; the page is described there and in docs/browser.md.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

from feeddrive_mj.paper import figures as paper_figures
from feeddrive_mj.runs.result import RunResult
from feeddrive_mj.viz.html.reports import write_reproduce_page
from feeddrive_mj.viz.style import FIGURE_ENGINES


def write_report_page(
    out: Path, results: Mapping[str, RunResult], report: Mapping[str, Any]
) -> Path:
    """Write ``out/report.html`` beside ``out/report.md``; returns its path."""
    drawn = [engine for engine, _, _ in FIGURE_ENGINES]
    figures = {}
    for spec in paper_figures.FIGURES:
        programs = []
        for prog in spec.programs:
            r = results[prog.preset]
            by_engine = {e: r.responses[e] for e in drawn if e in r.responses}
            programs.append((prog.label.replace("$", ""), r.scenario.motion.T, by_engine))
        figures[f"figures/{spec.name}.png"] = (spec.panels, programs)
    prov = {"parameters": report.get("parameters", {}), **report.get("provenance", {})}
    return write_reproduce_page(out / "report.md", figures, paper_figures.AFTER_STOP_SPAN, prov)
