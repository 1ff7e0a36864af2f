"""Modes along the travel and the cutting point's receptance on the engines: ``feeddrive modes``.

:func:`modes_map` asks each engine for its own linear system (A, B, C) about its static
equilibrium with the table held at each position (``Engine.linear_systems``), turns them into
modes, shapes and receptances (:mod:`feeddrive_mj.analysis.modes`) and returns a
:class:`ModesResult`, whose :meth:`~ModesResult.write` gives::

    modes.csv              engine, s, mode, frequency, damping_ratio, label (one row per mode)
    modes.json             the shapes per position, the units, the agreement, provenance
    modes.png, .svg        frequency against position, the engines overlaid, modes labelled
    mode_shapes.png, .svg  the mode shapes at the scenario's s_start and s_end
    frf.csv                engine, s, frequency, magnitude, phase, real, imag (a servo
                           drive: and the horizontal receptance's, magnitude_x .. imag_x)
    frf.png, .svg          |G| and phase of the receptance at five positions

Units: :func:`feeddrive_mj.analysis.modes.display_units` (Hz and micrometres for SI
scenarios). With ``[drive]`` the modes are the closed loop's poles about its rest at r = s
(:mod:`feeddrive_mj.analysis.servo_modes`), and the receptance in x (a force along -x, the way
f_cx acts) joins the vertical one. docs/modes.md describes every file.
"""

from __future__ import annotations

import csv
import io
import json
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from feeddrive_mj import engines as engine_registry
from feeddrive_mj.analysis import modes as am
from feeddrive_mj.analysis import servo_modes as asm
from feeddrive_mj.checks import ScenarioError
from feeddrive_mj.contract import MODE_COORDINATES, LinearSystem
from feeddrive_mj.engines.stability import check_poles, check_stability
from feeddrive_mj.inputs.scenario import Scenario
from feeddrive_mj.provenance import atomic_write_text, json_ready, provenance
from feeddrive_mj.runs.executor import ExecutorLike, map_ordered
from feeddrive_mj.runs.output import MODES_FILES, staged_folder

#: Positions of the default map: this many, evenly over the whole allowed range 0 .. L - l.
DEFAULT_POSITIONS = 41

#: What modes.csv and frf.csv hold, column by column.
MODES_COLUMNS = ("engine", "s", "mode", "frequency", "damping_ratio", "label")
FRF_COLUMNS = ("engine", "s", "frequency", "magnitude", "phase", "real", "imag")
#: What frf.csv adds for a servo drive: the horizontal receptance (-x per f_cx), same units.
FRF_X_COLUMNS = ("magnitude_x", "phase_x", "real_x", "imag_x")


#: The default budget of a map: linearizations, positions times engines (each a few
#: milliseconds: the 41 positions of the default map on two engines take well under a second;
#: docs/benchmarks.md). ``--budget X`` multiplies it.
MAP_BUDGET = 10_000


def check_map_cost(
    count: int | None, at: Sequence[float] | None, engines: Sequence[str], factor: float = 1.0
) -> int:
    """The map's cost in linearizations (positions times engines), or a one-line
    ScenarioError naming ``--positions`` / ``--at`` beyond :data:`MAP_BUDGET` times
    ``factor``, before anything is made or computed."""
    n = len(at) if at is not None else (DEFAULT_POSITIONS if count is None else count)
    cost = n * max(1, len(engines))
    limit = MAP_BUDGET * factor
    if cost > limit:
        option = "--at" if at is not None else "--positions"
        raise ScenarioError(
            f"{option}: {n} positions on {len(engines)} engines is {cost} linearizations, more "
            f"than the budget of {limit:.3g}; give fewer positions or raise the budget "
            f"(--budget {math.ceil(cost / MAP_BUDGET)})"
        )
    return cost


def map_positions(
    scenario: Scenario, at: Sequence[float] | None = None, count: int | None = None
) -> tuple[float, ...]:
    """The held positions of a map: ``at`` as given, or ``count`` evenly over 0 .. L - l.

    Raises
    ------
    ScenarioError
        Both given, a position off the allowed range, or fewer than two positions (one line
        naming the option).
    """
    travel = scenario.machine.L - scenario.machine.l
    if at is not None and count is not None:
        raise ScenarioError("at: give the positions or their number (positions), not both")
    if at is not None:
        if len(at) == 0:
            raise ScenarioError("at: give at least one position")
        for s in at:
            if not 0.0 <= s <= travel:
                raise ScenarioError(
                    f"at: the table must stay on the base, 0 <= s <= L - l = {travel:g}, got {s:g}"
                )
        return tuple(float(s) for s in at)
    n = DEFAULT_POSITIONS if count is None else count
    if n < 2:
        raise ScenarioError(f"positions: must be an integer >= 2, got {n}")
    return tuple(float(s) for s in np.linspace(0.0, travel, n))


@dataclass
class ModesResult:
    """Each engine's modes over the positions, the shapes at s_start/s_end and the receptance.

    Attributes
    ----------
    scenario : Scenario
    positions : tuple of float
        The map's held positions [length].
    systems : dict
        Engine -> one LinearSystem per position.
    modes : dict
        Engine -> one list of :class:`~feeddrive_mj.analysis.modes.Mode` per position.
    shapes : dict
        Engine -> ``{"s_start": [Mode], "s_end": [Mode]}`` at the scenario's travel ends.
    frf_positions : tuple of float
        The receptance's positions (:func:`~feeddrive_mj.analysis.modes.frf_indices`).
    omega : ndarray
        The receptance's angular frequencies [rad/time].
    frf : dict
        Engine -> complex array (frf position, omega) [length/force].
    timings : dict
        Wall time per engine [s] (not written to any file).
    frf_x : dict
        A servo drive: engine -> the horizontal receptance (a force along -x at the cutting
        point, the displacement along -x), like ``frf`` [length/force]; empty otherwise.
    """

    scenario: Scenario
    positions: tuple[float, ...]
    systems: dict[str, list[LinearSystem]]
    modes: dict[str, list[list[am.Mode]]]
    shapes: dict[str, dict[str, list[am.Mode]]]
    frf_positions: tuple[float, ...]
    omega: np.ndarray
    frf: dict[str, np.ndarray]
    timings: dict[str, float] = field(default_factory=dict)
    frf_x: dict[str, np.ndarray] = field(default_factory=dict)

    @property
    def units(self) -> am.DisplayUnits:
        """The units the results are written in."""
        return am.display_units(self.scenario.units)

    @property
    def engines(self) -> list[str]:
        """The engines, in the order they were run."""
        return list(self.systems)

    def shape_positions(self) -> dict[str, float]:
        """Where the mode shapes are drawn: the scenario's s_start and s_end [length]."""
        return {"s_start": self.scenario.motion.s_start, "s_end": self.scenario.motion.s_end}

    def static_compliance(self, horizontal: bool = False) -> dict[str, list[float]]:
        """Each engine's ``G(0)`` at the receptance's positions [length/force] (``horizontal``:
        a servo drive's in x)."""
        idx = am.frf_indices(len(self.positions))
        way = asm.horizontal if horizontal else (lambda sy: sy)
        return {
            e: [am.static_compliance(way(sy[i])) for i in idx] for e, sy in self.systems.items()
        }

    def agreement(self) -> dict[str, dict[str, float | int]]:
        """Each comparison pair of the registry (:func:`feeddrive_mj.engines.comparison_pairs`:
        a simulator against each reference, the other references against the corrected one):
        the largest relative differences of the map."""
        return {
            f"{a} vs {b}": am.relative_differences(self.modes[a], self.modes[b])
            for a, b in engine_registry.comparison_pairs(self.modes)
        }

    # ------------------------------------------------------------------ files
    def modes_csv(self) -> str:
        """modes.csv: one row per engine, position and mode (frequency in the shown unit)."""
        du = self.units
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(MODES_COLUMNS)
        for e, per_s in self.modes.items():
            for s, ms in zip(self.positions, per_s, strict=True):
                for m in ms:
                    f = du.frequency_of(m.frequency)
                    row = [e, f"{s:.17g}", m.number, f"{f:.17g}", f"{m.damping_ratio:.17g}"]
                    w.writerow([*row, m.label])
        return buf.getvalue()

    def frf_csv(self) -> str:
        """frf.csv: the receptance per engine, position and frequency (shown units, degrees)."""
        du = self.units
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow([*FRF_COLUMNS, *(FRF_X_COLUMNS if self.frf_x else ())])
        f = du.frequency_of(self.omega)
        for e, G in self.frf.items():
            for k, (s, g) in enumerate(zip(self.frf_positions, G, strict=True)):
                parts = [g, self.frf_x[e][k]] if self.frf_x else [g]
                cols = [f]
                for gs in (x * du.displacement_factor for x in parts):
                    cols += [np.abs(gs), np.degrees(np.angle(gs)), gs.real, gs.imag]
                for row in zip(*cols, strict=True):
                    w.writerow([e, f"{s:.17g}", *(f"{x:.17g}" for x in row)])
        return buf.getvalue()

    def to_json(self) -> dict[str, Any]:
        """modes.json's content (see docs/modes.md)."""
        du = self.units

        def mode(m: am.Mode) -> dict[str, Any]:
            d = m.to_dict()
            d["frequency"] = du.frequency_of(m.frequency)
            d["damped_frequency"] = du.frequency_of(m.damped_frequency)
            return d

        compliance = self.static_compliance()
        return {
            "scenario": self.scenario.name,
            "units": du.to_dict(),
            "coordinates": list(asm.SERVO_COORDINATES if self.frf_x else MODE_COORDINATES),
            "shape_normalisation": (
                "each shape in its coordinates' units (length, rad), phase-aligned with its "
                "dominant coordinate and scaled so that that coordinate moves its body's far "
                "end by 1 length unit (participation = |shape| x (1, 1, L, 1, l"
                + (", 1, 1 for s, w))" if self.frf_x else "))")
            ),
            "engines": self.engines,
            "positions": list(self.positions),
            "map": {
                e: [
                    {"s": s, "equilibrium": sy["equilibrium"], "modes": [mode(m) for m in ms]}
                    for s, sy, ms in zip(self.positions, self.systems[e], per_s, strict=True)
                ]
                for e, per_s in self.modes.items()
            },
            "shapes": {
                e: {
                    k: {"s": self.shape_positions()[k], "modes": [mode(m) for m in ms]}
                    for k, ms in by_pos.items()
                }
                for e, by_pos in self.shapes.items()
            },
            "frf": {
                "input": "force along the paper's +y (down) at the cutting point",
                "output": "the cutting point's displacement along the paper's +y",
                "positions": list(self.frf_positions),
                "static_compliance": {
                    e: [c * du.displacement_factor for c in v] for e, v in compliance.items()
                },
                "file": "frf.csv",
                **({"x": self._frf_x_json()} if self.frf_x else {}),
            },
            "agreement": self.agreement(),
            "provenance": provenance(self.scenario),
        }

    def _frf_x_json(self) -> dict[str, Any]:
        factor = self.units.displacement_factor
        return {
            "input": "force along the paper's -x (the way f_cx acts) at the cutting point",
            "output": "the cutting point's displacement along the paper's -x",
            "static_compliance": {
                e: [c * factor for c in v] for e, v in self.static_compliance(True).items()
            },
            "columns": list(FRF_X_COLUMNS),
        }

    def write(self, out_dir: str | Path, replace: bool = False) -> dict[str, Path]:
        """Write every file of the module docstring into ``out_dir``: the folder is built under
        a temporary name and put in place complete (:func:`.output.staged_folder`); a folder
        that is not empty is refused, or with ``replace`` replaced whole if it is a map's."""
        from feeddrive_mj.viz import modes as viz_modes
        from feeddrive_mj.viz.html.modes import write_modes_page

        with staged_folder(out_dir, replace, MODES_FILES) as (out, target):
            atomic_write_text(out / "modes.csv", self.modes_csv())
            # strict JSON: a non-finite number (an undamped mode's infinite receptance) is null
            text = json.dumps(json_ready(self.to_json()), indent=2, allow_nan=False) + "\n"
            atomic_write_text(out / "modes.json", text)
            atomic_write_text(out / "frf.csv", self.frf_csv())
            viz_modes.write_figures(self, out)
            write_modes_page(self, out)
            names = sorted(p.name for p in out.iterdir())
        return {name: target / name for name in names}


@dataclass(frozen=True)
class _Linearize:
    """Task (picklable): one engine's linear systems at the positions, and its wall time."""

    scenario: Scenario
    positions: tuple[float, ...]

    def __call__(self, name: str) -> tuple[list[LinearSystem], float]:
        t0 = time.perf_counter()
        systems = engine_registry.get(name).linear_systems(self.scenario, self.positions)
        return systems, time.perf_counter() - t0


def _systems(
    scenario: Scenario,
    engines: str | Sequence[str] | None,
    positions: Sequence[float],
    workers: ExecutorLike = 1,
) -> tuple[dict[str, list[LinearSystem]], dict[str, float]]:
    names = engine_registry.select(engines)
    done = map_ordered(_Linearize(scenario, tuple(positions)), names, workers)
    return {n: d[0] for n, d in zip(names, done, strict=True)}, {
        n: d[1] for n, d in zip(names, done, strict=True)
    }


def modes_map(
    scenario: Scenario,
    positions: Sequence[float] | None = None,
    engines: str | Sequence[str] | None = None,
    workers: ExecutorLike = 1,
) -> ModesResult:
    """Each engine's modes at each held position, the shapes at s_start/s_end, the receptance.

    With ``[drive]``: the closed loop's poles about its rest at ``r = s``, labelled
    (:mod:`feeddrive_mj.analysis.servo_modes`), and the horizontal receptance too; an engine
    without the servo drive or an unstable loop is refused in one line (docs/modes.md).

    Parameters
    ----------
    scenario : Scenario
        The machine and cutting force (its motion gives s_start and s_end for the shapes).
    positions : sequence of float, optional
        Held positions [length]; default :func:`map_positions` (41 over 0 .. L - l).
    engines : sequence of str, or names separated by commas
        Registry names (:func:`feeddrive_mj.engines.select`; default the corrected reference
        and MuJoCo).
    workers : int or executor, optional
        Where the engines' linearizations run, one engine per job
        (:func:`feeddrive_mj.runs.executor.map_ordered`); default 1, this process.
    """
    pos = map_positions(scenario) if positions is None else tuple(float(s) for s in positions)
    if scenario.drive is not None:  # before anything runs: every engine models the drive,
        engine_registry.refuse_servo(engine_registry.select(engines), scenario)
        check_stability(scenario)  # and the loop is stable at the travel's ends
    ends = (scenario.motion.s_start, scenario.motion.s_end)
    systems, timings = _systems(scenario, engines, (*pos, *ends), workers)
    if scenario.drive is not None:  # a receptance needs a stable loop at every position
        for sy in systems.values():
            for x in sy:
                check_poles(scenario, x["s"], np.linalg.eigvals(x["A"]))
    machine = scenario.machine
    modes, shapes = {}, {}
    for name, sy in systems.items():
        per_s = [asm.modes_of(x, machine) for x in sy]
        modes[name] = per_s[: len(pos)]
        shapes[name] = {"s_start": per_s[len(pos)], "s_end": per_s[len(pos) + 1]}
        systems[name] = sy[: len(pos)]
    idx = am.frf_indices(len(pos))
    first = next(iter(modes.values()))
    omega = am.frequency_grid([first[i] for i in idx])
    frf = {
        name: np.array([am.receptance(sy[i], omega) for i in idx]) for name, sy in systems.items()
    }
    frf_x = {}
    if scenario.drive is not None:
        frf_x = {
            name: np.array([am.receptance(asm.horizontal(sy[i]), omega) for i in idx])
            for name, sy in systems.items()
        }
    at = tuple(pos[i] for i in idx)
    return ModesResult(scenario, pos, systems, modes, shapes, at, omega, frf, timings, frf_x)


def modes_at(
    scenario: Scenario, s: float, engines: str | Sequence[str] | None = None
) -> dict[str, list[am.Mode]]:
    """Each engine's modes with the table held at ``s`` [length] (for the mode video); with
    ``[drive]`` the closed loop's at rest on ``s`` (:mod:`feeddrive_mj.analysis.servo_modes`).

    Raises
    ------
    ScenarioError
        ``s`` off the allowed range (one line naming ``at``).
    """
    if scenario.drive is not None:  # before anything runs: every engine models the drive
        engine_registry.refuse_servo(engine_registry.select(engines), scenario)
    (s,) = map_positions(scenario, at=[s])
    systems, _ = _systems(scenario, engines, [s])
    return {name: asm.modes_of(sy[0], scenario.machine) for name, sy in systems.items()}


def summary_lines(result: ModesResult) -> list[str]:
    """What ``feeddrive modes`` prints: the map's size, the agreement, the wall times."""
    du = result.units
    lines = [
        f"{result.scenario.name}: {len(result.positions)} positions, "
        f"{', '.join(f'{e} {dt:.2f} s' for e, dt in result.timings.items())}"
    ]
    for pair, d in result.agreement().items():
        other = d["positions_with_other_mode_count"]
        lines.append(
            f"{pair}: frequencies within {d['frequency']:.2g}, damping ratios within "
            f"{d['damping_ratio']:.2g} (relative)"
            + (f"; {other} positions with another number of modes" if other else "")
        )
    first = result.modes[result.engines[0]]
    for r in am.frequency_ranges(result.positions, first, du):
        lines.append(
            f"  mode {r['mode']} ({r['label']}): {r['min']:.6g} .. {r['max']:.6g} "
            f"{du.frequency} ({100.0 * r['variation']:.2g} %)"
        )
    return lines
