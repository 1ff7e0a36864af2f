"""Parameter sweeps: every point of a sweep file on the engines, spread by the executor seam.

:func:`run_sweep` runs the points that have no finished part yet in the output folder
(:mod:`feeddrive_mj.runs.sweep_store`), one task per point (the point's scenario on every
engine, so that the engines' NRMSE can be taken where the histories are), spread over local
processes or a Dask cluster by :func:`feeddrive_mj.runs.executor.open_executor`. Each finished
task's rows are written at once as a part file; the results table is merged from the parts at
the end, or on Ctrl-C (the runs in flight are lost, every finished row is kept). A run that
fails is an ``error`` row; the sweep goes on. The task function runs in the workers and returns
plain data only: the process driving the sweep writes every file, so the workers need no
shared disk.

Each point goes the way of ``feeddrive run``: its scenario complete (a shaper's mode resolved
when the sweep loaded, :func:`feeddrive_mj.inputs.sweep.load_sweep`), checked against a run's
budget before anything runs
(:func:`plan_sweep`, which also sums the points' estimates and refuses a sweep beyond
:data:`feeddrive_mj.runs.budget.STUDY_BUDGET`), and its result checked after the run
(:func:`feeddrive_mj.runs.acceptance.check_result`): a point that ``run`` would fail is an error row
with run's one-line message.
"""

from __future__ import annotations

import json
import re
import time
from collections import Counter
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from importlib import metadata
from pathlib import Path
from typing import Any

from tqdm import tqdm

from feeddrive_mj import engines as engine_registry
from feeddrive_mj.analysis.powerlaw import fit_power_law
from feeddrive_mj.analysis.rows import metric_columns, rows
from feeddrive_mj.checks import ScenarioError
from feeddrive_mj.inputs.scenario import Scenario
from feeddrive_mj.inputs.sweep import Sweep, describe
from feeddrive_mj.provenance import atomic_write_text, provenance
from feeddrive_mj.results import Response
from feeddrive_mj.runs import budget as budget_mod
from feeddrive_mj.runs.acceptance import check_result
from feeddrive_mj.runs.executor import map_unordered, open_executor
from feeddrive_mj.runs.jobs import Job
from feeddrive_mj.runs.result import RunResult
from feeddrive_mj.runs.sweep_store import STATUS_ERROR, STATUS_OK, SweepStore


@dataclass(frozen=True)
class PointTask:
    """One point of a sweep on every engine (picklable)."""

    run_id: str
    scenario: Scenario
    engines: tuple[str, ...]
    keep_histories: bool = False


@dataclass
class PointOutcome:
    """What a task returns: one row per engine, and the responses if histories are kept."""

    run_id: str
    rows: list[dict[str, Any]]
    responses: dict[str, Response] | None = None
    timings: dict[str, float] = field(default_factory=dict)


def one_line(exc: BaseException) -> str:
    """An exception as one line: its type and its message."""
    msg = " ".join(str(exc).split())
    return f"{type(exc).__name__}: {msg}" if msg else type(exc).__name__


def run_point(task: PointTask) -> PointOutcome:
    """Run one point on each engine in this process as ``feeddrive run`` would: the scenario
    complete, each engine's run, then the checks of a finished run; a failing engine, or a
    check the point breaks, gives error rows with the one-line error."""
    responses: dict[str, Response] = {}
    status: dict[str, dict[str, Any]] = {}
    timings: dict[str, float] = {e: 0.0 for e in task.engines}
    sc = task.scenario  # complete: a shaper's mode resolved when the sweep loaded
    for engine in task.engines:
        t0 = time.perf_counter()
        try:
            out, timings[engine] = Job(sc, engine)()
            responses[engine] = Response.from_engine(engine, out, sc.units)
            check_result(RunResult(sc, {engine: responses[engine]}, {}))
            status[engine] = {"status": STATUS_OK, "message": ""}
        except Exception as exc:  # the run's own failure: recorded, the sweep goes on
            timings[engine] = timings.get(engine) or time.perf_counter() - t0
            status[engine] = {"status": STATUS_ERROR, "message": one_line(exc)}
    ok = {e: r for e, r in responses.items() if status[e]["status"] == STATUS_OK}
    try:  # the checks between engines (MuJoCo against the corrected reference)
        check_result(RunResult(sc, ok, {}))
    except Exception as exc:
        for e in ok:
            status[e] = {"status": STATUS_ERROR, "message": one_line(exc)}
    try:
        metrics = rows(sc, responses, engine_registry.comparison_pairs(responses))
    except Exception as exc:  # a metric that cannot be taken fails the engines it needs
        metrics = {}
        for e in responses:
            status[e] = {"status": STATUS_ERROR, "message": one_line(exc)}
    out_rows = [
        {"engine": e, **status[e], **metrics.get(e, {}), "wall_time_s": timings[e]}
        for e in task.engines
    ]
    kept = responses if task.keep_histories else None
    return PointOutcome(task.run_id, out_rows, kept, timings)


def plan_sweep(
    sweep: Sweep, indices: Sequence[int], engines: Sequence[str], factor: float = 1.0
) -> budget_mod.Total:
    """The summed estimate of running the points ``indices`` on ``engines``, each point
    checked against a run's budget, the sum against the study's budget.

    Raises
    ------
    ScenarioError
        One line: a point beyond a run's budget (naming the point and the key), or the sweep
        beyond :data:`~feeddrive_mj.runs.budget.STUDY_BUDGET` times ``factor`` (as soon as the
        points counted so far exceed it).
    """
    total = budget_mod.Total()
    for i in indices:
        try:
            est = budget_mod.check(sweep.points[i].scenario, engines, factor)
        except ScenarioError as exc:
            msg = str(exc)
            if not msg.startswith("point "):
                msg = f"{describe(i, sweep.points.values(i))}: {msg}"
            msg = f"{sweep.source}: {msg}"
            raise ScenarioError(msg) from None
        total.add(est)
        if total.ratio(factor) > 1.0:
            budget_mod.check_total(total, "sweep", factor, of=len(indices))
    return total


def causes(table: Any) -> dict[str, int]:
    """The error rows counted by cause: the message with its numbers left out, first seen
    first."""
    data = table.to_pydict()
    found = [
        cause(m) for s, m in zip(data["status"], data["message"], strict=True) if s == STATUS_ERROR
    ]
    return dict(Counter(found).most_common())


def cause(message: str | None) -> str:
    """An error message without its numbers (``point 4`` and ``NRMSE 6.1e-3`` alike)."""
    text = _NUMBER.sub("#", message or "no message")
    return text if len(text) <= 160 else text[:157] + "..."


_NUMBER = re.compile(r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?")


def lost_rows(engines: Sequence[str], exc: BaseException) -> list[dict[str, Any]]:
    """Error rows for a task the executor lost (a worker died): not on record as finished."""
    msg = f"lost by the executor, rerun to retry ({one_line(exc)})"
    return [{"engine": e, "status": STATUS_ERROR, "message": msg} for e in engines]


@dataclass
class SweepReport:
    """What a sweep did.

    Attributes
    ----------
    out_dir : Path
    n_points, n_engines : int
    ran : int
        Points run by this call.
    skipped : int
        Points finished before (found in the folder).
    errors : int
        Rows with status ``error`` in the results table.
    causes : dict
        The error rows by cause (:func:`cause`): count.
    estimate : Total
        The summed estimate of the points run by this call.
    interrupted : bool
        Stopped by Ctrl-C (the results hold every finished row).
    fits : dict
        One axis only: the power-law fits per engine and metric (:func:`fits`).
    written : list of Path
    """

    out_dir: Path
    n_points: int
    n_engines: int
    ran: int = 0
    skipped: int = 0
    errors: int = 0
    causes: dict[str, int] = field(default_factory=dict)
    estimate: budget_mod.Total = field(default_factory=budget_mod.Total)
    interrupted: bool = False
    fits: dict[str, dict[str, Any]] = field(default_factory=dict)
    written: list[Path] = field(default_factory=list)


def run_sweep(
    sweep: Sweep,
    out_dir: str | Path,
    engines: str | Sequence[str] | None = None,
    workers: int | None = None,
    scheduler: str | None = None,
    keep_histories: bool = False,
    progress: bool = True,
    figures: bool = True,
    *,
    budget: float = 1.0,
    replace: bool = False,
    announce: Callable[[str], None] | None = None,
) -> SweepReport:
    """Run a sweep into ``out_dir``, skipping the points finished there before.

    Parameters
    ----------
    sweep : Sweep
        From :func:`feeddrive_mj.inputs.sweep.load_sweep` (every point validated).
    out_dir : path
        New or empty, or the same sweep's folder (same base and engines: its finished points
        are skipped); anything else is refused unless ``replace`` (a sweep's, replaced whole).
    engines : registry names, e.g. ``["reference:corrected"]`` or ``"mujoco,reference"``
        (:func:`feeddrive_mj.engines.select`; default both the corrected reference and MuJoCo)
    workers, scheduler
        Where the runs go (:func:`feeddrive_mj.runs.executor.open_executor`).
    keep_histories : bool
        Also write each run's files (CSV, summary.json, scenario.toml) to ``runs/<run_id>/``.
    progress, figures : bool
        A progress bar on stderr; the figures and report.html at the end
        (:mod:`feeddrive_mj.viz.sweep`, :mod:`feeddrive_mj.viz.html.sweep`).
    budget, announce
        Factor on a run's and the study's budget (:mod:`.budget`); ``announce(line)``, if
        given, gets the estimate before anything runs.

    Raises
    ------
    ScenarioError
        Before anything runs: an unusable ``out_dir``, a point or the sweep beyond its budget.
    """
    engines = tuple(engine_registry.select(engines))
    meta = _metadata(sweep, engines)
    store = SweepStore(out_dir, engines)
    fresh = store.check_folder(meta["identity"], replace)
    report = SweepReport(Path(out_dir), len(sweep.points), len(engines))
    ids = sweep.points.run_ids()
    todo = _todo(sweep, store, ids, fresh, keep_histories, budget, report, announce)
    tasks = _tasks(sweep, ids, todo, engines, keep_histories)  # made as the workers free up
    lost: dict[str, list[dict[str, Any]]] = {}
    bar = None
    try:
        with open_executor(workers, scheduler, n_items=len(todo)) as executor:
            store.open(replace=fresh and replace)
            report.written.append(
                atomic_write_text(store.root / "sweep.json", json.dumps(meta, indent=2) + "\n")
            )
            bar = tqdm(total=len(todo), unit="run", desc="sweep", disable=not progress)
            outcomes = map_unordered(
                run_point, tasks, executor, return_exceptions=True, n_items=len(todo)
            )
            for i, outcome in outcomes:
                if isinstance(outcome, BaseException):
                    lost[ids[todo[i]]] = lost_rows(engines, outcome)
                else:
                    _record(store, outcome, sweep.points, todo[i])
                report.ran += 1
                bar.update()
    except KeyboardInterrupt:
        report.interrupted = True
    except BaseException:
        if bar is not None:  # the sweep had started: keep its finished rows, then fail
            store.merge(sweep, lost, metadata=meta)
        raise
    finally:
        if bar is not None:
            bar.close()
    if bar is None:  # interrupted before the executor was up: nothing ran, nothing written
        return report
    return _finish(store, sweep, engines, lost, meta, report, figures)


def _tasks(
    sweep: Sweep, ids: list[str], todo: list[int], engines: tuple[str, ...], keep: bool
) -> Iterator[PointTask]:
    """The tasks of the points ``todo``, each made when the executor asks for it."""
    for i in todo:
        yield PointTask(ids[i], sweep.points[i].scenario, engines, keep)


def _todo(
    sweep: Sweep,
    store: SweepStore,
    ids: list[str],
    fresh: bool,
    keep_histories: bool,
    budget: float,
    report: SweepReport,
    announce: Callable[[str], None] | None,
) -> list[int]:
    """The points still to run (all of them in a fresh folder), their estimate checked
    (:func:`plan_sweep`) and announced; ``report`` gets the skipped count and the estimate."""
    done = set() if fresh else store.finished(ids, histories=keep_histories)
    todo = [i for i, rid in enumerate(ids) if rid not in done]
    report.skipped = len(ids) - len(todo)
    report.estimate = plan_sweep(sweep, todo, store.engines, budget)
    if announce is not None:
        announce(
            f"sweep: {len(todo)} of {len(ids)} points to run on {len(store.engines)} engines: "
            f"{report.estimate.text()}"
        )
    return todo


def _finish(
    store: SweepStore,
    sweep: Sweep,
    engines: tuple[str, ...],
    lost: dict[str, list[dict[str, Any]]],
    meta: dict[str, Any],
    report: SweepReport,
    figures: bool,
) -> SweepReport:
    """Merge the table, count the errors by cause, fit and draw."""
    table = store.merge(sweep, lost, metadata=meta)
    report.written += [store.root / "results.parquet", store.root / "results.csv"]
    report.errors = table.column("status").to_pylist().count(STATUS_ERROR)
    report.causes = causes(table)
    if len(sweep.axes) == 1 and not report.interrupted:
        report.fits = fits(table, sweep.axes[0], engines)
        text = json.dumps({"axis": sweep.axes[0], "fits": report.fits}, indent=2) + "\n"
        report.written.append(atomic_write_text(store.root / "fits.json", text))
    if figures and not report.interrupted and table.num_rows:
        report.written += _draw(table.to_pydict(), sweep.axes, engines, store.root)
    return report


def _draw(
    data: dict[str, list[Any]], axes: Sequence[str], engines: Sequence[str], root: Path
) -> list[Path]:
    """The sweep's figures (one or two axes) and its report.html; returns their paths."""
    from feeddrive_mj.viz.html.sweep import write_sweep_page
    from feeddrive_mj.viz.sweep import save_sweep_figures

    written = save_sweep_figures(data, axes, engines, root) if len(axes) in (1, 2) else []
    return [*written, write_sweep_page(data, axes, engines, root)]


def _record(store: SweepStore, outcome: PointOutcome, points: Any, i: int) -> None:
    """Write a finished run (point ``i``): its histories first (if kept), then its part."""
    if outcome.responses:
        RunResult(points[i].scenario, outcome.responses, outcome.timings).write(
            store.history_dir(outcome.run_id), plot=False
        )
    store.write_part(outcome.run_id, outcome.rows)


def fits(table: Any, axis: str, engines: Sequence[str]) -> dict[str, dict[str, Any]]:
    """Power-law fits (:func:`feeddrive_mj.analysis.powerlaw.fit_power_law`) of every metric
    against the one axis, per engine, on the rows with status ``ok``."""
    data = table.to_pydict()
    out: dict[str, dict[str, Any]] = {}
    if axis not in data or any(isinstance(v, str) for v in data[axis]):
        return out
    for engine in engines:
        keep = [
            i
            for i, (e, s) in enumerate(zip(data["engine"], data["status"], strict=True))
            if e == engine and s == STATUS_OK
        ]
        x = [data[axis][i] for i in keep]
        out[engine] = {
            c: fit_power_law(x, [data[c][i] for i in keep])
            for c in metric_columns(engine_registry.comparison_pairs(engines))
        }
    return out


def _metadata(sweep: Sweep, engines: Sequence[str]) -> dict[str, Any]:
    """sweep.json and the results' metadata: the sweep file, the engines, the provenance."""
    return {
        "sweep_file": sweep.source,
        "sweep_text": sweep.text,
        "mode": sweep.mode,
        "axes": list(sweep.axes),
        "n_points": len(sweep.points),
        "engines": list(engines),
        "base": sweep.base,
        # a value for one key of an exclusive pair replaces the base's other key
        "replaced": [{"key": k, "replaces": other} for k, other in sweep.replaced],
        # what a resumed sweep must share with the folder's (docs/sweep.md)
        "identity": {"base": sweep.base, "engines": list(engines)},
        "provenance": provenance(),
        "sweep_packages": {name: _version(name) for name in ("pyarrow", "dask", "distributed")},
    }


def _version(name: str) -> str:
    try:
        return metadata.version(name)
    except metadata.PackageNotFoundError:
        return "not installed"
