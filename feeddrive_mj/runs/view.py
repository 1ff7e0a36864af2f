"""``feeddrive view``: what it replays, a run folder read back or a scenario run now.

A run folder (written by ``feeddrive run`` or :meth:`RunResult.write`) is read back by
:meth:`RunResult.read`; a scenario file or a preset is run on the default engines first (MuJoCo
and the corrected reference, which plays the ghost). The replay itself is
:func:`feeddrive_mj.viz.view.studio.serve`.
"""

from __future__ import annotations

from pathlib import Path

from feeddrive_mj.checks import ScenarioError
from feeddrive_mj.runs.result import RunResult
from feeddrive_mj.runs.runner import resolve_scenario, run


def replay_target(
    target: str | Path | None, preset: str | None, budget: float = 1.0, progress: bool = True
) -> RunResult:
    """The run to replay: a run folder read back, or a scenario file or preset run now."""
    if preset is not None:
        return run(resolve_scenario(preset), budget=budget, progress=progress)
    if target is None:
        raise ScenarioError("view: give a run folder, a scenario file or --preset NAME")
    path = Path(target)
    if path.is_dir():
        return RunResult.read(path)
    return run(resolve_scenario(path), budget=budget, progress=progress)
