"""The machine: the paper's physical parameters, by symbol, in any consistent units.

Engine-neutral (standard library only). :data:`MACHINE_FIELDS` (defined in
:mod:`feeddrive_mj.contract`, which the reference reads too) is the one table of the keys, their
meaning, dimension and check; :class:`Machine` holds the values, one field per key.
"""

from __future__ import annotations

import math
from dataclasses import make_dataclass

from feeddrive_mj.contract import MACHINE_FIELDS

__all__ = ["MACHINE_FIELDS", "Machine"]

#: The dataclass of the fields, one float per key of :data:`MACHINE_FIELDS` in its order;
#: :class:`Machine` adds the derived quantities.
_MachineFields = make_dataclass(
    "_MachineFields",
    [(k, float) for k in MACHINE_FIELDS],
    frozen=True,
    namespace={"__module__": __name__},
)


class Machine(_MachineFields):
    """Machine parameters, in the paper's symbols and any consistent units.

    Parameters
    ----------
    m : float
        Mass of the base [mass].
    M : float
        Mass of the table [mass].
    L : float
        Length of the base [length].
    a, b : float
        Distances from the table's left end A to its mass centre P and from P to its right end,
        along the table; the table length is ``l = a + b`` [length].
    c : float
        Distance from A to the cutting point, along the table [length].
    H : float
        Height of P above the guideway line [length].
    H_P : float
        Distance of the ball-screw nut below P [length].
    H_W : float
        Height of the cutting point above P [length].
    I_B, I_M : float
        Moments of inertia of the base about Q and of the table about P [mass length^2].
    k1, k2, k3 : float
        Stiffness of each guideway interface, each vertical support, the horizontal support
        [force/length].
    c1, c2, c3 : float
        The matching viscous damping coefficients [force time/length].
    mu : float
        Guideway friction coefficient [-].
    g : float
        Gravitational acceleration, along +y (down) [length/time^2].
    """

    @property
    def l(self) -> float:  # noqa: E743 - the paper's symbol
        """Table length ``l = a + b`` [length]."""
        return self.a + self.b

    def natural_frequency_bound(self) -> float:
        """Largest uncoupled natural frequency of the machine [rad/time].

        The table's heave-pitch pair on its interfaces is bounded by the trace of its
        ``M^-1 K`` (2 k1 / M + k1 (a^2 + b^2) / I_M, in coordinates where the mass matrix is
        diagonal); the base's modes by their single-coordinate values. It only sets the default
        time steps: docs/convergence.md compares it with the coupled eigenvalues.
        """
        return math.sqrt(max(self._frequency_terms().values()))

    def _frequency_terms(self) -> dict[str, float]:
        """The squared frequencies of :meth:`natural_frequency_bound`, keyed by the mass or
        inertia each divides by (the table's pair: by the larger of its two terms)."""
        table_heave = 2.0 * self.k1 / self.M
        table_pitch = self.k1 * (self.a**2 + self.b**2) / self.I_M
        return {
            "machine.M" if table_heave >= table_pitch else "machine.I_M": table_heave + table_pitch,
            "machine.m": max(2.0 * self.k2, self.k3) / self.m,  # base heave, base sway
            "machine.I_B": self.k2 * self.L**2 / 2.0 / self.I_B,  # base pitch about Q
        }

    def frequency_key(self) -> str:
        """The key that sets :meth:`natural_frequency_bound`, for messages about time steps."""
        terms = self._frequency_terms()
        return max(terms, key=lambda k: terms[k])
