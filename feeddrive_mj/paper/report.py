"""The report of ``feeddrive reproduce``: its content (report.json), report.md, the README block.

:func:`build_report` assembles the content from the runs, the verdicts and the figures;
:func:`render_markdown` writes report.md from that content only (so report.md and report.json
never disagree); :func:`claims_table` is the claims as a table (the report's summary, and the
README's block that ``scripts/publish.py`` rewrites).
What each section means: docs/reproduce.md, "The report".
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from typing import Any

from feeddrive_mj import engines as engine_registry
from feeddrive_mj.analysis.metrics import AFTER_STOP_SHORT, agreement, peaks, tracking_error
from feeddrive_mj.analysis.modes import frequency_ranges
from feeddrive_mj.inputs.presets import PRESETS
from feeddrive_mj.paper.experiments import ASSUMPTION_R, ASSUMPTIONS, JUDGED
from feeddrive_mj.provenance import provenance
from feeddrive_mj.runs.modes import ModesResult
from feeddrive_mj.runs.result import RunResult

TITLE = "Cheng & Shiu's feed-drive model, reproduced: figures, claims, agreement"
#: Signals and windows of the per-scenario tables.
REPORT_SIGNALS = ("h1", "h3", "h5")
REPORT_WINDOWS = ("motion", "after_stop_10", "after_stop")
WINDOW_TEXT = {
    "motion": "during the motion [0, T]",
    "after_stop_10": f"just after the stop (T, T+{AFTER_STOP_SHORT:g}]",
    "after_stop": "after the stop (T, t_end]",
}

# --------------------------------------------------------------------------------------------
# report.json
# --------------------------------------------------------------------------------------------


def scenario_table(result: RunResult) -> dict[str, Any]:
    """The report's numbers for one preset: peaks per engine, agreement, tracking error."""
    sc = result.scenario
    pk = {e: peaks(r, sc) for e, r in result.responses.items()}
    entry: dict[str, Any] = {
        "paper": PRESETS[sc.name].figures if sc.name in PRESETS else "",
        "profile": sc.motion.profile,
        "T": sc.motion.T,
        "v_max": sc.program().v_max,
        "peak_fraction": sc.motion.peak_fraction,
        "t_end": sc.simulation.t_end,
        "peaks": {
            e: {s: {w: p[s][w] for w in REPORT_WINDOWS} for s in REPORT_SIGNALS}
            for e, p in pk.items()
        },
        "agreement": {},
    }
    sims = engine_registry.simulators(result.responses)
    for sim, against in engine_registry.comparison_pairs(result.responses):
        if sim in sims:  # each simulator against each reference and the first simulator
            ag = agreement(result.responses[sim], result.responses[against], sc)
            entry["agreement"][f"{sim} vs {against}"] = {s: ag[s] for s in REPORT_SIGNALS}
    if sims:
        entry["tracking_error"] = tracking_error(result.responses[sims[0]], sc)
    return entry


def build_report(
    results: Mapping[str, RunResult],
    claims: Sequence[Mapping[str, Any]],
    modes: Mapping[str, Any],
    sensitivity: Mapping[str, Any] | None,
    figures: Sequence[Mapping[str, Any]],
    frequency_map: Mapping[str, Any] | None = None,
) -> dict[str, Any]:
    """report.json's content.

    Parameters
    ----------
    results : RunResult by preset name (every engine)
    claims : :func:`feeddrive_mj.paper.claims.judge_engines` output
    modes : each engine's linear modes by position (``{engine: {"s_start": [...], ...}}``)
    sensitivity : the sensitivity study, or None if it was skipped
    figures : :func:`feeddrive_mj.paper.figures.write_figures` output
    frequency_map : :func:`frequency_map_entry` output, or None
    """
    first = next(iter(results.values())).scenario  # the presets share the paper's machine
    return {
        "title": TITLE,
        "claims": list(claims),
        "scenarios": {name: scenario_table(r) for name, r in results.items()},
        "linear_modes": dict(modes),
        "frequency_map": None if frequency_map is None else dict(frequency_map),
        "assumptions": {
            "varied": [
                {k: (list(v) if k == "values" else v) for k, v in a.items()} for a in ASSUMPTIONS
            ],
            "fixed": [ASSUMPTION_R],
        },
        "sensitivity": sensitivity,
        "figures": list(figures),
        "parameters": {
            "machine": first.to_dict()["machine"],
            "presets": {n: r.scenario.to_dict()["motion"] for n, r in results.items()},
            "simulation": {n: r.scenario.to_dict()["simulation"] for n, r in results.items()},
        },
        "provenance": provenance(),
    }


# --------------------------------------------------------------------------------------------
# The claims table
# --------------------------------------------------------------------------------------------


def claims_table(report: Mapping[str, Any]) -> str:
    """The claims as a markdown table (the README's block and the report's summary)."""
    ref, sim = engine_registry.judge(JUDGED), engine_registry.simulators(JUDGED)[0]
    lines = [
        "| # | Claim | Reference (corrected) | MuJoCo | Numbers (reference; MuJoCo) |",
        "|---|---|---|---|---|",
    ]
    for c in report["claims"]:
        h = c["holds"]
        s = c["summary"]

        def mark(e: str, h: Mapping[str, bool] = h) -> str:
            return "holds" if h[e] else "**does not hold**"

        nums = s[ref]
        if s[sim] != nums:
            nums += f"; {engine_registry.spec(sim).label}: {s[sim]}"
        lines.append(f"| {c['claim']} | {c['statement']} | {mark(ref)} | {mark(sim)} | {nums} |")
    return "\n".join(lines) + "\n"


# --------------------------------------------------------------------------------------------
# report.md
# --------------------------------------------------------------------------------------------


def _g(x: float | None, digits: int = 3) -> str:
    if x is None:
        return "n/a"
    if isinstance(x, float) and (math.isinf(x) or math.isnan(x)):
        return str(x)
    return f"{x:.{digits}g}"


def render_markdown(report: Mapping[str, Any]) -> str:
    """report.md from the report's content (:func:`build_report`)."""
    prov = report["provenance"]
    L: list[str] = [
        f"# {report['title']}",
        "",
        f"Generated by `feeddrive reproduce` on {prov['date']} at revision "
        f"`{prov['git_revision']}`. Every number below is also in `report.json`; the runs' "
        "CSV files are under `runs/`. How each claim is judged: docs/reproduce.md.",
        "",
    ]
    L += _md_claims(report["claims"], claims_table(report))
    L += _md_scenarios(report["scenarios"])
    L += _md_modes(report["linear_modes"])
    L += _md_frequency_map(report.get("frequency_map"))
    L += _md_assumptions(report["assumptions"], report["sensitivity"])
    L += ["## Figures", ""]
    for f in report["figures"]:
        png = next(x for x in f["files"] if x.endswith(".png"))
        L += [f"### {f['caption']}", "", f"![{f['caption']}](figures/{png})", ""]
    L += [
        "## Provenance",
        "",
        "```json",
        json.dumps({"parameters": report["parameters"], **report["provenance"]}, indent=2),
        "```",
        "",
    ]
    return "\n".join(L)


def _md_claims(claims: Sequence[Mapping[str, Any]], table: str) -> list[str]:
    L = ["## The paper's claims", "", table]
    for c in claims:
        L += [
            f"### Claim {c['claim']}",
            "",
            f"*{c['statement']}*",
            "",
            f"Criterion: {c['criterion']}.",
            "",
        ]
        for e, h in c["holds"].items():
            parts = ", ".join(f"{k}: {'yes' if v else 'no'}" for k, v in c["parts"][e].items())
            L.append(
                f"- {e}: **{'holds' if h else 'does not hold'}** ({c['summary'][e]}). {parts}."
            )
        L.append(
            f"- The engines {'agree' if c['engines_agree'] else '**disagree**'} on the verdict."
        )
        L.append("")
    return L


def _md_scenarios(scenarios: Mapping[str, Mapping[str, Any]]) -> list[str]:
    L = [
        "## Scenarios",
        "",
        "Peaks are the largest |x - x_eq| in each window (x_eq: the engine's static equilibrium "
        "at s_start during the motion, at s_end after it); NRMSE = RMS(x_MuJoCo - x_ref) / "
        "RMS(x_ref - x_ref(0)) over the whole run; peak error = |peak_MuJoCo - peak_ref| / "
        "peak_ref (docs/metrics.md).",
        "",
    ]
    for name, s in scenarios.items():
        L += [
            f"### {name}",
            "",
            f"{s['profile']}, T = {_g(s['T'])}, v_max = {_g(s['v_max'])}"
            + (f", r = {_g(s['peak_fraction'])}" if s["peak_fraction"] is not None else "")
            + f", observed to t_end = {_g(s['t_end'])}. Paper: {s['paper']}.",
            "",
        ]
        engines = list(s["peaks"])
        L.append("| signal | window | " + " | ".join(f"peak, {e}" for e in engines) + " |")
        L.append("|---|---|" + "---|" * len(engines))
        for sig in REPORT_SIGNALS:
            for w in REPORT_WINDOWS:
                vals = " | ".join(_g(s["peaks"][e][sig][w]["peak"]) for e in engines)
                L.append(f"| {sig} | {WINDOW_TEXT[w]} | {vals} |")
        L.append("")
        if s["agreement"]:
            L += _md_agreement(s)
    return L


def _md_agreement(s: Mapping[str, Any]) -> list[str]:
    pairs = list(s["agreement"])
    head = " | ".join(
        f"{p.replace('mujoco vs reference:', 'vs ')}: {m}"
        for p in pairs
        for m in ("NRMSE", "peak err. motion", "peak err. after stop")
    )
    L = [f"| signal | {head} |", "|---|" + "---|" * (3 * len(pairs))]
    for sig in REPORT_SIGNALS:
        cells = []
        for p in pairs:
            a = s["agreement"][p][sig]
            cells += [
                _g(a["nrmse"]),
                _g(a["peak_error"].get("motion")),
                _g(a["peak_error"].get("after_stop")),
            ]
        L.append(f"| {sig} | " + " | ".join(cells) + " |")
    te = s["tracking_error"]
    L += [
        "",
        f"MuJoCo's tracking error max |s - s_program| = {_g(te['max_abs'])} "
        f"({_g(te['max_over_L'])} L).",
        "",
    ]
    return L


def _md_modes(modes: Mapping[str, Mapping[str, Sequence[Mapping[str, float]]]]) -> list[str]:
    L = [
        "## Linearized natural frequencies and damping ratios",
        "",
        "Oscillatory modes of the linearization about the static equilibrium with the table "
        "held at s (frequencies in rad per time unit).",
        "",
    ]
    engines = list(modes)
    n = max(len(modes[e][p]) for e in engines for p in modes[e])
    L.append("| mode | " + " | ".join(f"{e} at {p}" for e in engines for p in modes[e]) + " |")
    L.append("|---|" + "---|" * sum(len(modes[e]) for e in engines))
    for k in range(n):
        cells = []
        for e in engines:
            for p in modes[e]:
                m = modes[e][p]
                cells.append(
                    f"w = {_g(m[k]['frequency'], 5)}, zeta = {_g(m[k]['damping_ratio'])}"
                    if k < len(m)
                    else ""
                )
        L.append(f"| {k + 1} | " + " | ".join(cells) + " |")
    L.append("")
    return L


def _md_assumptions(
    assumptions: Mapping[str, Sequence[Any]], sens: Mapping[str, Any] | None
) -> list[str]:
    L = ["## Assumptions the paper does not fix, and how the verdicts move", ""]
    for a in assumptions["varied"]:
        L.append(f"- {a['key']} = {a['default']:g}: {a['reason']}")
    for a in assumptions["fixed"]:
        L.append(f"- {a}")
    L.append("")
    if sens is None:
        return [*L, "The sensitivity study was skipped (`--no-sensitivity`).", ""]
    L += [f"One assumption at a time, every preset on the {sens['engine']} engine.", ""]
    L.append(
        "| claim | default | "
        + " | ".join(f"{v['key']} = {v['value']:g}" for v in sens["variations"])
        + " | verdict moves with | "
        "holds for some plausible value |"
    )
    L.append("|---|---|" + "---|" * len(sens["variations"]) + "---|---|")
    for k, pc in sens["per_claim"].items():
        cells = ["holds" if v["holds"][k] else "no" for v in sens["variations"]]
        L.append(
            f"| {k} | {'holds' if pc['default'] else 'no'} | "
            + " | ".join(cells)
            + f" | {', '.join(pc['moves_with']) or 'none of them'} | "
            f"{'yes' if pc['holds_for_some_plausible_value'] else 'no'} |"
        )
    L.append("")
    for v in sens["variations"]:
        L.append(f"- {v['key']} = {v['value']:g}:")
        L += [f"  - claim {k}: {line}" for k, line in v["summary"].items()]
    L.append("")
    return L


def frequency_map_entry(result: ModesResult, figure: str) -> dict[str, Any]:
    """report.json's frequency map: each mode's range along the travel, the agreement.

    ``result`` is :func:`feeddrive_mj.runs.modes.modes_map`'s; ``figure`` the map's PNG,
    relative to the report.
    """
    first = result.modes[result.engines[0]]
    return {
        "engines": result.engines,
        "positions": list(result.positions),
        "units": result.units.to_dict(),
        "modes": frequency_ranges(result.positions, first, result.units),
        "agreement": result.agreement(),
        "figure": figure,
    }


def _md_frequency_map(fmap: Mapping[str, Any] | None) -> list[str]:
    if fmap is None:
        return []
    unit = fmap["units"]["frequency"]
    pos = fmap["positions"]
    L = [
        "## Natural frequencies along the travel",
        "",
        f"Each mode's undamped natural frequency with the table held at {len(pos)} positions "
        f"from s = {pos[0]:g} to {pos[-1]:g} ({', '.join(fmap['engines'])}; `feeddrive modes`, "
        "docs/modes.md).",
        "",
        f"![frequency against position]({fmap['figure']})",
        "",
        f"| mode | label | lowest [{unit}] | at s | highest [{unit}] | at s | variation |",
        "|---|---|---|---|---|---|---|",
    ]
    for m in fmap["modes"]:
        L.append(
            f"| {m['mode']} | {m['label']} | {m['min']:.6g} | {m['s_of_min']:g} | "
            f"{m['max']:.6g} | {m['s_of_max']:g} | {100 * m['variation']:.3g} % |"
        )
    L.append("")
    for pair, d in fmap["agreement"].items():
        L.append(
            f"- {pair}: frequencies agree within {_g(d['frequency'], 2)} and damping ratios "
            f"within {_g(d['damping_ratio'], 2)} (relative), at every position."
        )
    L.append("")
    return L
