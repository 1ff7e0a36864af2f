"""The content of ``summary.json``: peaks per engine and window, agreement, parameters.

The metrics are defined in :mod:`feeddrive_mj.analysis.metrics` (docs/metrics.md).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from feeddrive_mj.analysis.metrics import AFTER_STOP_SHORT, agreement, peaks, tracking_error
from feeddrive_mj.inputs.scenario import Scenario
from feeddrive_mj.provenance import provenance
from feeddrive_mj.results import Response


def comparison_pairs(names: Sequence[str]) -> list[tuple[str, str]]:
    """(engine, reference) pairs to compare: MuJoCo against each reference variant, and the
    as-printed variant against the corrected one."""
    names = list(names)
    refs = [n for n in names if n.startswith("reference:")]
    pairs = [("mujoco", r) for r in refs if "mujoco" in names]
    if "reference:as-printed" in names and "reference:corrected" in names:
        pairs.append(("reference:as-printed", "reference:corrected"))
    return pairs


def summarize(scenario: Scenario, responses: Mapping[str, Response]) -> dict[str, Any]:
    """The content of summary.json: peaks per engine, agreement, parameters, provenance."""
    sc = scenario
    T = sc.motion.T
    engines = {}
    for name, resp in responses.items():
        engines[name] = {
            "peaks": peaks(resp, sc),
            "equilibrium_start": resp.equilibrium_start,
            "equilibrium_end": resp.equilibrium_end,
            "info": resp.info,
        }
    agree = {
        f"{a} vs {b}": agreement(responses[a], responses[b], sc)
        for a, b in comparison_pairs(list(responses))
    }
    out: dict[str, Any] = {
        "scenario": sc.name,
        "windows": {
            "motion": [0.0, T],
            "after_stop_10": [T, min(T + AFTER_STOP_SHORT, sc.simulation.t_end)],
            "after_stop": [T, sc.simulation.t_end],
        },
        "units": {"length": sc.units.length, "time": sc.units.time, "force": sc.units.force},
        "engines": engines,
        "agreement": agree,
    }
    if "mujoco" in responses:
        out["tracking_error"] = tracking_error(responses["mujoco"], sc)
    out["numerics"] = sc.numerics.to_dict()  # the run's steps, grid and breakpoints
    out["parameters"] = sc.to_dict()
    out["provenance"] = provenance()
    return out
