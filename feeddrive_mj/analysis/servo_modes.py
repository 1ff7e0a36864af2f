"""A servo drive's closed-loop poles, labelled: the machine's modes, the drive's, the loops'.

docs/modes.md, "A servo drive". An engine's closed-loop linear system (``linear_systems`` of a
scenario with ``[drive]``: its positions, their rates, then the controller's states ``z``,
``F_m``) is first written in **common states**: the mode coordinates (h5, h3, theta_B, h1,
theta_M), the table's travel ``s`` and the drive's lead over it ``w = u - s``, their rates, and
``z``, ``F_m`` where the loop has them. Each eigenvalue (one per complex pair, and each real
one) is a :class:`ClosedLoopMode`, labelled by its **participation factors**
``p_i = |v_i w_i|`` (right and left eigenvectors, summing to 1; unchanged by the units of the
states) summed over groups of states:

=============================  ================================================
group (states)                 label
=============================  ================================================
the machine (five, and rates)  as for the ideal drive: the dominant coordinate
w, w'                          ``drive axial`` (the screw-nut spring's mode)
s                              ``position loop``
s'                             ``velocity loop``
z                              ``integral``
F_m                            ``current lag``
=============================  ================================================

Oscillatory poles are numbered 1, 2, ... by frequency ``|lambda|`` (the numbering a shaper's
``mode = N`` uses), the real poles after them by ``|lambda|``; a real pole has ``frequency``
``|lambda|`` (its rate, 1 / time constant), ``damped_frequency`` 0 and damping ratio 1.
Imports numpy and the analysis of modes only.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from feeddrive_mj.analysis import modes as am
from feeddrive_mj.contract import MODE_COORDINATES, LinearSystem
from feeddrive_mj.inputs.scenario import Machine

#: The closed loop's position coordinates in the common states: the mode coordinates, the
#: table's travel s and the drive's lead over the table w = u - s [length, rad].
SERVO_COORDINATES = (*MODE_COORDINATES, "s", "w")
#: The controller's states, in the common order (those the loop has).
CONTROLLER_STATES = ("z", "F_m")
#: The label of each group of common states that is not the machine's.
LOOP_LABELS = {
    "w": "drive axial",
    "s": "position loop",
    "s_dot": "velocity loop",
    "z": "integral",
    "F_m": "current lag",
}


def is_closed_loop(system: LinearSystem) -> bool:
    """Whether ``system`` is a servo drive's closed loop (it names its controller states)."""
    return "controller" in system


def common_map(system: LinearSystem) -> tuple[np.ndarray, tuple[str, ...]]:
    """``T`` with ``x_common = T x``: common states from the engine's, and the controller's
    names present, in :data:`CONTROLLER_STATES` order."""
    coords = tuple(system["coordinates"])
    n = len(coords)
    Tq = np.zeros((len(SERVO_COORDINATES), n))
    Tq[:5] = am.position_map(coords)
    j = {name: i for i, name in enumerate(coords)}
    Tq[5, j["s"]] = 1.0
    if "w" in j:
        Tq[6, j["w"]] = 1.0
    else:  # the drive coordinate u itself (MuJoCo's joint): w = u - s
        Tq[6, j["u"]], Tq[6, j["s"]] = 1.0, -1.0
    ctrl = tuple(system["controller"])  # type: ignore[typeddict-item]
    present = tuple(c for c in CONTROLLER_STATES if c in ctrl)
    k = len(present)
    T = np.zeros((2 * len(SERVO_COORDINATES) + k, 2 * n + k))
    T[:7, :n] = Tq
    T[7:14, n : 2 * n] = Tq
    for i, name in enumerate(present):
        T[14 + i, 2 * n + ctrl.index(name)] = 1.0
    return T, present


def _groups(present: tuple[str, ...]) -> dict[str, list[int]]:
    out = {"machine": [*range(5), *range(7, 12)], "w": [6, 13], "s": [5], "s_dot": [12]}
    for i, name in enumerate(present):
        out[name] = [14 + i]
    return out


@dataclass(frozen=True)
class ClosedLoopMode(am.Mode):
    """A pole of the closed loop (:class:`~feeddrive_mj.analysis.modes.Mode`, and more).

    ``shape``, ``shape_imag`` and ``participation`` are over :data:`SERVO_COORDINATES` (the
    weights of :func:`~feeddrive_mj.analysis.modes.participation_weights`, 1 for s and w),
    scaled by the largest participation; ``dominant`` is the machine's dominant coordinate or
    the group of :data:`LOOP_LABELS`.

    Attributes
    ----------
    kind : str
        ``oscillatory`` (a complex pair) or ``real``.
    participation_factors : dict
        Group (``machine``, ``w``, ``s``, ``s_dot``, ``z``, ``F_m``) -> summed participation
        factor [-] (sum 1).
    """

    kind: str = "oscillatory"
    participation_factors: tuple[tuple[str, float], ...] = ()

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready: :meth:`Mode.to_dict` over :data:`SERVO_COORDINATES`, the kind and the
        participation factors."""
        return {
            "mode": self.number,
            "kind": self.kind,
            "frequency": self.frequency,
            "damped_frequency": self.damped_frequency,
            "damping_ratio": self.damping_ratio,
            "label": self.label,
            "dominant": self.dominant,
            "participation_factors": dict(self.participation_factors),
            "shape": dict(zip(SERVO_COORDINATES, self.shape, strict=True)),
            "shape_imag": dict(zip(SERVO_COORDINATES, self.shape_imag, strict=True)),
            "participation": dict(zip(SERVO_COORDINATES, self.participation, strict=True)),
        }


def closed_loop_modes(system: LinearSystem, machine: Machine) -> list[ClosedLoopMode]:
    """Every pole of a closed-loop system, labelled and numbered (module docstring)."""
    T, present = common_map(system)
    A = T @ np.asarray(system["A"], dtype=float) @ np.linalg.inv(T)
    lam, V = np.linalg.eig(A)
    W = np.linalg.inv(V)
    factors = np.abs(V * W.T)
    factors /= factors.sum(axis=0)
    groups = _groups(present)
    weights = np.array([*am.participation_weights(machine), 1.0, 1.0])
    keep = [k for k in range(lam.size) if lam[k].imag >= 0.0]
    osc = sorted((k for k in keep if lam[k].imag > 0.0), key=lambda k: abs(lam[k]))
    real = sorted((k for k in keep if lam[k].imag == 0.0), key=lambda k: abs(lam[k]))
    out = []
    for number, k in enumerate([*osc, *real], start=1):
        by_group = {g: float(factors[idx, k].sum()) for g, idx in groups.items()}
        group = max(by_group, key=lambda g: by_group[g])
        v = V[:7, k]
        j = int(np.argmax(np.abs(v) * weights))
        phi = v / (v[j] * weights[j])
        if group == "machine":
            jm = int(np.argmax(np.abs(v[:5]) * weights[:5]))
            dominant, label = MODE_COORDINATES[jm], am.COORDINATE_LABELS[MODE_COORDINATES[jm]]
        else:
            dominant, label = group, LOOP_LABELS[group]
        out.append(
            ClosedLoopMode(
                number=number,
                frequency=float(abs(lam[k])),
                damped_frequency=float(lam[k].imag),
                damping_ratio=float(-lam[k].real / abs(lam[k])),
                dominant=dominant,
                label=label,
                shape=tuple(float(x) for x in phi.real),
                shape_imag=tuple(float(x) for x in phi.imag),
                participation=tuple(float(x) for x in np.abs(phi) * weights),
                kind="oscillatory" if lam[k].imag > 0.0 else "real",
                participation_factors=tuple(by_group.items()),
            )
        )
    return out


def modes_of(system: LinearSystem, machine: Machine) -> list[am.Mode]:
    """A system's modes: :func:`closed_loop_modes` for a servo drive's closed loop, else
    :func:`feeddrive_mj.analysis.modes.modes_of` (the held table's oscillatory modes)."""
    if is_closed_loop(system):
        return list(closed_loop_modes(system, machine))
    return am.modes_of(system, machine)


def horizontal(system: LinearSystem) -> LinearSystem:
    """The closed loop's system with the horizontal input and output (``B_x``, ``C_x``: a force
    along -x at the cutting point, the way f_cx acts, and the point's displacement along -x)
    as ``B``, ``C``, for :func:`~feeddrive_mj.analysis.modes.receptance`."""
    return {**system, "B": system["B_x"], "C": system["C_x"]}  # type: ignore[typeddict-item]
