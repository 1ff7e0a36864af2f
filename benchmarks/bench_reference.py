"""Benchmark of the reference: CyRK's compiled DOP853 against SciPy's, the same compiled kernel.

A script, not a test (docs/benchmarks.md). Each repeat runs ``feeddrive_reference.simulate`` on
the same preset and variant with ``integrator="cyrk"`` (the default) and ``integrator="scipy"``
(the SciPy path, numba right-hand side) back to back (their order alternating), so each repeat
gives one ratio measured under the same load; the script prints the minimum and the median over
the repeats of the wall times, of the CPU times and of the per-repeat ratios, the number of
right-hand-side calls of each path and the largest NRMSE between the two paths over the
signals. With ``--cold`` it also times the kernels' first build in a fresh process from an
empty cache (numba compiles the C callbacks CyRK calls) and from the cache just written
(numba loads them), once each.

    .venv/bin/python benchmarks/bench_reference.py [--presets NAME ...] [--repeat N] [--cold]
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))


def timed(fn):
    """``(wall [s], cpu [s], result)`` of one call."""
    w0, c0 = time.perf_counter(), time.process_time()
    out = fn()
    return time.perf_counter() - w0, time.process_time() - c0, out


def worst_nrmse(a: dict, b: dict) -> float:
    """The largest NRMSE of one output against the other over the signals that move."""
    from feeddrive_mj.analysis.metrics import nrmse

    errs = [nrmse(a["signals"][k], b["signals"][k]) for k in a["signals"]]
    return max(e for e in errs if e is not None)


def bench_case(sc, variant: str, repeat: int) -> dict:
    """Interleaved repeats of both integrators on one scenario and variant."""
    import feeddrive_reference as reference

    rows = {"cyrk": [], "scipy": []}
    for k in range(repeat):
        order = ("cyrk", "scipy") if k % 2 == 0 else ("scipy", "cyrk")
        outs = {}
        for path in order:
            wall, cpu, outs[path] = timed(
                lambda path=path: reference.simulate(sc, variant, integrator=path)
            )
            rows[path].append((wall, cpu))
    nfev = (outs["cyrk"]["info"]["nfev"], outs["scipy"]["info"]["nfev"])
    return {"rows": rows, "nrmse": worst_nrmse(outs["cyrk"], outs["scipy"]), "nfev": nfev}


def cold_start() -> tuple[float, float]:
    """Seconds to make the kernels ready in a fresh process: empty cache, then warm cache."""
    code = (
        "import time; t = time.perf_counter()\n"
        "import feeddrive_reference as r\n"
        "r.ReferenceModel.preload('corrected'); r.ReferenceModel.preload('as-printed')\n"
        "print(time.perf_counter() - t)\n"
    )
    out = []
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "NUMBA_CACHE_DIR": cache}
        for _ in range(2):
            proc = subprocess.run(
                [sys.executable, "-c", code],
                capture_output=True,
                text=True,
                check=True,
                env=env,
                timeout=600,
            )
            out.append(float(proc.stdout.strip()))
    return out[0], out[1]


def _mm(xs: list[float]) -> str:
    return f"{min(xs):7.3f} {statistics.median(xs):7.3f}"


def main() -> int:
    from feeddrive_mj.inputs.presets import PAPER_PRESETS, PRESETS, preset
    from feeddrive_mj.provenance import package_versions

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--presets", nargs="+", default=list(PAPER_PRESETS), choices=list(PRESETS))
    ap.add_argument("--variants", nargs="+", default=["corrected", "as-printed"])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--cold", action="store_true", help="also time the kernels' first build")
    args = ap.parse_args()

    import feeddrive_reference as reference
    from feeddrive_reference import compiled, cyrk

    from feeddrive_mj import engines

    if compiled.kernels() is None or not cyrk.available():
        print("numba or CyRK is not installed: nothing to compare")
        return 1
    print(
        f"{os.cpu_count()} CPUs; load average {os.getloadavg()[0]:.2f}; rtol "
        f"{reference.DEFAULT_RTOL:g}; {args.repeat} repeats; versions {package_versions()}"
    )
    print(
        f"{'preset':<28}{'variant':<12}{'nfev cyrk/scipy':>16}  {'cyrk wall min/med':>17}"
        f"  {'scipy wall min/med':>18}  {'ratio wall min/med':>18}  {'ratio cpu min/med':>17}"
        "  NRMSE"
    )
    totals: dict[str, list[list[float]]] = {"cyrk": [], "scipy": []}
    worst = 0.0
    for name in args.presets:
        sc = preset(name, modes=engines.reference_modes)
        for variant in args.variants:
            for path in ("cyrk", "scipy"):  # warm: kernels, program, statics, caches
                reference.simulate(sc, variant, integrator=path)
            res = bench_case(sc, variant, args.repeat)
            cy, sp = res["rows"]["cyrk"], res["rows"]["scipy"]
            r_wall = [a[0] / b[0] for a, b in zip(cy, sp, strict=True)]
            r_cpu = [a[1] / b[1] for a, b in zip(cy, sp, strict=True)]
            for path, rows in res["rows"].items():
                for k, (wall, _) in enumerate(rows):
                    if len(totals[path]) <= k:
                        totals[path].append([])
                    totals[path][k].append(wall)
            worst = max(worst, res["nrmse"])
            nfev = f"{res['nfev'][0]}/{res['nfev'][1]}"
            print(
                f"{name:<28}{variant:<12}{nfev:>16}  {_mm([w for w, _ in cy]):>17}"
                f"  {_mm([w for w, _ in sp]):>18}  {_mm(r_wall):>18}  {_mm(r_cpu):>17}"
                f"  {res['nrmse']:.2e}"
            )
    sums = [sum(a) / sum(b) for a, b in zip(totals["cyrk"], totals["scipy"], strict=True)]
    print(f"{'all runs above, per repeat: cyrk / scipy wall':<76}{_mm(sums):>18}")
    print(f"largest NRMSE between the two paths, any signal: {worst:.2e} (goal <= 1e-10)")
    if args.cold:
        build, load = cold_start()
        print(f"kernels ready in a fresh process: {build:.2f} s from an empty cache (compile),")
        print(f"                                  {load:.2f} s from the cache (load)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
