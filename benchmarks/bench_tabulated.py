"""Benchmark: the cost of a tabulated move against its row count (docs/benchmarks.md). A script,
not a test: run on demand.

    .venv/bin/python benchmarks/bench_tabulated.py [--rows 200 2000 20000 80000] [--repeat 3]

The move is the preset ``tabulated-reversal`` (40 samples over T = 80, a reversal), resampled
from its own spline at each row count (80 000 rows: a 1 kHz setpoint stream), on the paper
machine with the preset's window. Its baseline, run in the same repeat and process, is the
cycloid of the same length and window (``cycloidal-v0.01``). For each row count it reports,
as min / median over the repeats:

- the time to load the scenario (read the file, fit the spline, resolve the numerics),
- each engine's run (MuJoCo native path, the corrected reference) and the ratio of the two
  engines' total to the cycloid's;
- the cost per row, and the growth exponent between successive row counts
  (``log(t2 / t1) / log(n2 / n1)``: 1 is linear; the engines' time includes the window's
  fixed cost, so their exponent is below 1 while it is linear).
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


def resampled(folder: Path, rows: int):
    """The preset ``tabulated-reversal`` resampled at ``rows`` rows: its scenario and file."""
    base = preset("tabulated-reversal")
    T = base.motion.T
    t = np.arange(rows) * (T / (rows - 1))
    t[-1] = T
    s = base.program().evaluate(t)[0]
    file = write_samples(folder / f"move-{rows}.csv", t, s)
    return base, file


def load(base, file: Path):
    data = base.to_dict()
    data["motion"] = {"profile": "tabulated", "file": str(file)}
    sc = scenario_from_dict(data, name=file.stem)
    return sc, sc.numerics


def timed(fn):
    t0 = time.perf_counter()
    out = fn()
    return time.perf_counter() - t0, out


def run_engines(sc) -> dict[str, float]:
    return {e: timed(lambda e=e: get(e).simulate(sc))[0] for e in ENGINES}


def _mm(xs: list[float], fmt: str = ".3g") -> str:
    return f"{min(xs):{fmt}} / {statistics.median(xs):{fmt}}"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rows", type=int, nargs="+", default=[200, 2000, 20000, 80000])
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    cycloid = preset("cycloidal-v0.01")
    folder = Path(tempfile.mkdtemp(prefix="bench-tabulated-"))
    files = {n: resampled(folder, n) for n in args.rows}
    run_engines(cycloid)  # warm-up: compiled kernels, first MuJoCo model
    res: dict[int, dict[str, list[float]]] = {n: {} for n in args.rows}
    for _ in range(args.repeat):
        for n, (base, file) in files.items():
            t_load, (sc, nu) = timed(lambda b=base, f=file: load(b, f))
            base_times = run_engines(cycloid)  # the baseline of this repeat, back to back
            times = run_engines(sc)
            r = res[n]
            r.setdefault("load", []).append(t_load)
            for e in ENGINES:
                r.setdefault(e, []).append(times[e])
            r.setdefault("ratio", []).append(sum(times.values()) / sum(base_times.values()))
            r.setdefault("steps", []).append(nu.rk4_steps)
    print(
        f"tabulated-reversal resampled, t_end = {cycloid.simulation.t_end:g}, baseline "
        f"{cycloid.name}; {args.repeat} repeats (min / median); shared machine; versions "
        f"{package_versions()}"
    )
    head = f"{'rows':>7} {'load [s]':>15} {'MuJoCo [s]':>15} {'reference [s]':>15}"
    print(head + f" {'/ cycloid':>13} {'load/row [us]':>15} {'RK4 steps':>10}")
    for n in args.rows:
        r = res[n]
        per_row = [1e6 * x / n for x in r["load"]]
        print(
            f"{n:>7} {_mm(r['load']):>15} {_mm(r['mujoco']):>15} "
            f"{_mm(r['reference:corrected']):>15} {_mm(r['ratio'], '.2f'):>13} "
            f"{_mm(per_row, '.1f'):>15} {r['steps'][0]:>10}"
        )
    print("growth exponent log(t2/t1)/log(n2/n1) of the medians (1 = linear):")
    for a, b in zip(args.rows[:-1], args.rows[1:], strict=True):
        k = math.log(b / a)
        parts = []
        for what in ("load", "mujoco", "reference:corrected"):
            ta, tb = statistics.median(res[a][what]), statistics.median(res[b][what])
            parts.append(f"{what} {math.log(tb / ta) / k:.2f}")
        print(f"  {a} -> {b} rows: " + ", ".join(parts))


if __name__ == "__main__":
    main()
