"""MuJoCo's own linearization of the machine with the table held: mass matrix, force derivatives.

The held machine
----------------
MuJoCo's equations of motion are ``M(q) qacc = F(q, v) + b(q) u``: ``M`` the joint-space mass
matrix (``mj_fullM``), ``F`` the smooth generalized force ``qfrc_smooth`` with ``ctrl = 0``
(springs and dampers of the joints and tendons, minus gravity and the velocity products, plus
the constant cutting force applied at site ``cutting_point`` with ``mj_applyFT``), ``b`` the
generalized force of the ball-screw actuator per unit control (``qfrc_actuator`` at
``ctrl = 1``) and ``u = f_P``. Holding the slide means ``qacc_s = 0`` with the thrust as the
unknown::

    u = -(M^-1 F)_s / (M^-1 b)_s,    qacc = P M^-1 F,    P = I - (M^-1 b) e_s^T / (M^-1 b)_s

No friction acts (the table stands still, sgn(0) = 0; docs/conventions.md).

The linearization
-----------------
About the static equilibrium (``qacc = 0``, found by Newton's method on the free
coordinates), with ``u`` fixed at the equilibrium's thrust ``u0`` in ``F``:
``K = -dF/dq`` (which includes the change of the thrust's moment arm, ``db/dq u0``) and
``D = -dF/dv``, by central differences of MuJoCo's ``qfrc_smooth``; then, with ``G`` the free
rows of ``P M^-1``::

    A = [[0, I], [-G K_f, -G D_f]]      B = [[0], [G J^T e]]      C = [-J_z,f, 0]

``J`` is the cutting point's translational Jacobian (``mj_jacSite``) and ``e`` the world's -z,
the paper's +y (docs/conventions.md). It is continuous-time and exact to the differences'
rounding (``mjd_transitionFD`` would linearize MuJoCo's discrete step instead, and refuses RK4).

The prescribed-thrust control callback is out of the way: this module never calls
``mj_forward`` (which calls ``mjcb_control``) but the four stages it is made of without the
callback (``mj_fwdPosition``, ``mj_fwdVelocity``, ``mj_fwdActuation``,
``mj_fwdAcceleration``; no constraints act in this model), on an ``MjData`` of its own.
"""

from __future__ import annotations

from collections.abc import Iterable

import mujoco
import numpy as np

from feeddrive_mj.contract import EQUILIBRIUM_KEYS, LinearSystem
from feeddrive_mj.engines.mujoco.model import build_model
from feeddrive_mj.engines.mujoco.physics import FeedDrive
from feeddrive_mj.inputs.scenario import Scenario
from feeddrive_mj.linearization import (
    HELD_COORDINATES,
    MAX_NEWTON,
    central_jacobian,
    held_steps,
    newton_to_rounding,
)

#: The free coordinates with the table held, in state order (shared with the other simulator).
COORDINATES = HELD_COORDINATES


class HeldMachine:
    """One scenario's MuJoCo model with the table held; not picklable (holds MjModel/MjData).

    Parameters
    ----------
    scenario : Scenario
        Machine and cutting force.
    """

    def __init__(self, scenario: Scenario) -> None:
        self.scenario = scenario
        machine = scenario.machine
        self.model = build_model(machine)
        self.data = mujoco.MjData(self.model)
        self.fd = FeedDrive(self.model, self.data)
        self.i_s = self.fd.dof_index("s")
        self.q_s = self.fd.qpos_index("s")
        self.free_q = np.array([self.fd.qpos_index(n) for n in COORDINATES])
        self.free_v = np.array([self.fd.dof_index(n) for n in COORDINATES])
        self.i_cut = int(self.model.site("cutting_point").id)
        self.i_table = int(self.model.body("table").id)
        self.i_thrust = int(self.model.actuator("thrust").id)
        cut = scenario.cutting
        # the cutting force in the world: -f_cx along x, f_cy along paper +y = world -z
        self.cut_force = np.array([-cut.f_cx, 0.0, -cut.f_cy])
        L = machine.L
        self.dq = held_steps(L)
        self.dv = self.dq * machine.natural_frequency_bound()

    # ------------------------------------------------------------------ MuJoCo's quantities
    def forces(self, qpos: np.ndarray, qvel: np.ndarray, ctrl: float) -> np.ndarray:
        """``qfrc_smooth`` at the state with the thrust control ``ctrl`` (a copy) [force].

        Runs the forward stages without the control callback; the cutting force enters
        ``qfrc_applied`` through ``mj_applyFT`` at the cutting point's current position.
        """
        m, d = self.model, self.data
        d.qpos[:] = qpos
        d.qvel[:] = qvel
        d.ctrl[self.i_thrust] = ctrl
        mujoco.mj_fwdPosition(m, d)
        d.qfrc_applied[:] = 0.0
        if self.cut_force.any():
            point = d.site_xpos[self.i_cut].copy()
            mujoco.mj_applyFT(
                m, d, self.cut_force, np.zeros(3), point, self.i_table, d.qfrc_applied
            )
        mujoco.mj_fwdVelocity(m, d)
        mujoco.mj_fwdActuation(m, d)
        mujoco.mj_fwdAcceleration(m, d)
        return d.qfrc_smooth.copy()

    def matrices(self, qpos: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(M, F, b)`` at ``qpos`` with zero velocity: mass matrix, ``qfrc_smooth`` at
        ``ctrl = 0`` and the thrust's generalized force per unit control."""
        zero = np.zeros(self.model.nv)
        b = self.forces(qpos, zero, 1.0)
        F = self.forces(qpos, zero, 0.0)
        M = np.zeros((self.model.nv, self.model.nv))
        mujoco.mj_fullM(self.model, self.data, M)
        return M, F, b - F

    def held_acceleration(self, qpos: np.ndarray) -> tuple[np.ndarray, float]:
        """``qacc`` (all dofs) at rest with the slide held, and the thrust ``u`` that holds it."""
        M, F, b = self.matrices(qpos)
        x = np.linalg.solve(M, F)
        y = np.linalg.solve(M, b)
        u = -x[self.i_s] / y[self.i_s]
        return x + y * u, float(u)

    # ------------------------------------------------------------------ statics
    def equilibrium(self, s: float) -> tuple[np.ndarray, float, float]:
        """The static equilibrium with the table held at ``s`` [length].

        Newton's method on the free coordinates' held accelerations, central-difference
        Jacobian, iterated until the residual stops falling.

        Returns
        -------
        qpos : ndarray
        thrust : float
            ``f_P`` that holds the table there [force].
        residual : float
            ``max |qacc|`` of the free coordinates [length/time^2, rad/time^2].
        """
        q = np.zeros(self.model.nq)
        q[self.q_s] = s

        def residual(x: np.ndarray) -> np.ndarray:
            qq = q.copy()
            qq[self.free_q] = x
            return self.held_acceleration(qq)[0][self.free_v]

        x, res = newton_to_rounding(residual, q[self.free_q], self.dq, MAX_NEWTON)
        qpos = q.copy()
        qpos[self.free_q] = x
        return qpos, self.held_acceleration(qpos)[1], res

    def equilibrium_values(self, qpos: np.ndarray, thrust: float) -> dict[str, float]:
        """The contract's equilibrium keys at ``qpos`` held by ``thrust`` (paper frame)."""
        self.forces(qpos, np.zeros(self.model.nv), thrust)
        state = self.fd.paper_state()
        return {k: state[k] for k in EQUILIBRIUM_KEYS}

    # ------------------------------------------------------------------ linearization
    def system(self, s: float) -> LinearSystem:
        """The linearization about the static equilibrium at ``s`` (see the module docstring)."""
        qpos, u0, _ = self.equilibrium(s)
        nv, n = self.model.nv, len(COORDINATES)
        M, _, b = self.matrices(qpos)

        def f_of_q(x: np.ndarray) -> np.ndarray:
            qq = qpos.copy()
            qq[self.free_q] = x
            return self.forces(qq, np.zeros(nv), u0)

        def f_of_v(x: np.ndarray) -> np.ndarray:
            vv = np.zeros(nv)
            vv[self.free_v] = x
            return self.forces(qpos, vv, u0)

        K = -central_jacobian(f_of_q, qpos[self.free_q].copy(), self.dq)
        D = -central_jacobian(f_of_v, np.zeros(n), self.dv)
        w = np.linalg.solve(M, b)
        P = np.eye(nv) - np.outer(w, np.eye(nv)[self.i_s]) / w[self.i_s]
        G = (P @ np.linalg.inv(M))[self.free_v]
        values = self.equilibrium_values(qpos, u0)  # also leaves the data at the equilibrium
        jacp = np.zeros((3, nv))
        mujoco.mj_jacSite(self.model, self.data, jacp, None, self.i_cut)
        A = np.zeros((2 * n, 2 * n))
        A[:n, n:] = np.eye(n)
        A[n:, :n] = -G @ K
        A[n:, n:] = -G @ D
        B = np.zeros((2 * n, 1))
        B[n:, 0] = G @ -jacp[2]
        C = np.zeros((1, 2 * n))
        C[0, :n] = -jacp[2, self.free_v]
        cut = self.data.site_xpos[self.i_cut]
        return {
            "s": float(s),
            "coordinates": COORDINATES,
            "A": A,
            "B": B,
            "C": C,
            "equilibrium": values,
            "cutting_point": (float(cut[0]), float(-cut[2])),
        }


def linear_systems(scenario: Scenario, positions: Iterable[float]) -> list[LinearSystem]:
    """MuJoCo's linearization about the static equilibrium at each position (one model).

    Parameters
    ----------
    scenario : Scenario
        Machine and cutting force.
    positions : iterable of float
        Held positions of A along the base [length].

    Returns
    -------
    list of LinearSystem
        Coordinates :data:`COORDINATES` (MuJoCo's joints), state ``(q, q')``.
    """
    held = HeldMachine(scenario)
    return [held.system(float(s)) for s in positions]
