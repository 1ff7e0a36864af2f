"""feeddrive-mj: Cheng & Shiu's feed-drive model as a reference ODE and in MuJoCo, side by side.

The engine-neutral inputs (:mod:`feeddrive_mj.inputs`, :mod:`feeddrive_mj.motion`) import no
MuJoCo; importing this package does not either, nor numpy: every name below loads its room on
first use (so that the command line installs its interrupt handling before any heavy import).
The layout and its layer order: docs/architecture.md.

>>> import feeddrive_mj
>>> result = feeddrive_mj.run("cycloidal-v0.01")        # doctest: +SKIP
>>> result.mujoco["h1"], result.summary()["agreement"]  # doctest: +SKIP
"""

from __future__ import annotations

import importlib
import importlib.util
from typing import Any

#: Public name -> the module that defines it.
_HOMES = {
    "PRESETS": "feeddrive_mj.inputs.presets",
    "preset": "feeddrive_mj.runs.scenarios",
    "Machine": "feeddrive_mj.inputs.scenario",
    "Scenario": "feeddrive_mj.inputs.scenario",
    "ScenarioError": "feeddrive_mj.inputs.scenario",
    "load_scenario": "feeddrive_mj.runs.scenarios",
    "loads_scenario": "feeddrive_mj.runs.scenarios",
    "MotionProgram": "feeddrive_mj.motion",
    "Response": "feeddrive_mj.results",
    "RunResult": "feeddrive_mj.runs.result",
    "run": "feeddrive_mj.runs.runner",
    "run_many": "feeddrive_mj.runs.runner",
}

__all__ = sorted(_HOMES)


def __getattr__(name: str) -> Any:
    if name in _HOMES:
        return getattr(importlib.import_module(_HOMES[name]), name)
    if importlib.util.find_spec(f"{__name__}.{name}") is not None:  # a room: feeddrive_mj.motion
        return importlib.import_module(f"{__name__}.{name}")
    raise AttributeError(f"module 'feeddrive_mj' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted([*globals(), *_HOMES])
