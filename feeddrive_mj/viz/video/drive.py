"""The servo drive in a video: the drive on the screw, the screw-nut spring, magnified.

A run with ``[drive] type = "servo"`` (docs/drive.md) has one more coordinate, the drive's u
(the nut's travel set by the screw's rotation), and one more spring, the screw-nut interface,
stretched by ``u - xi`` (xi = X_T - a, the world-x displacement of the table's nut point T).
The render model adds the drive body of ``models/servo.xml`` (joint ``u``, its collar on the
screw) and draws (docs/video.md, "The servo drive"):

- the collar, recoloured :data:`~feeddrive_mj.viz.style.DRIVE_RGB`, moved along the screw to
  sit :data:`REST_GAP` l behind the table's nut block when the screw-nut spring is
  unstretched, and the spring between them (a drawn tendon, as the support springs);
- ``u`` posed so that the collar's offset from the drawn nut is X (u - xi): the screw-nut
  deflection magnified by the same factor X as every other deflection, the travel true scale;
- the front rail translucent (:data:`FRONT_RAIL_ALPHA`): the screw, the nut and the collar
  run between the rails, below their tops, where the edge-on views would not see them.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import numpy as np

from feeddrive_mj.viz.style import DRIVE_RGB

if TYPE_CHECKING:
    from feeddrive_mj.inputs.drive import Drive
    from feeddrive_mj.inputs.scenario import Machine
    from feeddrive_mj.results import Response

#: The drive's joint in models/servo.xml; its qpos is the drive coordinate u.
DRIVE_JOINT = "u"
#: Gap between the collar's face and the nut block's face when the screw-nut spring is
#: unstretched, in table lengths l [-]: twice the largest deflection the automatic factor draws
#: (5 % of l), so that at that factor the collar never reaches the nut.
REST_GAP = 0.1
#: The collar's radius and half length, as fractions of the nut block's half height and half
#: length [-] (models/servo.xml: 0.009 and 0.004 L beside the nut block's 0.012 and 0.008).
COLLAR_SIZE = (0.75, 0.5)
#: The drawn screw-nut spring's radius, a fraction of the collar's [-]: wider than the screw.
SPRING_RADIUS = 0.8
#: Opacity of the front rail in a servo video (the screw and the nut show through it) [-].
FRONT_RAIL_ALPHA = 0.3
#: Render-only elements of the drawn screw-nut spring (sites and the tendon between them).
SPRING_NAMES = ("video/collar_face", "video/nut_face", "video/screw_nut_spring")


def nut_offset(q: Mapping[str, np.ndarray], machine: Machine) -> np.ndarray:
    """``xi - s``: the world-x displacement of the nut point T less the travel s [length].

    ``X_T = h5 + s cos thB - h1 sin thB + a cos thM + (H - H_P) sin thM`` and ``xi = X_T - a``
    (docs/drive.md), written in the small terms, without the cancellation of xi and s (both of
    the travel's size). ``q`` holds ``s``, ``h5``, ``h1``, ``theta_B`` and ``theta_M`` (or ``phi``
    = theta_M - theta_B, as the render pose does).
    """
    thb = np.asarray(q["theta_B"])
    thm = np.asarray(q["theta_M"]) if "theta_M" in q else thb + np.asarray(q["phi"])
    e = machine.H - machine.H_P
    return (
        np.asarray(q["s"]) * (np.cos(thb) - 1.0)
        + np.asarray(q["h5"])
        - np.asarray(q["h1"]) * np.sin(thb)
        + machine.a * (np.cos(thm) - 1.0)
        + e * np.sin(thm)
    )


def screw_nut_deflection(signals: Mapping[str, np.ndarray], machine: Machine) -> np.ndarray:
    """``u - xi``, the screw-nut spring's stretch along world x [length] (its force
    ``k_a (u - xi)`` plus the damper's)."""
    return (np.asarray(signals["u"]) - np.asarray(signals["s"])) - nut_offset(signals, machine)


def drive_pose(
    response: Response,
    times: np.ndarray,
    drawn: Mapping[str, np.ndarray],
    magnify: float,
    machine: Machine,
) -> np.ndarray:
    """The render qpos of ``u`` at ``times``: the drawn nut's xi plus X (u - xi) [length].

    Parameters
    ----------
    response : Response
        A servo run's response (its signals ``u``, ``s`` and the deflections).
    times : ndarray
        Frame times [time].
    drawn : mapping of ndarray
        The render pose of the machine at ``times`` (:func:`~.scene.joint_values`: s true
        scale, deflections times X).
    magnify : float
        Deflection factor X [-].
    machine : Machine
        For a, H and H_P [length].
    """
    dev = np.interp(times, response.time, screw_nut_deflection(response.signals, machine))
    return np.asarray(drawn["s"]) + nut_offset(drawn, machine) + magnify * dev


def add_drive(
    spec: Any, machine: Machine, drive: Drive, ghost: tuple[str, list[float], float] | None
) -> None:
    """Add the drive body of ``models/servo.xml`` to the render spec, drawn (module docstring).

    The drive's numbers are applied as a run applies them
    (:func:`~feeddrive_mj.engines.mujoco.servo_model.apply_drive`); its actuators, keyframe
    and sensors are dropped (nothing is simulated), and the body is attached under its own
    names (``drive``, ``u``, ``drive_collar``, ``drive_nut``). With ``ghost`` = (prefix, RGBA,
    shrink) a second copy (the ghost's drive, joint ``prefix + "u"``) carries only its collar,
    in that colour, ``shrink`` smaller so that it hides inside the solid's where the engines
    agree. Modifies ``spec`` in place.
    """
    servo = _servo_spec(machine, drive)
    body = _attach(spec, servo, "servo/", "")
    nut = spec.geom("nut_block")
    nut_half_x, nut_half_z = float(nut.size[0]), float(nut.size[2])
    collar = spec.geom("drive_collar")
    radius, half = COLLAR_SIZE[0] * nut_half_z, COLLAR_SIZE[1] * nut_half_x
    face = machine.a - nut_half_x - REST_GAP * machine.l  # collar face at rest, drive frame
    collar.material = ""
    collar.rgba = [*DRIVE_RGB, 1.0]
    collar.size = [radius, half, 0.0]
    collar.pos = [face - half, 0.0, 0.0]
    body.add_site(name=SPRING_NAMES[0], pos=[face, 0.0, 0.0], group=4)
    table = spec.body("table")
    table.add_site(name=SPRING_NAMES[1], pos=[machine.a - nut_half_x, 0.0, nut.pos[2]], group=4)
    # drawn around the screw (radius 0.006 L), inside the collar (0.009 L)
    spring = spec.add_tendon(
        name=SPRING_NAMES[2], material="spring_mat", width=SPRING_RADIUS * radius, group=2
    )
    spring.wrap_site(SPRING_NAMES[0])
    spring.wrap_site(SPRING_NAMES[1])
    rail = spec.geom("base_rail_front")
    rail.rgba = [*spec.material(rail.material).rgba[:3], FRONT_RAIL_ALPHA]
    rail.material = ""
    if ghost is not None:
        _ghost_drive(spec, _servo_spec(machine, drive), *ghost)


def _attach(spec: Any, servo: Any, prefix: str, name_prefix: str) -> Any:
    """Attach the servo spec's body ``drive`` to ``spec``, its elements named ``name_prefix``
    + their names. Attaching copies every asset and custom number of the servo spec under
    ``prefix``: those copies are dropped."""
    body = spec.worldbody.add_frame().attach_body(servo.body("drive"), prefix, "")
    for el in [body, *body.joints, *body.geoms, *body.sites]:
        el.name = name_prefix + el.name.removeprefix(prefix)
    copies = [*spec.materials, *spec.textures, *spec.numerics]
    for el in [m for m in copies if m.name.startswith(prefix)]:
        spec.delete(el)
    return body


def _servo_spec(machine: Machine, drive: Drive) -> Any:
    """models/servo.xml with the machine's and the drive's numbers, without what acts."""
    from feeddrive_mj.engines.mujoco import model as fd_model
    from feeddrive_mj.engines.mujoco.servo_model import apply_drive

    servo = fd_model.load_spec(servo=True)
    fd_model.apply_machine(servo, machine)
    apply_drive(servo, machine, drive)
    for el in [*servo.actuators, *servo.keys, *servo.sensors]:
        servo.delete(el)
    return servo


def _ghost_drive(spec: Any, servo: Any, prefix: str, rgba: list[float], shrink: float) -> None:
    """The ghost's drive: a copy of the drive body with only its collar, translucent and
    smaller; the ghost's front rail is removed (it would tint the view through the rail)."""
    body = _attach(spec, servo, "servo-ghost/", prefix)
    solid = spec.geom("drive_collar")
    collar = spec.geom(prefix + "drive_collar")
    collar.material = ""
    collar.rgba = rgba
    collar.size = [solid.size[0] * (1 - shrink), solid.size[1] * (1 - shrink), 0.0]
    collar.pos = solid.pos
    for el in body.sites:
        spec.delete(el)
    rail = spec.geom(prefix + "base_rail_front")
    if rail is not None:
        spec.delete(rail)
