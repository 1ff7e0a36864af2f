"""The design's runs, planned: which scenario each task runs, on which engine, kept or reduced.

Three batches (:mod:`feeddrive_mj.design.job` runs them):

1. the given program and its effect diagnostics on every engine (:func:`given_tasks`): the
   floors, the signals the program cannot move, and the modes that dominate;
2. every candidate on every engine, every candidate at every robustness condition on the
   robustness engine, the floor probes there, and the textbook check's extra runs
   (:func:`main_tasks`);
3. the effect diagnostics of the best candidates (:func:`best_tasks`).

A task key is a tuple naming what it is: ``("given", engine, stage)``, ``("rank", name,
engine)``, ``("robust", condition, name)``, ``("probe", condition)``, ``("textbook-base",
name, e)``, ``("textbook-shaped", name, e)``, ``("best", name, engine, stage)``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from feeddrive_mj.design.batch import Task
from feeddrive_mj.design.candidates import (
    Candidate,
    Mode,
    build,
    replace_sections,
    retarget,
    with_given,
)
from feeddrive_mj.design.effects import FRICTION, stages
from feeddrive_mj.design.robustness import (
    TEXTBOOK_SHAPERS,
    Condition,
    end_of,
    machine_of,
    scaled_stiffness,
    shortened_base,
    textbook_base,
)
from feeddrive_mj.design.settings import Numerics, Settings
from feeddrive_mj.inputs.scenario import RK4_STEPS_PER_PERIOD, Scenario
from feeddrive_mj.inputs.timescales import PROGRAM_MIN_STEPS

#: The stage name of a run with every effect on.
FULL = "full"


@dataclass(frozen=True)
class Plan:
    """What one design runs (everything but the stages that depend on the results)."""

    scenario: Scenario  # the given scenario, resolved
    engines: tuple[str, ...]
    robust_engine: str
    numerics: Numerics
    settings: Settings
    modes: tuple[Mode, ...]  # the dominant modes, largest share first
    candidates: tuple[Candidate, ...]
    conditions: tuple[Condition, ...]
    moved: Mapping[str, Mapping[str, Candidate]] = field(default_factory=dict, compare=False)

    def __post_init__(self) -> None:
        # the candidates of the shorter moves, built once (:meth:`at`)
        s0, s1 = self.travel
        for cond in self.conditions:
            if cond.kind == "end" and cond.key not in self.moved:
                s_end = end_of(cond, s0, s1)
                made = build(s0, s_end, self.T, self.modes, self.settings.bases,
                             self.settings.shapers)  # fmt: skip
                out = {c.name: c for c in made}
                given = self.given()
                if given.name not in out:
                    moved = retarget(given, s_end)
                    if moved is not None:
                        out[given.name] = moved
                self.moved[cond.key] = out

    @property
    def T(self) -> float:
        """The move time [time]."""
        return self.scenario.motion.T

    @property
    def travel(self) -> tuple[float, float]:
        """``(s_start, s_end)`` [length]."""
        return self.scenario.motion.s_start, self.scenario.motion.s_end

    def run_scenario(self, candidate: Candidate, robust: bool = False, **sections: Any) -> Scenario:
        """A candidate on the given machine with the design's numerics (``robust``: those of
        the robustness study) and section overrides; a candidate whose program has a time
        scale shorter than the design's step resolves (a short shaped move) gets a finer
        MuJoCo step, an exact divisor of the output step, as a run's default would be."""
        sim = self.numerics.simulation(self.T, robust)
        free = {k: v for k, v in sim.items() if k != "timestep"}
        tau = candidate.scenario(self.scenario, free, **sections).program_scales().tau
        if sim["timestep"] > tau / PROGRAM_MIN_STEPS:
            substeps = math.ceil(sim["output_step"] / (tau / RK4_STEPS_PER_PERIOD) - 1e-9)
            sim["timestep"] = sim["output_step"] / substeps
        return candidate.scenario(self.scenario, sim, **sections)

    def given(self) -> Candidate:
        """The given program's candidate."""
        return next(c for c in self.candidates if c.given)

    def at(self, condition: Condition) -> Mapping[str, Candidate]:
        """The candidates of a robustness condition, by name (the given program only where it
        can be moved to the condition's end)."""
        if condition.kind != "end":
            return {c.name: c for c in self.candidates}
        return self.moved[condition.key]

    def probe(self, condition: Condition) -> str:
        """The candidate whose friction-off run measures the floors at a condition."""
        names = self.at(condition)
        given = self.given().name
        return given if given in names else next(iter(names))

    def textbook_errors(self) -> list[float]:
        """Every frequency error of the textbook check, 0 included, sorted."""
        s = self.settings
        return sorted({0.0, *s.textbook_errors, *s.frequency_errors})

    def textbook_programs(self) -> dict[str, tuple[Candidate, Candidate]]:
        """Shaper -> (the shaped candidate, its shortened base) of the textbook check (none on
        a servo drive: docs/design.md, "A servo drive")."""
        if self.scenario.drive is not None:
            return {}
        base = textbook_base(self.candidates)
        by_name = {c.name: c for c in self.candidates}
        out = {}
        for shaper in TEXTBOOK_SHAPERS:
            shaped = by_name.get(f"{base}+{shaper}")
            short = shortened_base(base, shaper, *self.travel, self.T, self.modes)
            if shaped is not None and short is not None:
                out[shaper] = (shaped, short)
        return out


def plan_candidates(
    scenario: Scenario, modes: Sequence[Mode], settings: Settings
) -> list[Candidate]:
    """The design's candidates: the bases and shaped bases, and the given program."""
    s = scenario.motion
    made = build(s.s_start, s.s_end, s.T, modes, settings.bases, settings.shapers)
    return with_given(made, scenario)


def given_tasks(scenario: Scenario, engines: Sequence[str], numerics: Numerics) -> list[Task]:
    """Batch 1: the given program, every effect on and each diagnostic stage, every engine."""
    sim = numerics.simulation(scenario.motion.T)
    runs = [(FULL, {})] + stages(scenario)
    return [
        Task(("given", e, stage), replace_sections(scenario, simulation=sim, **sections), e, True)
        for e in engines
        for stage, sections in runs
    ]


def main_tasks(plan: Plan) -> list[Task]:
    """Batch 2: ranking, robustness with floor probes, and the textbook check's extra runs."""
    tasks = [
        Task(("rank", c.name, e), plan.run_scenario(c), e, keep=True)
        for c in plan.candidates
        for e in plan.engines
    ]
    if not plan.settings.robustness:
        return tasks
    friction = [st for st in stages(plan.scenario) if st[0] == FRICTION]
    for cond in plan.conditions:
        probe = plan.probe(cond)
        machine = machine_of(cond, plan.scenario)
        for name, c in plan.at(cond).items():
            sc = plan.run_scenario(c, True, machine=machine)
            tasks.append(Task(("robust", cond.key, name), sc, plan.robust_engine, name == probe))
        for _, sections in friction:
            off = {**machine, **sections["machine"]}
            sc = plan.run_scenario(plan.at(cond)[probe], True, machine=off)
            tasks.append(Task(("probe", cond.key), sc, plan.robust_engine, keep=True))
    return tasks + textbook_tasks(plan)


def textbook_tasks(plan: Plan) -> list[Task]:
    """The textbook check's runs that the ranking and robustness batches do not make."""
    tasks, seen = [], set()
    done = {0.0, *plan.settings.frequency_errors}
    for shaped, short in plan.textbook_programs().values():
        for e in plan.textbook_errors():
            machine = scaled_stiffness(plan.scenario, e) if e else None
            extra = {"machine": machine} if machine else {}
            key = ("textbook-base", short.name, e)
            if key not in seen:
                seen.add(key)
                sim = plan.numerics.simulation(short.program().duration, robust=True)
                sc = short.scenario(plan.scenario, sim, **extra)
                tasks.append(Task(key, sc, plan.robust_engine))
            if e not in done:
                tasks.append(
                    Task(
                        ("textbook-shaped", shaped.name, e),
                        plan.run_scenario(shaped, True, **extra),
                        plan.robust_engine,
                    )
                )
    return tasks


def best_tasks(plan: Plan, names: Sequence[str]) -> list[Task]:
    """Batch 3: the effect diagnostics of the best candidates, every engine."""
    by_name = {c.name: c for c in plan.candidates}
    return [
        Task(("best", name, e, stage), plan.run_scenario(by_name[name], **sections), e, keep=True)
        for name in names
        for e in plan.engines
        for stage, sections in stages(plan.scenario)
    ]
