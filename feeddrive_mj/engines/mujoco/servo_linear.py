"""MuJoCo's own linearization of the servo drive's closed loop (``models/servo.xml``).

docs/modes.md, "A servo drive". About the closed loop's rest on ``r = s``
(:meth:`~feeddrive_mj.engines.mujoco.servo.ServoEngine.rest`: Newton on ``qacc = 0`` and
``act_dot = 0`` with the servo callback installed), the continuous-time dynamics
``x = (qpos, qvel, act) -> dx/dt = (qvel, qacc, act_dot)`` of ``mj_forward`` (the callback's
loops, friction and cutting force, the screw-nut actuator's bias, the motor's filter and the
integrator's activation, all MuJoCo's own at every evaluation) are differentiated by central
differences: ``A``. The model's joints are hinges and slides, so ``d qpos / dt = qvel``
exactly. ``mjd_transitionFD`` would linearize the discrete RK4 step instead (it refuses RK4).

The inputs are forces at the site ``cutting_point``: ``qacc = M^-1 J^T e`` (``mj_solveM``,
``mj_jacSite``), with ``e`` the world's -z (the paper's +y: ``B``) or -x (the way f_cx acts:
``B_x``); no control reads an acceleration, so nothing else responds at once. The outputs
``C``, ``C_x`` are the site's displacement along the same directions, ``e . J``.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

import mujoco
import numpy as np

from feeddrive_mj.contract import LinearSystem
from feeddrive_mj.engines.mujoco.callback import control_callback
from feeddrive_mj.engines.mujoco.servo import ServoEngine
from feeddrive_mj.linearization import HELD_STEP, SERVO_RATE_STEP_OF_VS, central_jacobian

#: MuJoCo's activations by actuator: what each is in the closed loop's state.
ACTIVATION_NAMES = {"motor": "F_m", "velocity_integral": "z"}


def _steps(engine: ServoEngine, names: list[str]) -> np.ndarray:
    """Central-difference steps of ``(qpos, qvel, act)``: HELD_STEP L for lengths and HELD_STEP
    for angles; rates the position step times the drive's axial frequency, at most
    SERVO_RATE_STEP_OF_VS v_s; z and F_m the change of k_a HELD_STEP L in force (as the rest's)."""
    m, mc, dr = engine.model, engine.machine, engine.drive
    q = np.array([HELD_STEP if n in ("theta_B", "phi") else HELD_STEP * mc.L for n in names])
    omega = dr.axial_frequency(mc.M)
    v = np.minimum(q * omega, SERVO_RATE_STEP_OF_VS * dr.friction_velocity)
    acts = []
    for i in range(m.nu):
        if int(m.actuator_actadr[i]) >= 0:
            name = ACTIVATION_NAMES[m.actuator(i).name]
            force = HELD_STEP * mc.L * dr.k_a
            acts.append(force * dr.T_i / dr.K_v if name == "z" else force)
    return np.concatenate([q, v, acts])


def joint_names(model: Any) -> tuple[str, ...]:
    """The model's joint names in qpos order (every joint 1-dof)."""
    order = np.argsort([int(model.jnt_qposadr[j]) for j in range(model.njnt)], kind="stable")
    return tuple(model.joint(int(j)).name for j in order)


def activation_names(model: Any) -> tuple[str, ...]:
    """The closed loop's names of the activations, in ``act`` order (z, F_m)."""
    out = [""] * model.na
    for i in range(model.nu):
        adr = int(model.actuator_actadr[i])
        if adr >= 0:
            out[adr] = ACTIVATION_NAMES[model.actuator(i).name]
    return tuple(out)


def closed_loop_system(engine: ServoEngine, s: float) -> LinearSystem:
    """MuJoCo's closed loop at rest on ``r = s`` [length] (module docstring). The callback
    must be installed."""
    m, d = engine.model, engine.data
    nq, nv, na = m.nq, m.nv, m.na
    engine.rest(float(s))
    names = list(joint_names(m))
    x0 = np.concatenate([d.qpos, d.qvel, d.act])

    def f(x: np.ndarray) -> np.ndarray:
        d.qpos[:] = x[:nq]
        d.qvel[:] = x[nq : nq + nv]
        d.act[:] = x[nq + nv :]
        mujoco.mj_forward(m, d)
        return np.concatenate([d.qvel, d.qacc, d.act_dot])

    A = central_jacobian(f, x0.copy(), _steps(engine, names))
    f(x0)  # the data back at the rest
    values = engine.rest_values()
    jacp = np.zeros((3, nv))
    mujoco.mj_jacSite(m, d, jacp, None, engine.i_cut)
    n = nq + nv + na
    systems = {}
    for key, e in (("", np.array([0.0, 0.0, -1.0])), ("_x", np.array([-1.0, 0.0, 0.0]))):
        qacc = np.zeros(nv)
        mujoco.mj_solveM(m, d, qacc.reshape(1, -1), (e @ jacp).reshape(1, -1))
        B = np.zeros((n, 1))
        B[nq : nq + nv, 0] = qacc
        C = np.zeros((1, n))
        C[0, :nq] = e @ jacp
        systems["B" + key], systems["C" + key] = B, C
    cut = d.site_xpos[engine.i_cut]
    return {
        "s": float(s),
        "coordinates": tuple(names),
        "A": A,
        **systems,
        "controller": activation_names(m),
        "equilibrium": values,
        "cutting_point": (float(cut[0]), float(-cut[2])),
    }  # type: ignore[typeddict-item]


def closed_loop_systems(scenario: Any, positions: Iterable[float]) -> list[LinearSystem]:
    """:func:`closed_loop_system` at each position [length], on one model, the callback
    installed for the whole map."""
    engine = ServoEngine(scenario)
    with control_callback(engine.callback):
        return [closed_loop_system(engine, float(s)) for s in positions]
