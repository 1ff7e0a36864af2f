"""The engine contract: the one definition both engines, the results and the analysis share.

An *engine* takes a validated :class:`~feeddrive_mj.inputs.Scenario` and returns an
:class:`EngineOutput`, a plain picklable dict (no engine objects inside)::

    {
      "t": ndarray,                        # == scenario.times(): k * output_step
      "signals": {name: ndarray},          # every name of SIGNALS, same length as t
      "equilibrium_start": {name: float},  # static equilibrium at s_start (EQUILIBRIUM_KEYS)
      "equilibrium_end": {name: float},    # static equilibrium at s_end
      "info": {...},                       # JSON-serialisable: solver, steps, tolerances, ...
    }

Every signal is in the paper's frame (x right, y down, angles from x toward y) and the
scenario's units. ``s, v, a`` are the engine's own (MuJoCo reports its slider joint), so the
tracking error ``|s - s_program|`` is measurable.

Imports the standard library and numpy only.
"""

from __future__ import annotations

from typing import Any, Protocol, TypedDict

import numpy as np

#: Signal name -> (description, dimension). Dimensions become the scenario's unit labels in
#: :func:`feeddrive_mj.results.unit_label`. The order is the CSV column order.
SIGNALS: dict[str, tuple[str, str]] = {
    "s": ("travel of A along the base", "length"),
    "v": ("table speed along the base, V_Mt", "length/time"),
    "a": ("table acceleration along the base, a_Mt", "length/time^2"),
    "h1": ("displacement of A normal to the base, + toward the base", "length"),
    "h3": ("vertical displacement of D, + down", "length"),
    "h5": ("horizontal displacement of D, + right", "length"),
    "theta_M": ("table rotation", "rad"),
    "theta_B": ("base rotation", "rad"),
    "f_P": ("ball-screw thrust along x", "force"),
    "N": ("normal load on the guideway, f1+f2+f3+f4", "force"),
    "h1_dot": ("rate of h1", "length/time"),
    "h3_dot": ("rate of h3", "length/time"),
    "h5_dot": ("rate of h5", "length/time"),
    "theta_M_dot": ("rate of theta_M", "rad/time"),
    "theta_B_dot": ("rate of theta_B", "rad/time"),
}

#: The servo drive's signals (docs/drive.md): a run of a scenario with ``[drive]`` has these
#: besides :data:`SIGNALS` (CSV columns after them, in this order). There ``s, v, a`` are the
#: table's own and ``f_P`` the screw-nut force.
SERVO_SIGNALS: dict[str, tuple[str, str]] = {
    "s_ref": ("the program's position of A along the base (the loops' reference)", "length"),
    "u": ("drive coordinate: the nut's travel set by the screw's rotation", "length"),
    "F_m": ("motor force on the drive, along the nut's travel", "force"),
    "e": ("following error s_ref - s", "length"),
}


def signal_names(servo: bool) -> tuple[str, ...]:
    """The signals of a run: :data:`SIGNALS`, and :data:`SERVO_SIGNALS` with a servo drive."""
    return (*SIGNALS, *SERVO_SIGNALS) if servo else tuple(SIGNALS)


#: Signals with a static equilibrium value (the deflections and the loads).
EQUILIBRIUM_KEYS: tuple[str, ...] = ("h1", "h3", "h5", "theta_M", "theta_B", "f_P", "N")

#: The five free coordinates of the linearized machine, in the order of mode shapes.
MODE_COORDINATES: tuple[str, ...] = ("h5", "h3", "theta_B", "h1", "theta_M")


class EngineOutput(TypedDict):
    """What an engine's ``simulate`` returns (see the module docstring)."""

    t: np.ndarray
    signals: dict[str, np.ndarray]
    equilibrium_start: dict[str, float]
    equilibrium_end: dict[str, float]
    info: dict[str, Any]


class LinearSystem(TypedDict):
    """One engine's linearization about its static equilibrium with the table held at ``s``.

    Continuous time, ``dx/dt = A x + B w``, ``y = C x``, with ``x`` the deviation of the state
    from the equilibrium: the engine's own position coordinates (``coordinates``, n of them),
    then their rates. The input ``w`` is a force along the paper's +y (down, toward the base)
    at the cutting point [force]; the output ``y`` is the cutting point's displacement along
    the paper's +y [length]. ``C (j omega - A)^-1 B`` is the cutting point's direct receptance.
    """

    s: float  # the held position of A along the base [length]
    coordinates: tuple[str, ...]  # the engine's n position coordinates, in state order
    A: np.ndarray  # (2n, 2n) [1/time, 1/time^2]
    B: np.ndarray  # (2n, 1) [state rate per force]
    C: np.ndarray  # (1, 2n) [length per state unit]
    equilibrium: dict[str, float]  # EQUILIBRIUM_KEYS at s
    cutting_point: tuple[float, float]  # the cutting point at the equilibrium, (x, y) [length]


class Engine(Protocol):
    """An engine of the registry (:mod:`feeddrive_mj.engines`).

    ``simulate`` runs a scenario; ``static_equilibrium``, ``linear_modes`` and
    ``linear_systems`` describe the machine with the table held at ``s``. Each linear mode is a
    dict with at least ``"frequency"`` (undamped natural frequency [rad/time]) and
    ``"damping_ratio"`` [-], sorted by frequency; ``linear_systems`` gives one
    :class:`LinearSystem` per position, from the engine's own model.
    """

    name: str

    def simulate(self, scenario: Any) -> EngineOutput: ...

    def static_equilibrium(self, scenario: Any, s: float) -> dict[str, float]: ...

    def linear_modes(self, scenario: Any, s: float) -> list[dict[str, Any]]: ...

    def linear_systems(self, scenario: Any, positions: Any) -> list[LinearSystem]: ...
