"""What the drawing code takes: a finished run, as plain data (viz never runs an engine).

A :class:`FinishedRun` is any object with ``.scenario`` and ``.responses``, such as the
``RunResult`` that ``feeddrive_mj.run`` returns; viz sits below the runs layer, so it names the
shape it needs here instead of importing that class. The same data can be given as a mapping
of responses plus the scenario (:func:`as_finished`).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

from feeddrive_mj import engines as engine_registry
from feeddrive_mj.inputs.scenario import Scenario
from feeddrive_mj.results import Response


@runtime_checkable
class FinishedRun(Protocol):
    """A scenario and the responses of the engines run on it (e.g. a ``RunResult``)."""

    @property
    def scenario(self) -> Scenario:
        """The validated input of the run."""
        ...

    @property
    def responses(self) -> Mapping[str, Response]:
        """The responses by engine name ("mujoco", "reference:corrected", ...)."""
        ...


@dataclass(frozen=True)
class Finished:
    """The plain :class:`FinishedRun`: a scenario and its responses."""

    scenario: Scenario
    responses: Mapping[str, Response]


def as_finished(
    run: FinishedRun | Mapping[str, Response], scenario: Scenario | None = None
) -> FinishedRun:
    """One finished run from either accepted form.

    Parameters
    ----------
    run : FinishedRun or mapping of Response
        An object with ``.scenario`` and ``.responses``, or the responses by engine name.
    scenario : Scenario, optional
        Required with a mapping of responses; not allowed with a FinishedRun (which carries
        its own, so two could disagree).

    Raises
    ------
    TypeError
        A missing, extra or wrongly typed argument.
    """
    if isinstance(run, Mapping):
        if not isinstance(scenario, Scenario):
            raise TypeError(
                "scenario: a mapping of responses needs the Scenario they were run on, "
                f"got {type(scenario).__name__}"
            )
        return Finished(scenario, run)
    if not isinstance(run, FinishedRun):
        raise TypeError(
            "run: must have .scenario and .responses (e.g. a RunResult) or be a mapping of "
            f"responses, got {type(run).__name__}"
        )
    if scenario is not None:
        raise TypeError("scenario: given twice (the run carries its own scenario)")
    return run


def mujoco_response(run: FinishedRun) -> Response:
    """The response that poses the machine: the run's first simulator (MuJoCo).

    Raises
    ------
    ValueError
        The run has no simulator's response (one line naming the engines it has).
    """
    known = [e for e in run.responses if e in engine_registry.REGISTRY]
    sims = engine_registry.simulators(known)
    if not sims:
        have = ", ".join(run.responses) or "none"
        raise ValueError(f"responses: a 'mujoco' response is needed, got {have}")
    return run.responses[sims[0]]


def reference_response(run: FinishedRun) -> Response | None:
    """The reference response (the corrected one if it was run), or None."""
    known = [e for e in run.responses if e in engine_registry.REGISTRY]
    name = engine_registry.primary_reference(known)
    return None if name is None else run.responses[name]


def ghost_response(run: FinishedRun) -> Response | None:
    """The response drawn as the translucent ghost over the posed machine: a second simulator
    if one ran (Pinocchio over MuJoCo: two readings of one MJCF file), else the reference
    response (the corrected one if it was run), else None."""
    known = [e for e in run.responses if e in engine_registry.REGISTRY]
    sims = engine_registry.simulators(known)
    if len(sims) > 1:
        return run.responses[sims[1]]
    return reference_response(run)
