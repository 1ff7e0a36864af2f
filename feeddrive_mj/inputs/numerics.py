"""A run's numerics, resolved once: time steps, output grid, breakpoints and cost.

:func:`resolve` computes, from a validated scenario's sections, everything a run needs to know
about its own discretisation (docs/scenario.md, "Numerical defaults"):

- the shortest time scale the run resolves and the key that sets it: the machine's fastest
  period ``2 pi / Machine.natural_frequency_bound()`` or the program's own time scale
  (:func:`feeddrive_mj.inputs.timescales.program_scales`, from what the program does, never
  from the length of its pieces), whichever is shorter;
- the output grid ``k * output_step``, ``k = 0 .. n_output - 1`` (the scenario's step or a 1-2-5
  value at or below time scale / :data:`OUTPUT_POINTS_PER_PERIOD`); it follows the time scale,
  not the program's pieces;
- the MuJoCo RK4 step, ``output_step / substeps`` (the scenario's, or the largest that keeps
  :data:`RK4_STEPS_PER_PERIOD` steps per time scale);
- the program's breakpoints inside the window placed on that step grid
  (:class:`Breakpoint`): on a step boundary, or splitting the step that holds it;
- the cost: MuJoCo's RK4 steps (exact), the reference's segments and the radians it
  integrates, the output samples; :mod:`feeddrive_mj.runs.budget` turns them into the
  estimate it checks.

The result, :class:`RunNumerics`, is what the budget, the engines and the outputs read
(``Scenario.numerics``, computed once per scenario). Engine-neutral (numpy and the motion
protocol only).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from feeddrive_mj.inputs.machine import Machine
from feeddrive_mj.inputs.sections import (
    OUTPUT_POINTS_PER_PERIOD,
    RK4_STEPS_PER_PERIOD,
    Motion,
    Simulation,
)
from feeddrive_mj.inputs.timescales import ProgramScales, program_scales
from feeddrive_mj.motion import MotionProgram

#: A breakpoint closer than this fraction of a step to a step boundary is that boundary.
SNAP = 1e-9
#: Beyond this many move times the window, not the step, makes a run long (the key a refused
#: run names is then ``simulation.t_end``).
LONG_WINDOW = 10.0


@dataclass(frozen=True)
class Breakpoint:
    """A program breakpoint inside the window, placed on the RK4 step grid.

    Attributes
    ----------
    step : int
        The global index ``k * substeps + j`` of the step it starts (``split`` False) or
        splits (``split`` True).
    split : bool
        Whether it falls inside the step (the step is cut there) rather than on its start.
    time : float
        The breakpoint [time].
    piece : int
        The program piece that starts there.
    """

    step: int
    split: bool
    time: float
    piece: int


@dataclass(frozen=True)
class RunNumerics:
    """One run's numerics (module docstring), resolved once by :func:`resolve`.

    Attributes
    ----------
    t_end : float
        End of the window [time].
    time_scale : float
        The shortest time scale the run resolves [time].
    time_scale_key : str
        The key that sets it (a ``machine.*`` key or a ``motion.*`` key).
    fastest_period : float
        ``2 pi / Machine.natural_frequency_bound()`` [time].
    program : ProgramScales
        The program's own time scale, peaks and key.
    output_step : float
        Spacing of the output grid [time].
    substeps : int
        MuJoCo RK4 steps per output step.
    n_output : int
        Output samples, t = 0 .. t_end inclusive.
    breakpoints : tuple of Breakpoint
        The program's breakpoints within the window, in time order.
    segments : int
        Program pieces that reach into the window (the reference integrates one at a time).
    radians : float
        Radians of the fastest motion over the window: the machine's fastest frequency over
        t_end plus the program's own oscillations (``2 pi T / tau``) [rad].
    step_key, sample_key, span_key : str
        The key a run beyond the budget names for its RK4 steps, its samples and the
        reference's span.
    """

    t_end: float
    time_scale: float
    time_scale_key: str
    fastest_period: float
    program: ProgramScales
    output_step: float
    substeps: int
    n_output: int
    breakpoints: tuple[Breakpoint, ...]
    segments: int
    radians: float
    step_key: str
    sample_key: str
    span_key: str

    @property
    def timestep(self) -> float:
        """MuJoCo RK4 step [time], an exact divisor of the output step."""
        return self.output_step / self.substeps

    @property
    def split_steps(self) -> int:
        """Breakpoints that fall inside a step (each adds one RK4 step)."""
        return sum(1 for b in self.breakpoints if b.split)

    @property
    def rk4_steps(self) -> int:
        """MuJoCo RK4 steps of the run: output samples times substeps, plus the splits."""
        return (self.n_output - 1) * self.substeps + self.split_steps

    def times(self) -> np.ndarray:
        """The uniform output grid ``k * output_step``, built by multiplication [time]."""
        return np.arange(self.n_output, dtype=float) * self.output_step

    def to_dict(self) -> dict[str, Any]:
        """The record of ``summary.json`` (``numerics``): plain JSON values."""
        return {
            "time_scale": self.time_scale,
            "time_scale_key": self.time_scale_key,
            "fastest_period": self.fastest_period,
            "program_time_scale": self.program.tau if math.isfinite(self.program.tau) else None,
            "output_step": self.output_step,
            "timestep": self.timestep,
            "substeps": self.substeps,
            "output_samples": self.n_output,
            "breakpoints": len(self.breakpoints),
            "split_steps": self.split_steps,
            "rk4_steps": self.rk4_steps,
            "segments": self.segments,
        }


def grid_size(t_end: float, step: float) -> int:
    """Number of points ``k * step`` in [0, t_end] (t_end counts within 1e-9 of a step)."""
    return int(math.floor(t_end / step + 1e-9)) + 1


def nice_floor(x: float) -> float:
    """Largest 1-2-5 x 10^k value <= x."""
    e = math.floor(math.log10(x))
    for mant in (5.0, 2.0, 1.0):
        v = mant * 10.0**e
        if v <= x * (1 + 1e-12):
            return float(f"{v:.12g}")
    return float(f"{10.0 ** (e - 1) * 5:.12g}")


def resolve(
    machine: Machine,
    motion: Motion,
    simulation: Simulation,
    program: MotionProgram | None = None,
    scales: ProgramScales | None = None,
    drive: tuple[float, str] | None = None,
) -> RunNumerics:
    """The numerics of a run of the validated sections (``program`` and ``scales``: the
    motion's program and its scales, when already built; ``drive``: a servo drive's shortest
    time scale and its key, ``feeddrive_mj.inputs.scenario.drive_time_scale``)."""
    program = motion.program() if program is None else program
    scales = program_scales(motion, program) if scales is None else scales
    sim = simulation
    fastest = 2.0 * math.pi / machine.natural_frequency_bound()
    best = (fastest, machine.frequency_key())
    if drive is not None:
        best = min(best, drive, key=lambda pair: pair[0])
    tau, key = (scales.tau, scales.key) if scales.tau < best[0] else best
    dt_out = sim.output_step if sim.output_step is not None else nice_floor(
        tau / OUTPUT_POINTS_PER_PERIOD
    )  # fmt: skip
    if sim.timestep is not None:
        substeps = max(1, round(dt_out / sim.timestep))
    else:
        substeps = max(1, math.ceil(dt_out / (tau / RK4_STEPS_PER_PERIOD) - 1e-9))
    n_output = grid_size(sim.t_end, dt_out)
    breaks = place_breakpoints(program, dt_out, substeps, n_output)
    pieces = program.pieces
    segments = sum(1 for p in pieces if p.t0 < sim.t_end)
    T = program.duration
    radians = sim.t_end * machine.natural_frequency_bound()
    if math.isfinite(scales.tau):  # the program's own oscillations (none without a scale)
        radians = radians + (
            2.0 * math.pi * min(T, sim.t_end) / scales.tau if scales.tau > 0.0 else math.inf
        )
    long_window = sim.t_end > LONG_WINDOW * T
    return RunNumerics(
        t_end=sim.t_end,
        time_scale=tau,
        time_scale_key=key,
        fastest_period=fastest,
        program=scales,
        output_step=dt_out,
        substeps=substeps,
        n_output=n_output,
        breakpoints=breaks,
        segments=segments,
        radians=radians,
        step_key="simulation.t_end" if long_window else (
            "simulation.timestep" if sim.timestep is not None else key
        ),
        sample_key="simulation.t_end" if long_window else (
            "simulation.output_step" if sim.output_step is not None else key
        ),
        span_key="simulation.t_end" if long_window else (
            "simulation.rtol" if sim.rtol is not None else machine.frequency_key()
        ),
    )  # fmt: skip


def place_breakpoints(
    program: MotionProgram, output_step: float, substeps: int, n_output: int
) -> tuple[Breakpoint, ...]:
    """The breakpoints ``pieces[i].t0`` (i >= 1) up to the last grid point, on the step grid.

    The step holding a breakpoint starts at ``t_k + j h`` (built by multiplication, as the
    stepping loop builds it, ``t_k = k * output_step``); within :data:`SNAP` steps of either
    end of that step the breakpoint is that step boundary, otherwise it splits the step.
    """
    h = output_step / substeps
    t_end = (n_output - 1) * output_step
    out = []
    for index, piece in enumerate(program.pieces[1:], start=1):
        tb = piece.t0
        if tb > t_end + SNAP * h:
            break
        k = min(int(math.floor(tb / output_step)), n_output - 1)
        tk = k * output_step
        j = min(max(int(math.floor((tb - tk) / h)), 0), substeps - 1)
        i = k * substeps + j
        t_i = tk + j * h
        t_i1 = tk + (j + 1) * h
        if abs(tb - t_i) <= SNAP * h:
            out.append(Breakpoint(i, False, tb, index))
        elif abs(t_i1 - tb) <= SNAP * h:
            out.append(Breakpoint(i + 1, False, tb, index))
        else:
            out.append(Breakpoint(i, True, tb, index))
    return tuple(out)
