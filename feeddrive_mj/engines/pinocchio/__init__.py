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
from feeddrive_mj.engines.pinocchio import simulate as _simulate
from feeddrive_mj.engines.pinocchio.statics import HeldMachine
from feeddrive_mj.inputs.scenario import Scenario


class PinocchioEngine:
    """Pinocchio's reading of the MJCF file as an engine of the registry."""

    name = "pinocchio"

    def simulate(self, scenario: Scenario) -> EngineOutput:
        """Run the scenario (the engine contract)."""
        return _simulate.simulate(scenario)

    def static_equilibrium(self, scenario: Scenario, s: float) -> dict[str, float]:
        """Static equilibrium with the table held at ``s``, and ``residual``."""
        held = HeldMachine(scenario)
        q, residual = held.equilibrium(s)
        return {**held.values(q), "residual": residual}

    def linear_modes(self, scenario: Scenario, s: float) -> list[dict[str, Any]]:
        """Linear modes about the static equilibrium at ``s``, sorted by frequency."""
        return HeldMachine(scenario).modes(s)

    def linear_systems(self, scenario: Scenario, positions: Iterable[float]) -> list[LinearSystem]:
        """Pinocchio's linearization (A, B, C) about the static equilibrium at each position."""
        held = HeldMachine(scenario)
        return [held.system(float(s)) for s in positions]
