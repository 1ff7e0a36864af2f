"""Time the main job: ``feeddrive reproduce`` with its defaults (no video).

A script, not a test (docs/benchmarks.md). Each repeat runs the whole job (every preset on
MuJoCo and both reference variants, the sensitivity runs, the run files, the figures and the
report) in a fresh process, as ``feeddrive reproduce`` does, and reads its ``timing.json``. It
prints the wall time of the process and of each phase, minimum and median over the repeats, and
two ratios measured within each repeat: the job's wall time over the sum of its engine runs'
own wall times (below 1 when the worker processes overlap the runs; what exceeds the engine
share is the files, figures, report and start-up), and the job's CPU time over its wall time
(how much of the 2 cores it keeps busy). The budget is 5 s on an idle 2-core machine.

With ``--baseline DIR`` (a source tree of another revision, e.g. ``git archive REV | tar x -C
DIR``, with the MuJoCo side's native extension copied or built in it) each repeat also runs the
job of that tree, back to back with this one (order alternating), with the same interpreter and
packages (``DIR`` first on ``PYTHONPATH``), and prints the ratios this / baseline of the CPU time
and of the wall time, per repeat, min and median: what carries over from a shared machine is the
CPU ratio.

    .venv/bin/python benchmarks/bench_reproduce.py [--workers N] [--no-sensitivity] [--repeat K]
        [--baseline DIR]
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

BUDGET_S = 5.0


def source_path(tree: Path, tmp: str) -> str:
    """A ``PYTHONPATH`` entry that imports ``tree``'s packages: ``feeddrive_mj`` and the
    reference (``reference/``, installed as ``feeddrive_reference``), as links in ``tmp``."""
    links = Path(tmp) / "baseline-path"
    links.mkdir()
    (links / "feeddrive_mj").symlink_to(tree.resolve() / "feeddrive_mj")
    (links / "feeddrive_reference").symlink_to(tree.resolve() / "reference")
    return str(links)


def one_job(jobs: int | None, sensitivity: bool, tree: Path | None = None) -> dict:
    """Run ``feeddrive reproduce`` once (a fresh process; of ``tree``'s sources if given):
    wall, CPU and its timing.json."""
    cli = Path(sys.executable).with_name("feeddrive")
    with tempfile.TemporaryDirectory() as tmp:
        cmd = [str(cli), "reproduce", "--out", str(Path(tmp) / "out")]
        cmd += ["--workers", str(jobs)] if jobs else []
        cmd += [] if sensitivity else ["--no-sensitivity"]
        env = dict(os.environ)
        if tree is not None:
            env["PYTHONPATH"] = source_path(tree, tmp)
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        subprocess.run(
            cmd, capture_output=True, text=True, check=True, timeout=900, cwd=tmp, env=env
        )
        wall = time.perf_counter() - t0
        after = resource.getrusage(resource.RUSAGE_CHILDREN)  # the job and its workers
        cpu = sum(getattr(after, f) - getattr(before, f) for f in ("ru_utime", "ru_stime"))
        timing = json.loads((Path(tmp) / "out" / "timing.json").read_text())
    return {"wall": wall, "cpu": cpu, "timing": timing}


def _mm(xs: list[float]) -> str:
    return f"{min(xs):7.2f} {statistics.median(xs):7.2f}"


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--workers", type=int, default=None)
    p.add_argument("--no-sensitivity", action="store_true")
    p.add_argument("--repeat", type=int, default=3)
    p.add_argument("--baseline", type=Path, default=None, help="another revision's source tree")
    args = p.parse_args()
    if args.baseline is not None and not (args.baseline / "feeddrive_mj").is_dir():
        p.error(f"--baseline: {args.baseline} holds no feeddrive_mj/ (a source tree)")

    runs, base = [], []
    for k in range(args.repeat):
        if args.baseline is not None and k % 2 == 1:
            base.append(one_job(args.workers, not args.no_sensitivity, args.baseline))
        runs.append(one_job(args.workers, not args.no_sensitivity))
        if args.baseline is not None and k % 2 == 0:
            base.append(one_job(args.workers, not args.no_sensitivity, args.baseline))
    walls = [r["wall"] for r in runs]
    print(f"{os.cpu_count()} CPUs, jobs = {args.workers or 'default'}, {args.repeat} repeats")
    print(f"{'measure':<44}{'min':>8}{'median':>8}")
    verdict = "within" if min(walls) <= BUDGET_S else "OVER"
    print(f"{'process wall time [s]':<44}{_mm(walls)}   (budget {BUDGET_S:g} s: {verdict})")
    print(f"{'  of which inside reproduce() [s]':<44}{_mm([r['timing']['wall_s'] for r in runs])}")
    for name in runs[0]["timing"]["phases_s"]:
        phase = [r["timing"]["phases_s"][name] for r in runs]
        print(f"{'  phase ' + name + ' [s]':<44}{_mm(phase)}")
    print(
        f"{'sum of the engine runs own wall times [s]':<44}"
        f"{_mm([r['timing']['engine_sum_s'] for r in runs])}"
    )
    by_engine: dict[str, list[float]] = {}
    for r in runs:
        sums: dict[str, float] = {}
        for key, dt in r["timing"]["engine_runs_s"].items():
            eng = key.split(" | ")[1]
            sums[eng] = sums.get(eng, 0.0) + dt
        for eng, dt in sums.items():
            by_engine.setdefault(eng, []).append(dt)
    for eng, dts in sorted(by_engine.items()):
        n = sum(1 for key in runs[0]["timing"]["engine_runs_s"] if key.endswith(f"| {eng}"))
        print(f"{'  ' + eng + f' ({n} runs) [s]':<44}{_mm(dts)}")
    ratio = [r["wall"] / r["timing"]["engine_sum_s"] for r in runs]
    busy = [r["cpu"] / r["wall"] for r in runs]
    print(f"{'ratio process wall / engine runs sum':<44}{_mm(ratio)}")
    print(f"{'ratio CPU time / process wall (2 = both busy)':<44}{_mm(busy)}")
    print(f"{'CPU time of the job and its workers [s]':<44}{_mm([r['cpu'] for r in runs])}")
    if base:
        print(f"{'baseline: process wall time [s]':<44}{_mm([b['wall'] for b in base])}")
        print(f"{'baseline: CPU time [s]':<44}{_mm([b['cpu'] for b in base])}")
        cpu_ratio = [r["cpu"] / b["cpu"] for r, b in zip(runs, base, strict=True)]
        wall_ratio = [r["wall"] / b["wall"] for r, b in zip(runs, base, strict=True)]
        print(f"{'ratio CPU time, this / baseline':<44}{_mm(cpu_ratio)}")
        print(f"{'ratio wall time, this / baseline':<44}{_mm(wall_ratio)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
