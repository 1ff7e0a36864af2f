"""The motion program as a figure: s, V, a and the jerk, breakpoints marked (``feeddrive
program``).

Draws a program only (no engine runs); the scenario is complete (a shaper given by ``mode``
was resolved when it loaded).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from feeddrive_mj.checks import ScenarioError
from feeddrive_mj.inputs.scenario import Scenario
from feeddrive_mj.motion import MotionProgram
from feeddrive_mj.viz.plots import plt, provenance_metadata, save_figure
from feeddrive_mj.viz.style import PROGRAM_BREAK_LINE, PROGRAM_LINE

#: Figure formats ``feeddrive program --out`` writes.
FORMATS = ("png", "svg")
#: Samples per piece for the curves and the peaks (each piece's ends included).
SAMPLES_PER_PIECE = 400
#: The most samples a drawing takes over all pieces (a tabulated move of 100 000 rows has as
#: many pieces): each piece then gets fewer, and never fewer than its two ends and its middle.
MAX_SAMPLES = 400_000


def sampled(program: MotionProgram, t_end: float) -> dict[str, np.ndarray]:
    """``t, s, V, a, jerk`` sampled piece by piece on ``[0, t_end]``, each piece from its own
    formula (both one-sided values at a breakpoint, so the jumps show)."""
    parts: dict[str, list[np.ndarray]] = {k: [] for k in ("t", "s", "v", "a", "jerk")}
    per_piece = max(3, min(SAMPLES_PER_PIECE, MAX_SAMPLES // max(1, len(program.pieces))))
    for i, piece in enumerate(program.pieces):
        lo, hi = piece.t0, min(piece.t1, t_end)
        if hi <= lo:
            break
        t = np.linspace(lo, hi, per_piece)
        s, v, a = program.evaluate(t, piece=i)
        for key, x in zip(parts, (t, s, v, a, piece.acceleration_series().jerk(t)), strict=True):
            parts[key].append(np.broadcast_to(x, t.shape))
    return {k: np.concatenate(v) for k, v in parts.items()}


def facts(program: MotionProgram) -> dict[str, Any]:
    """Move time, peak speed (the program's), peak |a| and |jerk| (on the piece samples)."""
    curves = sampled(program, program.duration)
    return {
        "profile": program.profile,
        "move_time": program.duration,
        "peak_speed": program.v_max,
        "peak_acceleration": float(np.max(np.abs(curves["a"]))),
        "peak_jerk": float(np.max(np.abs(curves["jerk"]))),
        "breakpoints": len(program.breakpoints),
    }


def plot_program(scenario: Scenario):
    """The figure (four axes sharing t) and the facts of the scenario's program."""
    program = scenario.program()
    T = program.duration
    curves = sampled(program, 1.1 * T)
    units = scenario.units
    labels = {
        "s": f"$s$ [{units.length}]",
        "v": f"$V_{{Mt}}$ [{units.length}/{units.time}]",
        "a": f"$a_{{Mt}}$ [{units.length}/{units.time}$^2$]",
        "jerk": f"jerk [{units.length}/{units.time}$^3$]",
    }
    fig, axes = plt.subplots(4, 1, figsize=(9, 9), sharex=True)
    for ax, key in zip(axes, labels, strict=True):
        ax.plot(curves["t"], curves[key], **PROGRAM_LINE)
        for tb in program.breakpoints:
            ax.axvline(tb, **PROGRAM_BREAK_LINE)
        ax.set_ylabel(labels[key])
        ax.grid(True, lw=0.3, alpha=0.5)
        ax.ticklabel_format(axis="y", style="sci", scilimits=(-3, 3))
    axes[-1].set_xlabel(f"$t$ [{units.time}]")
    f = facts(program)
    shapers = ", ".join(s.type for s in scenario.motion.shapers)
    fig.suptitle(
        f"{scenario.name}: {program.profile}{' shaped by ' + shapers if shapers else ''}\n"
        f"T = {f['move_time']:.6g}, peak V = {f['peak_speed']:.4g}, |a| = "
        f"{f['peak_acceleration']:.4g}, |jerk| = {f['peak_jerk']:.4g} "
        f"(dotted: {f['breakpoints']} breakpoints)",
        fontsize=9,
    )
    fig.tight_layout()
    return fig, f


def save_program_figure(scenario: Scenario, path: str | Path) -> dict[str, Any]:
    """Write the program's figure to ``path`` (png or svg; atomically); returns its facts.

    Raises
    ------
    ScenarioError
        An output file of another format (one line naming ``--out``).
    """
    path = Path(path)
    fmt = path.suffix.lstrip(".").lower()
    if fmt not in FORMATS:
        raise ScenarioError(f"--out: must end in .{' or .'.join(FORMATS)}, got {path.name!r}")
    fig, f = plot_program(scenario)
    save_figure(fig, path, provenance_metadata(scenario))
    return {**f, "path": str(path)}
