"""Time ``feeddrive design`` of one preset with its defaults (both engines, robustness, report).

A script, not a test: runs the design ``--repeat`` times and prints, per run, the wall time of
the whole design and of its batches, the number of engine runs and their summed wall time per
engine, and the ratios that carry over between machines: the design's wall time in units of
one reference run and of one MuJoCo run of the given program measured in the same process
just before (a quiet machine's ~0.25 s and ~0.5 s), wall / engine sum (below 1: the two
worker processes overlap the runs), and the CPU time of the design and its workers, which a
busy machine inflates far less than the wall time (over the workers: the wall time on an idle
machine, if the runs spread perfectly). Then min and median over the repeats. The budget is 60 s
on a 2-core machine. With ``--check`` it also prints the must-show numbers of the last run.

    .venv/bin/python benchmarks/bench_design.py [--preset NAME] [--workers N] [--repeat K]
        [--optimize] [--out DIR]
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

BUDGET_S = 60.0


def _unit_runs(preset: str) -> dict[str, float]:
    """Wall time of one run of the given program per engine, at the design's numerics."""
    from feeddrive_mj.design.batch import Task, perform
    from feeddrive_mj.design.candidates import replace_sections
    from feeddrive_mj.design.modal import modal_basis
    from feeddrive_mj.design.settings import Settings, numerics
    from feeddrive_mj.inputs.presets import preset as get

    sc = get(preset)
    basis = modal_basis(sc, sc.motion.s_end)
    num = numerics(sc.machine, float(basis.frequencies.min()), Settings())
    run = replace_sections(sc, simulation=num.simulation(sc.motion.T))
    out = {}
    for engine in ("reference:corrected", "mujoco"):
        perform(Task("warm", run, engine))  # imports, model compilation
        out[engine] = min(perform(Task(k, run, engine)).wall for k in range(3))
    return out


def _cpu() -> float:
    """CPU time of this process and of its finished children (the pool's workers) [s]."""
    own = resource.getrusage(resource.RUSAGE_SELF)
    kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + kids.ru_utime + kids.ru_stime


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--preset", default="cycloidal-v0.01")
    p.add_argument("--workers", type=int, default=None)
    p.add_argument("--repeat", type=int, default=1)
    p.add_argument("--optimize", action="store_true")
    p.add_argument("--out", type=Path, default=None, help="keep the last run's files here")
    args = p.parse_args()

    from feeddrive_mj.design.report import design, summary_lines

    unit = _unit_runs(args.preset)
    print(f"{os.cpu_count()} CPUs, jobs = {args.workers or 'default'}, preset {args.preset}")
    print(
        f"one run of the given program: reference {unit['reference:corrected']:.3f} s, "
        f"MuJoCo {unit['mujoco']:.3f} s"
    )
    walls = []
    for k in range(args.repeat):
        with tempfile.TemporaryDirectory() as tmp:
            out = args.out if args.out is not None and k == args.repeat - 1 else Path(tmp)
            t0, c0 = time.perf_counter(), _cpu()
            design(args.preset, out, optimize=args.optimize, workers=args.workers, progress=False)
            wall, cpu = time.perf_counter() - t0, _cpu() - c0
            timing = json.loads((out / "timing.json").read_text())
            lines = summary_lines(out / "design.json")
        walls.append(wall)
        runs = timing["engine_runs"]
        total = sum(v["seconds"] for v in runs.values())
        print(f"run {k + 1}: wall {wall:6.2f} s (budget {BUDGET_S:g} s: "
              f"{'within' if wall <= BUDGET_S else 'OVER'})")  # fmt: skip
        for name, dt in timing.items():
            if isinstance(dt, float):
                print(f"  {name:<28} {dt:7.2f} s")
        for eng, v in sorted(runs.items()):
            print(f"  {eng:<22} {v['runs']:4d} runs, {v['seconds']:7.2f} s "
                  f"({v['seconds'] / v['runs']:.3f} s each)")  # fmt: skip
        print(f"  wall / engine sum            {wall / total:.3f}")
        # on an idle machine the wall time is about the CPU time over the workers
        print(f"  CPU time (with the workers)  {cpu:7.2f} s; / {args.workers or os.cpu_count()} "
              f"workers = {cpu / (args.workers or os.cpu_count()):.2f} s")  # fmt: skip
        print(f"  wall / one reference run     {wall / unit['reference:corrected']:.1f}")
        print(f"  wall / one MuJoCo run        {wall / unit['mujoco']:.1f}")
    print(f"wall over {len(walls)} runs: min {min(walls):.2f} s, median "
          f"{statistics.median(walls):.2f} s")  # fmt: skip
    for line in lines:
        print(line)
    return 0


if __name__ == "__main__":
    sys.exit(main())
