"""Modes along the travel and the cutting point's receptance, from an engine's (A, B, C).

Pure functions of the engines' :class:`~feeddrive_mj.contract.LinearSystem` (each engine
linearizes its own model about its own static equilibrium with the table held at ``s``): the
map from an engine's position coordinates to the shared mode coordinates
(:data:`~feeddrive_mj.contract.MODE_COORDINATES`: h5, h3, theta_B, h1, theta_M), the modes with
normalised shapes and labels, the receptance and the static compliance, and the units a
scenario's results are shown in. Runs nothing; imports numpy only. docs/modes.md describes the
definitions.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from feeddrive_mj.contract import MODE_COORDINATES, LinearSystem
from feeddrive_mj.inputs.scenario import Machine, Units
from feeddrive_mj.linearization import oscillatory_eigenpairs

#: Each mode coordinate's name in words: a mode's label is that of its dominant coordinate.
COORDINATE_LABELS: dict[str, str] = {
    "h5": "base horizontal",
    "h3": "base vertical",
    "theta_B": "base rotation",
    "h1": "table vertical",
    "theta_M": "table rotation",
}

#: How each mode coordinate is written in an engine's own coordinates: coefficient per name.
#: MuJoCo's joint ``phi`` is the table's rotation relative to the base, theta_M - theta_B.
_MODE_COORDINATE_SOURCES: dict[str, tuple[dict[str, float], ...]] = {
    "h5": ({"h5": 1.0},),
    "h3": ({"h3": 1.0},),
    "theta_B": ({"theta_B": 1.0},),
    "h1": ({"h1": 1.0},),
    "theta_M": ({"theta_M": 1.0}, {"theta_B": 1.0, "phi": 1.0}),
}

#: The FRF's positions: this many of the map's positions, evenly spread by index.
FRF_POSITIONS = 5


def position_map(coordinates: Sequence[str]) -> np.ndarray:
    """The matrix ``T`` with ``q_mode = T q``: mode coordinates from an engine's coordinates.

    Parameters
    ----------
    coordinates : sequence of str
        The engine's n position coordinates (e.g. the reference's ``h1, h3, h5, theta_M,
        theta_B`` or MuJoCo's joints ``h5, h3, theta_B, h1, phi``).

    Returns
    -------
    ndarray, (5, n)
        Rows in :data:`MODE_COORDINATES` order.

    Raises
    ------
    ValueError
        A mode coordinate cannot be formed from ``coordinates``.
    """
    index = {name: j for j, name in enumerate(coordinates)}
    T = np.zeros((len(MODE_COORDINATES), len(coordinates)))
    for i, target in enumerate(MODE_COORDINATES):
        source = next(
            (src for src in _MODE_COORDINATE_SOURCES[target] if set(src) <= set(index)), None
        )
        if source is None:
            raise ValueError(
                f"coordinates: {target} cannot be formed from {', '.join(coordinates)}"
            )
        for name, coef in source.items():
            T[i, index[name]] = coef
    return T


def participation_weights(machine: Machine) -> np.ndarray:
    """Per mode coordinate, the displacement of its body's far end per unit coordinate [-, length].

    1 for the translations h5, h3, h1; L for theta_B (about D, the base's right end moves by
    L theta_B) and l for theta_M (about A, the table's right end moves by l theta_M). A mode's
    participation of a coordinate is its amplitude times this weight: a length, so that
    translations and rotations compare.
    """
    weight = {"h5": 1.0, "h3": 1.0, "theta_B": machine.L, "h1": 1.0, "theta_M": machine.l}
    return np.array([weight[name] for name in MODE_COORDINATES])


@dataclass(frozen=True)
class Mode:
    """One oscillatory mode of a linear system, in the mode coordinates.

    Attributes
    ----------
    number : int
        1, 2, ... in increasing ``frequency`` at this position.
    frequency : float
        Undamped natural frequency ``|lambda|`` [rad/time].
    damped_frequency : float
        ``Im lambda`` [rad/time].
    damping_ratio : float
        ``-Re lambda / |lambda|`` [-].
    dominant : str
        The mode coordinate with the largest participation.
    label : str
        :data:`COORDINATE_LABELS` of ``dominant``, e.g. "base rotation".
    shape, shape_imag : tuple of float
        Real and imaginary parts of the mode shape over :data:`MODE_COORDINATES` in each
        coordinate's unit [length, rad], phase-aligned with and scaled by the dominant
        coordinate so that its participation is exactly 1 [length].
    participation : tuple of float
        ``|shape|`` times :func:`participation_weights`, largest 1 [-].
    """

    number: int
    frequency: float
    damped_frequency: float
    damping_ratio: float
    dominant: str
    label: str
    shape: tuple[float, ...]
    shape_imag: tuple[float, ...]
    participation: tuple[float, ...]

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready: the numbers and the shape by coordinate name."""
        return {
            "mode": self.number,
            "frequency": self.frequency,
            "damped_frequency": self.damped_frequency,
            "damping_ratio": self.damping_ratio,
            "label": self.label,
            "dominant": self.dominant,
            "shape": dict(zip(MODE_COORDINATES, self.shape, strict=True)),
            "shape_imag": dict(zip(MODE_COORDINATES, self.shape_imag, strict=True)),
            "participation": dict(zip(MODE_COORDINATES, self.participation, strict=True)),
        }


def modes_of(system: LinearSystem, machine: Machine) -> list[Mode]:
    """The oscillatory modes of ``system``, sorted by frequency, with shapes and labels.

    Parameters
    ----------
    system : LinearSystem
        One engine's linearization at one position.
    machine : Machine
        For the participation weights (L and l) [length].
    """
    lam, vec = oscillatory_eigenpairs(np.asarray(system["A"], dtype=float))
    T = position_map(system["coordinates"])
    n = T.shape[1]
    weights = participation_weights(machine)
    out = []
    for k in range(lam.size):
        v = T @ vec[:n, k]
        j = int(np.argmax(np.abs(v) * weights))
        phi = v / (v[j] * weights[j])
        out.append(
            Mode(
                number=k + 1,
                frequency=float(abs(lam[k])),
                damped_frequency=float(lam[k].imag),
                damping_ratio=float(-lam[k].real / abs(lam[k])),
                dominant=MODE_COORDINATES[j],
                label=COORDINATE_LABELS[MODE_COORDINATES[j]],
                shape=tuple(float(x) for x in phi.real),
                shape_imag=tuple(float(x) for x in phi.imag),
                participation=tuple(float(x) for x in np.abs(phi) * weights),
            )
        )
    return out


def receptance(system: LinearSystem, omega: np.ndarray) -> np.ndarray:
    """``G(j omega) = C (j omega I - A)^-1 B`` at each angular frequency [length/force].

    Parameters
    ----------
    system : LinearSystem
        One engine's linearization (input: a force along +y at the cutting point; output: the
        cutting point's displacement along +y).
    omega : ndarray
        Angular frequencies [rad/time].

    Returns
    -------
    ndarray, complex, like ``omega``
    """
    A, B, C = (np.asarray(system[k], dtype=float) for k in ("A", "B", "C"))
    w = np.asarray(omega, dtype=float)
    lhs = 1j * w.reshape(-1, 1, 1) * np.eye(A.shape[0]) - A
    x = np.linalg.solve(lhs, np.broadcast_to(B.astype(complex), (w.size, *B.shape)))
    return (C @ x)[:, 0, 0].reshape(w.shape)


def static_compliance(system: LinearSystem) -> float:
    """The receptance at zero frequency, ``-C A^-1 B`` [length/force]."""
    A, B, C = (np.asarray(system[k], dtype=float) for k in ("A", "B", "C"))
    return float(-(C @ np.linalg.solve(A, B))[0, 0])


def frequency_grid(
    modes: Sequence[Sequence[Mode]], points: int = 400, refine: int = 21
) -> np.ndarray:
    """Angular frequencies for a receptance plot that resolve every resonance [rad/time].

    ``points`` log-spaced from a fifth of the slowest mode to five times the fastest, plus
    ``refine`` points across ``omega (1 -/+ 4 zeta)`` of each mode (its half-power band is
    ``omega (1 -/+ zeta)``), sorted and without repeats.

    Parameters
    ----------
    modes : sequence of sequences of Mode
        The modes the plot must resolve (e.g. at each of its positions).
    """
    flat = [m for ms in modes for m in ms]
    if not flat:
        raise ValueError("modes: no oscillatory mode to place the frequency grid")
    lo = 0.2 * min(m.frequency for m in flat)
    hi = 5.0 * max(m.frequency for m in flat)
    parts = [np.geomspace(lo, hi, points)]
    for m in flat:
        half = 4.0 * m.damping_ratio * m.frequency
        parts.append(np.linspace(m.frequency - half, m.frequency + half, refine))
    grid = np.unique(np.concatenate(parts))
    return grid[(grid >= lo) & (grid <= hi)]


def frf_indices(n_positions: int, count: int = FRF_POSITIONS) -> list[int]:
    """Indices of ``count`` positions of a map of ``n_positions``, evenly spread (all if fewer)."""
    if n_positions <= count:
        return list(range(n_positions))
    return sorted({int(round(x)) for x in np.linspace(0, n_positions - 1, count)})


def relative_differences(
    a: Sequence[Sequence[Mode]], b: Sequence[Sequence[Mode]]
) -> dict[str, float | int]:
    """Largest relative differences of frequency and damping ratio between two maps.

    Parameters
    ----------
    a, b : sequences (one per position, same positions) of sequences of Mode

    Returns
    -------
    dict
        ``frequency``, ``damping_ratio`` (max over positions and modes of ``|x_a / x_b - 1|``),
        ``positions_with_other_mode_count`` (positions where the numbers of modes differ;
        those are left out of the maxima).
    """
    df, dz, other = 0.0, 0.0, 0
    for ma, mb in zip(a, b, strict=True):
        if len(ma) != len(mb):
            other += 1
            continue
        for x, y in zip(ma, mb, strict=True):
            df = max(df, abs(x.frequency / y.frequency - 1.0))
            if y.damping_ratio != 0.0:
                dz = max(dz, abs(x.damping_ratio / y.damping_ratio - 1.0))
            elif x.damping_ratio != 0.0:
                dz = math.inf
    return {"frequency": df, "damping_ratio": dz, "positions_with_other_mode_count": other}


# --------------------------------------------------------------------------------------------
# Units of the results
# --------------------------------------------------------------------------------------------

#: The ``[units]`` labels that make a scenario SI (all four, compared exactly).
SI_LABELS: dict[str, str] = {"length": "m", "time": "s", "force": "N", "mass": "kg"}


@dataclass(frozen=True)
class DisplayUnits:
    """The units the modes, the receptance and their figures are written in.

    SI scenarios (:data:`SI_LABELS`) give frequencies in Hz and displacements in micrometres;
    any other scenario its own labels, frequencies in rad per its time unit.
    """

    si: bool
    frequency: str  # unit label of frequencies
    frequency_factor: float  # shown = factor * [rad/time]
    length: str  # unit label of positions s
    displacement: str  # unit label of displacements
    displacement_factor: float  # shown = factor * [length]
    compliance: str  # unit label of the receptance

    def frequency_of(self, omega: Any) -> Any:
        """Angular frequency [rad/time] (a float or an array) in the shown unit."""
        return omega * self.frequency_factor

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready labels (the factors are implied by them)."""
        return {
            "si": self.si,
            "frequency": self.frequency,
            "s": self.length,
            "displacement": self.displacement,
            "receptance": self.compliance,
            "damping_ratio": "-",
        }


def is_si(units: Units) -> bool:
    """Whether a scenario's ``[units]`` say SI: length m, time s, force N and mass kg."""
    return all(getattr(units, k) == v for k, v in SI_LABELS.items())


def display_units(units: Units) -> DisplayUnits:
    """The units results are shown in for a scenario's ``[units]`` (see :class:`DisplayUnits`)."""
    if is_si(units):
        return DisplayUnits(True, "Hz", 1.0 / (2.0 * math.pi), "m", "µm", 1e6, "µm/N")
    time = f"({units.time})" if " " in units.time or "/" in units.time else units.time
    force = f"({units.force})" if " " in units.force or "/" in units.force else units.force
    return DisplayUnits(
        False, f"rad/{time}", 1.0, units.length, units.length, 1.0, f"{units.length}/{force}"
    )


def frequencies(modes: Sequence[Sequence[Mode]]) -> np.ndarray:
    """Frequencies of a map as an array (positions, modes), NaN where a position has fewer."""
    width = max((len(ms) for ms in modes), default=0)
    out = np.full((len(modes), width), np.nan)
    for i, ms in enumerate(modes):
        out[i, : len(ms)] = [m.frequency for m in ms]
    return out


def mode_labels(modes: Sequence[Sequence[Mode]]) -> list[str]:
    """The label of each mode number over a map: the most frequent along the travel."""
    width = max((len(ms) for ms in modes), default=0)
    out = []
    for k in range(width):
        counts: dict[str, int] = {}
        for ms in modes:
            if k < len(ms):
                counts[ms[k].label] = counts.get(ms[k].label, 0) + 1
        out.append(max(counts, key=lambda lab: counts[lab]))
    return out


def frequency_ranges(
    positions: Sequence[float], modes: Sequence[Sequence[Mode]], units: DisplayUnits
) -> list[dict[str, Any]]:
    """Each mode number's lowest and highest frequency over a map, and where (shown units).

    Returns
    -------
    list of dict
        ``mode``, ``label`` (:func:`mode_labels`), ``min``, ``s_of_min``, ``max``, ``s_of_max``
        [shown frequency unit, length] and ``variation`` (``max / min - 1``) [-].
    """
    f = units.frequency_of(frequencies(modes))
    out = []
    for k, label in enumerate(mode_labels(modes)):
        i_lo, i_hi = int(np.nanargmin(f[:, k])), int(np.nanargmax(f[:, k]))
        lo, hi = float(f[i_lo, k]), float(f[i_hi, k])
        out.append(
            {"mode": k + 1, "label": label, "min": lo, "s_of_min": float(positions[i_lo]),
             "max": hi, "s_of_max": float(positions[i_hi]), "variation": hi / lo - 1.0}
        )  # fmt: skip
    return out
