"""The motion program as a figure: s, V, a and the jerk, breakpoints marked (``feeddrive
program``).

Draws a program only (no engine runs); the scenario is complete (a shaper given by ``mode``
was resolved when it loaded).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from feeddrive_mj.checks import ScenarioError
from feeddrive_mj.inputs.scenario import Scenario
from feeddrive_mj.motion.sampling import facts, sampled
from feeddrive_mj.viz.plots import provenance_metadata, save_figure, subplots
from feeddrive_mj.viz.style import PROGRAM_BREAK_LINE, PROGRAM_LINE

#: Figure formats ``feeddrive program --out`` writes.
FORMATS = ("png", "svg")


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
    fig, axes = subplots(4, 1, figsize=(9, 9), sharex=True)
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
