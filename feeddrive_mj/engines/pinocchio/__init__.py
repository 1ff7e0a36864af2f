"""The Pinocchio engine: the same MJCF file read by a second rigid-body library.

Pinocchio (PyPI ``pin``, an optional extra: ``pip install -e '.[pinocchio]'``) parses
``models/feeddrive.xml`` with its own MJCF reader; the kinematics and inertias come from that
parse, every other force from the Machine, and SciPy's DOP853 integrates between the program's
breakpoints (docs/pinocchio.md). Independent of the MuJoCo engine: it imports nothing of it.

Rooms:

- :mod:`.model` -- the machine written into the MJCF file, Pinocchio's parse, names;
- :mod:`.dynamics` -- the forces from the Machine, the thrust exact by two ``aba`` calls;
- :mod:`.statics` -- static equilibrium, Pinocchio's own linearization, the modes;
- :mod:`.simulate` -- the piecewise run and the contract's signals.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

from feeddrive_mj.contract import EngineOutput, LinearSystem
from feeddrive_mj.inputs.drive import refuse_servo
from feeddrive_mj.inputs.scenario import Scenario

#: Integration method of ``scipy.integrate.solve_ivp``.
METHOD = "DOP853"
#: Default relative tolerance, ``atol = rtol * scales`` (:func:`.simulate.scales`); a scenario's
#: ``simulation.rtol`` (the tolerance of the adaptive engines) replaces it. The signed normal load
#: N barely moves (docs/metrics.md, "Signals with a small denominator"), so its NRMSE needs the
#: table's h1 to ~1e-10 of its motion: at 3e-13 (the reference's default) Pinocchio leaves up
#: to 7.9e-7 on N against MuJoCo (polynomial7-v0.01), at 1e-13 2.7e-7, for 17 % more
#: right-hand sides (docs/pinocchio.md, "Tolerance").
RTOL = 1e-13


class PinocchioEngine:
    """Pinocchio's reading of the MJCF file as an engine of the registry.

    This module imports no pinocchio (the cost estimate reads :data:`RTOL` without the extra);
    making an engine does, and raises ``ImportError`` without it.
    """

    name = "pinocchio"

    def __init__(self) -> None:
        from feeddrive_mj.engines.pinocchio import simulate, statics

        self._simulate = simulate.simulate
        self._held = statics.HeldMachine

    def simulate(self, scenario: Scenario) -> EngineOutput:
        """Run the scenario (the engine contract); a servo drive is refused (one line)."""
        refuse_servo(scenario, "engine pinocchio")
        return self._simulate(scenario)

    def static_equilibrium(self, scenario: Scenario, s: float) -> dict[str, float]:
        """Static equilibrium with the table held at ``s``, and ``residual``."""
        held = self._held(scenario)
        q, residual = held.equilibrium(s)
        return {**held.values(q), "residual": residual}

    def linear_modes(self, scenario: Scenario, s: float) -> list[dict[str, Any]]:
        """Linear modes about the static equilibrium at ``s``, sorted by frequency."""
        return self._held(scenario).modes(s)

    def linear_systems(self, scenario: Scenario, positions: Iterable[float]) -> list[LinearSystem]:
        """Pinocchio's linearization (A, B, C) about the static equilibrium at each position;
        a servo drive is refused (one line)."""
        refuse_servo(scenario, "engine pinocchio")
        held = self._held(scenario)
        return [held.system(float(s)) for s in positions]
