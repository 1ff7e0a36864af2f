"""The feed drive's equations of motion in Pinocchio: the forces from the Machine, two ``aba``.

Pinocchio supplies the rigid-body part: the kinematics (``computeJointJacobians``, frame
placements), the mass matrix and the bias forces with gravity inside ``aba``. Every other force
is computed here from the :class:`~feeddrive_mj.inputs.machine.Machine` and applied as a
generalized force ``tau`` (Pinocchio's model has none of them, :mod:`.model`):

- the springs and dampers, linear in the joint coordinates (eqs 17 and 21, as in the MJCF
  file's joint stiffness and fixed tendons; docs/mujoco-model.md)::

      f12 = k1 h1 + c1 h1'           f34 = k1 (h1 + l phi) + c1 (h1' + l phi')
      f56 = k2 h3 + c2 h3'           f78 = k2 (h3 + L theta_B) + c2 (h3' + L theta_B')
      f9  = k3 h5 + c3 h5'

  each ``k (w . q) + c (w . v)`` with ``w`` its coefficients over the joints, so
  ``tau = -K q - C v`` with ``K = sum k w w^T``, ``C = sum c w w^T``; ``N = f12 + f34`` (the
  signed normal load);

- the guideway friction ``F t_B`` with ``F = -mu N sgn(V)``, on the table and (reaction) on
  the base at the guideway point ``D + s t_B``, through Pinocchio's spatial Jacobians of both
  bodies (:meth:`Dynamics.point_forces`);
- the constant cutting force ``(-f_cx, 0, -f_cy)`` (world; the paper's +y is world -z) at the
  frame ``cutting_point``: ``tau += J_cut^T f``;
- the ball-screw thrust ``f_P`` along world x at the frame ``nut``, reaction to the ground:
  ``tau += f_P J_nut,x^T``. The accelerations are affine in ``f_P``, so two ``aba`` calls
  (``f_P = 0`` and ``f_P = 1``) give ``s'' = x + y f_P`` and ``f_P = (a - x) / y`` makes
  ``s''`` equal the program's ``a`` exactly, at every evaluation (the MuJoCo side does the
  same at every RK4 stage).

Imports numpy and pinocchio.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from feeddrive_mj.engines.pinocchio.model import JOINTS, ParsedModel
from feeddrive_mj.inputs.scenario import Scenario

#: Point Jacobians in world axes (a frame's origin) and spatial Jacobians (twists at the world
#: origin), Pinocchio's conventions.
_WORLD = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
_SPATIAL = pin.ReferenceFrame.WORLD


class Dynamics:
    """One scenario's equations of motion on Pinocchio's model (not picklable).

    Parameters
    ----------
    scenario : Scenario
        Machine and cutting force.
    parsed : ParsedModel
        Pinocchio's model of the scenario's machine (:func:`.model.build`).
    """

    def __init__(self, scenario: Scenario, parsed: ParsedModel) -> None:
        self.scenario = scenario
        self.parsed = parsed
        self.model, self.data = parsed.model, parsed.data
        self.nv = int(self.model.nv)
        mc = scenario.machine
        self.machine = mc
        self.i = {name: parsed.q[name] for name in JOINTS}
        self.i_s = self.i["s"]
        self.K, self.C, self.n_k, self.n_c = self._spring_matrices()
        cut = scenario.cutting
        self.cut_force = np.array([-cut.f_cx, 0.0, -cut.f_cy])
        self.has_cutting = bool(cut.f_cx != 0.0 or cut.f_cy != 0.0)
        self.j_base, self.j_table = parsed.joint_ids["base"], parsed.joint_ids["table"]
        self.f_nut, self.f_cut = parsed.frame_ids["nut"], parsed.frame_ids["cutting_point"]

    # ------------------------------------------------------------------ forces
    def _spring_matrices(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``K``, ``C`` (generalized ``tau = -K q - C v``) and the rows ``N = nK q + nC v``.

        Each spring-damper of the machine stretches by ``w . q`` (``w`` its coefficients over
        the joints, eqs 17 and 21) and adds ``k w w^T`` to ``K``, ``c w w^T`` to ``C``.
        """
        mc, i, nv = self.machine, self.i, self.nv

        def w(**coef: float) -> np.ndarray:
            out = np.zeros(nv)
            for name, x in coef.items():
                out[i[name]] = x
            return out

        interfaces = [w(h1=1.0), w(h1=1.0, phi=mc.l)]  # f1, f2 at A; f3, f4 at the right end
        springs = [(mc.k1, mc.c1, x) for x in interfaces]
        springs += [(mc.k2, mc.c2, w(h3=1.0)), (mc.k2, mc.c2, w(h3=1.0, theta_B=mc.L))]
        springs += [(mc.k3, mc.c3, w(h5=1.0))]  # f9, f10
        K = sum(k * np.outer(x, x) for k, _, x in springs)
        C = sum(c * np.outer(x, x) for _, c, x in springs)
        n_k = mc.k1 * sum(interfaces)
        n_c = mc.c1 * sum(interfaces)
        return K, C, n_k, n_c

    def springs(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, float]:
        """Generalized spring and damper forces (Pinocchio's ``v`` order) and ``N`` [force]."""
        return -(self.K @ q) - self.C @ v, float(self.n_k @ q + self.n_c @ v)

    def kinematics(self, q: np.ndarray) -> None:
        """Joint Jacobians and frame placements at ``q`` (what :meth:`point_forces` reads)."""
        pin.computeJointJacobians(self.model, self.data, q)
        pin.updateFramePlacements(self.model, self.data)

    def thrust_direction(self) -> np.ndarray:
        """The thrust's generalized force per unit f_P: ``J_nut,x`` (after :meth:`kinematics`)."""
        return pin.getFrameJacobian(self.model, self.data, self.f_nut, _WORLD)[0].copy()

    def cutting_jacobian(self) -> np.ndarray:
        """The cutting point's translational Jacobian, world axes (after :meth:`kinematics`)."""
        return pin.getFrameJacobian(self.model, self.data, self.f_cut, _WORLD)[:3]

    def point_forces(self, q: np.ndarray, friction: float) -> np.ndarray:
        """Generalized force of the friction ``friction t_B`` (on the table at the guideway point,
        its reaction on the base) and of the cutting force (after :meth:`kinematics`).

        The friction pair acts at one point ``p``: its generalized force is
        ``(J_table - J_base)^T (f, p x f)`` with the bodies' spatial Jacobians (Pinocchio's
        ``WORLD`` convention: twists at the world origin) and the wrench about that origin.
        """
        tau = np.zeros(self.nv)
        if friction != 0.0:
            base = self.data.oMi[self.j_base]
            t_b = base.rotation[:, 0]
            p = base.translation + q[self.i_s] * t_b  # D + s t_B
            m, d = self.model, self.data
            J = pin.getJointJacobian(m, d, self.j_table, _SPATIAL)
            J -= pin.getJointJacobian(m, d, self.j_base, _SPATIAL)
            px, py, pz = p.tolist()
            fx, fy, fz = (friction * t_b).tolist()
            wrench = [fx, fy, fz, py * fz - pz * fy, pz * fx - px * fz, px * fy - py * fx]
            tau += J.T @ np.array(wrench)
        if self.has_cutting:
            tau += self.cutting_jacobian().T @ self.cut_force
        return tau

    # ------------------------------------------------------------------ accelerations
    def accelerations(
        self, q: np.ndarray, v: np.ndarray, a: float, mu_sgn: float
    ) -> tuple[np.ndarray, float, float]:
        """Accelerations with ``s'' = a`` imposed by the thrust, the thrust and ``N``.

        Parameters
        ----------
        q, v : ndarray
            Pinocchio's coordinates and rates (the MJCF joints in file order).
        a : float
            The program's acceleration [length/time^2].
        mu_sgn : float
            ``mu sgn(V)`` of the current piece (0 when the table is held).

        Returns
        -------
        tuple
            ``(qdd, f_P, N)``: accelerations (nv), thrust [force], normal load [force].
        """
        self.kinematics(q)
        tau, n_load = self.springs(q, v)
        tau += self.point_forces(q, -mu_sgn * n_load)
        m, d, i_s = self.model, self.data, self.i["s"]
        x = pin.aba(m, d, q, v, tau).copy()
        y = pin.aba(m, d, q, v, tau + self.thrust_direction()) - x
        f_p = (a - x[i_s]) / y[i_s] if y[i_s] != 0.0 else math.nan
        return x + f_p * y, float(f_p), n_load

    # ------------------------------------------------------------------ the held machine
    def generalized_forces(self, q: np.ndarray, v: np.ndarray, f_p: float) -> np.ndarray:
        """Every generalized force but inertia at ``(q, v)`` with the thrust ``f_p`` and no
        friction: springs, dampers, cutting, thrust, minus gravity and velocity products
        (Pinocchio's ``nonLinearEffects``) [force]. ``M(q) qdd`` equals it."""
        self.kinematics(q)
        tau, _ = self.springs(q, v)
        tau += self.point_forces(q, 0.0) + f_p * self.thrust_direction()
        return tau - pin.nonLinearEffects(self.model, self.data, q, v)

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """Pinocchio's joint-space mass matrix at ``q`` (``crba``, both triangles)."""
        M = pin.crba(self.model, self.data, q)
        return np.triu(M) + np.triu(M, 1).T
