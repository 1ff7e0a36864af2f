"""The MuJoCo engine: the MJCF model of ``models/`` run with RK4, the thrust exact at each stage.

Rooms (docs/mujoco-model.md):

- :mod:`.model` -- MJCF loading, the machine applied by name;
- :mod:`.physics` -- named accessors in the paper's frame;
- :mod:`.callback` -- MuJoCo's process-global hooks: the one lock, the scoped control
  callback, compiling without a callback;
- :mod:`.engine` -- one scenario's model and data with the thrust/friction/cutting callback;
- :mod:`.statics` -- static equilibrium, linear modes (table held);
- :mod:`.linear` -- MuJoCo's own linearization of the held machine (mass matrix, force
  derivatives, the cutting point's Jacobian), with the control callback out of the way;
- :mod:`.stepping` -- RK4 stepping onto the program's breakpoints, recording, ``simulate``;
- :mod:`.servo` -- the servo drive's model, callback, rest state and run (docs/drive.md);
- :mod:`.native` -- the compiled callback and stepping loop (``_native.c``), the path choice;
- :mod:`.convergence` -- the fixed-step convergence study.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

from feeddrive_mj.contract import EngineOutput, LinearSystem
from feeddrive_mj.engines.mujoco import linear, native, servo, statics, stepping
from feeddrive_mj.inputs.scenario import Scenario


class MujocoEngine:
    """The MuJoCo side as an engine of the registry.

    Making one resolves the implementation (:func:`native.resolve`), so that a fallback to
    the Python path is noted when the engine is made; each run resolves it again.
    """

    name = "mujoco"

    def __init__(self) -> None:
        native.resolve()

    def simulate(self, scenario: Scenario) -> EngineOutput:
        """Run the scenario (the engine contract); a servo drive on its own model
        (:mod:`.servo`)."""
        if scenario.drive is not None:
            return servo.simulate_servo(scenario)
        return stepping.simulate(scenario)

    def static_equilibrium(self, scenario: Scenario, s: float) -> dict[str, float]:
        """Static equilibrium with the table held at ``s``."""
        return statics.static_equilibrium(scenario, s)

    def linear_modes(self, scenario: Scenario, s: float) -> list[dict[str, Any]]:
        """Linear modes about the static equilibrium at ``s``, sorted by frequency."""
        return statics.linear_modes(scenario, s)

    def linear_systems(self, scenario: Scenario, positions: Iterable[float]) -> list[LinearSystem]:
        """MuJoCo's linearization (A, B, C) about the static equilibrium at each position; with
        ``[drive]`` the closed loop's about its rest (:mod:`.servo_linear`)."""
        if scenario.drive is not None:
            from feeddrive_mj.engines.mujoco import servo_linear

            return servo_linear.closed_loop_systems(scenario, positions)
        return linear.linear_systems(scenario, positions)
