"""feeddrive-mj: Cheng & Shiu's feed-drive model as a reference ODE and in MuJoCo, side by side.

The engine-neutral inputs (:mod:`feeddrive_mj.scenario`, :mod:`feeddrive_mj.motion`,
:mod:`feeddrive_mj.presets`) import no MuJoCo; importing this package does not either. The
MuJoCo side loads on first use of :func:`run` or of the MuJoCo modules.

>>> import feeddrive_mj
>>> result = feeddrive_mj.run("cycloidal-v0.01")        # doctest: +SKIP
>>> result.mujoco["h1"], result.summary()["agreement"]  # doctest: +SKIP
"""

from __future__ import annotations

from typing import Any

from feeddrive_mj.motion import MotionProgram
from feeddrive_mj.presets import PRESETS, preset
from feeddrive_mj.scenario import (
    Machine,
    Scenario,
    ScenarioError,
    load_scenario,
    loads_scenario,
)

__all__ = [
    "Machine",
    "MotionProgram",
    "PRESETS",
    "Response",
    "RunResult",
    "Scenario",
    "ScenarioError",
    "load_scenario",
    "loads_scenario",
    "preset",
    "run",
    "run_many",
]

_LAZY = {
    "run": ("feeddrive_mj.runner", "run"),
    "run_many": ("feeddrive_mj.runner", "run_many"),
    "Response": ("feeddrive_mj.results", "Response"),
    "RunResult": ("feeddrive_mj.results", "RunResult"),
}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        import importlib

        module, attr = _LAZY[name]
        return getattr(importlib.import_module(module), attr)
    raise AttributeError(f"module 'feeddrive_mj' has no attribute {name!r}")
