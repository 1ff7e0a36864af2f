"""The design job: ``feeddrive design`` (:func:`run_design`).

For one scenario (its machine, travel and move time T_move): the given program's residual
vibration decomposed by cause, the modes that dominate it, the candidates
(:mod:`.candidates`), every candidate on every engine and ranked (:mod:`.ranking`), the best
ones' causes, the robustness study and the textbook check (:mod:`.robustness`), optionally the
optimizer (:mod:`.optimize`), and the report (:mod:`.report`). The runs go through the
runner's executor seam in three batches (:mod:`.plan`). The result is a plain dict, the
content of design.json.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Hashable, Mapping, Sequence
from pathlib import Path
from typing import Any

from feeddrive_mj import engines as engine_registry
from feeddrive_mj.checks import ScenarioError
from feeddrive_mj.design import effects as fx
from feeddrive_mj.design import servo as sv
from feeddrive_mj.design.batch import Measured, Task, nrmse_kept, run_tasks
from feeddrive_mj.design.candidates import Mode
from feeddrive_mj.design.confirm import (
    CONFIRMING,
    confirm_tasks,
    confirmation_section,
    confirmed_names,
)
from feeddrive_mj.design.cost import design_cost
from feeddrive_mj.design.modal import coefficients, contributions, dominant_modes, modal_basis
from feeddrive_mj.design.modal import shares as mode_shares
from feeddrive_mj.design.plan import (
    FULL,
    Plan,
    best_tasks,
    given_tasks,
    main_tasks,
    plan_candidates,
)
from feeddrive_mj.design.ranking import against, agreement, order, peak_jerk, score
from feeddrive_mj.design.robustness import conditions, machine_of
from feeddrive_mj.design.sections import robustness_section, textbook_section
from feeddrive_mj.design.settings import KEPT, RANKED, Settings, numerics
from feeddrive_mj.inputs.scenario import Scenario
from feeddrive_mj.provenance import provenance
from feeddrive_mj.runs.executor import ExecutorLike, shared_pool
from feeddrive_mj.runs.runner import resolve_scenario


class DesignError(RuntimeError):
    """A design that cannot rank any program on this scenario (one line saying why)."""


Runs = Mapping[Hashable, Measured]

JUDGE = engine_registry.judge(engine_registry.REGISTRY)  # ranks alone by default


class _Progress:
    """One tqdm bar on stderr over a design's runs (disabled with ``progress=False``)."""

    def __init__(self, enabled: bool) -> None:
        self.bar: Any = None  # opened at the first batch: a refusal before it prints one line
        self.enabled = enabled
        self.walls: dict[str, list[float]] = {}

    def run(self, tasks: list[Task], workers: ExecutorLike) -> dict[Hashable, Measured]:
        if self.bar is None:
            from tqdm import tqdm

            self.bar = tqdm(
                desc="design runs", unit="run", file=sys.stderr, disable=not self.enabled
            )
        self.bar.total = (self.bar.total or 0) + len(tasks)
        self.bar.refresh()
        return run_tasks(tasks, workers, self._done)

    def _done(self, task: Task, m: Measured) -> None:
        self.walls.setdefault(task.engine, []).append(m.wall)
        self.bar.update(1)

    def summary(self) -> dict[str, dict[str, float]]:
        """Runs and their summed wall time [s] per engine."""
        return {e: {"runs": len(w), "seconds": sum(w)} for e, w in self.walls.items()}

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def run_design(
    scenario: Scenario | str | Path,
    engines: str | Sequence[str] | None = None,
    settings: Settings | None = None,
    optimize: bool = False,
    workers: ExecutorLike = None,
    progress: bool = True,
    *,
    budget: float = 1.0,
) -> tuple[dict[str, Any], Plan, dict[str, float]]:
    """Run the design study of a scenario (a Scenario, a preset name or a TOML path).

    ``engines`` None: the judge ranks, MuJoCo confirms (:mod:`.confirm`). The cost is checked
    before the first run (:func:`.cost.design_cost`, ``budget`` its factor).

    Returns
    -------
    doc : dict
        The content of design.json (docs/design.md describes every key).
    plan : Plan
        The candidates and settings (for the report's figures and scenario files).
    timing : dict
        Wall times of the batches [s] (kept out of ``doc``, whose content is deterministic).
    """
    settings = settings or Settings()
    if settings.optimize_band and not optimize:  # it would change the numerics, silently
        raise ScenarioError("optimize_band: only with optimize=True (the optimizer's band)")
    wall0 = time.perf_counter()
    sc = resolve_scenario(scenario)
    if optimize and sv.is_servo(sc):  # its objective is the residual score alone
        raise ScenarioError(
            "--optimize: not on a servo drive ([drive]); the design ranks its candidates by "
            "residual vibration and settling time without it (docs/design.md, A servo drive)"
        )
    confirm = settings.confirm if engines is None else 0  # named engines: no confirmation
    engines = (JUDGE,) if engines is None else tuple(engine_registry.select(engines))
    decider = engine_registry.judge(engines) or engines[0]
    if sv.is_servo(sc):  # every machine's closed loop checked before the first run
        conds = conditions(settings.frequency_errors, settings.end_fractions)
        machines = [(c.label(), machine_of(c, sc)) for c in conds if c.kind == "frequency"]
        machines = machines if settings.robustness else []
        sv.check_machines(sc, [("given", {}), *machines])
    # loaded before the one pool's workers fork, so that they inherit them
    for name in (*engines, *([CONFIRMING] if confirm else [])):
        engine_registry.get(name)
    bar = _Progress(progress)
    with shared_pool(workers, POOL_ITEMS) as pool:
        try:
            doc, plan, (t1, t2, t3) = _study(
                sc, engines, decider, settings, optimize, confirm, budget, pool, bar
            )
        finally:
            bar.close()
    doc["numerics"] = plan.numerics.to_dict()
    doc["settings"] = {
        "frequency_errors": list(settings.frequency_errors),
        "end_fractions": list(settings.end_fractions),
        "textbook_errors": plan.textbook_errors() if settings.robustness else [],
        "shapers": list(settings.shapers),
        "effect_share": fx.EFFECT_SHARE,
        "confirm": confirm,
        **({"settle_tolerance": sv.default_tolerance(settings)} if sv.is_servo(sc) else {}),
    }
    doc["provenance"] = provenance(sc)
    timing = {
        "given_program": t1 - wall0,
        "candidates_and_robustness": t2 - t1,
        "best_and_assembly": t3 - t2,
        "optimization": time.perf_counter() - t3,
        "total": time.perf_counter() - wall0,
        "engine_runs": bar.summary(),
    }
    return doc, plan, timing


POOL_ITEMS = 1024  # items a design's one pool is opened for: it has every worker asked for
WINDOW_SETTLE = sv.WINDOW_TIME_CONSTANTS


def _study(
    sc: Scenario,
    engines: tuple[str, ...],
    decider: str,
    settings: Settings,
    optimize: bool,
    confirm: int,
    budget: float,
    jobs: ExecutorLike,
    bar: _Progress,
) -> tuple[dict[str, Any], Plan, tuple[float, float, float]]:
    """The batches of :func:`run_design` on one executor: design.json's content (without the
    numerics, settings and provenance), the plan and the times at the batches' ends."""
    servo = sv.is_servo(sc)
    if servo:  # the closed loop's modes (its stability checked by run_design)
        basis = None
        settle = WINDOW_SETTLE * sv.slowest_time_constant(sc, sc.motion.s_end)
        slowest = sv.modes_at(sc, sc.motion.s_end)[0]["frequency"]
        num = numerics(sc.machine, slowest, settings, sv.fastest_period(sc), settle)
    else:
        basis = modal_basis(sc, sc.motion.s_end)
        num = numerics(sc.machine, float(basis.frequencies.min()), settings)
    first = given_tasks(sc, engines, num)
    # top N, given, paper's best (a servo drive: also the top N by settling, paper's fastest)
    confirming = (CONFIRMING, (2 * confirm + 3) if servo else (confirm + 2)) if confirm else None
    design_cost(first, engines, settings, optimize, budget, bar.enabled, confirming)
    given = bar.run(first, jobs)
    doc = _given_section(sc, engines, decider, given, basis)
    modes = tuple(Mode(**m) for m in doc["dominant_modes"])
    cands = plan_candidates(sc, modes, settings)
    conds = conditions(settings.frequency_errors, settings.end_fractions)
    plan = Plan(sc, engines, decider, num, settings, modes, tuple(cands), tuple(conds))
    t1 = time.perf_counter()
    main = bar.run(main_tasks(plan), jobs)
    t2 = time.perf_counter()
    doc.update(_ranking_section(plan, main, doc))
    if servo:
        doc["settling"] = sv.settling_section(plan, main, doc, sv.default_tolerance(settings))
    bests = sorted({doc["ranking"][e][0] for e in engines})
    names = confirmed_names(doc, confirm) if confirm else []
    best = bar.run(best_tasks(plan, bests) + confirm_tasks(plan, names), jobs)
    doc["best_effects"] = _best_effects(plan, main, best, bests)
    if names:
        doc["confirmation"] = confirmation_section(plan, main, best, doc, names)
    if settings.robustness:
        doc["robustness"] = robustness_section(plan, main, doc)
        if not servo:  # docs/design.md, "A servo drive": no textbook check
            doc["textbook"] = textbook_section(plan, main, basis, doc)
    t3 = time.perf_counter()
    if optimize:
        from feeddrive_mj.design.optimize import optimize_best

        doc["optimization"] = optimize_best(plan, doc, jobs)
    return doc, plan, (t1, t2, t3)


# --------------------------------------------------------------------------------------------
# The sections of design.json
# --------------------------------------------------------------------------------------------


def _given_section(
    sc: Scenario, engines: tuple[str, ...], decider: str, runs: Runs, basis: Any
) -> dict[str, Any]:
    """The given program: effects by cause, floors, what is ranked, the dominant modes."""
    T = sc.motion.T
    names = [st for st, _ in fx.stages(sc)]
    parts = {
        e: fx.decompose(
            runs[("given", e, FULL)], [(st, runs[("given", e, st)]) for st in names], T, RANKED
        )
        for e in engines
    }
    not_ranked = fx.set_by_effects(parts[decider])
    given = {e: runs[("given", e, FULL)].residual for e in engines}
    ranked = [n for n in RANKED if n not in not_ranked and all(given[e][n] > 0 for e in engines)]
    if not ranked:  # nothing left for a program to change: no ranking, no dominant mode
        causes = "; ".join(f"{n}: {why}" for n, why in not_ranked.items()) or "none moves"
        raise DesignError(
            f"design: no signal of {', '.join(RANKED)} is left to rank programs by: the effects "
            f"a program does not change set each one ({causes}); lower them (machine.mu, "
            "cutting) or design on another scenario"
        )
    own = runs[("given", decider, names[-1] if names else FULL)]
    if basis is None:  # a servo drive: the closed loop's modes, fitted after the stop
        modes = sv.fitted_shares(sc, own, T, ranked)
        dominant = sv.dominant(modes, ranked)
    else:
        c = coefficients(basis, own.deviation, own.t_state, T)
        share = mode_shares(contributions(basis, c, ranked))
        modes = basis.modes()
        for k, m in enumerate(modes):
            m["share"] = {n: share[n][k] for n in ranked}
        dominant = [
            {"number": k + 1, **{q: modes[k][q] for q in ("frequency", "damping_ratio")}}
            for k in dominant_modes(share, 2)
        ]
    return {
        "scenario": sc.name,
        "machine": sc.to_dict()["machine"],
        "travel": [sc.motion.s_start, sc.motion.s_end],
        "T_move": T,
        "engines": list(engines),
        "deciding_engine": decider,
        "effects": parts,
        "floors": {e: fx.floors(parts[e]) for e in engines},
        "not_ranked": {n: {"set_by": why} for n, why in not_ranked.items()},
        "ranked_signals": ranked,
        "given_residual": given,
        "modes_at_end": modes,
        "dominant_modes": dominant,
    }


def _program_facts(candidate: Any) -> dict[str, Any]:
    from feeddrive_mj.motion.sampling import facts

    prog = candidate.program()
    f = facts(prog)
    return {
        "T": prog.duration,
        "peak_speed": prog.v_max,
        "peak_acceleration": f["peak_acceleration"],
        "peak_jerk": peak_jerk(prog),
    }


def _ranking_section(plan: Plan, runs: Runs, doc: Mapping[str, Any]) -> dict[str, Any]:
    """Every candidate's numbers per engine, the orders, their agreement, the best against the
    paper's best."""
    ranked, floors, given = doc["ranked_signals"], doc["floors"], doc["given_residual"]
    rows, scores = [], {e: {} for e in plan.engines}
    pairs = engine_registry.comparison_pairs(plan.engines)
    top = engine_registry.judge(plan.engines)
    # the first engine compared against the judge (a simulator against the reference)
    pair = next((p for p in pairs if p[1] == top), pairs[0] if pairs else None)
    for c in plan.candidates:
        row = {
            "name": c.name,
            "base": c.base,
            "shaper": c.shaper,
            "paper": c.paper,
            "given": c.given,
            "description": c.description,
            "motion": c.motion,
            **_program_facts(c),
            "engines": {},
        }
        for e in plan.engines:
            m = runs[("rank", c.name, e)]
            scores[e][c.name] = score(m.residual, given[e], floors[e], ranked)
            row["engines"][e] = {
                "score": scores[e][c.name],
                "residual": m.residual,
                "during": m.during,
                "peak_thrust": m.peak_thrust,
            }
        if pair is not None:
            mj, ref = runs[("rank", c.name, pair[0])], runs[("rank", c.name, pair[1])]
            row["agreement"] = {
                "nrmse": {n: nrmse_kept(mj, ref, n) for n in KEPT},
                "residual_difference": {
                    n: abs(mj.residual[n] - ref.residual[n]) / ref.residual[n] for n in RANKED
                },
            }
        rows.append(row)
    orders = {e: order(scores[e]) for e in plan.engines}
    for row in rows:
        for e in plan.engines:
            row["engines"][e]["rank"] = orders[e].index(row["name"]) + 1
    out: dict[str, Any] = {"candidates": rows, "ranking": orders}
    if pair is not None:
        out["agreement"] = agreement(orders[pair[0]], orders[pair[1]], top=5)
    paper = [r for r in rows if r["paper"]]
    if not paper:  # none of the paper's programs among the bases chosen
        return out
    out["against_paper"] = {
        e: {
            "best": orders[e][0],
            "best_paper": min(paper, key=lambda r: r["engines"][e]["score"])["name"],
            "signals": against(
                next(r for r in rows if r["name"] == orders[e][0])["engines"][e]["residual"],
                [r["engines"][e]["residual"] for r in paper],
                RANKED,
            ),
        }
        for e in plan.engines
    }
    return out


def _best_effects(plan: Plan, main: Runs, best: Runs, names: list[str]) -> dict[str, Any]:
    """The best candidates' residual vibration by cause, per engine."""
    stages = [st for st, _ in fx.stages(plan.scenario)]
    return {
        name: {
            e: fx.decompose(
                main[("rank", name, e)],
                [(st, best[("best", name, e, st)]) for st in stages],
                plan.T,
                RANKED,
            )
            for e in plan.engines
        }
        for name in names
    }
