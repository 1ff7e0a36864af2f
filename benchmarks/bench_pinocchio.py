"""Benchmark of the Pinocchio engine against the other two (docs/pinocchio.md). A script, not a
test: run on demand (needs the extra, ``pip install -e '.[pinocchio]'``).

    .venv/bin/python benchmarks/bench_pinocchio.py [--preset NAME] [--repeat N]

Each repeat runs the corrected reference, MuJoCo and Pinocchio on the preset back to back and
takes the ratios of this process's CPU time (other processes' load stays out of it), Pinocchio
over each of the others; and the cost of one Pinocchio right-hand side against its two bare
``aba`` calls. Reported as min and median over the repeats.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np
import pinocchio as pin

from feeddrive_mj import engines
from feeddrive_mj.engines.pinocchio import model as pm
from feeddrive_mj.engines.pinocchio.dynamics import Dynamics
from feeddrive_mj.inputs.presets import preset
from feeddrive_mj.provenance import package_versions

NAMES = ("reference:corrected", "mujoco", "pinocchio")


def cpu(fn) -> tuple[float, object]:
    """``(this process's CPU time [s], fn())``."""
    c0 = time.process_time()
    out = fn()
    return time.process_time() - c0, out


def rhs_ratio(sc, n: int) -> float:
    """CPU time of ``n`` right-hand sides (forces, kinematics, two aba) over ``2 n`` bare aba."""
    dyn = Dynamics(sc, pm.build(sc.machine))
    q = np.zeros(dyn.nv)
    q[dyn.i_s] = sc.motion.s_start
    v = np.full(dyn.nv, 1e-4)
    tau = np.zeros(dyn.nv)
    mu = sc.machine.mu

    def full() -> None:
        for _ in range(n):
            dyn.accelerations(q, v, 1e-3, mu)

    def bare() -> None:
        for _ in range(2 * n):
            pin.aba(dyn.model, dyn.data, q, v, tau)

    return cpu(full)[0] / cpu(bare)[0]


def _min_med(xs: list[float]) -> str:
    return f"{min(xs):.2f} / {statistics.median(xs):.2f}"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--preset", default="cycloidal-v0.04")
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    sc = preset(args.preset)
    runners = {name: engines.get(name) for name in NAMES}
    for engine in runners.values():  # warm up (numba, the native path, imports)
        engine.simulate(sc)
    times: dict[str, list[float]] = {name: [] for name in NAMES}
    rhs: list[float] = []
    nfev = 0
    for _ in range(args.repeat):
        for name, engine in runners.items():
            t, out = cpu(lambda engine=engine: engine.simulate(sc))
            times[name].append(t)
            if name == "pinocchio":
                nfev = int(out["info"]["nfev"])
        rhs.append(rhs_ratio(sc, 2000))
    print(
        f"preset {sc.name}: t_end = {sc.simulation.t_end:g}, {args.repeat} repeats, Pinocchio "
        f"{nfev} right-hand sides; versions {package_versions()}"
    )
    print(f"{'measure (min / median over repeats)':<56}{'value':>14}")
    for name in NAMES:
        print(f"{name + ' run, CPU [s]':<56}{_min_med(times[name]):>14}")
    for other in NAMES[:2]:
        ratio = [a / b for a, b in zip(times["pinocchio"], times[other], strict=True)]
        print(f"{'pinocchio / ' + other + ', CPU':<56}{_min_med(ratio):>14}")
    print(f"{'one right-hand side / two bare aba calls, CPU':<56}{_min_med(rhs):>14}")


if __name__ == "__main__":
    main()
