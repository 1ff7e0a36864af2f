"""The servo drive's MJCF (``models/servo.xml``): its numbers applied by name, the model built.

docs/drive.md, "The two engines". :func:`build_servo_model` is
:func:`~feeddrive_mj.engines.mujoco.model.build_model` for a scenario with ``[drive]``: the
machine's numbers (:func:`~feeddrive_mj.engines.mujoco.model.apply_machine`), then the
drive's (:func:`apply_drive`).
"""

from __future__ import annotations

import mujoco
import numpy as np

from feeddrive_mj.engines.mujoco.callback import compile_without_callback
from feeddrive_mj.engines.mujoco.model import (
    apply_machine,
    joint_order,
    load_spec,
    strip_to_physics,
)
from feeddrive_mj.inputs.drive import Drive
from feeddrive_mj.inputs.scenario import Machine

#: The drive body's drawn size, for its (inert) rotational inertia: a cube of this side [L].
_DRIVE_CUBE = 0.1


def build_servo_model(machine: Machine, drive: Drive, physics_only: bool = False) -> mujoco.MjModel:
    """Compile ``models/servo.xml`` for ``machine`` and ``drive`` (physics only: the model the
    runs step, :func:`~feeddrive_mj.engines.mujoco.model.strip_to_physics`)."""
    spec = load_spec(servo=True)
    apply_machine(spec, machine)
    apply_drive(spec, machine, drive)
    if physics_only:
        strip_to_physics(spec)
    return compile_without_callback(spec)


def apply_drive(spec: mujoco.MjSpec, machine: Machine, drive: Drive) -> mujoco.MjSpec:
    """Set the servo drive's numbers of ``models/servo.xml`` by element name (docs/drive.md).

    Removes the ideal drive's actuator ``thrust`` (and its sensor), and the actuator
    ``velocity_integral`` of a drive without ``T_i``; the motor becomes a first-order filter
    (its activation F_m, time constant ``tau_c``) with a force lag. Modifies ``spec`` in place.
    """
    z_nut = machine.H - machine.H_P
    for name in ("thrust_force",):
        if spec.sensor(name) is not None:
            spec.delete(spec.sensor(name))
    if spec.actuator("thrust") is not None:
        spec.delete(spec.actuator("thrust"))
    body = spec.body("drive")
    body.pos = [0.0, 0.0, z_nut]
    body.explicitinertial = True
    body.mass = drive.m_d
    body.ipos = [0.0, 0.0, 0.0]
    body.inertia = [drive.m_d * (_DRIVE_CUBE * machine.L) ** 2 / 6.0] * 3
    spec.joint("u").damping = [drive.c_d, 0.0, 0.0]
    spec.site("drive_nut").pos = [machine.a, 0.0, 0.0]
    if spec.geom("drive_collar") is not None:
        spec.geom("drive_collar").pos = [machine.a, 0.0, 0.0]
    bias = np.zeros(10)
    bias[1], bias[2] = -drive.k_a, -drive.c_a
    spec.actuator("screw_nut").biasprm = bias
    motor = spec.actuator("motor")
    if drive.lag:
        motor.dyntype = mujoco.mjtDyn.mjDYN_FILTER
        dyn = np.zeros(10)
        dyn[0] = drive.tau_c
        motor.dynprm = dyn
    if not drive.integral:
        spec.delete(spec.actuator("velocity_integral"))
    home = spec.key("home")
    order = joint_order(spec)
    qpos = np.zeros(len(order))
    qpos[order.index("s")] = qpos[order.index("u")] = (machine.L - machine.l) / 2.0
    home.qpos = qpos
    home.ctrl = np.zeros(len(spec.actuators))
    home.act = np.zeros(sum(1 for a in spec.actuators if a.dyntype != mujoco.mjtDyn.mjDYN_NONE))
    return spec
