"""The feed drive: ``[drive]`` of a scenario (docs/drive.md).

Absent, the drive is the paper's ideal one: the thrust is whatever makes the table follow the
program exactly. ``type = "servo"`` builds a servo drive instead: a motor turning a
ground-mounted ball screw whose nut is a spring-damper on the table, and a cascaded position
(P) / velocity (PI) loop with feedforward and an optional first-order force lag, fed by the
program. Engine-neutral (standard library only); :data:`DRIVE_FIELDS` is the one table of the
keys, their meaning, dimension and rule.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from feeddrive_mj.checks import ScenarioError, check_keys, number

#: The drive types a scenario may give.
DRIVE_TYPES = ("servo",)
#: The position feedback: the motor's rotary encoder (y = u) or a linear scale on the table
#: (y = s).
FEEDBACKS = ("motor", "table")

#: Numeric keys of ``[drive]``: meaning, dimension, rule (``pos``: > 0, ``nonneg``: >= 0,
#: ``real``: finite) and whether the key may be omitted (``T_i``: no integral action).
DRIVE_FIELDS: dict[str, tuple[str, str, str, bool]] = {
    "k_a": ("axial stiffness of screw, nut and bearings in series", "force/length", "pos", False),
    "c_a": ("damping of the screw-nut spring", "force*time/length", "nonneg", False),
    "m_d": ("drive inertia reflected to the nut's travel, J (2 pi / lead)^2", "mass", "pos", False),
    "c_d": ("viscous drag of the drive", "force*time/length", "nonneg", False),
    "K_p": ("position loop gain", "1/time", "pos", False),
    "K_v": ("velocity loop gain", "force*time/length", "pos", False),
    "T_i": ("integral time of the velocity loop (omitted: no integral)", "time", "pos", True),
    "tau_c": ("lag of the force (current) loop; 0: ideal", "time", "nonneg", False),
    "k_vff": ("velocity feedforward fraction", "-", "real", False),
    "k_aff": ("acceleration feedforward fraction (feedforward mass M + m_d)", "-", "real", False),
    "friction_velocity": (
        "v_s of the guideway friction mu N tanh(V / v_s)",
        "length/time",
        "pos",
        False,
    ),
}
#: Every key of ``[drive]``.
DRIVE_KEYS = frozenset({"type", "feedback", *DRIVE_FIELDS})


@dataclass(frozen=True)
class Drive:
    """A servo feed drive (docs/drive.md), scenario units.

    Parameters
    ----------
    k_a, c_a : float
        Axial stiffness [force/length] and damping [force time/length] of the screw-nut
        interface: ``f_P = k_a (u - xi) + c_a (u' - xi')``.
    m_d, c_d : float
        Drive inertia reflected to the nut's travel [mass] and its viscous drag
        [force time/length]: ``m_d u'' = F_m - f_P - c_d u'``.
    feedback : str
        ``"motor"`` (y = u) or ``"table"`` (y = s).
    K_p : float
        Position gain [1/time].
    K_v : float
        Velocity gain [force time/length].
    T_i : float or None
        Integral time of the velocity loop [time]; None: no integral.
    tau_c : float
        Lag of the force loop [time]; 0: ``F_m = F_cmd``.
    k_vff, k_aff : float
        Velocity and acceleration feedforward fractions [-].
    friction_velocity : float
        ``v_s`` of the smooth guideway friction ``mu N tanh(s' / v_s)`` [length/time].
    type : str
        ``"servo"``.
    """

    k_a: float
    c_a: float
    m_d: float
    c_d: float
    feedback: str
    K_p: float
    K_v: float
    T_i: float | None
    tau_c: float
    k_vff: float
    k_aff: float
    friction_velocity: float
    type: str = "servo"

    @property
    def integral(self) -> bool:
        """Whether the velocity loop has integral action (``T_i`` given)."""
        return self.T_i is not None

    @property
    def lag(self) -> bool:
        """Whether the force loop has a lag (``tau_c > 0``)."""
        return self.tau_c > 0.0

    def axial_frequency(self, table_mass: float) -> float:
        """The screw-nut spring between the drive and a free table mass: ``sqrt(k_a (1/m_d +
        1/M))`` [rad/time] (the drive's axial mode without the loop)."""
        return math.sqrt(self.k_a * (1.0 / self.m_d + 1.0 / table_mass))

    def to_dict(self) -> dict[str, Any]:
        """The ``[drive]`` table in file order (``T_i`` left out when there is no integral)."""
        out: dict[str, Any] = {"type": self.type}
        for key in ("k_a", "c_a", "m_d", "c_d"):
            out[key] = getattr(self, key)
        out["feedback"] = self.feedback
        for key in ("K_p", "K_v", "T_i", "tau_c", "k_vff", "k_aff", "friction_velocity"):
            if getattr(self, key) is not None:
                out[key] = getattr(self, key)
        return out


def parse_drive(table: Any) -> Drive:
    """``[drive]``: every key required but ``T_i``; each by its rule; one line naming the key."""
    dt = check_keys("drive", table, DRIVE_KEYS)
    if "type" not in dt:
        raise ScenarioError(f"drive.type: missing key (one of {', '.join(DRIVE_TYPES)})")
    if dt["type"] not in DRIVE_TYPES:
        raise ScenarioError(
            f"drive.type: must be one of {', '.join(DRIVE_TYPES)}, got {dt['type']!r}"
        )
    if "feedback" not in dt:
        raise ScenarioError(f"drive.feedback: missing key (one of {', '.join(FEEDBACKS)})")
    if dt["feedback"] not in FEEDBACKS:
        raise ScenarioError(
            f"drive.feedback: must be one of {', '.join(FEEDBACKS)} (motor: rotary encoder, "
            f"y = u; table: linear scale, y = s), got {dt['feedback']!r}"
        )
    values: dict[str, Any] = {}
    for key, (meaning, _, rule, optional) in DRIVE_FIELDS.items():
        if key not in dt:
            if optional:
                values[key] = None
                continue
            raise ScenarioError(f"drive.{key}: missing key ({meaning})")
        values[key] = number(f"drive.{key}", dt[key], rule)
    return Drive(feedback=dt["feedback"], type=dt["type"], **values)


def refuse_servo(scenario: Any, what: str) -> None:
    """A one-line ScenarioError for a command or engine that describes the ideal drive only.

    The Pinocchio engine and the as-printed reference do not model the servo drive's closed
    loop (docs/drive.md, "Not yet"): a scenario with ``[drive]`` is refused rather than
    answered for a different machine.
    """
    if getattr(scenario, "drive", None) is not None:
        raise ScenarioError(
            f"drive: {what} does not model a servo drive yet (it describes the ideal drive); "
            "remove [drive] to use it on the ideal drive (docs/drive.md, Not yet)"
        )
