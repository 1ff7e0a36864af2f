"""``feeddrive view``: what it replays (a run folder, or a scenario run now) and the replay.

A run folder (written by ``feeddrive run`` or :meth:`RunResult.write`) is read back: its
scenario.toml and the CSV file of each engine that summary.json names; a scenario file or a
preset is run on both engines first. The replay itself is
:func:`feeddrive_mj.viz.view.studio.serve`.
"""

from __future__ import annotations

import json
from pathlib import Path

from feeddrive_mj.checks import ScenarioError
from feeddrive_mj.inputs.scenario import load_scenario
from feeddrive_mj.results import Response, csv_name
from feeddrive_mj.runs.result import RunResult
from feeddrive_mj.runs.runner import resolve_scenario, run


def read_run_folder(folder: str | Path) -> RunResult:
    """The run a folder holds (scenario.toml, summary.json and the engines' CSV files).

    The responses are the CSV files' (bit for bit the run), their equilibria and solver facts
    summary.json's.

    Raises
    ------
    ScenarioError
        The folder lacks scenario.toml, summary.json or an engine's CSV file (one line naming
        the file).
    """
    folder = Path(folder)
    for name in ("scenario.toml", "summary.json"):
        if not (folder / name).is_file():
            raise ScenarioError(f"{folder}: not a run folder (no {name})")
    scenario = load_scenario(folder / "scenario.toml")
    summary = json.loads((folder / "summary.json").read_text(encoding="utf-8"))
    engines = list(summary["engines"])
    n_ref = sum(1 for e in engines if e.startswith("reference"))
    responses: dict[str, Response] = {}
    for engine in engines:
        name = (
            "reference.csv" if n_ref == 1 and engine.startswith("reference") else csv_name(engine)
        )
        path = folder / name
        if not path.is_file():
            raise ScenarioError(f"{folder}: no {name} for engine {engine} (summary.json names it)")
        resp = Response.from_csv(path, engine, scenario.units)
        doc = summary["engines"][engine]  # the equilibria and solver facts are summary.json's
        resp.equilibrium_start = dict(doc.get("equilibrium_start", {}))
        resp.equilibrium_end = dict(doc.get("equilibrium_end", {}))
        resp.info = dict(doc.get("info", {}))
        responses[engine] = resp
    return RunResult(scenario, responses)


def replay_target(
    target: str | Path | None, preset: str | None, budget: float = 1.0, progress: bool = True
) -> RunResult:
    """The run to replay: a run folder read back, or a scenario file or preset run now."""
    if preset is not None:
        return run(resolve_scenario(preset), engine="both", budget=budget, progress=progress)
    if target is None:
        raise ScenarioError("view: give a run folder, a scenario file or --preset NAME")
    path = Path(target)
    if path.is_dir():
        return read_run_folder(path)
    return run(resolve_scenario(path), engine="both", budget=budget, progress=progress)
