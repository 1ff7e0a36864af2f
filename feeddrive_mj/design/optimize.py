"""``--optimize``: tune the best fixed candidate's parameters with ``scipy.optimize``.

The parametric program (:func:`parametrize`) is the best candidate of the deciding engine with
its own parameters free (the best with a base of :data:`~.candidates.BASES`, where the given
program, of a kind of its own, ranks first):

- a shaped program: each shaper's frequency (as ``log(omega / omega_0)``, within -20 % .. +25 %)
  and damping ratio (0 .. 0.3), the base shortened again for every trial so that the move still
  takes T_move;
- an unshaped S-curve: its acceleration-phase time ``T_a / T`` (0.02 .. 0.5) and jerk time
  ``t_j / T_a`` (0.01 .. 0.5), the limits following from the times;
- any other unshaped program: the program with a two-mode shaper, tuned as above.

The objective is the design's score (:func:`feeddrive_mj.design.ranking.score`) on the
robustness engine, or with a band b > 0 its largest value on the machines off by -b, 0 and +b
(floors measured on each), minimized by Nelder-Mead (``scipy.optimize.minimize``, bounded)
within the settings' number of evaluations. The tuned program is then run on every engine;
the gain is the best fixed candidate's score over the tuned one's.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from feeddrive_mj.design.batch import Task, difference_peak, run_tasks
from feeddrive_mj.design.candidates import (
    BASES,
    Candidate,
    exact_end,
    motion_for,
    s_curve_limits,
    shaper_tables,
)
from feeddrive_mj.design.effects import FRICTION, stages
from feeddrive_mj.design.plan import Plan
from feeddrive_mj.design.ranking import score
from feeddrive_mj.design.robustness import scaled_stiffness
from feeddrive_mj.runs.executor import ExecutorLike

#: Bounds of the parameters (module docstring).
FREQUENCY_RANGE = (0.8, 1.25)
DAMPING_RANGE = (0.0, 0.3)
PHASE_RANGE = (0.02, 0.5)
JERK_RANGE = (0.01, 0.5)


@dataclass(frozen=True)
class Parametric:
    """A program family with free parameters ``x`` (``make(x)`` builds the candidate)."""

    names: tuple[str, ...]
    x0: np.ndarray
    bounds: tuple[tuple[float, float], ...]
    steps: np.ndarray
    make: Callable[[np.ndarray], Candidate]


def parametrize(candidate: Candidate, plan: Plan) -> Parametric:
    """The parametric program of a candidate (module docstring)."""
    if candidate.shaper == "none" and candidate.base in ("s-curve", "s-curve-tuned"):
        return _s_curve(candidate, plan)
    tables = candidate.motion.get("shaper") or shaper_tables("2-mode", plan.modes)
    return _shaped(candidate, plan, tables)


def _shaped(candidate: Candidate, plan: Plan, tables: Sequence[Mapping[str, Any]]) -> Parametric:
    s0, s1 = plan.travel
    w0 = [float(t["frequency"]) for t in tables]
    names, x0, bounds, steps = [], [], [], []
    lo, hi = (math.log(v) for v in FREQUENCY_RANGE)
    for i, t in enumerate(tables):
        z = float(t.get("damping_ratio", 0.0))
        names += [f"log(omega_{i + 1} / omega_{i + 1},0)", f"zeta_{i + 1}"]
        x0 += [0.0, z]
        bounds += [(lo, hi), DAMPING_RANGE]
        steps += [0.03, 0.01 if z + 0.01 <= DAMPING_RANGE[1] else -0.01]

    def make(x: np.ndarray) -> Candidate:
        new = [
            {**t, "frequency": w0[i] * math.exp(x[2 * i]), "damping_ratio": float(x[2 * i + 1])}
            for i, t in enumerate(tables)
        ]
        motion = motion_for(candidate.base, s0, s1, plan.T, plan.modes, new)
        if motion is None:
            raise ValueError("optimize: the base cannot take the shortened time")
        return Candidate(
            f"{candidate.name} (tuned)",
            candidate.base,
            candidate.shaper,
            motion,
            description=f"{candidate.description}; shapers tuned",
        )

    return Parametric(tuple(names), np.array(x0), tuple(bounds), np.array(steps), make)


def _s_curve(candidate: Candidate, plan: Plan) -> Parametric:
    s0, s1 = plan.travel
    D = abs(s1 - s0)
    m = candidate.motion
    t_j = m["a_max"] / m["j_max"]
    T_a = m["v_max"] / m["a_max"] + t_j
    x0 = np.array([T_a / plan.T, t_j / T_a])

    def make(x: np.ndarray) -> Candidate:
        T_a = float(x[0]) * plan.T
        keys = s_curve_limits(D, plan.T, float(x[1]) * T_a, T_a)
        if keys is None:
            raise ValueError("optimize: S-curve times out of range")
        motion = exact_end({"profile": keys.pop("profile"), "s_start": s0, "s_end": s1, **keys},
                           plan.T)  # fmt: skip
        return Candidate(
            f"{candidate.name} (tuned)",
            candidate.base,
            "none",
            motion,
            description=f"{candidate.description}; times tuned",
        )

    return Parametric(
        ("T_a / T", "t_j / T_a"), x0, (PHASE_RANGE, JERK_RANGE), np.array([0.03, 0.05]), make
    )


def _floors(plan: Plan, doc: Mapping[str, Any], errors: Sequence[float], workers: ExecutorLike):
    """Floors of the robustness engine at each band error (friction-off probe runs)."""
    e = plan.robust_engine
    out = {0.0: doc["floors"][e]}
    friction = [st for st in stages(plan.scenario) if st[0] == FRICTION]
    given = plan.given()
    others = [err for err in errors if err != 0.0]
    if not friction or not others:
        return {err: out.get(err, {n: 0.0 for n in doc["floors"][e]}) for err in errors}
    tasks = []
    for err in others:
        machine = scaled_stiffness(plan.scenario, err)
        tasks.append(Task(("on", err), plan.run_scenario(given, machine=machine), e, True))
        off = {**machine, **friction[0][1]["machine"]}
        tasks.append(Task(("off", err), plan.run_scenario(given, machine=off), e, True))
    runs = run_tasks(tasks, workers)
    for err in others:
        out[err] = {
            n: difference_peak(runs[("on", err)], runs[("off", err)], n, plan.T)
            for n in doc["floors"][e]
        }
    return out


def _objective(plan, doc, errors, floors, workers) -> Callable[[Candidate], tuple[float, dict]]:
    e = plan.robust_engine
    given, ranked = doc["given_residual"][e], doc["ranked_signals"]

    def evaluate(c: Candidate) -> tuple[float, dict]:
        tasks = []
        for err in errors:
            extra = {"machine": scaled_stiffness(plan.scenario, err)} if err else {}
            tasks.append(Task(err, plan.run_scenario(c, **extra), e))
        runs = run_tasks(tasks, workers)
        scores = {err: score(runs[err].residual, given, floors[err], ranked) for err in errors}
        return max(scores.values()), scores

    return evaluate


def optimize_best(plan: Plan, doc: Mapping[str, Any], workers: ExecutorLike = None) -> dict:
    """Tune the best fixed candidate (module docstring); the section of design.json."""
    from scipy.optimize import minimize

    e_rob = plan.robust_engine
    by_name = {c.name: c for c in plan.candidates}
    # the best fixed candidate that has a base to rebuild (not a given program of its own kind)
    start = next(by_name[n] for n in doc["ranking"][e_rob] if by_name[n].base in BASES)
    param = parametrize(start, plan)
    b = plan.settings.optimize_band
    errors = (0.0,) if b == 0.0 else (-b, 0.0, b)
    evaluate = _objective(plan, doc, errors, _floors(plan, doc, errors, workers), workers)
    history: list[float] = []

    def fun(x: np.ndarray) -> float:
        value = evaluate(param.make(x))[0]
        history.append(value)
        return value

    fixed = {
        en: next(r for r in doc["candidates"] if r["name"] == start.name)["engines"][en]
        for en in plan.engines
    }
    f_fixed = evaluate(start)[0] if b else fixed[e_rob]["score"]
    simplex = np.vstack(
        [param.x0]
        + [param.x0 + np.eye(len(param.x0))[i] * param.steps[i] for i in range(len(param.x0))]
    )
    res = minimize(
        fun,
        param.x0,
        method="Nelder-Mead",
        bounds=param.bounds,
        options={
            "maxfev": plan.settings.optimize_evaluations,
            "initial_simplex": simplex,
            "xatol": 1e-4,
            "fatol": 0.0,
        },
    )
    tuned = param.make(res.x)
    runs = run_tasks([Task(en, plan.run_scenario(tuned), en) for en in plan.engines], workers)
    engines = {}
    for en in plan.engines:
        s_tuned = score(
            runs[en].residual, doc["given_residual"][en], doc["floors"][en], doc["ranked_signals"]
        )
        engines[en] = {
            "score": s_tuned,
            "residual": runs[en].residual,
            "gain": fixed[en]["score"] / s_tuned if s_tuned > 0 else math.inf,
        }
    return {
        "start": start.name,
        "parameters": list(param.names),
        "x0": [float(v) for v in param.x0],
        "x": [float(v) for v in res.x],
        "band": b,
        "evaluations": int(res.nfev),
        "objective_fixed": f_fixed,
        "objective_start": history[0],
        "objective": float(res.fun),
        "objective_gain": f_fixed / float(res.fun) if res.fun > 0 else math.inf,
        "history": history,
        "motion": tuned.motion,
        "name": tuned.name,
        "engines": engines,
    }
