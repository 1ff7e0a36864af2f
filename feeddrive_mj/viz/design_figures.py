"""The figures of ``feeddrive design``, drawn from the content of design.json (plain data).

- ``ranking.png``: every candidate's score on a log scale, bars for the deciding engine and a
  marker per engine, the friction floor as a line;
- ``robustness.png``: one panel per candidate (rows: base programs, columns: shapers), the
  score against the frequency error;
- ``robustness-end.png``: the score at the nominal end and at the shorter moves;
- ``textbook.png``: ZV, ZVD and EI, the measured residual ratios against the textbook curve;
- ``programs.png``: s, V, a and the jerk of the best programs.

viz sits below the design room, so these functions take dicts and arrays, never its objects.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.patches import Rectangle

from feeddrive_mj.inputs.scenario import Scenario
from feeddrive_mj.motion.shaper import ShaperSpec, impulses, residual_vibration
from feeddrive_mj.viz.plots import provenance_metadata, save_figure, subplots
from feeddrive_mj.viz.style import (
    DESIGN_ENGINE_MARKERS,
    DESIGN_FLOOR_LINE,
    DESIGN_MODAL_MARKER,
    DESIGN_PROGRAM_COLORS,
    DESIGN_SHAPER_COLORS,
    DESIGN_SIGNAL_MARKERS,
    DESIGN_TEXTBOOK_LINE,
    engine_label,
    engine_look,
)


def _meta(doc: Mapping[str, Any]) -> dict[str, str]:
    return {"Software": "feeddrive-mj", "Description": f"feeddrive design of {doc['scenario']}"}


def floor_score(doc: Mapping[str, Any], engine: str) -> float:
    """The best score a program could reach: every ranked signal at friction's floor [-]."""
    ranked = doc["ranked_signals"]
    logs = []
    for n in ranked:
        f = doc["floors"][engine].get(n, 0.0)
        if f <= 0.0:
            return 0.0
        logs.append(math.log(f / doc["given_residual"][engine][n]))
    return math.exp(sum(logs) / len(logs))


def ranking_figure(doc: Mapping[str, Any], path: str | Path) -> Path:
    """``ranking.png`` (module docstring)."""
    e = doc["deciding_engine"]
    names = doc["ranking"][e]
    by_name = {r["name"]: r for r in doc["candidates"]}
    fig, ax = subplots(figsize=(8.5, 1.2 + 0.2 * len(names)))
    y = np.arange(len(names))[::-1]
    scores = [by_name[n]["engines"][e]["score"] for n in names]
    colors = [DESIGN_SHAPER_COLORS[by_name[n]["shaper"]] for n in names]
    ax.barh(y, scores, color=colors, height=0.7, alpha=0.75)
    for engine in doc["engines"]:
        label, marker = engine_look(engine, DESIGN_ENGINE_MARKERS, dict(marker="o"))
        ax.plot(
            [by_name[n]["engines"][engine]["score"] for n in names],
            y,
            ls="none",
            label=label,
            **marker,
        )
    floor = floor_score(doc, e)
    if floor > 0.0:
        ax.axvline(floor, label="every ranked signal at friction's floor", **DESIGN_FLOOR_LINE)
    ax.set_xscale("log")
    ax.set_yticks(y)
    ax.set_yticklabels([n + (" (paper)" if by_name[n]["paper"] else "") for n in names], fontsize=7)
    ax.set_ylim(-0.7, len(names) - 0.3)
    ax.set_xlabel(
        "score: residual vibration after the stop / the given program's "
        f"(geometric mean over {', '.join(doc['ranked_signals'])})"
    )
    handles = [Rectangle((0, 0), 1, 1, color=c, alpha=0.75) for c in DESIGN_SHAPER_COLORS.values()]
    # the best candidates (short bars) are at the top: both legends go there
    leg = ax.legend(
        handles,
        [f"shaper: {s}" for s in DESIGN_SHAPER_COLORS],
        loc="upper right",
        bbox_to_anchor=(1.0, 0.86),
        fontsize=7,
    )
    ax.add_artist(leg)
    ax.legend(loc="upper right", fontsize=7)
    ax.grid(True, axis="x", which="both", lw=0.3, alpha=0.5)
    ax.set_title(
        f"{doc['scenario']}: {len(names)} programs of T_move = {doc['T_move']:g}", fontsize=10
    )
    fig.tight_layout()
    return save_figure(fig, path, _meta(doc))


def _grid(doc: Mapping[str, Any]) -> tuple[list[str], list[str]]:
    bases = list(dict.fromkeys(r["base"] for r in doc["candidates"]))
    shapers = list(dict.fromkeys(r["shaper"] for r in doc["candidates"]))
    return bases, shapers


def robustness_figure(doc: Mapping[str, Any], path: str | Path) -> Path:
    """``robustness.png``: one panel per candidate, score against the frequency error."""
    rob = doc["robustness"]
    e = rob["engine"]
    conds = [c for c in rob["conditions"] if c["kind"] == "frequency"]
    by_name = {r["name"]: r for r in doc["candidates"]}
    bases, shapers = _grid(doc)
    fig, axes = subplots(
        len(bases),
        len(shapers),
        figsize=(2.1 * len(shapers) + 0.8, 1.45 * len(bases) + 0.9),
        sharex=True,
        sharey=True,
        squeeze=False,
    )
    floor = floor_score(doc, e)
    for i, base in enumerate(bases):
        for j, shaper in enumerate(shapers):
            ax = axes[i, j]
            name = base if shaper == "none" else f"{base}+{shaper}"
            if name not in by_name:
                ax.set_visible(False)
                continue
            pts = [(0.0, by_name[name]["engines"][e]["score"])]
            pts += [
                (c["value"], rob["candidates"][name][c["key"]]["score"])
                for c in conds
                if c["key"] in rob["candidates"].get(name, {})
            ]
            pts.sort()
            ax.plot(
                [100 * p[0] for p in pts],
                [p[1] for p in pts],
                marker="o",
                ms=3,
                lw=1.2,
                color=DESIGN_SHAPER_COLORS[shaper],
            )
            if floor > 0.0:
                ax.axhline(floor, **DESIGN_FLOOR_LINE)
            ax.set_yscale("log")
            # decades only, and the title at a set height: minor ticks and the automatic
            # title placement measure every tick of every one of the many panels (slow)
            ax.minorticks_off()
            ax.grid(True, which="major", lw=0.3, alpha=0.4)
            ax.set_title(name, fontsize=7, y=1.0, pad=3)
            ax.tick_params(labelsize=6)
    for ax in axes[-1]:
        ax.set_xlabel("frequency error e [%]", fontsize=7)
    for ax in axes[:, 0]:
        ax.set_ylabel("score", fontsize=7)
    fig.suptitle(
        f"{doc['scenario']}: score against the frequency error ({engine_label(e)}; "
        "the given program scores 1; dashed: friction's floor)",
        fontsize=9,
    )
    # fixed margins: tight_layout measures every one of the many axes (slow)
    fig.subplots_adjust(left=0.07, right=0.99, bottom=0.06, top=0.94, wspace=0.08, hspace=0.45)
    return save_figure(fig, path, _meta(doc))


def end_figure(doc: Mapping[str, Any], path: str | Path) -> Path:
    """``robustness-end.png``: the score at the nominal end and at each shorter move."""
    rob = doc["robustness"]
    e = rob["engine"]
    conds = [c for c in rob["conditions"] if c["kind"] == "end"]
    names = doc["ranking"][e]
    by_name = {r["name"]: r for r in doc["candidates"]}
    fig, ax = subplots(figsize=(8.5, 1.2 + 0.2 * len(names)))
    y = np.arange(len(names))[::-1]
    ax.plot(
        [by_name[n]["engines"][e]["score"] for n in names],
        y,
        "o",
        ms=4,
        color="0.2",
        label="nominal end",
    )
    for k, c in enumerate(conds):
        vals = [rob["candidates"].get(n, {}).get(c["key"], {}).get("score", np.nan) for n in names]
        ax.plot(vals, y, marker="svD^"[k % 4], ls="none", ms=4, mfc="none", label=c["label"])
    ax.set_xscale("log")
    ax.set_yticks(y)
    ax.set_yticklabels(names, fontsize=7)
    ax.set_xlabel("score (normalised by the given program at the nominal end)")
    ax.legend(fontsize=7)
    ax.grid(True, axis="x", which="both", lw=0.3, alpha=0.5)
    ax.set_title(
        f"{doc['scenario']}: moves ending elsewhere on the travel ({engine_label(e)})", fontsize=10
    )
    fig.tight_layout()
    return save_figure(fig, path, _meta(doc))


def textbook_figure(doc: Mapping[str, Any], path: str | Path) -> Path:
    """``textbook.png``: measured residual ratios of ZV, ZVD, EI against the textbook curve."""
    tb = doc["textbook"]
    mode = doc["modes_at_end"][tb["mode"] - 1]
    w0, z0 = mode["frequency"], mode["damping_ratio"]
    shapers = list(tb["shapers"])
    fig, axes = subplots(
        1, len(shapers), figsize=(3.6 * len(shapers), 3.4), sharey=True, squeeze=False
    )
    fine = np.linspace(-0.25, 0.25, 201)
    for ax, shaper in zip(axes[0], shapers, strict=True):
        entry = tb["shapers"][shaper]
        A, t = impulses(ShaperSpec(shaper, w0, z0))
        curve = [residual_vibration(A, t, w0 * (1 + x), z0 / (1 + x)) for x in fine]
        ax.plot(100 * fine, curve, label="textbook", **DESIGN_TEXTBOOK_LINE)
        rows = entry["rows"]
        es = [100 * r["frequency_error"] for r in rows]
        ax.plot(
            es,
            [r["modal"] for r in rows],
            label=f"mode {tb['mode']} (measured)",
            **DESIGN_MODAL_MARKER,
        )
        for n, marker in DESIGN_SIGNAL_MARKERS.items():
            if n in rows[0]["signals"] and n in doc["ranked_signals"]:
                ax.plot(
                    es,
                    [r["signals"][n]["ratio"] for r in rows],
                    marker=marker,
                    ls="none",
                    ms=4,
                    alpha=0.6,
                    label=f"{n} peak ratio",
                )
        ax.set_title(f"{shaper} on {entry['shaped'].split('+')[0]}", fontsize=9)
        ax.set_xlabel("frequency error e [%]")
        ax.grid(True, lw=0.3, alpha=0.5)
    axes[0, 0].set_ylabel("residual vibration, shaped / unshaped")
    axes[0, 0].legend(fontsize=7)
    fig.suptitle(
        f"{doc['scenario']}: mode {tb['mode']} ({w0:.4g} rad/time), {engine_label(tb['engine'])}",
        fontsize=9,
    )
    fig.tight_layout()
    return save_figure(fig, path, _meta(doc))


def programs_figure(
    curves: Mapping[str, Mapping[str, np.ndarray]], scenario: Scenario, path: str | Path
) -> Path:
    """``programs.png``: s, V, a and the jerk of each program (``curves[name]``: ``t, s, v, a,
    jerk``, e.g. :func:`feeddrive_mj.motion.sampling.sampled`)."""
    u = scenario.units
    labels = {
        "s": f"s [{u.length}]",
        "v": f"V [{u.length}/{u.time}]",
        "a": f"a [{u.length}/{u.time}$^2$]",
        "jerk": f"jerk [{u.length}/{u.time}$^3$]",
    }
    fig, axes = subplots(4, 1, figsize=(8.5, 8.0), sharex=True)
    for k, (name, c) in enumerate(curves.items()):
        color = DESIGN_PROGRAM_COLORS[k % len(DESIGN_PROGRAM_COLORS)]
        for ax, key in zip(axes, labels, strict=True):
            ax.plot(c["t"], c[key], color=color, lw=1.1, label=name)
    for ax, key in zip(axes, labels, strict=True):
        ax.set_ylabel(labels[key])
        ax.grid(True, lw=0.3, alpha=0.5)
        ax.ticklabel_format(axis="y", style="sci", scilimits=(-3, 3))
    axes[-1].set_xlabel(f"t [{u.time}]")
    axes[0].legend(fontsize=8)
    fig.suptitle(f"{scenario.name}: the best programs (jerk between breakpoints)", fontsize=10)
    fig.tight_layout()
    return save_figure(fig, path, provenance_metadata(scenario))
