"""Benchmark: the cost of a tabulated move against its row count (docs/benchmarks.md). A script,
not a test: run on demand.

    .venv/bin/python benchmarks/bench_tabulated.py [--rows 200 2000 20000 80000] [--repeat 3]

The move is the preset ``tabulated-reversal`` (40 samples over T = 80, a reversal), resampled
from its own spline at each row count (80 000 rows: a 1 kHz setpoint stream), on the paper
machine with the preset's window. Its baseline, run in the same repeat and process right
before it, is the cycloid of the same length and window (``cycloidal-v0.01``). Every time is
this process's CPU time (``time.process_time``: other jobs on the machine stay out of it, and
the engines run in this process). For each row count it reports, as min / median over the
repeats:

- the time to load the scenario (read the file, fit the spline, resolve the numerics),
- each engine's run (MuJoCo, the corrected reference on its default integrator),
- the ratio of the whole tabulated run (load and both engines) to the cycloid's,
- the cost per row of what the rows add: (tabulated - cycloid) / rows, flat when the growth is
  linear and falling while a fixed cost still dominates,
- the growth exponent ``log(t2 / t1) / log(n2 / n1)`` of each part between successive row
  counts (1 is linear; the engines' times include the window's fixed cost, so their exponent
  sits below 1 while it dominates).
"""

from __future__ import annotations

import argparse
import math
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

from feeddrive_mj.engines import get
from feeddrive_mj.inputs.presets import preset
from feeddrive_mj.inputs.scenario import scenario_from_dict
from feeddrive_mj.motion.tabulated import write_samples
from feeddrive_mj.provenance import package_versions

ENGINES = ("mujoco", "reference:corrected")
PARTS = ("load", *ENGINES)


def resampled(folder: Path, rows: int):
    """The preset ``tabulated-reversal`` resampled at ``rows`` rows: its scenario and file."""
    base = preset("tabulated-reversal")
    T = base.motion.T
    t = np.arange(rows) * (T / (rows - 1))
    t[-1] = T
    s = base.program().evaluate(t)[0]
    file = write_samples(folder / f"move-{rows}.csv", t, s)
    return base, file


def load_tabulated(base, file: Path):
    data = base.to_dict()
    data["motion"] = {"profile": "tabulated", "file": str(file)}
    sc = scenario_from_dict(data, name=file.stem)
    return sc, sc.numerics


def load_cycloid():
    sc = preset("cycloidal-v0.01")
    return sc, sc.numerics


def cpu_timed(fn):
    """``fn()``'s result and this process's CPU time for it [s]."""
    t0 = time.process_time()
    out = fn()
    return time.process_time() - t0, out


def run(load) -> tuple[dict[str, float], object]:
    """Load a scenario and run both engines on it: the CPU time of each part, the numerics."""
    times = {}
    times["load"], (sc, nu) = cpu_timed(load)
    for e in ENGINES:
        times[e] = cpu_timed(lambda e=e: get(e).simulate(sc))[0]
    return times, nu


def _mm(xs: list[float], fmt: str = ".3g") -> str:
    return f"{min(xs):{fmt}} / {statistics.median(xs):{fmt}}"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rows", type=int, nargs="+", default=[200, 2000, 20000, 80000])
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    folder = Path(tempfile.mkdtemp(prefix="bench-tabulated-"))
    files = {n: resampled(folder, n) for n in args.rows}
    run(load_cycloid)  # warm-up: compiled kernels, first MuJoCo model
    for base, file in files.values():  # and each program's kernel, once
        run(lambda b=base, f=file: load_tabulated(b, f))
    res: dict[int, dict[str, list[float]]] = {n: {} for n in args.rows}
    for _ in range(args.repeat):
        for n, (base, file) in files.items():
            base_times, _ = run(load_cycloid)  # the baseline of this repeat, back to back
            times, nu = run(lambda b=base, f=file: load_tabulated(b, f))
            r = res[n]
            for part in PARTS:
                r.setdefault(part, []).append(times[part])
            total, base_total = sum(times.values()), sum(base_times.values())
            r.setdefault("total", []).append(total)
            r.setdefault("ratio", []).append(total / base_total)
            r.setdefault("per_row", []).append(1e6 * (total - base_total) / n)
            r["steps"], r["segments"] = nu.rk4_steps, nu.segments
    print(
        f"tabulated-reversal resampled, window of cycloidal-v0.01; {args.repeat} repeats "
        f"(min / median), CPU time of this process; versions {package_versions()}"
    )
    print(
        f"{'rows':>7} {'load [s]':>15} {'MuJoCo [s]':>15} {'reference [s]':>15} "
        f"{'/ cycloid':>13} {'added/row [us]':>15} {'RK4 steps':>10} {'segments':>9}"
    )
    for n in args.rows:
        r = res[n]
        print(
            f"{n:>7} {_mm(r['load']):>15} {_mm(r['mujoco']):>15} "
            f"{_mm(r['reference:corrected']):>15} {_mm(r['ratio'], '.2f'):>13} "
            f"{_mm(r['per_row'], '.1f'):>15} {r['steps']:>10.0f} {r['segments']:>9}"
        )
    print("growth exponent log(t2/t1)/log(n2/n1) of the medians (1 = linear):")
    for a, b in zip(args.rows[:-1], args.rows[1:], strict=True):
        k = math.log(b / a)
        parts = []
        for what in (*PARTS, "total"):
            ta, tb = statistics.median(res[a][what]), statistics.median(res[b][what])
            parts.append(f"{what} {math.log(tb / ta) / k:.2f}")
        print(f"  {a} -> {b} rows: " + ", ".join(parts))


if __name__ == "__main__":
    main()
