"""Run scenarios on the engines: the Python entry point (``feeddrive_mj.run``, ``run_many``).

Every job is a pure function of its (picklable) inputs, so runs can be spread over processes
through the executor seam (:mod:`feeddrive_mj.runs.executor`).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from pathlib import Path

from feeddrive_mj import engines as engine_registry
from feeddrive_mj.engines.stability import check_stability
from feeddrive_mj.inputs.presets import PRESETS
from feeddrive_mj.inputs.scenario import Scenario, ScenarioError
from feeddrive_mj.results import Response
from feeddrive_mj.runs import budget as budget_mod
from feeddrive_mj.runs import interrupts
from feeddrive_mj.runs.acceptance import check_result
from feeddrive_mj.runs.executor import ExecutorLike, map_unordered
from feeddrive_mj.runs.jobs import Job, call
from feeddrive_mj.runs.result import RunResult
from feeddrive_mj.runs.scenarios import load_scenario, preset


def resolve_scenario(scenario: Scenario | str | Path) -> Scenario:
    """A Scenario from a Scenario, a preset name or a TOML path (loaded complete: a shaper's
    ``mode = N`` resolved, :mod:`feeddrive_mj.runs.scenarios`)."""
    if isinstance(scenario, Scenario):
        return scenario
    if isinstance(scenario, str) and scenario in PRESETS:
        return preset(scenario)
    path = Path(scenario)
    if path.suffix.lower() != ".toml" and not path.exists():
        raise ScenarioError(
            f"scenario: {scenario!s} is neither a preset ({', '.join(PRESETS)}) nor a .toml file"
        )
    return load_scenario(path)


def run(
    scenario: Scenario | str | Path,
    engines: str | Sequence[str] | None = None,
    *,
    budget: float = 1.0,
    check: bool = True,
    progress: bool = False,
) -> RunResult:
    """Run one scenario on the chosen engines, in this process.

    Parameters
    ----------
    scenario : Scenario, preset name or path to a TOML scenario file
    engines : registry names, as a list or separated by commas (``"mujoco,reference"``);
        default :data:`feeddrive_mj.engines.DEFAULT` (the corrected reference and MuJoCo).
        Read by :func:`feeddrive_mj.engines.select`.
    budget : factor on :data:`feeddrive_mj.runs.budget.BUDGET` (docs/reliability.md)
    check : apply the checks of :mod:`feeddrive_mj.runs.acceptance` to the result
    progress : print progress lines to stderr for long runs

    Returns
    -------
    RunResult
        Labelled responses by engine, with :meth:`RunResult.summary` and :meth:`RunResult.write`.

    Raises
    ------
    ScenarioError
        Bad input, or a run beyond the budget (before anything runs).
    RunCheckError
        A finished run that breaks a bound of :mod:`feeddrive_mj.runs.acceptance`.
    """
    sc = resolve_scenario(scenario)
    return run_many([sc], engines, workers=1, budget=budget, check=check, progress=progress)[0]


def run_many(
    scenarios: Iterable[Scenario],
    engines: str | Sequence[str] | None = None,
    workers: ExecutorLike = None,
    on_done: Callable[[Scenario, str, float], None] | None = None,
    *,
    budget: float = 1.0,
    check: bool = True,
    progress: bool = False,
) -> list[RunResult]:
    """Run several scenarios on several engines, spread over processes.

    Parameters
    ----------
    scenarios : iterable of Scenario
    engines : registry names, e.g. ``["mujoco", "reference:corrected", "reference:as-printed"]``
        or ``"mujoco,reference"`` (as for :func:`run`)
    workers : number of worker processes (default: the CPU count, at most the number of jobs;
        1 runs everything in this process), or a ``concurrent.futures.Executor``.
    on_done : called as ``on_done(scenario, engine, wall_time_s)`` when each job finishes.
    budget, check, progress : as for :func:`run`; every scenario is checked against the budget
        before any job starts.

    A scenario is complete when built (a shaper's ``mode = N`` resolved when it loads,
    :mod:`feeddrive_mj.runs.scenarios`): every engine and the analysis run the same program.
    """
    return run_groups(
        [(scenarios, engines)], workers, on_done, budget=budget, check=check, progress=progress
    )[0]


def run_groups(
    groups: Sequence[tuple[Iterable[Scenario], str | Sequence[str] | None]],
    workers: ExecutorLike = None,
    on_done: Callable[[Scenario, str, float], None] | None = None,
    *,
    budget: float = 1.0,
    check: bool = True,
    progress: bool = False,
) -> list[list[RunResult]]:
    """Several ``(scenarios, engines)`` groups as one batch of jobs: one :class:`RunResult`
    list per group, each as :func:`run_many` returns it (arguments as there).

    The jobs go to the workers group by group and, within a group, engine by engine in the
    order given (every scenario on the first engine, then on the second, ...): list the
    slowest engine first and the pool ends on short jobs, with no worker idle while another
    finishes a long one.
    """
    grouped = [(list(scs), engine_registry.select(engs)) for scs, engs in groups]
    for scs, _ in grouped:
        for sc in scs:  # a servo drive's closed loop: stable at both ends, before anything runs
            check_stability(sc)
    for name in dict.fromkeys(e for _, engs in grouped for e in engs):
        # each engine made here once: its one-time notes (the MuJoCo path's fallback) print
        # once, and forked workers inherit it
        engine_registry.get(name)
    jobs = []
    for scs, engs in grouped:
        estimates = [budget_mod.check(sc, engs, budget) for sc in scs]
        jobs += [
            Job(sc, e, _progress_text(est, e) if progress else None)
            for e in engs
            for sc, est in zip(scs, estimates, strict=True)
        ]
    outs: list = [None] * len(jobs)
    for i, out in map_unordered(call, jobs, workers):
        interrupts.raise_if_pending()
        outs[i] = out
        if on_done:
            on_done(jobs[i].scenario, jobs[i].engine, out[1])
    results: list[list[RunResult]] = []
    start = 0
    for scs, engs in grouped:
        group = []
        for k, sc in enumerate(scs):
            mine = {e: outs[start + j * len(scs) + k] for j, e in enumerate(engs)}
            responses = {e: Response.from_engine(e, out, sc.units) for e, (out, _) in mine.items()}
            result = RunResult(sc, responses, {e: dt for e, (_, dt) in mine.items()})
            if check:
                check_result(result)
            group.append(result)
        results.append(group)
        start += len(scs) * len(engs)
    return results


def _progress_text(est: budget_mod.Estimate, engine: str) -> str | None:
    """The estimate a long job's progress lines quote, or None for a short job."""
    cost = est.costs[engine]
    return (
        f"about {cost.amount:.2g} {cost.what}"
        if cost.amount > budget_mod.PROGRESS_THRESHOLD
        else None
    )
