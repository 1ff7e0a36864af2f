"""The design's outputs: design.json, design.md, the scenario files and the figures.

``feeddrive design ... --out DIR`` calls :func:`design`, which writes::

    DIR/design.json      every number (docs/design.md lists the keys)
    DIR/design.md        the report: modes, causes, ranking, the comparison with the paper's
                         programs, robustness, the textbook check, the optimizer
    DIR/report.html      design.md with the ranking interactive (docs/browser.md)
    DIR/best.toml        the winning scenario (runnable with feeddrive run / feeddrive video)
    DIR/best-paper.toml  the best of the paper's programs, same machine and move time
    DIR/best-fixed.toml  the best fixed candidate, when the optimizer's program wins
    DIR/figures/         ranking.png, robustness.png, robustness-end.png, textbook.png,
                         programs.png
    DIR/timing.json      wall times (the one file that differs between runs, with the date
                         and revision in the provenance)

Every file is written atomically.
"""

from __future__ import annotations

import json
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from feeddrive_mj.design.candidates import Candidate, replace_sections
from feeddrive_mj.design.job import POOL_ITEMS, run_design
from feeddrive_mj.design.plan import Plan
from feeddrive_mj.design.report_text import render_markdown
from feeddrive_mj.design.settings import Settings
from feeddrive_mj.inputs.scenario import Scenario
from feeddrive_mj.motion.sampling import sampled
from feeddrive_mj.provenance import atomic_write_text, json_ready
from feeddrive_mj.runs.executor import ExecutorLike, map_ordered, shared_pool
from feeddrive_mj.runs.output import DESIGN_FILES, check_target, staged_folder
from feeddrive_mj.viz import design_figures
from feeddrive_mj.viz.html.reports import write_design_page

#: Programs drawn in programs.png: the best few and the best of the paper's.
DRAWN_BEST = 3


def design(
    scenario: Scenario | str | Path,
    out: str | Path,
    engines: str | Sequence[str] | None = None,
    settings: Settings | None = None,
    optimize: bool = False,
    workers: ExecutorLike = None,
    progress: bool = True,
    *,
    replace: bool = False,
    budget: float = 1.0,
) -> dict[str, Path]:
    """Run the design study (:func:`feeddrive_mj.design.job.run_design`) and write its files.

    ``out`` is checked before the first run (:func:`feeddrive_mj.runs.output.check_target`),
    and so is the design's estimated cost (``budget``: the factor on the budgets).

    Returns
    -------
    dict
        File name -> path of everything written.
    """
    check_target(out, replace, DESIGN_FILES)
    with shared_pool(workers, POOL_ITEMS) as pool:  # one pool: the runs, then the figures
        doc, plan, timing = run_design(
            scenario, engines, settings, optimize, pool, progress, budget=budget
        )
        return write(doc, plan, timing, Path(out), pool, replace)


def summary_lines(design_json: str | Path) -> list[str]:
    """A few lines for the terminal: each engine's best and how much quieter it is than the
    paper's best, and whether the engines agree on the top five."""
    doc = json.loads(Path(design_json).read_text(encoding="utf-8"))
    lines = []
    for engine, order in doc["ranking"].items():
        a = doc.get("against_paper", {}).get(engine)
        if a is None:
            lines.append(f"{engine}: best {order[0]} (none of the paper's programs compared)")
            continue
        lower = ", ".join(f"{n} {v['ratio']:.3g}x" for n, v in a["signals"].items())
        lines.append(f"{engine}: best {a['best']}; against the paper's best, lower by: {lower}")
    for engine, a in doc.get("settling", {}).get("against_paper", {}).items():
        lines.append(
            f"{engine}: settles fastest {a['fastest']} ({_settle(a['settling_time'])}); the "
            f"paper's fastest {a['fastest_paper']} ({_settle(a['settling_time_paper'])})"
        )
    if "agreement" in doc:
        agree = "agree" if doc["agreement"]["same_top"] else "DO NOT agree"
        lines.append(f"the engines {agree} on the top {doc['agreement']['top']}")
    return lines


def _settle(ts: float | None) -> str:
    return "not settled in the window" if ts is None else f"settling time {ts:.3g}"


def _json(obj: Any) -> str:
    return json.dumps(_clean(obj), indent=2, allow_nan=False) + "\n"


_clean = json_ready  # numpy scalars to floats, non-finite floats to None (an unbounded jerk)


def winners(doc: dict[str, Any], plan: Plan) -> dict[str, Candidate]:
    """The scenario files' programs: ``best``, ``best-paper`` (if the paper's programs are
    among the candidates) and, when the tuned program beats the best fixed one on the
    optimizer's objective (the deciding engine; over the band, if one is given), ``best-fixed``
    with ``best`` the tuned one."""
    e = doc["deciding_engine"]
    by_name = {c.name: c for c in plan.candidates}
    fixed = by_name[doc["ranking"][e][0]]
    out = {"best": fixed}
    if "against_paper" in doc:
        out["best-paper"] = by_name[doc["against_paper"][e]["best_paper"]]
    opt = doc.get("optimization")
    if opt and opt["objective_gain"] > 1.0:  # better on its objective (the band, if any)
        out["best"] = Candidate(
            opt["name"],
            fixed.base,
            fixed.shaper,
            opt["motion"],
            description=f"{fixed.description}, tuned",
        )
        out["best-fixed"] = fixed
    return out


def scenario_file(plan: Plan, candidate: Candidate, role: str) -> str:
    """A candidate as a scenario file: the given scenario with this program (and its own
    ``[simulation]``, so that ``feeddrive run`` uses the project's default numerics)."""
    sc = plan.scenario
    chosen = replace_sections(sc, motion=candidate.motion, name=f"{sc.name}-{role}")
    head = (
        f"# feeddrive design of {sc.name}: {role} = {candidate.name}\n"
        f"# {candidate.description}; same machine, travel and move time T = {plan.T:g}\n"
    )
    return head + chosen.to_toml()


def write(
    doc: dict[str, Any],
    plan: Plan,
    timing: dict[str, float],
    out: Path,
    workers: ExecutorLike = None,
    replace: bool = False,
) -> dict[str, Path]:
    """Write every output file of a finished design into ``out`` (figures drawn by ``workers``
    worker processes): the folder is built under a temporary name and put in place complete
    (:func:`feeddrive_mj.runs.output.staged_folder`); a folder that is not empty is refused,
    or with ``replace`` replaced whole if it is a design's."""
    with staged_folder(out, replace, DESIGN_FILES) as (tmp, target):
        _write_files(doc, plan, timing, tmp, workers)
        names = sorted(str(p.relative_to(tmp)) for p in tmp.rglob("*") if p.is_file())
    return {name: target / name for name in names}


def _write_files(
    doc: dict[str, Any], plan: Plan, timing: dict[str, float], out: Path, workers: ExecutorLike
) -> None:
    """The files of :func:`write`, into the (temporary) folder ``out``."""
    wall0 = time.perf_counter()
    written: dict[str, Path] = {}
    for role, cand in winners(doc, plan).items():
        written[f"{role}.toml"] = atomic_write_text(
            out / f"{role}.toml", scenario_file(plan, cand, role)
        )
    doc = {**doc, "files": sorted({*written, "design.json", "design.md", "report.html"})}
    figures = _figures(doc, plan, out / "figures", workers)
    written.update({f"figures/{p.name}": p for p in figures})
    doc["files"] = sorted({*doc["files"], *(f"figures/{p.name}" for p in figures)})
    written["design.json"] = atomic_write_text(out / "design.json", _json(doc))
    written["design.md"] = atomic_write_text(out / "design.md", render_markdown(_clean(doc)))
    written["report.html"] = write_design_page(out, _clean(doc))
    report = time.perf_counter() - wall0
    timing = {**timing, "report": report, "total_with_report": timing["total"] + report}
    atomic_write_text(out / "timing.json", _json(timing))


def kinematics(candidate: Candidate) -> dict[str, np.ndarray]:
    """``t, s, v, a, jerk`` of a candidate's program over the move, piece by piece
    (:func:`feeddrive_mj.motion.sampling.sampled`)."""
    prog = candidate.program()
    return sampled(prog, prog.duration)


class _Figure:
    """Task: draw one figure (picklable, so that the figures are drawn in worker processes)."""

    def __init__(self, name: str, args: tuple, path: Path) -> None:
        self.name, self.args, self.path = name, args, path

    def __call__(self) -> Path:
        return getattr(design_figures, self.name)(*self.args, self.path)


def _draw(task: _Figure) -> Path:
    return task()


def _figures(doc: dict[str, Any], plan: Plan, folder: Path, workers: ExecutorLike) -> list[Path]:
    e = doc["deciding_engine"]
    tasks = [_Figure("ranking_figure", (doc,), folder / "ranking.png")]
    if "robustness" in doc:
        tasks.append(_Figure("robustness_figure", (doc,), folder / "robustness.png"))
        if any(c["kind"] == "end" for c in doc["robustness"]["conditions"]):
            tasks.append(_Figure("end_figure", (doc,), folder / "robustness-end.png"))
    if doc.get("textbook", {}).get("shapers"):
        tasks.append(_Figure("textbook_figure", (doc,), folder / "textbook.png"))
    by_name = {c.name: c for c in plan.candidates}
    drawn = list(doc["ranking"][e][:DRAWN_BEST])
    paper = doc.get("against_paper", {}).get(e, {}).get("best_paper")
    if paper is not None and paper not in drawn:
        drawn.append(paper)
    curves = {name: kinematics(by_name[name]) for name in drawn}
    tasks.append(_Figure("programs_figure", (curves, plan.scenario), folder / "programs.png"))
    folder.mkdir(parents=True, exist_ok=True)
    return map_ordered(_draw, tasks, workers)
