"""A design on a servo drive (``[drive] type = "servo"``): settling beside residual vibration.

With a servo drive the table is not held on its program: after the stop the closed loop
settles, and the question is twofold (docs/design.md, "A servo drive"):

- the residual vibration, scored as for the ideal drive (:mod:`.ranking`), and
- the settling time after the stop: how long until the following error ``|e| = |s_ref - s|``
  stays inside the band, the settle tolerance times the travel (``Settings.settle_tolerance``,
  by default :data:`feeddrive_mj.analysis.servo.SETTLE_TOLERANCE`, as in a run's summary);
  measured on the design's runs by :func:`feeddrive_mj.analysis.servo.settling_time`.

The candidates are ordered twice: by score and by settling time (ties, such as the candidates
already inside the band at the stop, by the peak ``|e|`` after the stop, then by name).

The modes the shapers tune to are the closed loop's oscillatory poles at s_end (the modal
provider :func:`feeddrive_mj.engines.reference_modes`); which of them the given program's
residual vibration is made of is fitted to its ranked signals after the stop
(:func:`feeddrive_mj.analysis.residual.modal_amplitudes`, every closed-loop pole, the real ones
as decays), since a servo run's outputs do not carry the drive's rates and the integral, the
state the ideal drive's modal projection needs.
"""

from __future__ import annotations

import math
from collections.abc import Hashable, Mapping, Sequence
from typing import Any

import numpy as np

from feeddrive_mj.analysis.servo import SETTLE_TOLERANCE, settling_time
from feeddrive_mj.design.batch import Measured
from feeddrive_mj.inputs.scenario import Scenario

#: Slowest closed-loop real pole: the window after the stop lasts at least this many of its
#: time constants (e^-3 = 5 % of the controller's transient left at the window's end), so that
#: the settling the ranking measures fits in it.
WINDOW_TIME_CONSTANTS = 3.0


def is_servo(scenario: Scenario) -> bool:
    """Whether the scenario has a servo drive."""
    return scenario.drive is not None


def closed_loop_poles(scenario: Scenario, s: float) -> np.ndarray:
    """Every closed-loop pole at rest on ``r = s`` with ``Im >= 0``, by ``|lambda|`` [1/time]."""
    from feeddrive_reference.servo import ServoModel

    poles = ServoModel(scenario).poles(float(s))
    keep = poles[poles.imag >= 0.0]
    return keep[np.argsort(np.abs(keep), kind="stable")]


def modes_at(scenario: Scenario, s: float) -> list[dict[str, float]]:
    """The closed loop's oscillatory modes at ``s`` from the modal provider (mode N = entry
    N - 1: what a shaper's ``mode = N`` resolves to): ``mode``, ``frequency``,
    ``damping_ratio``."""
    from feeddrive_mj.engines import reference_modes

    return [
        {"mode": k + 1, "frequency": float(m["frequency"]), "damping_ratio": m["damping_ratio"]}
        for k, m in enumerate(reference_modes(scenario, s))
    ]


def slowest_time_constant(scenario: Scenario, s: float) -> float:
    """``1 / |Re lambda|`` of the slowest real closed-loop pole at ``s`` (0 without one) [time]."""
    poles = closed_loop_poles(scenario, s)
    real = [-p.real for p in poles if p.imag == 0.0 and p.real < 0.0]
    return 1.0 / min(real) if real else 0.0


def fastest_period(scenario: Scenario) -> float:
    """The drive's shortest time scale (:func:`feeddrive_mj.inputs.scenario.drive_time_scale`:
    its axial mode's period on the servo presets) [time]."""
    from feeddrive_mj.inputs.scenario import drive_time_scale

    return drive_time_scale(scenario)[0]


def check_machines(scenario: Scenario, machines: Sequence[tuple[str, Mapping[str, float]]]) -> None:
    """Refuse the design before its first run if the closed loop is unstable on the given
    machine or on any machine of the robustness study (one line naming the ``drive.*`` key,
    the condition and the pole; :func:`feeddrive_mj.engines.stability.check_stability`)."""
    from feeddrive_mj.checks import ScenarioError
    from feeddrive_mj.design.candidates import replace_sections
    from feeddrive_mj.engines.stability import check_stability

    for label, machine in machines:
        sc = replace_sections(scenario, machine=dict(machine)) if machine else scenario
        try:
            check_stability(sc)
        except ScenarioError as exc:
            if not machine:
                raise
            raise ScenarioError(
                f"{exc} (design: robustness machine {label}; --no-robustness skips it)"
            ) from None


def fitted_shares(
    scenario: Scenario, own: Measured, T: float, ranked: Sequence[str]
) -> list[dict[str, Any]]:
    """The closed loop's oscillatory modes at s_end, each with its share of each ranked
    signal's residual vibration (module docstring): the amplitudes fitted after the stop to
    every pole, each signal's oscillatory amplitudes normalised to sum 1."""
    from feeddrive_mj.analysis.residual import modal_amplitudes

    s_end = scenario.motion.s_end
    modes = modes_at(scenario, s_end)
    poles = closed_loop_poles(scenario, s_end)
    fit = [{"frequency": abs(p), "damping_ratio": -p.real / abs(p)} for p in poles]
    oscillatory = [k for k, p in enumerate(poles) if p.imag > 0.0]
    if own.t is None or own.signals is None:
        raise ValueError("fitted_shares: the run must keep its signals")
    after = own.t >= own.t_state
    t = own.t[after] - T
    for m in modes:
        m["share"] = {}
    for name in ranked:
        x = own.signals[name][after] - own.equilibrium_end[name]
        amps, _ = modal_amplitudes(t, x, fit)
        osc = [float(amps[k]) for k in oscillatory]
        total = math.fsum(osc)
        for m in modes:  # the provider's modes are the fitted poles' oscillatory ones
            k = min(range(len(osc)), key=lambda i: abs(abs(poles[oscillatory[i]]) - m["frequency"]))
            m["share"][name] = osc[k] / total if total > 0.0 else 0.0
    return modes


def dominant(modes: Sequence[Mapping[str, Any]], ranked: Sequence[str], n: int = 2) -> list[dict]:
    """The ``n`` modes with the largest summed share, largest first (ties by mode number)."""
    weight = [math.fsum(m["share"][name] for name in ranked) for m in modes]
    top = sorted(range(len(modes)), key=lambda k: (-weight[k], k))[:n]
    return [
        {
            "number": modes[k]["mode"],
            "frequency": modes[k]["frequency"],
            "damping_ratio": modes[k]["damping_ratio"],
        }
        for k in top
    ]


# --------------------------------------------------------------------------------------------
# Settling
# --------------------------------------------------------------------------------------------


def tracking(m: Measured, T: float, travel: float, tolerance: float) -> dict[str, Any]:
    """One run's tracking after a stop at ``T`` of a move over ``travel``: the settling time at
    the tolerance (None: not settled within the window), the following error, the motor
    force."""
    if m.servo is None:
        raise ValueError("tracking: not a servo run")
    ts = settling_time(m.servo.t, m.servo.e, T, tolerance * abs(travel))
    return {
        "settling_time": ts,
        "settled": ts is not None,
        "following_error": {
            "motion_peak": m.servo.motion_peak,
            "at_stop": m.servo.at_stop,
            "after_stop_peak": float(np.max(np.abs(m.servo.e))) if m.servo.e.size else 0.0,
        },
        "motor_force_peak": m.servo.motor_peak,
    }


def settle_order(rows: Mapping[str, Mapping[str, Any]]) -> list[str]:
    """Names by settling time (not settled last), then peak ``|e|`` after the stop, then name."""

    def key(name: str) -> tuple[float, float, str]:
        r = rows[name]
        ts = r["settling_time"]
        return (math.inf if ts is None else ts, r["following_error"]["after_stop_peak"], name)

    return sorted(rows, key=key)


def settling_section(
    plan: Any, runs: Mapping[Hashable, Measured], doc: dict[str, Any], tolerance: float
) -> dict[str, Any]:
    """Every candidate's tracking per engine (into its row of ``doc["candidates"]``, with its
    ``settling_rank``) and design.json's ``settling``: the order per engine and the fastest
    against the fastest of the paper's programs."""
    out: dict[str, Any] = {"tolerance": tolerance, "order": {}, "against_paper": {}}
    for e in plan.engines:
        rows = {}
        travel = plan.travel[1] - plan.travel[0]
        for c in plan.candidates:
            rows[c.name] = tracking(runs[("rank", c.name, e)], plan.T, travel, tolerance)
        order = settle_order(rows)
        out["order"][e] = order
        for row in doc["candidates"]:
            row["engines"][e]["servo"] = rows[row["name"]]
            row["engines"][e]["settling_rank"] = order.index(row["name"]) + 1
        paper = [r["name"] for r in doc["candidates"] if r["paper"]]
        if paper:
            best_paper = next(n for n in order if n in paper)
            out["against_paper"][e] = {
                "fastest": order[0],
                "fastest_paper": best_paper,
                "settling_time": rows[order[0]]["settling_time"],
                "settling_time_paper": rows[best_paper]["settling_time"],
                "after_stop_peak": rows[order[0]]["following_error"]["after_stop_peak"],
                "after_stop_peak_paper": rows[best_paper]["following_error"]["after_stop_peak"],
            }
    from feeddrive_mj import engines as registry

    pairs = registry.comparison_pairs(plan.engines)
    if pairs:  # two engines rank: their settling orders compared as their scores' are
        from feeddrive_mj.design.ranking import agreement

        sim, ref = pairs[0]
        out["agreement"] = {
            "engines": [sim, ref],
            **agreement(out["order"][sim], out["order"][ref], top=5),
        }
    mo = plan.scenario.motion
    out["band"] = tolerance * abs(mo.s_end - mo.s_start)
    out["settled_at_stop"] = {
        e: sum(1 for r in doc["candidates"] if r["engines"][e]["servo"]["settling_time"] == 0.0)
        for e in plan.engines
    }
    return out


def default_tolerance(settings: Any) -> float:
    """The settings' settle tolerance, or the run summary's default."""
    tol = getattr(settings, "settle_tolerance", None)
    return SETTLE_TOLERANCE if tol is None else float(tol)


# --------------------------------------------------------------------------------------------
# The report
# --------------------------------------------------------------------------------------------


def _time(ts: float | None) -> str:
    return "not settled" if ts is None else f"{ts:.3g}"


def settling_column(doc: Mapping[str, Any], row: Mapping[str, Any], e: str) -> list[str]:
    """The ranking table's settling-time cell (nothing without a servo drive)."""
    if "settling" not in doc:
        return []
    en = row["engines"][e]
    return [f"{_time(en['servo']['settling_time'])} (#{en['settling_rank']})"]


def render(doc: Mapping[str, Any]) -> list[str]:
    """design.md's ranking by settling time (empty without a servo drive)."""
    st = doc.get("settling")
    if not st:
        return []
    e = doc["deciding_engine"]
    by_name = {r["name"]: r for r in doc["candidates"]}
    rows = []
    for i, name in enumerate(st["order"][e], start=1):
        r = by_name[name]
        en = r["engines"][e]
        sv, fe = en["servo"], en["servo"]["following_error"]
        label = name + (" (paper)" if r["paper"] else "") + (" (given)" if r["given"] else "")
        rows.append(
            [
                str(i),
                label,
                _time(sv["settling_time"]),
                f"{fe['at_stop']:.3e}",
                f"{fe['after_stop_peak']:.3e}",
                f"{fe['motion_peak']:.3e}",
                f"{sv['motor_force_peak']:.3e}",
                f"{en['score']:.3e} (#{en['rank']})",
            ]
        )
    e_abs = "\\|e\\|"  # a pipe escaped inside a Markdown table
    header = ["#", "candidate", "settling time", f"{e_abs} at stop", f"peak {e_abs} after"]
    header += [f"peak {e_abs} during"]
    header += ["peak F_m", "residual score (#)"]
    lines = [
        "## Ranking by settling time",
        "",
        f"A servo drive: the time after the stop until the following error |e| = |s_ref - s| "
        f"stays below {st['tolerance']:g} of the travel ({st['band']:.3g}), on "
        f"{e}; ties (already inside the band at the stop) by the peak |e| after the stop. "
        f"{st['settled_at_stop'][e]} of {len(rows)} candidates are inside the band at the stop "
        "(settling time 0). `--settle-tolerance X` sets the band.",
        "",
        "| " + " | ".join(header) + " |",
        "|" + "---|" * len(header),
        *("| " + " | ".join(r) + " |" for r in rows),
        "",
    ]
    g = st.get("agreement")
    if g:
        lines += [
            f"By settling time the engines {'agree' if g['same_top'] else 'do NOT agree'} on the "
            f"top {g['top']}; Kendall's tau over all {len(rows)}: {g['kendall_tau']:.3f}.",
            "",
        ]
    a = st["against_paper"].get(e)
    if a:
        lines += [
            f"Fastest: **{a['fastest']}** (settling time {_time(a['settling_time'])}, peak |e| "
            f"after the stop {a['after_stop_peak']:.3e}); the fastest of the paper's programs: "
            f"{a['fastest_paper']} ({_time(a['settling_time_paper'])}, "
            f"{a['after_stop_peak_paper']:.3e}).",
            "",
        ]
    return lines
