"""Ranking the candidates by residual vibration after the stop, per engine.

The score of a candidate on one engine (docs/design.md, "The score")::

    score = geometric mean over the ranked signals j of  max(R_j, F_j) / R_j(given)

with ``R_j`` its residual vibration after the stop (peak ``|x_j - x_eq,j(s_end)|`` over the
window), ``F_j`` the floor friction sets in that signal on that engine
(:mod:`feeddrive_mj.design.effects`) and ``R_j(given)`` the scenario's own program's residual
vibration. The given program scores 1; 0.01 is a hundred times quieter, signal by signal on
average. A residual below the floor counts as the floor: what is left there is friction's
stop, and a candidate is not credited for the phase at which its own small remainder happens
to add to it (that would rank noise). Signals that friction sets even for the given program
are not ranked at all (:func:`feeddrive_mj.design.effects.set_by_effects`).

Also here: the program's peak jerk (:func:`peak_jerk`), the engines' agreement on the order
(:func:`agreement`) and the comparison with the best of the paper's programs
(:func:`against`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np

from feeddrive_mj.motion import MotionProgram


def score(
    residual: Mapping[str, float],
    given: Mapping[str, float],
    floors: Mapping[str, float],
    ranked: Sequence[str],
) -> float:
    """The candidate's score (module docstring) [-].

    Raises
    ------
    ValueError
        No ranked signal, or a ranked signal in which the given program leaves no residual
        vibration (nothing to normalise by).
    """
    if not ranked:
        raise ValueError("score: no signal to rank")
    logs = []
    for name in ranked:
        if not given[name] > 0.0:
            raise ValueError(f"score: the given program leaves no residual vibration in {name}")
        value = max(residual[name], floors.get(name, 0.0))
        if value <= 0.0:
            return 0.0
        logs.append(math.log(value / given[name]))
    return math.exp(math.fsum(logs) / len(logs))


def order(scores: Mapping[str, float]) -> list[str]:
    """Candidate names from the lowest score to the highest (equal scores by name)."""
    return sorted(scores, key=lambda name: (scores[name], name))


def agreement(a: Sequence[str], b: Sequence[str], top: int = 5) -> dict[str, object]:
    """How two engines' orders agree: the same ``top`` candidates in the same order, and
    Kendall's tau over all of them (``scipy.stats.kendalltau``)."""
    from scipy.stats import kendalltau

    if sorted(a) != sorted(b):
        raise ValueError("agreement: the two orders rank different candidates")
    pos_b = {name: i for i, name in enumerate(b)}
    tau = (
        kendalltau(np.arange(len(a)), [pos_b[name] for name in a]).statistic if len(a) > 1 else 1.0
    )
    return {
        "top": top,
        "same_top": list(a[:top]) == list(b[:top]),
        "first_difference": next(
            (i + 1 for i, (x, y) in enumerate(zip(a, b, strict=True)) if x != y), None
        ),
        "kendall_tau": float(tau),
    }


def against(
    best: Mapping[str, float], paper: Sequence[Mapping[str, float]], names: Sequence[str]
) -> dict[str, dict[str, float]]:
    """The best candidate against the best of the paper's programs, signal by signal: the
    paper's lowest residual vibration and how many times lower the best candidate's is."""
    out = {}
    for name in names:
        lowest = min(p[name] for p in paper)
        out[name] = {
            "paper_best": lowest,
            "best": best[name],
            "ratio": lowest / best[name] if best[name] > 0.0 else math.inf,
        }
    return out


def peak_jerk(program: MotionProgram) -> float:
    """Peak ``|jerk|`` over the move [length/time^3]; ``inf`` where the acceleration jumps (at a
    breakpoint, or from rest at the start), else the peak on the piece samples of
    :func:`feeddrive_mj.motion.sampling.facts`."""
    from feeddrive_mj.motion.sampling import facts

    f = facts(program)
    a_start = abs(program.pieces[0].at(program.pieces[0].t0)[2])
    if program.acceleration_jumps or a_start > 1e-9 * f["peak_acceleration"]:
        return math.inf
    return f["peak_jerk"]
