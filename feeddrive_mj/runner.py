"""Run scenarios on the engines: the Python entry point (``feeddrive_mj.run``).

Every job is a pure function of its (picklable) inputs, so runs can be spread over processes
with :func:`run_many`. MuJoCo's control callback is process-global (docs/architecture.md), which
is why parallelism here uses processes, never threads.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from feeddrive_mj.results import Response, RunResult
from feeddrive_mj.scenario import Scenario, ScenarioError, load_scenario

ENGINES = ("reference", "mujoco", "both")
REFERENCE_VARIANTS = ("as-printed", "corrected")


@dataclass(frozen=True)
class Job:
    """One engine run of one scenario (picklable)."""

    scenario: Scenario
    engine: str  # "mujoco" or "reference:<variant>"

    def __call__(self) -> tuple[dict[str, Any], float]:
        t0 = time.perf_counter()
        if self.engine == "mujoco":
            from feeddrive_mj import sim

            out = sim.simulate(self.scenario)
        else:
            import reference

            variant = self.engine.split(":", 1)[1]
            out = reference.simulate(self.scenario, variant=variant)
        return out, time.perf_counter() - t0


def _call(job: Job) -> tuple[dict[str, Any], float]:
    return job()


def resolve_scenario(scenario: Scenario | str | Path) -> Scenario:
    """A Scenario from a Scenario, a preset name or a TOML path."""
    if isinstance(scenario, Scenario):
        return scenario
    from feeddrive_mj.presets import PRESETS, preset

    if isinstance(scenario, str) and scenario in PRESETS:
        return preset(scenario)
    path = Path(scenario)
    if path.suffix.lower() != ".toml" and not path.exists():
        raise ScenarioError(
            f"scenario: {scenario!s} is neither a preset ({', '.join(PRESETS)}) nor a .toml file"
        )
    return load_scenario(path)


def engine_names(
    engine: str = "both", reference_variant: str | Sequence[str] = "corrected"
) -> list[str]:
    """The job names for an ``engine`` choice and reference variant(s)."""
    if engine not in ENGINES:
        raise ScenarioError(f"engine: must be one of {', '.join(ENGINES)}, got {engine!r}")
    variants = (
        [reference_variant] if isinstance(reference_variant, str) else list(reference_variant)
    )
    for v in variants:
        if v not in REFERENCE_VARIANTS:
            raise ScenarioError(
                f"reference-variant: must be one of {', '.join(REFERENCE_VARIANTS)}, got {v!r}"
            )
    names = []
    if engine in ("reference", "both"):
        names += [f"reference:{v}" for v in variants]
    if engine in ("mujoco", "both"):
        names.append("mujoco")
    return names


def run(
    scenario: Scenario | str | Path,
    engine: str = "both",
    reference_variant: str | Sequence[str] = "corrected",
) -> RunResult:
    """Run one scenario on the chosen engines, in this process.

    Parameters
    ----------
    scenario : Scenario, preset name or path to a TOML scenario file
    engine : {"both", "reference", "mujoco"}
    reference_variant : "corrected", "as-printed", or a sequence of both

    Returns
    -------
    RunResult
        Labelled responses by engine, with :meth:`RunResult.summary` and :meth:`RunResult.write`.
    """
    sc = resolve_scenario(scenario)
    responses: dict[str, Response] = {}
    timings: dict[str, float] = {}
    for name in engine_names(engine, reference_variant):
        out, dt = Job(sc, name)()
        responses[name] = Response.from_engine(name, out, sc.units)
        timings[name] = dt
    return RunResult(sc, responses, timings)


def run_many(
    scenarios: Iterable[Scenario],
    engines: Sequence[str],
    processes: int | None = None,
    on_done: Callable[[Scenario, str, float], None] | None = None,
) -> list[RunResult]:
    """Run several scenarios on several engines, spread over processes.

    Parameters
    ----------
    scenarios : iterable of Scenario
    engines : job names, e.g. ``["mujoco", "reference:corrected", "reference:as-printed"]``
    processes : number of worker processes (default: the CPU count, at most the number of jobs);
        1 runs everything in this process.
    on_done : called as ``on_done(scenario, engine, wall_time_s)`` when each job finishes.
    """
    scs = list(scenarios)
    jobs = [Job(sc, e) for sc in scs for e in engines]
    n = processes or min(len(jobs), os.cpu_count() or 1)
    outs: list[tuple[dict[str, Any], float]] = [({}, 0.0)] * len(jobs)  # by job index
    if n <= 1:
        for i, job in enumerate(jobs):
            outs[i] = job()
            if on_done:
                on_done(job.scenario, job.engine, outs[i][1])
    else:
        import multiprocessing as mp

        with ProcessPoolExecutor(max_workers=n, mp_context=mp.get_context("fork")) as pool:
            futures = {pool.submit(_call, job): i for i, job in enumerate(jobs)}
            for fut in as_completed(futures):
                i = futures[fut]
                outs[i] = fut.result()
                if on_done:
                    on_done(jobs[i].scenario, jobs[i].engine, outs[i][1])
    results = []
    for k, sc in enumerate(scs):
        mine = dict(zip(engines, outs[k * len(engines) : (k + 1) * len(engines)], strict=True))
        responses = {e: Response.from_engine(e, out, sc.units) for e, (out, _) in mine.items()}
        timings = {e: dt for e, (_, dt) in mine.items()}
        results.append(RunResult(sc, responses, timings))
    return results
