"""The robustness study's and the textbook check's sections of design.json (:mod:`.job`)."""

from __future__ import annotations

from collections.abc import Hashable, Mapping
from typing import Any

from feeddrive_mj.analysis.servo import SETTLE_TOLERANCE
from feeddrive_mj.design import effects as fx
from feeddrive_mj.design.batch import Measured, difference_peak
from feeddrive_mj.design.plan import Plan
from feeddrive_mj.design.ranking import score
from feeddrive_mj.design.robustness import end_of, textbook_base, textbook_rows, textbook_summary
from feeddrive_mj.design.servo import tracking
from feeddrive_mj.design.settings import RANKED

Runs = Mapping[Hashable, Measured]


def robustness_section(plan: Plan, runs: Runs, doc: Mapping[str, Any]) -> dict[str, Any]:
    """Each candidate's score and residual vibration at each condition (robustness engine),
    normalised by the given program at the same condition (nominal where it cannot be moved
    there), floors measured at the condition."""
    e = plan.robust_engine
    ranked, nominal = doc["ranked_signals"], doc["given_residual"][e]
    friction = any(st == fx.FRICTION for st, _ in fx.stages(plan.scenario))
    given = plan.given().name
    conds, table = [], {c.name: {} for c in plan.candidates}
    for cond in plan.conditions:
        probe = runs[("robust", cond.key, plan.probe(cond))]
        floors = {n: 0.0 for n in RANKED}
        if friction:
            off = runs[("probe", cond.key)]
            floors = {n: difference_peak(probe, off, n, plan.T) for n in RANKED}
        names = plan.at(cond)
        norm = runs[("robust", cond.key, given)].residual if given in names else nominal
        conds.append(
            {
                "key": cond.key,
                "kind": cond.kind,
                "value": cond.value,
                "label": cond.label(),
                "floors": floors,
                "normalised_by": "given" if given in names else "given, nominal",
            }
        )
        s0, s1 = plan.travel
        travel = (end_of(cond, s0, s1) if cond.kind == "end" else s1) - s0
        for name in names:
            m = runs[("robust", cond.key, name)]
            entry = table.setdefault(name, {})[cond.key] = {
                "score": score(m.residual, norm, floors, ranked),
                "residual": m.residual,
            }
            if m.servo is not None:  # a servo drive: its settling time there (docs/design.md)
                tol = plan.settings.settle_tolerance or SETTLE_TOLERANCE
                entry["settling_time"] = tracking(m, plan.T, travel, tol)["settling_time"]
    return {"engine": e, "conditions": conds, "candidates": table}


def textbook_section(plan: Plan, runs: Runs, basis: Any, doc: Mapping[str, Any]) -> dict:
    """ZV, ZVD and EI against their shortened base on the mistuned machines."""
    e_rob = plan.robust_engine
    k = doc["dominant_modes"][0]["number"] - 1
    out: dict[str, Any] = {"engine": e_rob, "mode": k + 1, "shapers": {}}
    for shaper, (shaped, short) in plan.textbook_programs().items():
        T_b = short.program().duration
        pairs = {}
        for err in plan.textbook_errors():
            if err == 0.0:
                s_run = runs[("rank", shaped.name, e_rob)]
            elif err in plan.settings.frequency_errors:
                s_run = runs[("robust", f"frequency{err:+g}", shaped.name)]
            else:
                s_run = runs[("textbook-shaped", shaped.name, err)]
            pairs[err] = (s_run, plan.T, runs[("textbook-base", short.name, err)], T_b)
        rows = textbook_rows(plan.scenario, shaper, plan.modes, k, pairs, doc["ranked_signals"])
        out["shapers"][shaper] = {
            "shaped": shaped.name,
            "base": short.name,
            "base_T": T_b,
            "rows": rows,
            "summary": textbook_summary(rows),
        }
    out["base"] = textbook_base(plan.candidates)
    return out
