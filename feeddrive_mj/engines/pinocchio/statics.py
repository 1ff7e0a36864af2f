"""The held table in Pinocchio: static equilibrium, its own linearization and the modes.

Holding the table means ``s'' = 0`` through the thrust, no friction (``sgn 0``) and zero
rates. With ``M`` Pinocchio's mass matrix (``crba``), ``F(q, v)`` every other generalized force
at a fixed thrust ``u`` (:meth:`~.dynamics.Dynamics.generalized_forces`: the Machine's springs,
dampers and cutting force, the thrust ``u b``, minus Pinocchio's ``nonLinearEffects``) and
``b = J_nut,x^T`` the thrust's generalized force per unit::

    u = -(M^-1 F)_s / (M^-1 b)_s,    P = I - (M^-1 b) e_s^T / (M^-1 b)_s,    G = (P M^-1)_free
    A = [[0, I], [-G K_f, -G D_f]]    B = [[0], [G J^T e]]    C = [-J_z,free, 0]

``K = -dF/dq`` and ``D = -dF/dv`` (free columns, ``u`` held at the equilibrium's thrust, so
``K`` includes the change of the thrust's and the cutting force's moment arms) by the central
differences shared with the other engines (:func:`feeddrive_mj.linearization.central_jacobian`);
``J`` the cutting point's Jacobian (Pinocchio's frame ``cutting_point``), ``e`` the world's -z
(the paper's +y). The same construction as MuJoCo's (:mod:`feeddrive_mj.engines.mujoco.linear`),
from Pinocchio's model: the two can only differ in the model.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from feeddrive_mj.contract import EQUILIBRIUM_KEYS, LinearSystem
from feeddrive_mj.engines.pinocchio import model
from feeddrive_mj.engines.pinocchio.dynamics import Dynamics
from feeddrive_mj.inputs.scenario import Scenario
from feeddrive_mj.linearization import (
    HELD_COORDINATES,
    MAX_NEWTON,
    central_jacobian,
    held_steps,
    modes_from_state_matrix,
    newton_to_rounding,
)

#: The free coordinates with the table held, in state order (shared with the other simulator).
COORDINATES = HELD_COORDINATES


class HeldMachine:
    """One scenario's Pinocchio model with the table held (not picklable).

    Parameters
    ----------
    scenario : Scenario
        Machine and cutting force.
    dynamics : Dynamics, optional
        The scenario's equations of motion (default: built from the scenario's machine).
    """

    def __init__(self, scenario: Scenario, dynamics: Dynamics | None = None) -> None:
        self.scenario = scenario
        self.dyn = (
            dynamics if dynamics is not None else Dynamics(scenario, model.build(scenario.machine))
        )
        i = self.dyn.i
        self.nv = self.dyn.nv
        self.i_s = i["s"]
        self.free = np.array([i[n] for n in COORDINATES])
        L = scenario.machine.L
        self.dq = held_steps(L)
        self.dv = self.dq * scenario.machine.natural_frequency_bound()

    def held_acceleration(self, q: np.ndarray) -> tuple[np.ndarray, float, float]:
        """Accelerations at rest with the table held at ``q``, the thrust and ``N``."""
        return self.dyn.accelerations(q, np.zeros(self.nv), 0.0, 0.0)

    def equilibrium(self, s: float) -> tuple[np.ndarray, float]:
        """The static equilibrium with the table held at ``s`` [length].

        Newton's method on the free coordinates' held accelerations with a central-difference
        Jacobian, iterated until the residual stops falling.

        Returns
        -------
        q : ndarray
            Pinocchio's coordinates there.
        residual : float
            ``max |qdd|`` of the free coordinates [length/time^2, rad/time^2].
        """
        q = np.zeros(self.nv)
        q[self.i_s] = s

        def residual(x: np.ndarray) -> np.ndarray:
            qq = q.copy()
            qq[self.free] = x
            return self.held_acceleration(qq)[0][self.free]

        x, res = newton_to_rounding(residual, q[self.free], self.dq, MAX_NEWTON)
        q[self.free] = x
        return q, res

    def values(self, q: np.ndarray) -> dict[str, float]:
        """The contract's equilibrium keys at the held state ``q`` (paper frame)."""
        _, f_p, n_load = self.held_acceleration(q)
        i = self.dyn.i
        out = {name: float(q[i[name]]) for name in ("h1", "h3", "h5", "theta_B")}
        out["theta_M"] = float(q[i["theta_B"]] + q[i["phi"]])
        out["f_P"] = f_p
        out["N"] = n_load
        return {k: out[k] for k in EQUILIBRIUM_KEYS}

    def system(self, s: float) -> LinearSystem:
        """The linearization about the static equilibrium at ``s`` (module docstring)."""
        dyn, free, n = self.dyn, self.free, len(COORDINATES)
        q0, _ = self.equilibrium(s)
        values = self.values(q0)
        u0 = values["f_P"]
        zero = np.zeros(self.nv)

        def f_of_q(x: np.ndarray) -> np.ndarray:
            qq = q0.copy()
            qq[free] = x
            return dyn.generalized_forces(qq, zero, u0)

        def f_of_v(x: np.ndarray) -> np.ndarray:
            vv = zero.copy()
            vv[free] = x
            return dyn.generalized_forces(q0, vv, u0)

        K = -central_jacobian(f_of_q, q0[free].copy(), self.dq)
        D = -central_jacobian(f_of_v, np.zeros(n), self.dv)
        M = dyn.mass_matrix(q0)
        dyn.kinematics(q0)
        b = dyn.thrust_direction()
        jac = dyn.cutting_jacobian().copy()
        cut = dyn.data.oMf[dyn.f_cut].translation.copy()
        w = np.linalg.solve(M, b)
        P = np.eye(self.nv) - np.outer(w, np.eye(self.nv)[self.i_s]) / w[self.i_s]
        G = (P @ np.linalg.inv(M))[free]
        A = np.zeros((2 * n, 2 * n))
        A[:n, n:] = np.eye(n)
        A[n:, :n] = -G @ K
        A[n:, n:] = -G @ D
        B = np.zeros((2 * n, 1))
        B[n:, 0] = G @ -jac[2]
        C = np.zeros((1, 2 * n))
        C[0, :n] = -jac[2, free]
        return {
            "s": float(s),
            "coordinates": COORDINATES,
            "A": A,
            "B": B,
            "C": C,
            "equilibrium": values,
            "cutting_point": (float(cut[0]), float(-cut[2])),
        }

    def modes(self, s: float) -> list[dict[str, Any]]:
        """Oscillatory modes of :meth:`system` at ``s``, sorted by frequency, with shapes
        (lengths in units of L; the last coordinate the joint ``phi``)."""
        L = self.scenario.machine.L
        return modes_from_state_matrix(self.system(s)["A"], COORDINATES, (L, L, 1.0, L, 1.0))
