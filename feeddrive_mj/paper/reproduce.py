"""The main job: every paper preset on both engines, the paper's figures, its claims, a report.

``feeddrive reproduce [--out DIR]`` calls :func:`reproduce`. It writes::

    DIR/report.md, DIR/report.json     the report (docs/reproduce.md)
    DIR/report.html                    the report with interactive figures (docs/browser.md)
    DIR/figures/figNN.png, .svg        the counterparts of the paper's Figures 5-14
    DIR/figures/modes.png, .svg        natural frequencies against the table's position
    DIR/runs/<preset>/                 each run's CSVs, summary.json and scenario.toml
    DIR/timing.json                    wall times (the only file that differs between runs
                                       apart from the date and revision in the provenance)
    DIR/videos/<preset>.mp4            with ``video=True``

Progress goes to stderr, one line per scenario and engine. This module is the orchestration
only: what is run is :mod:`feeddrive_mj.paper.experiments`, how the claims are judged
:mod:`feeddrive_mj.paper.claims`, and the report's content and text
:mod:`feeddrive_mj.paper.report`.
"""

from __future__ import annotations

import dataclasses
import json
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any, TextIO

from feeddrive_mj import engines as engine_registry
from feeddrive_mj.inputs.scenario import Scenario
from feeddrive_mj.paper import claims as claims_mod
from feeddrive_mj.paper import figures as paper_figures
from feeddrive_mj.paper.experiments import (
    ENGINES,
    JUDGED,
    SENSITIVITY_ENGINE,
    paper_scenarios,
    preset_of,
    run_engines,
    sensitivity_scenarios,
)
from feeddrive_mj.paper.page import ReportPage, write_report_page
from feeddrive_mj.paper.report import (
    build_report,
    frequency_map_entry,
    render_markdown,
)
from feeddrive_mj.provenance import atomic_write_text
from feeddrive_mj.runs.executor import ExecutorLike, map_ordered, shared_pool, submit_each
from feeddrive_mj.runs.modes import modes_map
from feeddrive_mj.runs.output import REPRODUCE_FILES, staged_folder
from feeddrive_mj.runs.result import RunResult
from feeddrive_mj.runs.runner import run_groups
from feeddrive_mj.viz.modes import plot_frequency_map, save_both
from feeddrive_mj.viz.plots import load_drawing
from feeddrive_mj.viz.style import drawn_engines

# --------------------------------------------------------------------------------------------
# Progress and the file-writing tasks
# --------------------------------------------------------------------------------------------


def progress_printer(
    start: float, stream: TextIO | None = None
) -> Callable[[Scenario, str, float], None]:
    """An ``on_done`` callback for :func:`runner.run_many`: one line per finished run.

    ``start`` is the job's ``time.perf_counter()`` at its start [s]; lines go to ``stream``
    (default: stderr).
    """

    def on_done(scenario: Scenario, engine: str, wall: float) -> None:
        print(
            f"[{time.perf_counter() - start:6.1f} s] {scenario.name:<36} {engine:<22} "
            f"{wall:6.2f} s",
            file=stream or sys.stderr,
            flush=True,
        )

    return on_done


class _WriteRun:
    """Task: a run's CSVs, summary.json, scenario.toml and report.html (no per-run PNG)."""

    def __init__(self, result: RunResult, out: Path):
        self.result, self.out = result, out

    def __call__(self) -> list[str]:
        return sorted(self.result.write(self.out, plot=False, replace=True, page=True))


class _DrawFigure:
    """Task: one paper figure, PNG and SVG, from the runs it draws (see :func:`figure_inputs`)."""

    def __init__(self, results: Mapping[str, RunResult], spec: Any, out: Path):
        self.results, self.spec, self.out = results, spec, out

    def __call__(self) -> dict[str, Any]:
        return paper_figures.write_figures(self.results, self.out, specs=[self.spec])[0]


class _FrequencyMap:
    """Task: the frequency map of a scenario's machine, drawn into ``folder``."""

    def __init__(self, scenario: Scenario, folder: Path):
        self.scenario, self.folder = scenario, folder

    def __call__(self) -> dict[str, Any]:
        return frequency_map(self.scenario, self.folder)


def figure_inputs(
    results: Mapping[str, RunResult], spec: paper_figures.FigureSpec
) -> dict[str, RunResult]:
    """The runs a figure draws: its programs' presets, with the engines and signals it draws.

    A task is pickled on its way to a worker process, so each figure gets this subset (a few
    signals of about a tenth of the runs) rather than every signal of every run.
    """
    drawn = drawn_engines(ENGINES)
    signals = {signal for signal, _ in spec.panels}
    out = {}
    for prog in spec.programs:
        r = results[prog.preset]
        out[prog.preset] = RunResult(
            r.scenario,
            {
                e: dataclasses.replace(
                    r.responses[e], signals={k: r.responses[e].signals[k] for k in signals}
                )
                for e in drawn
                if e in r.responses
            },
            r.timings,
        )
    return out


def _call(task: Callable[[], Any]) -> Any:
    """``task()``, as a module-level function that the executor can pickle."""
    return task()


def call_tasks(tasks: Sequence[Callable[[], Any]], workers: ExecutorLike = None) -> list[Any]:
    """Call each (picklable) task, spread over processes by the executor seam; results in task
    order (:func:`feeddrive_mj.runs.executor.map_ordered`)."""
    return map_ordered(_call, tasks, workers)


# --------------------------------------------------------------------------------------------
# Numbers beyond the runs: linear modes, the sensitivity study
# --------------------------------------------------------------------------------------------


def linear_modes(scenario: Scenario, engines: Sequence[str] = JUDGED) -> dict[str, Any]:
    """Linearized modes at s_start and s_end from each engine: ``{engine: {pos: [mode]}}``.

    Each mode keeps ``frequency`` and ``damping_ratio`` (floats), in the engine's order.
    """
    out: dict[str, Any] = {}
    positions = {"s_start": scenario.motion.s_start, "s_end": scenario.motion.s_end}
    for name in engines:
        engine = engine_registry.get(name)
        out[name] = {
            pos: [
                {"frequency": float(m["frequency"]), "damping_ratio": float(m["damping_ratio"])}
                for m in engine.linear_modes(scenario, s)
            ]
            for pos, s in positions.items()
        }
    return out


def frequency_map(scenario: Scenario, folder: Path) -> dict[str, Any]:
    """The frequency-versus-position map of the paper's machine (:data:`JUDGED` engines).

    Draws ``folder/modes.png`` and ``.svg`` and returns the report's entry
    (:func:`feeddrive_mj.paper.report.frequency_map_entry`).
    """
    result = modes_map(scenario, engines=JUDGED)
    save_both(plot_frequency_map(result), folder, "modes", scenario)
    return frequency_map_entry(result, f"{folder.name}/modes.png")


def sensitivity_study(
    runs: Sequence[tuple[str, float, RunResult]], default_claims: Sequence[Mapping[str, Any]]
) -> dict[str, Any]:
    """Verdicts (:data:`SENSITIVITY_ENGINE`) with each assumption varied, and how they move.

    Parameters
    ----------
    runs : ``(key, value, result)`` per preset and variation (the scenarios of
        :func:`feeddrive_mj.paper.experiments.sensitivity_scenarios`, run)
    default_claims : the verdicts with the defaults (:func:`claims.judge_engines` output, which
        must include :data:`SENSITIVITY_ENGINE`)
    """
    engine = SENSITIVITY_ENGINE
    variations = []
    groups: dict[tuple[str, float], dict[str, RunResult]] = {}
    for key, value, result in runs:
        groups.setdefault((key, value), {})[preset_of(result.scenario.name)] = result
    for (key, value), results in groups.items():
        sc = next(iter(results.values())).scenario
        modes = linear_modes(sc, engines=(engine,))[engine]
        verdicts = claims_mod.judge(results, engine, modes)
        variations.append(
            {
                "key": key,
                "value": value,
                "holds": {str(v.claim): v.holds for v in verdicts},
                "summary": {str(v.claim): claims_mod.summary_line(v) for v in verdicts},
            }
        )
    per_claim = {}
    for c in default_claims:
        k = str(c["claim"])
        default = c["holds"][engine]
        moved = [f"{v['key']} = {v['value']:g}" for v in variations if v["holds"][k] != default]
        per_claim[k] = {
            "default": default,
            "moves_with": moved,
            "holds_for_some_plausible_value": default or any(v["holds"][k] for v in variations),
        }
    return {"engine": engine, "variations": variations, "per_claim": per_claim}


# --------------------------------------------------------------------------------------------
# The job
# --------------------------------------------------------------------------------------------


class _Clock:
    """The job's wall times: per phase and per engine run, and the progress lines."""

    def __init__(self) -> None:
        self.start = self.t0 = time.perf_counter()
        self.phases: dict[str, float] = {}
        self.engine_runs: dict[str, float] = {}
        self._print = progress_printer(self.start)

    def on_done(self, sc: Scenario, engine: str, wall: float) -> None:
        self.engine_runs[f"{sc.name} | {engine}"] = wall
        self._print(sc, engine, wall)

    def phase(self, name: str) -> None:
        now = time.perf_counter()
        self.phases[name] = now - self.t0
        self.t0 = now

    def say(self, text: str) -> None:
        print(f"[{time.perf_counter() - self.start:6.1f} s] {text}", file=sys.stderr)

    def timing(self, workers: int | None) -> dict[str, Any]:
        return {
            "wall_s": time.perf_counter() - self.start,
            "phases_s": self.phases,
            "engine_sum_s": sum(self.engine_runs.values()),
            "engine_runs_s": self.engine_runs,
            "workers": workers,
        }


def _engine_runs(
    scenarios: Sequence[Scenario],
    var: Sequence[tuple[str, float, Scenario]],
    pool: ExecutorLike,
    clock: _Clock,
    names: Sequence[str] = ENGINES,
) -> tuple[dict[str, RunResult], list[tuple[str, float, RunResult]]]:
    """The engine runs as one batch, MuJoCo (the longest runs) first, the short sensitivity
    runs last: the paper runs by preset and the sensitivity runs ``(key, value, result)``."""
    paper_runs, var_results = run_groups(
        [(scenarios, list(names)), ([v[2] for v in var], [SENSITIVITY_ENGINE])],
        pool,
        clock.on_done,
    )
    results = {r.scenario.name: r for r in paper_runs}
    return results, [(k, v, r) for (k, v, _), r in zip(var, var_results, strict=True)]


def _drawing_tasks(
    results: Mapping[str, RunResult], scenario: Scenario, out: Path
) -> list[Callable[[], Any]]:
    """The frequency map (first: the report needs its entry), the figures (two panels before
    one) and the run files: independent tasks, longest first."""
    specs = sorted(paper_figures.FIGURES, key=lambda spec: -len(spec.panels))
    return [
        _FrequencyMap(scenario, out / "figures"),  # the presets share the machine
        *(_DrawFigure(figure_inputs(results, spec), spec, out / "figures") for spec in specs),
        *(_WriteRun(result, out / "runs" / name) for name, result in results.items()),
    ]


def reproduce(
    out: str | Path = "out/reproduce",
    video: bool = False,
    workers: int | None = None,
    sensitivity: bool = True,
    replace: bool = False,
    engines: Sequence[str] | None = None,
) -> Path:
    """Run the paper's presets, draw its figures, judge its claims and write the report.

    Parameters
    ----------
    out : path
        Output folder: built under a temporary name and put in place complete
        (:func:`feeddrive_mj.runs.output.staged_folder`); a folder that is not empty is
        refused, or with ``replace`` replaced whole if it is an earlier reproduce's.
    video : bool
        Also render a video per preset to ``out/videos/<preset>.mp4``.
    workers : int or None
        Worker processes (default: the CPU count).
    sensitivity : bool
        Also run the M / mu sensitivity study (corrected reference only).
    engines : sequence of str, optional
        The engines every preset runs on (registry names); default :data:`ENGINES`. They must
        include the :data:`JUDGED` engines (the claims are judged on them); any other
        simulator (Pinocchio) adds its columns to the agreement tables.

    Returns
    -------
    Path
        ``out/report.md``.
    """
    names = run_engines(engines)
    clock = _Clock()
    with staged_folder(out, replace, REPRODUCE_FILES) as (tmp, target):
        _reproduce_into(tmp, target, clock, video, workers, sensitivity, names)
    return target / "report.md"


def _reproduce_into(
    out: Path,
    target: Path,
    clock: _Clock,
    video: bool,
    workers: int | None,
    sensitivity: bool,
    names: Sequence[str] = ENGINES,
) -> None:
    """:func:`reproduce`'s work, into the temporary folder ``out`` that becomes ``target``.

    One pool runs the engines, then the frequency map, the figures, the run files and (without
    video) report.html, while this process judges the claims and writes the report.
    """

    scenarios = paper_scenarios()
    var = sensitivity_scenarios() if sensitivity else []
    # The engines (their modules, the reference's compiled kernels) and the drawing libraries
    # are loaded here, before the workers fork, so that every worker inherits them instead of
    # loading them again.
    for name in dict.fromkeys((*names, SENSITIVITY_ENGINE)):
        engine_registry.get(name)
    load_drawing()
    clock.phase("start")
    with shared_pool(workers, len(scenarios) * len(names) + len(var)) as pool:
        results, sens_runs = _engine_runs(scenarios, var, pool, clock, names)
        clock.phase("engines")
        fmap, *drawing = submit_each(_call, _drawing_tasks(results, scenarios[0], out), pool)

        modes = linear_modes(scenarios[0], engines=names)  # the presets share the machine
        claim_list = claims_mod.judge_engines(results, modes)
        sens = sensitivity_study(sens_runs, claim_list) if sensitivity else None
        figures = [paper_figures.figure_record(spec) for spec in paper_figures.FIGURES]
        report = build_report(results, claim_list, modes, sens, figures, fmap())
        report_json = atomic_write_text(out / "report.json", json.dumps(report, indent=2) + "\n")
        report_md = atomic_write_text(out / "report.md", render_markdown(report))
        clock.phase("report")
        pages = [] if video else submit_each(_call, [ReportPage(out, results, report)], pool)
        drawn = [d for d in (done() for done in drawing) if isinstance(d, dict)]
        if sorted(drawn, key=lambda d: d["name"]) != sorted(figures, key=lambda d: d["name"]):
            raise RuntimeError("reproduce: the figures written are not those the report names")
        for page in pages:
            page()
        clock.phase("run files, figures" + ("" if video else " and page"))

    if video:
        from feeddrive_mj.viz.video.render import render_video

        for name, result in results.items():
            render_video(result, out / "videos" / f"{name}.mp4")
            clock.say(f"video {name}")
        write_report_page(out, results, report)  # after the videos: it embeds them
        clock.phase("videos and page")

    timing = clock.timing(workers)
    atomic_write_text(out / "timing.json", json.dumps(timing, indent=2) + "\n")
    phases = ", ".join(f"{name} {dt:.1f} s" for name, dt in clock.phases.items())
    clock.say(f"done: {report_json.name}, {report_md.name} in {target} (phases: {phases})")
