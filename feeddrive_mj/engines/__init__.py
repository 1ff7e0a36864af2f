"""The engines, by name: the one registry that the runner, the CLI, reproduce and scripts use.

=========================  ===============================================================
name                       engine
=========================  ===============================================================
``mujoco``                 the MJCF model in MuJoCo, RK4 (:mod:`feeddrive_mj.engines.mujoco`)
``reference:corrected``    the paper's equations, every erratum fixed (SciPy DOP853)
``reference:as-printed``   the equations as printed, OCR defects mended
=========================  ===============================================================

Each entry builds an object of the :class:`feeddrive_mj.contract.Engine` protocol. A new
engine is one module plus one entry in :data:`REGISTRY`. The MuJoCo entry imports MuJoCo only
when it is first asked for, so reference-only runs never load it, and the reference loads SciPy
only when it runs.

:func:`reference_modes` is the modal provider that scenario loading resolves a shaper's
``mode = N`` with (``feeddrive_mj.load_scenario`` and ``feeddrive_mj.preset`` inject it).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

from feeddrive_mj.checks import ScenarioError
from feeddrive_mj.contract import Engine
from feeddrive_mj.inputs.scenario import Scenario

#: The reference's variants (``feeddrive_reference.VARIANTS``; a test keeps the two equal), named
#: here so that listing the engines loads neither SciPy nor MuJoCo.
REFERENCE_VARIANTS = ("as-printed", "corrected")


def _mujoco() -> Engine:
    from feeddrive_mj.engines.mujoco import MujocoEngine

    return MujocoEngine()


def _reference(variant: str) -> Callable[[], Engine]:
    def make() -> Engine:
        from feeddrive_mj.engines.reference import ReferenceEngine

        return ReferenceEngine(variant)

    return make


#: Engine name -> factory (each loads its engine's modules on first use).
REGISTRY: dict[str, Callable[[], Engine]] = {
    "mujoco": _mujoco,
    **{f"reference:{v}": _reference(v) for v in REFERENCE_VARIANTS},
}

#: The CLI's ``--engine`` choices and what they expand to (with ``--reference-variant``).
CHOICES = ("reference", "mujoco", "both")

#: The MuJoCo engine's implementations (``feeddrive_mj.engines.mujoco.native``): chosen by the
#: environment variable MUJOCO_PATH_ENV (``feeddrive run --mujoco-path``); ``auto`` is native
#: when its compiled extension loads, else python. Named here so that the CLI loads no MuJoCo
#: (``native.ENV`` and ``native.CHOICES``; a test keeps them equal).
MUJOCO_PATHS = ("auto", "native", "python")
MUJOCO_PATH_ENV = "FEEDDRIVE_MUJOCO_PATH"

_CACHE: dict[str, Engine] = {}


def get(name: str) -> Engine:
    """The engine registered under ``name`` (one instance per process).

    Raises
    ------
    ScenarioError
        One line naming the engine and the registered names.
    """
    if name not in REGISTRY:
        raise ScenarioError(f"engine: {name!r} is not one of {', '.join(REGISTRY)}")
    if name not in _CACHE:
        _CACHE[name] = REGISTRY[name]()
    return _CACHE[name]


def expand(engine: str = "both", reference_variant: str | Sequence[str] = "corrected") -> list[str]:
    """Registry names for a CLI-style choice: ``engine`` in :data:`CHOICES` and the variant(s).

    Raises
    ------
    ScenarioError
        An unknown choice or variant (one line naming the option).
    """
    if engine not in CHOICES:
        raise ScenarioError(f"engine: must be one of {', '.join(CHOICES)}, got {engine!r}")
    variants = (
        [reference_variant] if isinstance(reference_variant, str) else list(reference_variant)
    )
    if engine in ("reference", "both") and not variants:
        raise ScenarioError(
            f"reference-variant: give at least one of {', '.join(REFERENCE_VARIANTS)}"
        )
    if len(set(map(str, variants))) != len(variants):
        raise ScenarioError(f"reference-variant: each variant at most once, got {variants!r}")
    for v in variants:
        if v not in REFERENCE_VARIANTS:
            raise ScenarioError(
                f"reference-variant: must be one of {', '.join(REFERENCE_VARIANTS)}, got {v!r}"
            )
    names = []
    if engine in ("reference", "both"):
        names += [f"reference:{v}" for v in variants]
    if engine in ("mujoco", "both"):
        names.append("mujoco")
    return names


def reference_modes(scenario: Scenario, s: float) -> list[dict[str, Any]]:
    """The modal provider of scenario loading (``modes=`` of
    :func:`feeddrive_mj.inputs.scenario.scenario_from_dict`): the corrected reference's
    oscillatory linear modes about the static equilibrium with the table held at ``s``
    (:func:`feeddrive_reference.linear_modes`), sorted by frequency. A shaper's ``mode = N`` is
    resolved with it when the scenario is built, so that every engine runs the same program.
    """
    import feeddrive_reference

    return feeddrive_reference.linear_modes(scenario, s, variant="corrected")
