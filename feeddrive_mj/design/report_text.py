"""design.md: the design report as Markdown, from the content of design.json alone."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from feeddrive_mj import engines as engine_registry
from feeddrive_mj.design import confirm, servo
from feeddrive_mj.design.effects import EFFECT_SHARE, FRICTION


def _e(x: float | None, digits: int = 2) -> str:
    return "-" if x is None else f"{x:.{digits}e}"


def _g(x: float | None, digits: int = 3) -> str:
    return "-" if x is None else f"{x:.{digits}g}"


def _table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> list[str]:
    out = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    out += ["| " + " | ".join(r) + " |" for r in rows]
    return out + [""]


def _engine_label(e: str) -> str:
    return engine_registry.spec(e).label


def render_markdown(doc: Mapping[str, Any]) -> str:
    """The report (docs/design.md explains the method)."""
    parts = [
        _head(doc),
        _modes(doc),
        _effects(doc),
        _ranking(doc),
        servo.render(doc),
        confirm.render(doc),
        _against(doc),
        _best_effects(doc),
    ]
    if "robustness" in doc:
        parts.append(_robustness(doc))
    if doc.get("textbook", {}).get("shapers"):
        parts.append(_textbook(doc))
    if doc.get("optimization"):
        parts.append(_optimization(doc))
    parts.append(_files(doc))
    return "\n".join(line for part in parts for line in part)


def _head(doc: Mapping[str, Any]) -> list[str]:
    num = doc["numerics"]
    s0, s1 = doc["travel"]
    engines = ", ".join(_engine_label(e) for e in doc["engines"])
    return [
        f"# Design: {doc['scenario']}",
        "",
        f"Which program of the travel s = {s0:g} -> {s1:g} in T_move = {doc['T_move']:g} "
        "leaves the machine quietest after the stop, and how robust it is "
        "(method: docs/design.md).",
        "",
        f"- engines: {engines}; robustness on {_engine_label(doc['deciding_engine'])}",
        f"- {len(doc['candidates'])} candidates, each ending at T_move",
        f"- residual vibration: peak |x - x_eq(s_end)| over T < t <= T + "
        f"{num['window_after_stop']:g}",
        f"- numerics: output step {num['output_step']:g}, MuJoCo RK4 step "
        f"{num['mujoco_timestep']:g}, reference rtol {num['reference_rtol']:g}",
        f"- revision {doc['provenance']['git_revision']}, {doc['provenance']['date']}",
        "",
    ]


def _modes(doc: Mapping[str, Any]) -> list[str]:
    ranked = doc["ranked_signals"]
    rows = []
    for m in doc["modes_at_end"]:
        rows.append(
            [str(m["mode"]), _g(m["frequency"], 5), _g(m["damping_ratio"], 3)]
            + [f"{100 * m['share'][n]:.1f} %" for n in ranked]
        )
    dom = ", ".join(
        f"mode {m['number']} ({m['frequency']:.4g} rad/time)" for m in doc["dominant_modes"]
    )
    how = "from the state at the stop in the modal basis"
    if "settling" in doc:  # a servo drive
        how = (
            "the closed loop's oscillatory modes at rest on s_end, their amplitudes fitted "
            "after the stop to every closed-loop pole (the real ones as decays)"
        )
    return [
        "## The modes at s_end and what the given program leaves in them",
        "",
        "Share of each mode in the residual vibration of the given program's own part (every "
        f"effect off), {how}:",
        "",
        *_table(["mode", "frequency [rad/time]", "damping ratio", *ranked], rows),
        f"Dominant modes (the shapers are tuned to them): {dom}.",
        "",
    ]


def _effects(doc: Mapping[str, Any]) -> list[str]:
    lines = [
        "## What the program cannot move",
        "",
        "The given program's residual vibration by cause (runs with the effect switched off, "
        "differences after the stop):",
        "",
    ]
    for e, parts in doc["effects"].items():
        causes = [k for k in next(iter(parts.values())) if k not in ("total", "program")]
        rows = [
            [n, _e(row["total"])] + [_e(row[c]) for c in causes] + [_e(row["program"])]
            for n, row in parts.items()
        ]
        lines += [f"{_engine_label(e)}:", ""]
        lines += _table(["signal", "total", *causes, "the program's own"], rows)
    for n in doc["not_ranked"]:
        row = doc["effects"][doc["deciding_engine"]][n]
        lines.append(
            f"- **{n} is not ranked**: friction alone leaves {_e(row[FRICTION])} of the given "
            f"program's {_e(row['total'])} (at least {EFFECT_SHARE:.0%} is the rule); its own "
            f"part, with mu = 0, is {_e(row['program'])}. Friction steps on at the start and "
            "off at the stop whatever the program; a program reaches this signal only through "
            f"the normal load N(t) that friction is proportional to. {_spread(doc, n)}"
        )
    lines += ["", f"Ranked signals: {', '.join(doc['ranked_signals'])}.", ""]
    return lines


def _spread(doc: Mapping[str, Any], name: str) -> str:
    """How little a signal moves over the candidates (deciding engine)."""
    e = doc["deciding_engine"]
    vals = sorted((r["engines"][e]["residual"][name], r["name"]) for r in doc["candidates"])
    median = vals[len(vals) // 2][0]
    near = sum(1 for v, _ in vals if abs(v - median) <= 0.1 * median)
    return (
        f"Over the {len(vals)} candidates: median {_e(median)}, {near} within 10 % of it; "
        f"lowest {_e(vals[0][0])} ({vals[0][1]}), highest {_e(vals[-1][0])} ({vals[-1][1]})."
    )


def _ranking(doc: Mapping[str, Any]) -> list[str]:
    e = doc["deciding_engine"]
    ranked = doc["ranked_signals"]
    by_name = {r["name"]: r for r in doc["candidates"]}
    others = [x for x in doc["engines"] if x != e]
    header = ["#", "candidate", f"score ({_engine_label(e)})"]
    header += [f"score ({_engine_label(x)})" for x in others]
    header += [f"{n} after" for n in doc["not_ranked"] or []]
    header += [f"{n} after" for n in ranked]
    header += ["h1 during", "theta_M during", "peak thrust", "peak jerk"]
    header += ["settling time (#)"] if "settling" in doc else []
    if others:
        header.append("NRMSE (max)")
    rows = []
    for i, name in enumerate(doc["ranking"][e], start=1):
        r = by_name[name]
        en = r["engines"][e]
        label = name + (" (paper)" if r["paper"] else "") + (" (given)" if r["given"] else "")
        row = [str(i), label, _e(en["score"])]
        row += [f"{_e(r['engines'][x]['score'])} (#{r['engines'][x]['rank']})" for x in others]
        row += [_e(en["residual"][n]) for n in (*doc["not_ranked"], *ranked)]
        row += [_e(en["during"]["h1"]), _e(en["during"]["theta_M"]), _e(en["peak_thrust"])]
        row.append("unbounded" if r["peak_jerk"] is None else _e(r["peak_jerk"]))
        row += servo.settling_column(doc, r, e)
        if others:
            vals = [v for v in r["agreement"]["nrmse"].values() if v is not None]
            row.append(_e(max(vals)) if vals else "-")
        rows.append(row)
    lines = ["## Ranking", ""] + _table(header, rows)
    if "agreement" in doc:
        a = doc["agreement"]
        lines.append(
            f"The engines {'agree' if a['same_top'] else 'do NOT agree'} on the top "
            f"{a['top']} (same candidates, same order); Kendall's tau over all "
            f"{len(doc['candidates'])}: {a['kendall_tau']:.3f}"
            + (
                ""
                if a["first_difference"] is None
                else f"; the orders first differ at place {a['first_difference']}"
            )
            + "."
        )
        lines.append("")
    return lines


def _against(doc: Mapping[str, Any]) -> list[str]:
    lines = ["## The best candidate against the best of the paper's programs", ""]
    if "against_paper" not in doc:
        return lines + ["None of the paper's programs is among the candidates.", ""]
    for e, a in doc["against_paper"].items():
        rows = [
            [
                n,
                _e(v["paper_best"]),
                _e(v["best"]),
                f"{v['ratio']:.3g}x" + (" (not ranked)" if n in doc["not_ranked"] else ""),
            ]
            for n, v in a["signals"].items()
        ]
        lines += [
            f"{_engine_label(e)}: best **{a['best']}**; best of the paper's programs by score "
            f"{a['best_paper']} (per signal: the lowest of the paper's programs).",
            "",
        ]
        lines += _table(["signal", "paper's lowest", "best", "lower by"], rows)
    return lines


def _best_effects(doc: Mapping[str, Any]) -> list[str]:
    lines = ["## As low as the physics allows: the best candidates by cause", ""]
    floors = doc["floors"]
    for name, per in doc["best_effects"].items():
        for e, parts in per.items():
            rows = []
            for n, row in parts.items():
                causes = [k for k in row if k not in ("total", "program")]
                at_floor = row["total"] <= 1.05 * floors[e].get(n, 0.0)
                rows.append(
                    [
                        n,
                        _e(row["total"]),
                        *(_e(row[c]) for c in causes),
                        _e(row["program"]),
                        _e(floors[e].get(n)),
                        "yes" if at_floor else "no",
                    ]
                )
            causes = [k for k in next(iter(parts.values())) if k not in ("total", "program")]
            lines += [f"{name}, {_engine_label(e)}:", ""]
            lines += _table(
                [
                    "signal",
                    "total",
                    *causes,
                    "the program's own",
                    "friction floor (given)",
                    "at the floor",
                ],
                rows,
            )
    lines += [
        "Where a signal is at the floor, what is left is friction's stop (and start) on the "
        "machine, measured with mu = 0; the program's own part is below it.",
        "",
    ]
    return lines


def _robustness(doc: Mapping[str, Any]) -> list[str]:
    rob = doc["robustness"]
    e = rob["engine"]
    conds = rob["conditions"]
    by_name = {r["name"]: r for r in doc["candidates"]}
    header = ["candidate", "nominal", *(c["label"] for c in conds), "worst / nominal"]
    rows = []
    for name in doc["ranking"][e]:
        nominal = by_name[name]["engines"][e]["score"]
        vals = [rob["candidates"].get(name, {}).get(c["key"], {}).get("score") for c in conds]
        worst = max([v for v in vals if v is not None] + [nominal])
        rows.append([name, _e(nominal), *(_e(v) for v in vals), f"{worst / nominal:.3g}"])
    return [
        "## Robustness",
        "",
        f"Scores on {_engine_label(e)} with every stiffness scaled by (1 + e)^2 (frequencies "
        "off by e, the programs tuned to the nominal machine) and with the move ending "
        "earlier on the travel (same move time). Each is normalised by the given program on "
        "the same machine and move (so that a stiffer machine's smaller deflections do not "
        "count as robustness), with the floors measured there; the given program scores 1 "
        "there. Figures: figures/robustness.png, figures/robustness-end.png."
        + "".join(
            f" {c['label']}: normalised by the given program's nominal residual vibration (a "
            "program read from a table of samples cannot be moved to another end)."
            for c in conds
            if c["normalised_by"] != "given"
        ),
        "",
        *_table(header, rows),
    ]


def _textbook(doc: Mapping[str, Any]) -> list[str]:
    tb = doc["textbook"]
    lines = [
        "## ZV, ZVD and EI against the textbook",
        "",
        f"Each shaper on {tb['base']}, tuned to mode {tb['mode']}, against the same base "
        "shortened by the shaper's delay and unshaped, on machines off by e. `modal`: the "
        "ratio of that mode's residual amplitudes (state at the stop in the modal basis); "
        "`textbook`: the residual-vibration formula at the mistuned mode's frequency and "
        "damping ratio; signal columns: ratios of the residual peaks. Figure: "
        "figures/textbook.png.",
        "",
    ]
    for shaper, entry in tb["shapers"].items():
        names = list(entry["rows"][0]["signals"])
        rows = [
            [
                f"{100 * r['frequency_error']:+.0f} %",
                f"{r['textbook']:.4f}",
                f"{r['modal']:.4f}",
                *(
                    f"{r['signals'][n]['ratio']:.3f}"
                    + ("*" if r["signals"][n]["dominated"] else "")
                    for n in names
                ),
            ]
            for r in entry["rows"]
        ]
        summ = entry["summary"]
        lines += [f"**{shaper}** ({entry['shaped']} against {entry['base']}):", ""]
        lines += _table(["e", "textbook", "modal", *names], rows)
        dominated = ", ".join(
            f"{n} {_g(v['max_difference'])}"
            for n, v in summ["signals"].items()
            if v["max_difference"] is not None
        )
        lines.append(
            f"Largest |modal - textbook|: {summ['max_modal_difference']:.4f}. A * marks where "
            "the mode has at least 90 % of the signal in both runs; largest |ratio - textbook| "
            f"there: {dominated or 'none (no signal is dominated by the mode in both runs)'}."
        )
        lines.append("")
    return lines


def _optimization(doc: Mapping[str, Any]) -> list[str]:
    o = doc["optimization"]
    rows = [[_engine_label(e), _e(v["score"]), f"{v['gain']:.3g}"] for e, v in o["engines"].items()]
    band = "the nominal machine" if o["band"] == 0 else f"frequencies off by up to {o['band']:.0%}"
    return [
        "## Optimized program",
        "",
        f"Nelder-Mead on {', '.join(o['parameters'])} of {o['start']}, {o['evaluations']} "
        f"evaluations, objective: the score over {band}: {o['objective_fixed']:.3e} (best fixed) "
        f"-> {o['objective']:.3e} (gain {o['objective_gain']:.3g}). Parameters "
        f"{[round(v, 5) for v in o['x0']]} -> {[round(v, 5) for v in o['x']]}.",
        "",
        *_table(["engine", "score of the tuned program", "gain over the best fixed"], rows),
    ]


def _files(doc: Mapping[str, Any]) -> list[str]:
    return [
        "## Files",
        "",
        *(f"- {f}" for f in doc["files"]),
        "",
        "`feeddrive run best.toml --out DIR` runs the winner; `feeddrive video --compare "
        "best-paper.toml best.toml --out compare.mp4` shows the difference.",
        "",
    ]
