"""Benchmark of the reference: the numba-compiled right-hand side against the pure-Python one.

A script, not a test (docs/benchmarks.md). Each repeat runs ``feeddrive_reference.simulate`` on
the same preset and variant with ``compiled=True`` and ``compiled=False`` back to back (their
order alternating), so each repeat gives one ratio measured under the same load; the script
prints the minimum and the median over the repeats of the wall times, of the CPU times and of
the per-repeat ratios, and whether the two paths gave the same signals bit for bit. With
``--cold`` it also times the kernels' first build in a fresh process from an empty cache
(numba compiles) and from the cache just written (numba loads), once each.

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


def same_signals(a: dict, b: dict) -> bool:
    """Whether two engine outputs hold the same signals and equilibria, bit for bit."""
    import numpy as np

    sig = all(
        np.array_equal(a["signals"][k].view(np.int64), b["signals"][k].view(np.int64))
        for k in a["signals"]
    )
    return sig and a["equilibrium_start"] == b["equilibrium_start"]


def bench_case(sc, variant: str, repeat: int) -> dict:
    """Interleaved repeats of both paths on one scenario and variant."""
    import feeddrive_reference as reference

    rows = {"numba": [], "python": []}
    identical = True
    for k in range(repeat):
        order = ("numba", "python") if k % 2 == 0 else ("python", "numba")
        outs = {}
        for path in order:
            wall, cpu, outs[path] = timed(
                lambda path=path: reference.simulate(sc, variant, compiled=path == "numba")
            )
            rows[path].append((wall, cpu))
        identical &= same_signals(outs["numba"], outs["python"])
    nfev = outs["numba"]["info"]["nfev"]
    return {"rows": rows, "identical": identical, "nfev": nfev}


def cold_start() -> tuple[float, float]:
    """Seconds to make the kernels ready in a fresh process: empty cache, then warm cache."""
    code = (
        "import time; t = time.perf_counter()\n"
        "from feeddrive_reference import compiled; compiled.kernels()\n"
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
    from feeddrive_reference import compiled

    from feeddrive_mj import engines

    if compiled.kernels() is None:
        print("numba is not installed: nothing to compare")
        return 1
    print(
        f"{os.cpu_count()} CPUs; rtol {reference.DEFAULT_RTOL:g}; {args.repeat} repeats; "
        f"versions {package_versions()}"
    )
    print(
        f"{'preset':<28}{'variant':<12}{'nfev':>7}  {'numba wall min/med':>18}"
        f"  {'python wall min/med':>19}  {'ratio wall min/med':>18}  {'ratio cpu min/med':>17}"
        "  identical"
    )
    totals: dict[str, list[list[float]]] = {"numba": [], "python": []}
    for name in args.presets:
        sc = preset(name, modes=engines.reference_modes)
        for variant in args.variants:
            reference.simulate(sc, variant)  # warm: program, statics, caches
            res = bench_case(sc, variant, args.repeat)
            nb, py = res["rows"]["numba"], res["rows"]["python"]
            r_wall = [a[0] / b[0] for a, b in zip(nb, py, strict=True)]
            r_cpu = [a[1] / b[1] for a, b in zip(nb, py, strict=True)]
            for path, rows in res["rows"].items():
                for k, (wall, _) in enumerate(rows):
                    if len(totals[path]) <= k:
                        totals[path].append([])
                    totals[path][k].append(wall)
            print(
                f"{name:<28}{variant:<12}{res['nfev']:>7}  {_mm([w for w, _ in nb]):>18}"
                f"  {_mm([w for w, _ in py]):>19}  {_mm(r_wall):>18}  {_mm(r_cpu):>17}"
                f"  {'yes' if res['identical'] else 'NO'}"
            )
    sums = [sum(a) / sum(b) for a, b in zip(totals["numba"], totals["python"], strict=True)]
    print(f"{'all runs above, per repeat: numba / python wall':<66}{_mm(sums):>18}")
    if args.cold:
        build, load = cold_start()
        print(f"kernels ready in a fresh process: {build:.2f} s from an empty cache (compile),")
        print(f"                                  {load:.2f} s from the cache (load)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
