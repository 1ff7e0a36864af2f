"""The paper's experiment design: which engines and presets are run, and which assumptions vary.

The presets are those of :mod:`feeddrive_mj.inputs.presets`, each with a part in the paper
(docs/conventions.md, "The paper's scenarios"); the engines are names of the registry
:data:`feeddrive_mj.engines.REGISTRY`, checked when this module is imported. The assumptions
the paper does not fix take their defaults from the preset machine
(:func:`feeddrive_mj.inputs.presets.paper_machine`), so the numbers live in one place.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from feeddrive_mj import engines
from feeddrive_mj.checks import ScenarioError
from feeddrive_mj.inputs.presets import PAPER_PRESETS, paper_machine, preset
from feeddrive_mj.inputs.scenario import Scenario


def _registered(names: tuple[str, ...]) -> tuple[str, ...]:
    """``names``, after checking that each is an engine of the registry."""
    unknown = [n for n in names if n not in engines.REGISTRY]  # fails at import, by name
    if unknown:
        raise RuntimeError(
            f"paper engines {unknown} are not in feeddrive_mj.engines.REGISTRY "
            f"({', '.join(engines.REGISTRY)})"
        )
    return names


# --------------------------------------------------------------------------------------------
# Engines (registry names)
# --------------------------------------------------------------------------------------------

#: The engines every preset runs on, longest first so the process pool balances; also the
#: order of the engines in the report.
ENGINES: tuple[str, ...] = _registered(("mujoco", "reference:corrected", "reference:as-printed"))
#: The reference variants MuJoCo is compared against.
REFERENCES: tuple[str, ...] = tuple(engines.references(ENGINES))
#: Engines the claims are judged on.
JUDGED: tuple[str, ...] = _registered(("reference:corrected", "mujoco"))
#: The engine of the sensitivity study (the engines agree closely, and the reference is the
#: cheaper one: the study fits the time budget).
SENSITIVITY_ENGINE = "reference:corrected"
#: The reference tolerance of the sensitivity runs (scenario ``simulation.rtol``). They judge
#: verdicts, whose margins are 1e-2 relative and more (docs/reproduce.md), not the 1e-6
#: cross-check that sets the reference's default (3e-13); rtol 1e-10 leaves <= 4e-8 NRMSE on
#: h1, h3, h5 (docs/convergence-reference.md) at half the cost of the default.
SENSITIVITY_RTOL = 1e-10


def run_engines(choice: str | Sequence[str] | None) -> tuple[str, ...]:
    """The engines of ``feeddrive reproduce``: :data:`ENGINES`, or the ``choice`` (registry
    names, :func:`feeddrive_mj.engines.select`), which must include the :data:`JUDGED`.

    Raises
    ------
    ScenarioError
        A judged engine left out (one line naming ``engines``).
    """
    if choice is None:
        return ENGINES
    names = tuple(engines.select(choice))
    missing = [e for e in JUDGED if e not in names]
    if missing:
        raise ScenarioError(
            f"engines: reproduce judges the claims on {', '.join(JUDGED)}; add "
            f"{', '.join(missing)} (got {', '.join(names)})"
        )
    return names


# --------------------------------------------------------------------------------------------
# Which preset plays which part (docs/conventions.md, "The paper's scenarios")
# --------------------------------------------------------------------------------------------

#: Figs. 7-9: v_max -> preset (same travel, T = 80, 40, 20).
SPEEDS: dict[float, str] = {
    0.01: "cycloidal-v0.01",
    0.02: "cycloidal-v0.02",
    0.04: "cycloidal-v0.04",
}
#: Figs. 10-14: the paper's program types -> preset.
TYPES: dict[str, str] = {
    "type 1": "cycloidal-v0.01",
    "type 2": "asymmetric-r0.25",
    "type 3": "asymmetric-r0.75",
}
#: Figs. 5-6.
CONSTANT_ACCELERATION = "constant-acceleration-v0.01"
CYCLOIDAL = "cycloidal-v0.01"

# --------------------------------------------------------------------------------------------
# Assumptions the paper does not fix
# --------------------------------------------------------------------------------------------

_MACHINE = paper_machine()

#: The assumptions the paper does not fix, their default (the preset machine's value) and the
#: plausible values tried in the sensitivity study (one at a time, corrected reference only).
ASSUMPTIONS: tuple[dict[str, Any], ...] = (
    {
        "key": "M",
        "default": _MACHINE.M,
        "values": (_MACHINE.M / 2.0, _MACHINE.M * 2.0),
        "reason": "table mass; the paper gives I_M only: a uniform slab of length l has "
        f"M = 12 I_M / l^2 = {_MACHINE.M:g}. Tried: half and double.",
    },
    {
        "key": "mu",
        "default": _MACHINE.mu,
        "values": (0.02, 0.3),
        "reason": f"guideway friction coefficient; {_MACHINE.mu:g} for a lubricated sliding "
        "guideway. Tried: rolling guide (0.02) to dry sliding (0.3).",
    },
)
#: The assumption that is not varied (types 2 and 3 are defined by it).
ASSUMPTION_R = (
    "the asymmetric programs' peak fraction r (types 2 and 3): the paper gives none; "
    f"r = {preset(TYPES['type 2']).motion.peak_fraction:g} (early peak) and "
    f"{preset(TYPES['type 3']).motion.peak_fraction:g} (late peak), docs/conventions.md"
)


def paper_scenarios() -> list[Scenario]:
    """Every paper preset, validated."""
    return [preset(name) for name in PAPER_PRESETS]


def sensitivity_scenarios() -> list[tuple[str, float, Scenario]]:
    """``(key, value, scenario)`` for each preset with one assumption varied.

    The scenario's name is the preset's with ``" [key=value]"`` appended; its reference
    tolerance is :data:`SENSITIVITY_RTOL`.
    """
    out = []
    for a in ASSUMPTIONS:
        for value in a["values"]:
            for sc in paper_scenarios():
                var = sc.replace(
                    machine={a["key"]: value},
                    simulation={"rtol": SENSITIVITY_RTOL},
                    name=f"{sc.name} [{a['key']}={value:g}]",
                )
                out.append((a["key"], value, var))
    return out


def preset_of(scenario_name: str) -> str:
    """The preset a (sensitivity) scenario name stands for: the name without ``" [...]"``."""
    return scenario_name.split(" [", 1)[0]
