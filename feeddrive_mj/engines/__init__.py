"""The engines, by name: the one registry that the runner, the CLI, reproduce and scripts use.

========================  =========  ======================================================
name                      kind       engine
========================  =========  ======================================================
``mujoco``                simulator  the MJCF model in MuJoCo, RK4 (:mod:`.mujoco`)
``reference:corrected``   reference  the paper's equations, every erratum fixed (SciPy
                                     DOP853); the judge the others are measured against
``reference:as-printed``  reference  the equations as printed, OCR defects mended
``pinocchio``             simulator  the same MJCF file read by Pinocchio, SciPy DOP853
                                     (:mod:`.pinocchio`; the optional extra ``pinocchio``)
========================  =========  ======================================================

Each entry is a :class:`Spec`: what the engine is (its *kind*, its label, its plot style, the
name of its CSV file, whether it is the judge the others are measured against) and how to make
it and estimate its cost. Every module outside ``engines/`` asks these questions here
(:func:`spec`, :func:`references`, :func:`simulators`, :func:`judge`, :func:`comparison_pairs`)
and never compares engine names. A new engine is one module plus one :func:`register` call (or
one entry in :data:`REGISTRY`). The MuJoCo entry imports MuJoCo only when it is first asked
for, so reference-only runs never load it, and the reference loads SciPy only when it runs.

:func:`select` reads the one spelling of a choice of engines, the same in Python
(``run(..., engines="mujoco,reference")`` or a list of names) and on the command line
(``--engines mujoco,reference``).

:func:`reference_modes` is the modal provider that scenario loading resolves a shaper's
``mode = N`` with (``feeddrive_mj.load_scenario`` and ``feeddrive_mj.preset`` inject it).
"""

from __future__ import annotations

import importlib.util
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Any

from feeddrive_mj.checks import ScenarioError
from feeddrive_mj.contract import Engine
from feeddrive_mj.engines import costs
from feeddrive_mj.engines.costs import Cost
from feeddrive_mj.inputs.scenario import Scenario
from feeddrive_mj.inputs.sections import REFERENCE_INTEGRATOR_ENV as REFERENCE_INTEGRATOR_ENV
from feeddrive_mj.inputs.sections import REFERENCE_INTEGRATORS as REFERENCE_INTEGRATORS

#: The reference's variants (``feeddrive_reference.VARIANTS``; a test keeps the two equal), named
#: here so that listing the engines loads neither SciPy nor MuJoCo.
REFERENCE_VARIANTS = ("as-printed", "corrected")

#: What an engine can be. A *reference* integrates the paper's equations with the table's
#: travel prescribed exactly (its ``s`` is the program); a *simulator* is a rigid-body model
#: that drives the table along the program, so its tracking error ``|s - s_program|`` is
#: measured and checked, and its response poses the machine in the video.
KINDS = ("reference", "simulator")


@dataclass(frozen=True)
class Spec:
    """One engine of the registry.

    Attributes
    ----------
    name : str
        The registry name (``mujoco``, ``reference:corrected``).
    kind : str
        One of :data:`KINDS`.
    label : str
        Its name in figures, reports and progress lines (``MuJoCo``).
    style : str
        Its line style in the figures: a key of ``feeddrive_mj.viz.style.ENGINE_STYLES``
        (``judge``, ``variant``, ``simulator``); several engines may share one.
    make : callable
        Builds the :class:`~feeddrive_mj.contract.Engine` (loads its modules on first use).
    cost : callable
        ``cost(scenario) -> Cost``: what one run asks for, before it starts
        (:mod:`feeddrive_mj.engines.costs`).
    judge : bool
        The reference every other engine is measured against (at most one engine).
    csv : str
        Its CSV file in a run's folder.
    pool_order : int
        Jobs go to the workers by increasing ``pool_order`` (the slowest engine first, so a
        pool ends on short jobs).
    needs : tuple of str
        Modules the engine imports beyond the base install (:func:`installed` looks for them).
    extra : str
        The optional extra of the package that installs them (``pip install -e '.[extra]'``).
    servo : bool
        Whether it models a servo drive (``[drive]``, docs/drive.md); :func:`refuse_servo` names
        an engine that does not.
    """

    name: str
    kind: str
    label: str
    style: str
    make: Callable[[], Engine]
    cost: Callable[[Scenario], Cost]
    judge: bool = False
    csv: str = ""
    pool_order: int = 1
    needs: tuple[str, ...] = ()
    extra: str = ""
    servo: bool = True

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"engine {self.name!r}: kind must be one of {KINDS}, got {self.kind}")
        if not self.csv:
            object.__setattr__(self, "csv", self.name.replace(":", "-") + ".csv")

    @property
    def is_reference(self) -> bool:
        """Whether the engine integrates the paper's equations (kind ``reference``)."""
        return self.kind == "reference"


def _mujoco() -> Engine:
    from feeddrive_mj.engines.mujoco import MujocoEngine

    return MujocoEngine()


#: What a user without the optional extra is told (one line).
PINOCCHIO_MISSING = (
    "engines: 'pinocchio' needs the optional extra: pip install -e '.[pinocchio]' "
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


#: Engine name -> its :class:`Spec`, in the order the engines are listed.
REGISTRY: dict[str, Spec] = {
    "mujoco": Spec(
        "mujoco", "simulator", "MuJoCo", "simulator", _mujoco, costs.mujoco, csv="mujoco.csv",
        pool_order=0,
    ),
    "reference:corrected": Spec(
        "reference:corrected", "reference", "reference (corrected)", "judge",
        _reference("corrected"), costs.reference, judge=True, csv="reference.csv",
    ),
    "reference:as-printed": Spec(
        "reference:as-printed", "reference", "reference (as printed)", "variant",
        _reference("as-printed"), costs.reference, servo=False,
    ),
    "pinocchio": Spec(
        "pinocchio", "simulator", "Pinocchio", "check", _pinocchio, costs.pinocchio,
        csv="pinocchio.csv", pool_order=-1, needs=("pinocchio",), extra="pinocchio",
        servo=False,
    ),
}  # fmt: skip

#: Short names :func:`select` accepts for a registry name.
ALIASES = {"reference": "reference:corrected"}
#: The engines a run uses when none are named: the judge, then MuJoCo.
DEFAULT = ("reference:corrected", "mujoco")

#: The MuJoCo engine's implementations (``feeddrive_mj.engines.mujoco.native``): chosen by the
#: environment variable MUJOCO_PATH_ENV (``feeddrive run --mujoco-path``); ``auto`` is native
#: when its compiled extension loads, else python. Named here so that the CLI loads no MuJoCo
#: (``native.ENV`` and ``native.CHOICES``; a test keeps them equal).
MUJOCO_PATHS = ("auto", "native", "python")
MUJOCO_PATH_ENV = "FEEDDRIVE_MUJOCO_PATH"

#: The reference's integrators (``feeddrive_reference.INTEGRATORS``): chosen by the
#: environment variable REFERENCE_INTEGRATOR_ENV (``--reference-integrator``), which wins over
#: a scenario's ``simulation.reference_integrator``; unset, the scenario's or the reference's
#: default (cyrk).

_CACHE: dict[str, Engine] = {}


def installed(names: Iterable[str] | None = None) -> list[str]:
    """The engines among ``names`` (default: the registry) whose :attr:`Spec.needs` are
    importable: what this installation can run. Imports nothing (``importlib.util.find_spec``)."""
    out = []
    for name in REGISTRY if names is None else names:
        if all(importlib.util.find_spec(module) is not None for module in spec(name).needs):
            out.append(name)
    return out


def register(entry: Spec) -> Spec:
    """Add an engine to the registry (a name already registered is refused)."""
    if entry.name in REGISTRY:
        raise ValueError(f"engine {entry.name!r} is already registered")
    if entry.judge and any(s.judge for s in REGISTRY.values()):
        raise ValueError(f"engine {entry.name!r}: the registry has a judge already")
    REGISTRY[entry.name] = entry
    return entry


def unregister(name: str) -> None:
    """Remove an engine added by :func:`register` (and its instance)."""
    REGISTRY.pop(name, None)
    _CACHE.pop(name, None)


def spec(name: str) -> Spec:
    """The :class:`Spec` of ``name``.

    Raises
    ------
    ScenarioError
        One line naming the engine and the registered names.
    """
    try:
        return REGISTRY[name]
    except KeyError:
        raise ScenarioError(f"engines: {name!r} is not one of {', '.join(REGISTRY)}") from None


def get(name: str) -> Engine:
    """The engine registered under ``name`` (one instance per process).

    Raises
    ------
    ScenarioError
        One line naming the engine and the registered names.
    """
    entry = spec(name)
    if name not in _CACHE:
        _CACHE[name] = entry.make()
    return _CACHE[name]


def select(engines: str | Iterable[str] | None = None) -> list[str]:
    """Registry names for a choice of engines: ``None`` (:data:`DEFAULT`), names separated by
    commas (``"mujoco,reference"``) or an iterable of names; :data:`ALIASES` are accepted.

    Raises
    ------
    ScenarioError
        An unknown name, a name given twice or no engine at all (one line naming ``engines``).
    """
    if engines is None:
        return list(DEFAULT)
    items = engines.split(",") if isinstance(engines, str) else list(engines)
    names = []
    for item in items:
        if not isinstance(item, str):
            raise ScenarioError(f"engines: names must be strings, got {item!r}")
        name = ALIASES.get(item.strip(), item.strip())
        if name not in REGISTRY:
            known = ", ".join([*REGISTRY, *ALIASES])
            raise ScenarioError(f"engines: {item.strip()!r} is not one of {known}")
        if name in names:
            raise ScenarioError(f"engines: {name} is named twice")
        names.append(name)
    if not names:
        raise ScenarioError(f"engines: give at least one of {', '.join(REGISTRY)}")
    return names


def references(names: Iterable[str]) -> list[str]:
    """The engines among ``names`` of kind ``reference``, in order."""
    return [n for n in names if spec(n).is_reference]


def simulators(names: Iterable[str]) -> list[str]:
    """The engines among ``names`` of kind ``simulator``, in order."""
    return [n for n in names if spec(n).kind == "simulator"]


def judge(names: Iterable[str]) -> str | None:
    """The judge among ``names`` (the corrected reference), or None."""
    return next((n for n in names if spec(n).judge), None)


def primary_reference(names: Iterable[str]) -> str | None:
    """The reference a figure or video draws: the judge if it ran, else the first reference."""
    names = list(names)
    refs = references(names)
    return judge(names) or (refs[0] if refs else None)


def comparison_pairs(names: Iterable[str]) -> list[tuple[str, str]]:
    """(engine, against) pairs to compare among ``names``: each simulator against each
    reference, each other simulator against the first (two rigid-body libraries reading one
    MJCF file), then each other reference against the judge."""
    names = list(names)
    refs = references(names)
    sims = simulators(names)
    pairs = [(s, r) for s in sims for r in refs]
    pairs += [(s, sims[0]) for s in sims[1:]]
    top = judge(names)
    pairs += [(r, top) for r in refs if top is not None and r != top]
    return pairs


def pool_sorted(names: Iterable[str]) -> list[str]:
    """``names`` in the order their jobs go to the workers (:attr:`Spec.pool_order`)."""
    return sorted(names, key=lambda n: spec(n).pool_order)


def csv_names(names: Iterable[str]) -> dict[str, str]:
    """Engine -> its CSV file in a run's folder: :attr:`Spec.csv`, except that a single
    reference among ``names`` is ``reference.csv`` whatever its variant."""
    names = list(names)
    refs = references(names)
    return {n: "reference.csv" if refs == [n] else spec(n).csv for n in names}


def refuse_servo(names: Iterable[str], scenario: Scenario) -> None:
    """A one-line ScenarioError for a scenario with ``[drive]`` and an engine among ``names``
    that does not model a servo drive (:attr:`Spec.servo`), before anything runs."""
    from feeddrive_mj.inputs.drive import refuse_servo as refuse

    for name in names:
        if not spec(name).servo:
            refuse(scenario, f"engine {name}")


def reference_modes(scenario: Scenario, s: float) -> list[dict[str, Any]]:
    """The modal provider of scenario loading (``modes=`` of
    :func:`feeddrive_mj.inputs.scenario.scenario_from_dict`): the corrected reference's
    oscillatory linear modes about the static equilibrium with the table held at ``s``
    (:func:`feeddrive_reference.linear_modes`), sorted by frequency. A shaper's ``mode = N`` is
    resolved with it when the scenario is built, so that every engine runs the same program.

    A scenario with ``[drive]`` gets its closed loop's oscillatory poles about the rest at
    ``r = s``, sorted by frequency (:func:`feeddrive_reference.servo_linear.closed_loop_modes`):
    a shaper's ``mode = N`` tunes to the N-th closed-loop mode (docs/modes.md, "A servo drive").
    """
    if scenario.drive is not None:
        from feeddrive_reference.servo_linear import closed_loop_modes

        return closed_loop_modes(scenario, s)
    import feeddrive_reference

    return feeddrive_reference.linear_modes(scenario, s, variant="corrected")
