"""The README's agreement table: MuJoCo against the corrected reference on every paper preset.

A study script, not a test (tests/test_agreement.py asserts the thresholds). It runs every
paper preset (``feeddrive_mj.inputs.presets.PAPER_PRESETS``) on MuJoCo and both reference
variants through the registry (``feeddrive_mj.runs.runner.run_many``) and prints a Markdown
table: the NRMSE
(``feeddrive_mj.analysis.metrics.agreement``) of MuJoCo against the corrected reference for the
positions, f_P, N and the five rates, the relative error of the peak of h1 just after the stop,
MuJoCo's tracking error and, for contrast, the NRMSE of h1 against the as-printed reference::

    .venv/bin/python scripts/agreement_table.py [--workers 2]

With ``--three-way`` (needs the extra, ``pip install -e '.[pinocchio]'``) it runs every preset
on the corrected reference, MuJoCo and Pinocchio instead and prints docs/pinocchio.md's table:
per preset and pair, the largest NRMSE over every contract signal and its signal, and each
simulator's tracking error.
"""

from __future__ import annotations

import argparse
import sys

from feeddrive_mj.analysis.metrics import agreement, tracking_error
from feeddrive_mj.contract import SIGNALS
from feeddrive_mj.inputs.presets import PAPER_PRESETS, PRESETS, preset
from feeddrive_mj.runs.runner import run_many

#: The table's NRMSE columns: (signal, header).
COLUMNS = (
    ("h1", "h1"),
    ("h3", "h3"),
    ("h5", "h5"),
    ("theta_M", "theta_M"),
    ("theta_B", "theta_B"),
    ("f_P", "f_P"),
    ("N", "N"),
    ("h1_dot", "h1'"),
    ("h3_dot", "h3'"),
    ("h5_dot", "h5'"),
    ("theta_M_dot", "theta_M'"),
    ("theta_B_dot", "theta_B'"),
)


def table(workers: int) -> str:
    """Run the presets and return the Markdown table."""
    engines = ["mujoco", "reference:corrected", "reference:as-printed"]
    results = run_many([preset(n) for n in PAPER_PRESETS], engines, workers=workers)
    head = [h for _, h in COLUMNS] + [
        "peak h1 just after the stop",
        "max \\|s - s_prog\\| / L",
        "h1 against `as-printed`",
    ]
    lines = ["| preset | " + " | ".join(head) + " |", "|---" * (len(head) + 1) + "|"]
    for res in results:
        ref = agreement(res.mujoco, res.responses["reference:corrected"], res.scenario)
        printed = agreement(res.mujoco, res.responses["reference:as-printed"], res.scenario)
        cells = [f"{ref[sig]['nrmse']:.1e}" for sig, _ in COLUMNS]
        cells.append(f"{ref['h1']['peak_error']['after_stop_10']:.1e}")
        cells.append(f"{tracking_error(res.mujoco, res.scenario)['max_over_L']:.1e}")
        cells.append(f"{printed['h1']['nrmse']:.1e}")
        lines.append(f"| {res.scenario.name} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


#: The three-way table's pairs: (engine, against).
THREE_WAY = (
    ("pinocchio", "reference:corrected"),
    ("pinocchio", "mujoco"),
    ("mujoco", "reference:corrected"),
)


def three_way(workers: int) -> str:
    """Every preset on the three engines; the Markdown table of docs/pinocchio.md."""
    names = ["reference:corrected", "mujoco", "pinocchio"]
    results = run_many([preset(n) for n in PRESETS], names, workers=workers)
    head = [f"{a} vs {b}" for a, b in THREE_WAY] + ["max \\|s - s_prog\\| / L (Pinocchio)"]
    lines = ["| preset | " + " | ".join(head) + " |", "|---" * (len(head) + 1) + "|"]
    for res in results:
        cells = []
        for a, b in THREE_WAY:
            ag = res.agreement().pair(a, b).nrmse
            sig = max((s for s in SIGNALS if ag[s] is not None), key=lambda s: ag[s])
            cells.append(f"{ag[sig]:.1e} ({sig})")
        track = tracking_error(res.responses["pinocchio"], res.scenario)["max_over_L"]
        cells.append(f"{track:.1e}")
        lines.append(f"| {res.scenario.name} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--three-way", action="store_true", help="every preset on three engines")
    args = ap.parse_args()
    print(three_way(args.workers) if args.three_way else table(args.workers))
    return 0


if __name__ == "__main__":
    sys.exit(main())
