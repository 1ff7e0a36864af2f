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

The names every engine, the analysis and the inputs share are defined here once and derived
everywhere else: the machine's fields (:data:`MACHINE_FIELDS`, which
:class:`feeddrive_mj.inputs.Machine` and the reference's ``Parameters`` are built from), the five
deflection coordinates (:data:`COORDINATES`), the ten states (:data:`STATES`) and the signals.

Imports the standard library and numpy only.
"""

from __future__ import annotations

import sys
from typing import Any, NotRequired, Protocol, TypedDict

import numpy as np

#: Machine keys, their meaning, dimension and the check applied. ``pos``: finite and > 0;
#: ``nonneg``: finite and >= 0; ``real``: any finite number.
MACHINE_FIELDS: dict[str, tuple[str, str, str]] = {
    "m": ("mass of the base (supporting structure)", "mass", "pos"),
    "M": ("mass of the table", "mass", "pos"),
    "L": ("length of the base", "length", "pos"),
    "a": (
        "distance from the table's left end A to its mass centre P, along the table",
        "length",
        "pos",
    ),
    "b": ("distance from P to the table's right end, along the table", "length", "pos"),
    "c": (
        "distance from A to the cutting point, along the table (0 <= c <= l)",
        "length",
        "nonneg",
    ),
    "H": ("height of P above the guideway line", "length", "nonneg"),
    "H_P": ("distance of the ball-screw nut below P (the paper's arm h_P)", "length", "nonneg"),
    "H_W": ("height of the cutting point above P", "length", "nonneg"),
    "I_B": ("moment of inertia of the base about its mass centre Q", "mass*length^2", "pos"),
    "I_M": ("moment of inertia of the table about P", "mass*length^2", "pos"),
    "k1": ("stiffness of each guideway interface", "force/length", "pos"),
    "k2": ("stiffness of each vertical base support", "force/length", "pos"),
    "k3": ("stiffness of the horizontal base support", "force/length", "pos"),
    "c1": ("damping of each guideway interface", "force*time/length", "nonneg"),
    "c2": ("damping of each vertical base support", "force*time/length", "nonneg"),
    "c3": ("damping of the horizontal base support", "force*time/length", "nonneg"),
    "mu": ("friction coefficient of the guideway", "-", "nonneg"),
    "g": ("gravitational acceleration, along +y (down)", "length/time^2", "nonneg"),
}

#: The five deflection coordinates of the machine (paper frame): the table's normal
#: displacement h1, the base's vertical h3 and horizontal h5, the table's and the base's
#: rotations. The order of the states and of the CSV columns.
COORDINATES: tuple[str, ...] = ("h1", "h3", "h5", "theta_M", "theta_B")
#: The ten states: the coordinates, then their rates (``<name>_dot``).
STATES: tuple[str, ...] = (*COORDINATES, *(f"{c}_dot" for c in COORDINATES))
#: Relative tolerances an engine with an adaptive integrator honours (SciPy's solve_ivp
#: silently raises an rtol below 100 eps to 100 eps; above 1e-3 the agreement checks are void).
RTOL_RANGE = (100 * sys.float_info.epsilon, 1e-3)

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
    "theta_B": ("base rotation", "rad"),  # the COORDINATES, then the loads and the rates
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
EQUILIBRIUM_KEYS: tuple[str, ...] = (*COORDINATES, "f_P", "N")

#: The five free coordinates of the linearized machine, in the order of mode shapes (the base's
#: first, as the modes' labels read): :data:`COORDINATES` reordered.
MODE_COORDINATES: tuple[str, ...] = ("h5", "h3", "theta_B", "h1", "theta_M")
if sorted(MODE_COORDINATES) != sorted(COORDINATES):  # pragma: no cover - a programming error
    raise RuntimeError("contract: MODE_COORDINATES must reorder COORDINATES")
if list(SIGNALS) != ["s", "v", "a", *COORDINATES, "f_P", "N", *STATES[5:]]:  # pragma: no cover
    raise RuntimeError("contract: SIGNALS must list s, v, a, the states and the loads in order")


class ScenarioLike(Protocol):
    """What an engine reads of a scenario (:class:`feeddrive_mj.inputs.Scenario` is one): the
    machine (:data:`MACHINE_FIELDS`), the cutting force, the motion, the simulation settings,
    the program (:mod:`feeddrive_mj.motion`) and the output grid."""

    name: str
    machine: Any
    cutting: Any
    motion: Any
    simulation: Any

    def program(self) -> Any: ...

    def times(self) -> np.ndarray: ...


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
    A: np.ndarray  # (2n, 2n) [1/time, 1/time^2]; a closed loop's: 2n + k, k controller states
    B: np.ndarray  # (2n, 1) [state rate per force]
    C: np.ndarray  # (1, 2n) [length per state unit]
    equilibrium: dict[str, float]  # EQUILIBRIUM_KEYS at s
    cutting_point: tuple[float, float]  # the cutting point at the equilibrium, (x, y) [length]
    # A servo drive's closed loop (docs/modes.md, "A servo drive"), about its rest at r = s:
    # the state is the positions, their rates, then these controller states (z, F_m).
    controller: NotRequired[tuple[str, ...]]
    B_x: NotRequired[np.ndarray]  # a force along -x (the way f_cx acts) at the cutting point
    C_x: NotRequired[np.ndarray]  # the cutting point's displacement along -x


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
