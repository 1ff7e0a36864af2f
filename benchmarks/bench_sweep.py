"""Benchmark of sweeps (docs/benchmarks.md). A script, not a test: run on demand.

    .venv/bin/python benchmarks/bench_sweep.py [--points N] [--repeat K] [--large N] [--t-end T]

Reports, as ratios of wall times measured in this one run (min and median over ``--repeat``):

- overhead: a sweep of N points run serially (``workers=1``: the task, the rows, the part files,
  the merge into results.parquet/.csv) against calling the engine directly on the same
  scenarios in a loop, in the same process (goal: <= 1.05);
- parallel efficiency on 2 workers: ``T(1 worker) / (2 T(2 workers))`` for local processes and
  for an existing Dask LocalCluster of 2 one-thread worker processes (goal: >= 0.8); it needs
  two idle cores, so the script also prints the workers' busy fraction (the engines' own wall
  times, measured in the workers, over 2 x the sweep's wall time: the share of the workers'
  time spent in engine runs, which other load on the machine does not lower) and the machine's
  own efficiency on a control task (a pure-Python loop, 2 processes against 1);
- the wall time of ``--large`` reference-engine runs of the paper machine on 2 local worker
  processes (a Latin-hypercube sample over mu and M; goal: 1000 runs in <= 30 s), with the CPU
  time of the sweep and its workers (what carries over from a shared machine: over 2 workers,
  the wall time an idle machine would take). ``--large-only`` skips the ratios.

The scenarios are the paper's machine and cycloidal program (cycloidal-v0.01, T = 80) with
``t_end`` of ``--t-end`` (default: the preset's 120). Figures and the progress bar are off
(figures are drawn once per sweep, not per run).
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

ENGINE = "reference:corrected"


def sweep_text(points: int, t_end: float, sample: bool = False) -> str:
    head = f'[base]\npreset = "cycloidal-v0.01"\n"simulation.t_end" = {t_end!r}\n[sweep]\n'
    if sample:
        return head + (
            f'mode = "sample"\nn = {points}\nseed = 1\n'
            '"machine.mu" = { low = 0.02, high = 0.3, spacing = "log" }\n'
            '"machine.M" = { low = 0.03, high = 0.12 }\n'
        )
    return head + f'"machine.mu" = {{ start = 0.02, stop = 0.3, num = {points} }}\n'


def busy_loop(n: int) -> int:
    """Pure-Python CPU work with no I/O and no shared state: the machine's control task."""
    x = 0
    for i in range(n):
        x += i
    return x


def timed(fn) -> tuple[float, float]:
    """Wall time and this process's CPU time of ``fn()`` [s]."""
    w0, c0 = time.perf_counter(), time.process_time()
    fn()
    return time.perf_counter() - w0, time.process_time() - c0


def report(name: str, ratios: list[float], goal: str) -> None:
    print(f"{name:<46} min {min(ratios):.3f}, median {statistics.median(ratios):.3f}   ({goal})")


# long: a script's main: two phases of alternating measurements and their report
def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--points", type=int, default=12, help="points of the ratio sweeps")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--large", type=int, default=1000, help="runs of the large sweep (0: skip)")
    ap.add_argument("--t-end", type=float, default=120.0)
    ap.add_argument("--large-only", action="store_true", help="only the large sweep")
    args = ap.parse_args()

    import tomllib

    from feeddrive_mj import engines
    from feeddrive_mj.inputs.sweep import sweep_from_dict
    from feeddrive_mj.provenance import package_versions
    from feeddrive_mj.runs.sweep import run_sweep
    from feeddrive_mj.runs.sweep_store import read_results

    def load(text: str):
        return sweep_from_dict(tomllib.loads(text), base_dir=Path.cwd(), text=text)

    sweep = load(sweep_text(args.points, args.t_end))
    engine = engines.get(ENGINE)
    engine.simulate(sweep.points[0].scenario)  # imports and first-use costs, outside the clocks

    def direct() -> None:
        for p in sweep.points:
            engine.simulate(p.scenario)

    busy: dict[str, list[float]] = {"processes": [], "dask": []}

    def swept(record: str | None = None, **where) -> tuple[float, float]:
        """Wall and CPU time of the sweep; with ``record``, also the workers' busy fraction:
        the engines' own wall times (measured in the workers) over workers x wall time."""
        with tempfile.TemporaryDirectory() as tmp:
            out = timed(
                lambda: run_sweep(sweep, tmp, [ENGINE], progress=False, figures=False, **where)
            )
            if record:
                engine_s = sum(read_results(tmp).column("wall_time_s").to_pylist())
                busy[record].append(engine_s / (2 * out[0]))
        return out

    swept(workers=1)  # the first sweep imports scipy.stats and pyarrow's readers, once
    print(f"{os.cpu_count()} CPUs; load average {os.getloadavg()[0]:.2f}; {package_versions()}")
    if not args.large_only:
        _ratios(args, sweep, direct, swept, busy)
    if args.large:
        _large(args, load)


# long: the two phases of alternating measurements and their report
def _ratios(args, sweep, direct, swept, busy) -> None:
    print(f"{args.points} points of cycloidal-v0.01 (t_end {args.t_end:g}) on {ENGINE}")
    # Phase 1, no Dask in this process (the pool forks it): direct, 1 worker, 2 processes, and
    # the machine's own parallel efficiency on a control task of about the same size
    from feeddrive_mj.runs.executor import map_ordered

    control = [3_000_000] * args.points

    def machine(executor) -> float:
        """The control task's efficiency on 2 workers of ``executor`` (its 1 worker: serial)."""
        one, _ = timed(lambda: map_ordered(busy_loop, control, 1))
        two, _ = timed(lambda: map_ordered(busy_loop, control, executor))
        return one / (2 * two)

    wall, cpu, eff, rel = [], [], [], []
    for k in range(args.repeat):
        m = machine(2)
        (w_d, c_d), (w_1, c_1) = timed(direct), swept(workers=1)
        w_2, _ = swept("processes", workers=2)
        wall.append(w_1 / w_d)
        cpu.append(c_1 / c_d)
        eff.append(w_1 / (2 * w_2))
        rel.append(eff[-1] / m)
        print(
            f"  {k + 1}: direct {w_d:.2f} s, 1 worker {w_1:.2f} s, 2 processes {w_2:.2f} s; "
            f"control efficiency {m:.2f}"
        )
    # Phase 2: an existing Dask LocalCluster of 2 one-thread worker processes
    from distributed import Client, LocalCluster

    eff_dask, rel_dask = [], []
    with (
        LocalCluster(
            n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
        ) as cluster,
        Client(cluster) as client,
    ):
        address = cluster.scheduler_address
        pool = client.get_executor(pure=False)
        swept(scheduler=address)  # the workers import the engines once
        for k in range(args.repeat):
            m = machine(pool)
            (w_1, _), (w_2, _) = swept(workers=1), swept("dask", scheduler=address)
            eff_dask.append(w_1 / (2 * w_2))
            rel_dask.append(eff_dask[-1] / m)
            print(f"  {k + 1}: 1 worker {w_1:.2f} s, Dask 2 workers {w_2:.2f} s; control {m:.2f}")
    report("sweep (1 worker) / direct calls, wall time", wall, "goal <= 1.05")
    report("sweep (1 worker) / direct calls, CPU time", cpu, "goal <= 1.05")
    report("parallel efficiency, 2 local processes", eff, "goal >= 0.8")
    report("parallel efficiency, Dask 2 workers", eff_dask, "goal >= 0.8")
    report("  the same / the control task's, processes", rel, "other load divided out")
    report("  the same / the control task's, Dask", rel_dask, "other load divided out")
    report("busy fraction of 2 local processes", busy["processes"], "engines / (2 x wall)")
    report("busy fraction of 2 Dask workers", busy["dask"], "engines / (2 x wall)")
    print(f"load average at the end {os.getloadavg()[0]:.2f}")


def _large(args, load) -> None:
    """The large sweep on 2 processes: wall and CPU time (with the workers)."""
    import resource

    from feeddrive_mj.runs.sweep import run_sweep

    def cpu() -> float:
        own, kids = (
            resource.getrusage(resource.RUSAGE_SELF),
            resource.getrusage(resource.RUSAGE_CHILDREN),
        )
        return own.ru_utime + own.ru_stime + kids.ru_utime + kids.ru_stime

    big = load(sweep_text(args.large, args.t_end, sample=True))
    load0 = os.getloadavg()[0]
    with tempfile.TemporaryDirectory() as tmp:
        t0, c0 = time.perf_counter(), cpu()
        done = run_sweep(big, tmp, [ENGINE], workers=2, progress=True, figures=False)
        wall_s, cpu_s = time.perf_counter() - t0, cpu() - c0
    print(
        f"{args.large} runs (t_end {args.t_end:g}) on 2 processes: {wall_s:.1f} s "
        f"({wall_s / args.large * 1e3:.0f} ms per run; {done.errors} errors; goal <= 30 s); "
        f"CPU {cpu_s:.1f} s (/ 2 = {cpu_s / 2:.1f} s); load average {load0:.2f} -> "
        f"{os.getloadavg()[0]:.2f}"
    )


if __name__ == "__main__":
    main()
