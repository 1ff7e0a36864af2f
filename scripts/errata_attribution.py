"""Attribute the as-printed variant's disagreement with MuJoCo to the rows of docs/errata.md.

A study script, not a test. On every paper preset (``feeddrive_mj.inputs.presets.PAPER_PRESETS``) it
runs MuJoCo once and the reference ``corrected`` once (both from the engine registry,
``feeddrive_mj.engines.get``), and the reference ``as-printed``

(a) as printed (no fix),
(b) with each single fix of :data:`feeddrive_reference.ERRATA_FIXES`,
(c) with all fixes but one ("leave one out"),
(d) with all fixes,

and prints Markdown tables of the NRMSE against MuJoCo (``analysis.metrics.nrmse``: RMS of
the difference over RMS of MuJoCo's deviation from its t = 0 value). It also prints the
linearized table-pitch frequency at s = s_start for the same fix sets (no integration). Runs
are spread over processes by ``feeddrive_mj.runs.executor.map_ordered`` (MuJoCo's control
callback is process-global)::

    .venv/bin/python scripts/errata_attribution.py [--presets NAME ...] [--workers 2]
                                                   [--output FILE.md]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import feeddrive_reference as reference
import numpy as np

from feeddrive_mj import engines
from feeddrive_mj.analysis.metrics import nrmse
from feeddrive_mj.contract import COORDINATES
from feeddrive_mj.inputs.presets import PAPER_PRESETS, preset
from feeddrive_mj.runs.executor import map_ordered

#: Signals kept from each run (the rest are not scored).
KEPT = (*COORDINATES, "f_P")
#: The study's labels that are engines of the registry (the others are fix sets of the
#: as-printed reference, run directly).
REGISTERED = {"mujoco": "mujoco", "corrected": "reference:corrected"}
#: Signals of the attribution tables.
SCORED = ("h1", "theta_M", "f_P")
#: Presets of the short summary table (docs/errata.md, main table).
SUMMARY_PRESETS = ("cycloidal-v0.01", "constant-acceleration-v0.01")
#: Fix ids in errata-row order.
FIX_IDS = tuple(reference.ERRATA_FIXES)


def configurations() -> list[tuple[str, frozenset[str]]]:
    """The as-printed fix sets of the study: label -> fixes, in table order.

    Returns
    -------
    list of (str, frozenset of str)
        ``"as printed"``, ``"only <id>"`` for each fix, ``"all but <id>"`` for each fix and
        ``"all fixes"``.
    """
    every = reference.ALL_FIXES
    out = [("as printed", frozenset())]
    out += [(f"only {f}", frozenset({f})) for f in FIX_IDS]
    out += [(f"all but {f}", every - {f}) for f in FIX_IDS]
    out.append(("all fixes", every))
    return out


def run_job(job: tuple[str, str, frozenset[str]]) -> tuple[str, str, dict[str, np.ndarray], float]:
    """Run one engine on one preset (a process-pool task).

    Parameters
    ----------
    job : (str, str, frozenset of str)
        Preset name; ``"mujoco"``, ``"corrected"`` or an as-printed configuration label; the
        as-printed fixes (ignored for the other two).

    Returns
    -------
    tuple
        ``(preset, label, signals, wall_time_s)``, signals restricted to :data:`KEPT`.
    """
    name, label, fixes = job
    sc = preset(name)
    t0 = time.perf_counter()
    if label in REGISTERED:
        out = engines.get(REGISTERED[label]).simulate(sc)
    else:  # the registry's engines take no fixes: the reference itself
        out = reference.simulate(sc, "as-printed", fixes=fixes)
    sig = {k: np.asarray(out["signals"][k], dtype=float) for k in KEPT}
    return name, label, sig, time.perf_counter() - t0


def pitch_frequencies(name: str) -> dict[str, float]:
    """Linearized table-pitch frequency at ``s_start`` for each as-printed configuration.

    The pitch mode is the one whose frequency moves most between ``as-printed`` and
    ``corrected`` (the other four agree to ~1e-6, docs/errata.md).

    Parameters
    ----------
    name : str
        Preset name.

    Returns
    -------
    dict
        Label (as in :func:`configurations`, plus ``"corrected"``) -> frequency [rad/time].
    """
    sc = preset(name)
    s0 = sc.program().s_start
    corr = [m["frequency"] for m in reference.linear_modes(sc, s0, "corrected")]
    printed = [m["frequency"] for m in reference.linear_modes(sc, s0, "as-printed")]
    j = int(np.argmax(np.abs(np.subtract(printed, corr)) / np.asarray(corr)))
    out = {}
    for label, fixes in configurations():
        modes = reference.linear_modes(sc, s0, "as-printed", fixes=fixes)
        # the pitch mode: nearest to either variant's pitch frequency
        f = [m["frequency"] for m in modes]
        out[label] = min(f, key=lambda x: min(abs(x - corr[j]), abs(x - printed[j])))
    out["corrected"] = corr[j]
    return out


def fmt(x: float | None) -> str:
    """An NRMSE in three significant digits (``-`` if undefined)."""
    return "-" if x is None else f"{x:.2e}"


def table(header: list[str], rows: list[list[str]]) -> str:
    """A Markdown table."""
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines)


def collect(
    presets: list[str], workers: int
) -> tuple[dict[tuple[str, str], dict[str, np.ndarray]], dict[str, dict[str, float]], int, float]:
    """Run every job of the study and the pitch frequencies, over ``workers`` processes.

    Returns
    -------
    tuple
        ``(runs, pitch, n_runs, cpu_s)``: signals by ``(preset, label)``, the pitch
        frequencies by preset (:func:`pitch_frequencies`), the number of runs and their summed
        engine time [s].
    """
    jobs = []
    for name in presets:
        jobs.append((name, "mujoco", frozenset()))
        jobs.append((name, "corrected", frozenset()))
        jobs += [(name, label, fixes) for label, fixes in configurations()]
    # longest first (MuJoCo), so the pool does not end on one long job
    jobs.sort(key=lambda j: engines.spec(REGISTERED.get(j[1], "reference:as-printed")).pool_order)
    runs: dict[tuple[str, str], dict[str, np.ndarray]] = {}
    cpu = 0.0
    for name, label, sig, dt in map_ordered(run_job, jobs, workers):
        runs[(name, label)] = sig
        cpu += dt
    pitch = dict(zip(presets, map_ordered(pitch_frequencies, presets, workers), strict=True))
    return runs, pitch, len(jobs), cpu


def report(
    presets: list[str],
    runs: dict[tuple[str, str], dict[str, np.ndarray]],
    pitch: dict[str, dict[str, float]],
) -> list[str]:
    """The Markdown tables of the study (lines), from :func:`collect`'s runs and pitch."""

    def err(name: str, label: str, k: str) -> float | None:
        return nrmse(runs[(name, label)][k], runs[(name, "mujoco")][k])

    configs = configurations()
    out: list[str] = []
    out.append("## MuJoCo against each variant (NRMSE, reference vs MuJoCo)\n")
    rows = []
    for name in presets:
        for label, shown in (("as printed", "as-printed"), ("corrected", "corrected")):
            rows.append([name, shown] + [fmt(err(name, label, k)) for k in KEPT])
    out.append(table(["preset", "variant", *KEPT], rows))

    out.append("\n## Summary: NRMSE of h1 against MuJoCo (as printed / only this fixed / all")
    out.append("but this fixed)\n")
    summ = [p for p in SUMMARY_PRESETS if p in presets]
    rows = []
    for f in FIX_IDS:
        row = [f]
        for name in summ:
            row.append(
                f"{fmt(err(name, 'as printed', 'h1'))} / {fmt(err(name, f'only {f}', 'h1'))} / "
                f"{fmt(err(name, f'all but {f}', 'h1'))}"
            )
        rows.append(row)
    rows.append(["all fixes"] + [fmt(err(name, "all fixes", "h1")) for name in summ])
    out.append(table(["fix", *summ], rows))

    for name in presets:
        out.append(f"\n## {name}: as-printed with fixes, NRMSE against MuJoCo\n")
        rows = [[label] + [fmt(err(name, label, k)) for k in SCORED] for label, _ in configs]
        rows.append(["corrected"] + [fmt(err(name, "corrected", k)) for k in SCORED])
        out.append(table(["as-printed", *SCORED], rows))
    out += pitch_table(presets, pitch)
    return out


def pitch_table(presets: list[str], pitch: dict[str, dict[str, float]]) -> list[str]:
    """The pitch-frequency table (one column when every preset gives the same numbers)."""
    labels = ["as printed"] + [f"only {f}" for f in FIX_IDS] + ["all fixes", "corrected"]
    labels += [f"all but {f}" for f in FIX_IDS]
    first = presets[0]
    same = all(
        abs(pitch[n][lab] - pitch[first][lab]) <= 1e-9 * pitch[first][lab]
        for n in presets
        for lab in labels
    )
    names = [first] if same else list(presets)
    rows = [[lab] + [f"{pitch[n][lab]:.6f}" for n in names] for lab in labels]
    head = [f"{first} (same on every preset)"] if same and len(presets) > 1 else names
    return [
        "\n## Linearized table-pitch frequency at s_start [rad/time]\n",
        table(["as-printed", *head], rows),
    ]


def main(argv: list[str] | None = None) -> int:
    """Run the study and print (or write) the Markdown tables."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument(
        "--presets", nargs="+", default=list(PAPER_PRESETS), choices=list(PAPER_PRESETS)
    )
    ap.add_argument("--workers", type=int, default=2, help="processes (default 2)")
    ap.add_argument("--output", type=Path, help="also write the tables to this file")
    args = ap.parse_args(argv)

    wall0 = time.perf_counter()
    runs, pitch, n_runs, cpu = collect(args.presets, args.workers)
    out = report(args.presets, runs, pitch)
    wall = time.perf_counter() - wall0
    out.append(
        f"\n{n_runs} runs, {cpu:.1f} s of engine time in {wall:.1f} s wall "
        f"({args.workers} workers)."
    )
    text = "\n".join(out) + "\n"
    sys.stdout.write(text)
    if args.output is not None:
        args.output.write_text(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
