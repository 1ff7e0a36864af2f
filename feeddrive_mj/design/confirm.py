"""MuJoCo confirming the reference's ranking on a stated subset (the default ``feeddrive design``).

With the default engines (``engines=None``) the reference (the compiled CyRK path) runs every
candidate, the effect diagnostics and the robustness study and decides the ranking; MuJoCo then
reruns a stated subset (:func:`confirmed_names`): the reference's top :data:`CONFIRM_TOP`, the
given program and the best of the paper's programs. For each, the engines' residual vibrations
are compared signal by signal (relative difference) and their kept signals by NRMSE, and
MuJoCo's order of the subset (its residuals scored against its own run of the given program,
with the reference's floors) is compared with the reference's. ``engines=("reference",
"mujoco")`` (``--engines reference,mujoco``) keeps the full two-engine ranking instead (every
candidate and the effect diagnostics on both).
"""

from __future__ import annotations

import math
from collections.abc import Hashable, Mapping, Sequence
from typing import Any

from feeddrive_mj.design.batch import Measured, Task, nrmse_kept
from feeddrive_mj.design.plan import Plan
from feeddrive_mj.design.ranking import order, score
from feeddrive_mj.design.servo import settle_order, tracking
from feeddrive_mj.design.settings import KEPT, RANKED

#: The engine that confirms (how many of the reference's best: ``Settings.confirm``).
CONFIRMING = "mujoco"


def confirmed_names(doc: Mapping[str, Any], top: int) -> list[str]:
    """The subset MuJoCo reruns: the deciding engine's top ``top``, the given program and the
    best of the paper's programs, in the deciding engine's order."""
    e = doc["deciding_engine"]
    ranking = doc["ranking"][e]
    names = set(ranking[:top])
    names |= {r["name"] for r in doc["candidates"] if r["given"]}
    paper = doc.get("against_paper", {}).get(e, {}).get("best_paper")
    if paper is not None:
        names.add(paper)
    if "settling" in doc:  # a servo drive: the top by settling time and the paper's fastest
        names |= set(doc["settling"]["order"][e][:top])
        fastest = doc["settling"]["against_paper"].get(e, {}).get("fastest_paper")
        if fastest is not None:
            names.add(fastest)
    return [n for n in ranking if n in names]


def confirm_tasks(plan: Plan, names: Sequence[str]) -> list[Task]:
    """MuJoCo's runs of the subset, on the ranking's numerics, signals kept."""
    by_name = {c.name: c for c in plan.candidates}
    return [
        Task(("confirm", name), plan.run_scenario(by_name[name]), CONFIRMING, keep=True)
        for name in names
    ]


def confirmation_section(
    plan: Plan,
    main: Mapping[Hashable, Measured],
    runs: Mapping[Hashable, Measured],
    doc: Mapping[str, Any],
    names: Sequence[str],
) -> dict[str, Any]:
    """design.json's ``confirmation``: per candidate of the subset, MuJoCo's residuals, their
    relative difference from the reference's, the NRMSE of the kept signals; MuJoCo's order."""
    e = doc["deciding_engine"]
    ranked = doc["ranked_signals"]
    floors = doc["floors"][e]
    given = next(r["name"] for r in doc["candidates"] if r["given"])
    given_mj = runs[("confirm", given)].residual
    rows, scores = {}, {}
    for name in names:
        mj, ref = runs[("confirm", name)], main[("rank", name, e)]
        scores[name] = score(mj.residual, given_mj, floors, ranked)
        rows[name] = {
            "reference_rank": doc["ranking"][e].index(name) + 1,
            "residual": mj.residual,
            "score": scores[name],
            "residual_difference": {
                n: abs(mj.residual[n] - ref.residual[n]) / ref.residual[n] for n in RANKED
            },
            "nrmse": {n: nrmse_kept(mj, ref, n) for n in KEPT},
        }
    mj_order = order(scores)
    settling = settling_confirmation(plan, runs, doc, names, rows)
    return {
        **settling,
        "engine": CONFIRMING,
        "ranked_by": e,
        "candidates": rows,
        "order": mj_order,
        "same_order": mj_order == list(names),
        "max_residual_difference": max(
            v for r in rows.values() for v in r["residual_difference"].values()
        ),
        "max_nrmse": max(
            (v for r in rows.values() for v in r["nrmse"].values() if v is not None), default=0.0
        ),
    }


def settling_confirmation(
    plan: Plan,
    runs: Mapping[Hashable, Measured],
    doc: Mapping[str, Any],
    names: Sequence[str],
    rows: dict[str, dict[str, Any]],
) -> dict[str, Any]:
    """A servo drive's part of the confirmation (empty without one): MuJoCo's tracking of each
    confirmed candidate (into ``rows``), the largest difference of the settling times from the
    reference's [time], and whether MuJoCo orders the subset by settling time as the reference
    does."""
    if "settling" not in doc:
        return {}
    e, tol = doc["deciding_engine"], doc["settling"]["tolerance"]
    ref = {r["name"]: r["engines"][e]["servo"] for r in doc["candidates"]}
    mine, worst = {}, 0.0
    travel = plan.travel[1] - plan.travel[0]
    for name in names:
        mine[name] = tracking(runs[("confirm", name)], plan.T, travel, tol)
        rows[name]["servo"] = mine[name]
        a, b = mine[name]["settling_time"], ref[name]["settling_time"]
        worst = max(worst, math.inf if (a is None) != (b is None) else abs((a or 0.0) - (b or 0.0)))
    reference_order = [n for n in doc["settling"]["order"][e] if n in names]
    mj_order = settle_order(mine)
    return {
        "settling_order": mj_order,
        "same_settling_order": mj_order == reference_order,
        "max_settling_difference": worst,
    }


def render(doc: Mapping[str, Any]) -> list[str]:
    """The report's section on the confirmation (empty without one)."""
    c = doc.get("confirmation")
    if not c:
        return []
    n, top = len(c["candidates"]), doc["settings"]["confirm"]
    lines = [
        "## MuJoCo confirms",
        "",
        f"The ranking, the effects and the robustness study are the reference's "
        f"({c['ranked_by']}, every candidate); MuJoCo reran {n} of them: the reference's top "
        f"{top}, the given program and the best of the paper's programs "
        "(`--engines reference,mujoco` ranks every candidate on both engines).",
        "",
        "| reference # | candidate | MuJoCo score | largest residual difference | NRMSE (max) |",
        "|---|---|---|---|---|",
    ]
    for name, r in c["candidates"].items():
        diff = max(r["residual_difference"].values())
        nr = max((v for v in r["nrmse"].values() if v is not None), default=0.0)
        lines.append(
            f"| {r['reference_rank']} | {name} | {r['score']:.3g} | {diff:.2e} | {nr:.2e} |"
        )
    agree = "the same order" if c["same_order"] else "a DIFFERENT order"
    lines += [
        "",
        f"MuJoCo puts the {n} in {agree} (its residuals scored against its own run of the "
        f"given program, with the reference's floors); residuals within "
        f"{c['max_residual_difference']:.2e} relative, NRMSE at most {c['max_nrmse']:.2e}.",
        "",
    ]
    if "same_settling_order" in c:
        same = "the same order" if c["same_settling_order"] else "a DIFFERENT order"
        lines += [
            f"By settling time MuJoCo puts them in {same}; its settling times differ from the "
            f"reference's by at most {c['max_settling_difference']:.3g} time units.",
            "",
        ]
    return lines
