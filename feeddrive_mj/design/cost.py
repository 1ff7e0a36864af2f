"""The cost of a design, estimated before its first run (docs/reliability.md, "Studies of many
runs"): each run of the given program against a run's budget, the design's runs counted from
its settings against the study's."""

from __future__ import annotations

import re
import sys

from feeddrive_mj.checks import ScenarioError
from feeddrive_mj.design.batch import Task
from feeddrive_mj.design.candidates import BASES
from feeddrive_mj.design.settings import Settings
from feeddrive_mj.runs import budget as budget_mod


def design_cost(
    given: list[Task],
    engines: tuple[str, ...],
    settings: Settings,
    optimize: bool,
    factor: float,
    announce: bool = False,
    confirming: tuple[str, int] | None = None,
) -> budget_mod.Total:
    """The design's estimated cost: each of the given program's runs checked against a run's
    budget, and the design's runs (counted from the settings: every candidate on every engine,
    the robustness and textbook runs, the best ones' diagnostics, the optimizer's
    evaluations; ``confirming``: the confirming engine and its number of runs), each as costly as
    the given program's run on its engine, against the study's budget
    (:data:`feeddrive_mj.runs.budget.STUDY_BUDGET`).

    Raises
    ------
    ScenarioError
        One line: the run or the design beyond its budget, and the ``--budget`` that admits it.
    """
    per = {}
    for task in given:
        try:
            est = budget_mod.check(task.scenario, [task.engine], factor)
        except ScenarioError as exc:  # the design sets the numerics: name the user's key
            motion = task.scenario.motion
            key = "motion.duration" if motion.duration is not None else "motion.v_max"
            why = re.sub(r"change [\w.]+ or raise", "raise", str(exc).split(": ", 1)[-1])
            raise ScenarioError(
                f"{key}: the design's runs of a move of T = {motion.T:g} (window and steps "
                f"set by the design from T and the machine): {why}"
            ) from None
        per[task.engine] = max(per.get(task.engine, est), est, key=lambda e: e.memory)
    n_bases = len(settings.bases) if settings.bases is not None else len(BASES)
    n_candidates = n_bases * (1 + len(settings.shapers)) + 1
    stages = len(given) // max(1, len(engines))
    total = budget_mod.Total()
    for e in engines:
        total.add(per[e], stages + n_candidates + 2 * stages)  # given, ranked, the best two
    if settings.robustness:
        n_conditions = len(settings.frequency_errors) + len(settings.end_fractions)
        textbook = 0 if given[0].scenario.drive is not None else 2 * len(settings.textbook_errors)
        robust = n_conditions * (n_candidates + stages) + textbook
        total.add(per[engines[0]], robust)
    if optimize:
        total.add(per[engines[0]], settings.optimize_evaluations * 3)
    if confirming is not None:
        engine, runs = confirming
        total.add(budget_mod.check(given[0].scenario, [engine], factor), runs)
    budget_mod.check_total(total, "design", factor)
    if announce:
        print(f"design: {total.text()} (from the given program's runs)", file=sys.stderr)
    return total
