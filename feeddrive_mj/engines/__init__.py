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

:func:`resolve` fills in what a scenario leaves to the machine's modal analysis (a shaper's
``mode = N``), so that every engine runs the same program; the runner calls it before it
dispatches any job.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence

from feeddrive_mj.checks import ScenarioError
from feeddrive_mj.contract import Engine
from feeddrive_mj.inputs.scenario import Scenario

#: The reference's variants (``feeddrive_reference.VARIANTS``; a test keeps the two equal), named
#: here so that listing the engines loads neither SciPy nor MuJoCo.
REFERENCE_VARIANTS = ("as-printed", "corrected")


def _mujoco() -> Engine:
    from feeddrive_mj.engines.mujoco import MujocoEngine

    return MujocoEngine()


#: What a user without the optional extra is told (one line).
PINOCCHIO_MISSING = (
    "engine: 'pinocchio' needs the optional extra: pip install -e '.[pinocchio]' "
    "(or pip install 'feeddrive-mj[pinocchio]')"
)


def _pinocchio() -> Engine:
    from feeddrive_mj.engines.pinocchio import PinocchioEngine

    try:
        return PinocchioEngine()
    except ImportError as exc:
        if exc.name != "pinocchio":
            raise
        raise ScenarioError(PINOCCHIO_MISSING) from None


def _reference(variant: str) -> Callable[[], Engine]:
    def make() -> Engine:
        from feeddrive_mj.engines.reference import ReferenceEngine

        return ReferenceEngine(variant)

    return make


#: Engine name -> factory (each loads its engine's modules on first use).
REGISTRY: dict[str, Callable[[], Engine]] = {
    "mujoco": _mujoco,
    "pinocchio": _pinocchio,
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


def resolve(scenario: Scenario) -> Scenario:
    """The scenario with every shaper's ``mode = N`` replaced by that mode's frequency and (unless
    given) damping ratio; the scenario itself when nothing is left to resolve.

    The modes are the corrected reference's linear modes about the static equilibrium at s_end
    (:func:`feeddrive_reference.linear_modes`), sorted by frequency, computed with the shapers
    left out (the held table's modes do not depend on the program). The resolved shapers keep
    the mode number as a record; the window is checked again against the longer move.

    Raises
    ------
    ScenarioError
        A mode number beyond the machine's modes, a mode's damping ratio outside a shaper's
        range, or ``simulation.t_end`` no longer past the shaped move.
    """
    motion = scenario.motion
    if motion.resolved:
        return scenario
    import feeddrive_reference

    from feeddrive_mj.inputs import validate
    from feeddrive_mj.motion.shaper import with_modes

    unshaped = dataclasses.replace(scenario, motion=dataclasses.replace(motion, shapers=()))
    modes = feeddrive_reference.linear_modes(unshaped, motion.s_end, variant="corrected")
    done = dataclasses.replace(motion, shapers=with_modes(motion.shapers, modes))
    given = {k: v for k, v in dataclasses.asdict(scenario.simulation).items() if v is not None}
    scales = validate.loads(scenario.machine, done, scenario.cutting)
    validate.simulation(given, done, scales)
    return dataclasses.replace(scenario, motion=done)
