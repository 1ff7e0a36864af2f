"""The reference engine: an adapter from the registry to :mod:`feeddrive_reference`.

:mod:`feeddrive_reference` (the repository's ``reference/`` folder) is the paper's equations as
an ODE with SciPy, apart from the simulator; this adapter gives it the engine protocol of
:mod:`feeddrive_mj.contract`, one instance per variant.
"""

from __future__ import annotations

import os
from collections.abc import Iterable
from typing import Any

import feeddrive_reference

from feeddrive_mj.contract import EngineOutput, LinearSystem
from feeddrive_mj.inputs.drive import refuse_servo
from feeddrive_mj.inputs.scenario import Scenario
from feeddrive_mj.inputs.sections import REFERENCE_INTEGRATOR_ENV

#: The reference's variants ("as-printed", "corrected").
VARIANTS: tuple[str, ...] = tuple(feeddrive_reference.VARIANTS)


class ReferenceEngine:
    """One variant of the reference ODE, as an engine of the registry."""

    def __init__(self, variant: str) -> None:
        if variant not in VARIANTS:
            raise ValueError(f"reference variant: {variant!r} is not one of {', '.join(VARIANTS)}")
        self.variant = variant
        self.name = f"reference:{variant}"
        # The compiled right-hand side of the paper's programs and CyRK, ready (or the notice
        # that numba or CyRK is missing) when the engine is made: an engine made before a
        # process pool forks is inherited ready (other piece kinds are built on first use).
        feeddrive_reference.ReferenceModel.preload(variant)

    def simulate(self, scenario: Scenario) -> EngineOutput:
        """Run the scenario (the engine contract), with the integrator of the environment
        (``--reference-integrator``) or else the scenario's (``feeddrive_mj.engines``)."""
        integrator = os.environ.get(REFERENCE_INTEGRATOR_ENV) or None
        return feeddrive_reference.simulate(scenario, variant=self.variant, integrator=integrator)

    def static_equilibrium(self, scenario: Scenario, s: float) -> dict[str, float]:
        """Static equilibrium with the table held at ``s``."""
        return feeddrive_reference.static_equilibrium(scenario, s, variant=self.variant)

    def linear_modes(self, scenario: Scenario, s: float) -> list[dict[str, Any]]:
        """Linear modes about the static equilibrium at ``s``, sorted by frequency."""
        return feeddrive_reference.linear_modes(scenario, s, variant=self.variant)

    def linear_systems(self, scenario: Scenario, positions: Iterable[float]) -> list[LinearSystem]:
        """The reference's linear system (A, B, C) about the static equilibrium at each
        position; with ``[drive]`` the closed loop's about its rest (corrected equations only;
        :func:`feeddrive_reference.servo_linear.closed_loop_systems`)."""
        if scenario.drive is not None:
            from feeddrive_reference.servo_linear import closed_loop_systems

            if self.variant != "corrected":
                refuse_servo(scenario, f"engine {self.name}")
            return closed_loop_systems(scenario, positions)
        return feeddrive_reference.linear_systems(scenario, positions, variant=self.variant)
