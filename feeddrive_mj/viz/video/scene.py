"""The render model of a video: the machine posed from a run, its ghost, and the magnification.

- The machine of ``models/scene.xml`` posed from the MuJoCo run (:func:`joint_values`). The
  travel ``s`` is drawn at true scale; every deflection (h5, h3, theta_B, h1, phi = theta_M -
  theta_B, the values as the run reports them, so including the static sag) is multiplied by
  one factor X. The pose is set on a render-only MjData and placed with ``mj_kinematics`` (no
  physics is stepped).
- The reference solution as a translucent ghost of the base and the table, same X
  (:func:`build_render_model`). The ghost is slightly thinner in depth than the solid, so where
  the engines agree it hides inside it.
- A plain backdrop and the undeformed guideway line instead of the scene's floor and sky.

The factor X is automatic by default (:func:`auto_magnification`): the largest spring
deflection of either engine (h1 and h1 + l phi at the interfaces, h3 and h3 + L theta_B at the
supports, h5) is drawn as :data:`AUTO_MAGNIFY_FRACTION` of the table length l, rounded down to
a 1-2-2.5-5 value, and capped so that no magnified rotation exceeds :data:`MAX_AUTO_ROTATION`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from feeddrive_mj.viz.style import BACKDROP_RGB, GHOST_ALPHA, GHOST_RGB, GUIDEWAY_LINE_RGB
from feeddrive_mj.viz.video.backend import RenderBackendError
from feeddrive_mj.viz.video.drive import DRIVE_JOINT, add_drive, screw_nut_deflection
from feeddrive_mj.viz.video.encode import VideoOptionError
from feeddrive_mj.viz.video.options import check_positive, nice

if TYPE_CHECKING:
    from feeddrive_mj.inputs.drive import Drive
    from feeddrive_mj.inputs.scenario import Machine
    from feeddrive_mj.results import Response

#: The largest deflection is drawn as this fraction of the table length l [-].
AUTO_MAGNIFY_FRACTION = 0.05
#: The automatic factor is capped so that no magnified rotation exceeds this [rad]
#: (sin and tan differ from the angle by < 0.2 %: the linear model still looks right).
MAX_AUTO_ROTATION = 0.1
#: A user-given factor may not make a rotation exceed this [rad] (1 - cos = 12 %).
MAX_ROTATION = 0.5
#: The render-only orthographic cameras of the default layout: the whole machine over a
#: close-up of the table that follows its travel s (placed by :mod:`.layout`).
VIEW_CAMERAS = ("video/machine", "video/closeup")
#: Shadow map size of the render-only model [px] (the scene's default is 4096).
SHADOW_SIZE = 1024
#: Deflection joints of models/feeddrive.xml, magnified; ``s`` is drawn at true scale.
DEFLECTION_JOINTS = ("h5", "h3", "theta_B", "h1", "phi")
#: The ghost is this fraction of the solid's depth (world y), so it hides inside the solid.
GHOST_DEPTH_FRACTION = 0.8
#: The ghost's boxes are this much shorter and thinner (x, z) than the solid's [-].
GHOST_SHRINK = 0.02
#: Prefix of the ghost's elements in the render-only model.
GHOST_PREFIX = "ghost/"


# --------------------------------------------------------------------------------------------
# Magnification
# --------------------------------------------------------------------------------------------


def deflections(response: Response, machine: Machine) -> dict[str, np.ndarray]:
    """The spring deflections of one engine's response [length].

    h1 and h1 + l phi (left and right guideway interfaces), h3 and h3 + L theta_B (left and
    right base supports) and h5 (horizontal support): the displacements X multiplies; a servo
    run's also the screw-nut spring's u - xi (:func:`~.drive.screw_nut_deflection`).
    """
    sig = response.signals
    phi = sig["theta_M"] - sig["theta_B"]
    out = {
        "h1": sig["h1"],
        "h1 + l phi": sig["h1"] + machine.l * phi,
        "h3": sig["h3"],
        "h3 + L theta_B": sig["h3"] + machine.L * sig["theta_B"],
        "h5": sig["h5"],
    }
    if DRIVE_JOINT in sig:
        out["u - xi"] = screw_nut_deflection(sig, machine)
    return out


def max_rotation(responses: Sequence[Response]) -> float:
    """The largest |theta_M|, |theta_B| and |phi| of the responses [rad] (unmagnified)."""
    out = 0.0
    for r in responses:
        sig = r.signals
        for v in (sig["theta_M"], sig["theta_B"], sig["theta_M"] - sig["theta_B"]):
            out = max(out, float(np.max(np.abs(v))))
    return out


def auto_magnification(responses: Sequence[Response], machine: Machine) -> float:
    """The automatic deflection factor X [-] (see the module docstring).

    Parameters
    ----------
    responses : sequence of Response
        The engines drawn (MuJoCo and the reference ghost).
    machine : Machine
        For the table length l and the base length L [length].
    """
    d_max = max(
        float(np.max(np.abs(v))) for r in responses for v in deflections(r, machine).values()
    )
    if not math.isfinite(d_max):
        raise ValueError("magnify: the response contains non-finite deflections")
    if d_max <= 0.0:
        return 1.0
    x = AUTO_MAGNIFY_FRACTION * machine.l / d_max
    rot = max_rotation(responses)
    if rot > 0.0:
        x = min(x, MAX_AUTO_ROTATION / rot)
    return nice(x, (1.0, 2.0, 2.5, 5.0), "floor") if x >= 1.0 else x


def magnification(
    responses: Sequence[Response], machine: Machine, magnify: float | None = None
) -> tuple[float, float]:
    """The factor X drawn and the largest magnified rotation [rad].

    Parameters
    ----------
    responses : sequence of Response
        The engines drawn.
    machine : Machine
        For the lengths l and L [length].
    magnify : float, optional
        The user's factor X [-]; default :func:`auto_magnification`.

    Raises
    ------
    VideoOptionError
        ``magnify`` is not a number > 0, or turns the machine by more than :data:`MAX_ROTATION`
        (the message gives the largest allowed factor).
    """
    user_x = check_positive("magnify", magnify)
    x = user_x if user_x is not None else auto_magnification(responses, machine)
    rot = max_rotation(responses)
    if x * rot > MAX_ROTATION:
        raise VideoOptionError(
            f"magnify: {x:g} turns the machine by up to {x * rot:.2f} rad "
            f"(at most {MAX_ROTATION} rad); use at most {MAX_ROTATION / rot:.3g}"
        )
    return x, x * rot


# --------------------------------------------------------------------------------------------
# The render-only model
# --------------------------------------------------------------------------------------------


def _machine_spec(machine: Machine) -> Any:
    """models/scene.xml with the machine applied, as an MjSpec (the model owner's loader)."""
    from feeddrive_mj.engines.mujoco import model as fd_model

    spec = fd_model.load_spec(scene=True)
    fd_model.apply_machine(spec, machine)
    return spec


def _subtree_bodies(body: Any) -> list[Any]:
    out = [body]
    for child in body.bodies:
        out += _subtree_bodies(child)
    return out


def _joint_body(spec: Any, joint: str) -> Any:
    j = spec.joint(joint)
    if j is None:
        raise RenderBackendError(f"model: joint {joint!r} is missing from the machine file")
    return j.parent


def _make_ghost(spec: Any) -> None:
    """Attach a translucent copy of the base and the table, prefixed :data:`GHOST_PREFIX`.

    Only the box geoms of the base and table bodies (those carrying the deflection joints:
    slabs, rails, nut, workpiece; not the spring cylinders) are kept;
    their colour becomes :data:`GHOST_RGB`, opacity :data:`GHOST_ALPHA`, and each box is made
    :data:`GHOST_DEPTH_FRACTION` as deep (world y) so the ghost hides inside the solid where
    the engines agree. Sites, cameras and lights of the copy are dropped.
    """
    import mujoco

    ghost = spec.copy()
    base = _joint_body(ghost, "h5")
    table = _joint_body(ghost, "s")
    keep = {base.name, table.name}
    for body in _subtree_bodies(base):
        for g in list(body.geoms):
            if body.name not in keep or g.type != mujoco.mjtGeom.mjGEOM_BOX or g.rgba[3] == 0.0:
                ghost.delete(g)
                continue
            g.material = ""
            g.rgba = [*GHOST_RGB, GHOST_ALPHA]
            g.contype = 0
            g.conaffinity = 0
            _shrink_depth(g)
        for el in [*body.sites, *body.cameras, *body.lights]:
            ghost.delete(el)
    for el in [*ghost.materials, *ghost.textures]:  # the ghost's geoms use none of them
        ghost.delete(el)
    frame = spec.worldbody.add_frame()
    frame.attach_body(base, GHOST_PREFIX, "")


def _shrink_depth(geom: Any) -> None:
    """Make a geom slightly smaller than its solid twin, in place.

    Along world y (the views' line of sight) by :data:`GHOST_DEPTH_FRACTION`; along x and z by
    :data:`GHOST_SHRINK`, so that no ghost face is coplanar with a solid face (the top faces
    show at the views' elevation) and the ghost stays hidden where the engines agree.
    """
    import mujoco

    size = list(geom.size)
    if geom.type == mujoco.mjtGeom.mjGEOM_BOX:
        size = [
            size[0] * (1 - GHOST_SHRINK),
            size[1] * GHOST_DEPTH_FRACTION,
            size[2] * (1 - GHOST_SHRINK),
        ]
    geom.size = size


def _studio(spec: Any, machine: Machine) -> None:
    """Render-only backdrop: hide the floor plane, add a plain light wall behind the machine.

    The scene's checker floor and skybox seen edge-on through the near-horizontal orthographic
    views turn into distracting stripes; a flat wall keeps the machine's outline clear.
    """
    import mujoco

    for g in spec.geoms:
        if g.type == mujoco.mjtGeom.mjGEOM_PLANE:
            g.rgba = [0.0, 0.0, 0.0, 0.0]
            g.material = ""
    # Drop what the render model never draws: the skybox (the renderers switch it off; 4.7 MB
    # of the compiled model) and the floor's material and checker texture.
    used = {g.material for g in spec.geoms}
    for mat in [m for m in spec.materials if m.name not in used]:
        spec.delete(mat)
    kept = {t for m in spec.materials for t in m.textures if t}
    for tex in [t for t in spec.textures if t.name not in kept]:
        spec.delete(tex)
    mat = spec.add_material(
        name="video/backdrop", rgba=list(BACKDROP_RGB) + [1.0], emission=0.5, specular=0.0
    )
    spec.worldbody.add_geom(
        name="video/backdrop",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        material=mat.name,
        size=[20.0 * machine.L, 0.01 * machine.L, 20.0 * machine.L],
        pos=[0.5 * machine.L, 0.6 * machine.L, 0.0],
        contype=0,
        conaffinity=0,
    )
    # The undeformed guideway line (z = 0 from D to the base's right end), world-fixed, just in
    # front of the base: the base's magnified sag and tilt show against it.
    spec.worldbody.add_geom(
        name="video/guideway_line",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        rgba=list(GUIDEWAY_LINE_RGB) + [1.0],
        size=[0.5 * machine.L, 0.0005 * machine.L, 0.0006 * machine.L],
        pos=[0.5 * machine.L, -0.09 * machine.L, 0.0],
        contype=0,
        conaffinity=0,
    )


@dataclass
class RenderModel:
    """The compiled render-only model and the qpos addresses of the two machine copies."""

    model: Any
    solid: dict[str, int]
    ghost: dict[str, int] | None


def build_render_model(
    machine: Machine, size: tuple[int, int], *, ghost: bool = True, drive: Drive | None = None
) -> RenderModel:
    """Compile models/scene.xml for rendering: the machine, its ghost copy and the video cameras.

    Render-only changes to the spec copy: the ghost (:func:`_make_ghost`; the base and the
    table), a servo drive's body and its ghost (:func:`~.drive.add_drive`), two orthographic
    cameras (:data:`VIEW_CAMERAS`, placed by :mod:`.layout`), an offscreen buffer of at
    least ``size``, and a 1024 px shadow map (the scene's default 4096 px map triples the
    software renderer's frame time; at these sizes the shadows look the same).

    Parameters
    ----------
    machine : Machine
        Geometry of the machine (lengths [length]).
    size : (int, int)
        Largest image drawn [px].
    ghost : bool
        Attach the reference ghost.
    drive : Drive, optional
        A servo drive: draw its body, joint ``u`` (its qpos address in ``solid``).
    """
    import mujoco

    spec = _machine_spec(machine)
    if ghost:
        _make_ghost(spec)
    if drive is not None:
        ghost_style = (GHOST_PREFIX, [*GHOST_RGB, GHOST_ALPHA], GHOST_SHRINK) if ghost else None
        add_drive(spec, machine, drive, ghost_style)
    _studio(spec, machine)
    for name in VIEW_CAMERAS:
        spec.worldbody.add_camera(
            name=name, proj=mujoco.mjtProjection.mjPROJ_ORTHOGRAPHIC, fovy=1.0
        )
    spec.visual.global_.offwidth = max(int(spec.visual.global_.offwidth), size[0])
    spec.visual.global_.offheight = max(int(spec.visual.global_.offheight), size[1])
    spec.visual.quality.shadowsize = SHADOW_SIZE
    model = spec.compile()

    def addresses(prefix: str, extra: tuple[str, ...] = ()) -> dict[str, int]:
        out = {}
        for name in ("s", *DEFLECTION_JOINTS, *extra):
            jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, prefix + name)
            if jid < 0:
                raise RenderBackendError(f"model: joint {prefix + name!r} is missing")
            out[name] = int(model.jnt_qposadr[jid])
        return out

    extra = (DRIVE_JOINT,) if drive is not None else ()
    return RenderModel(
        model, addresses("", extra), addresses(GHOST_PREFIX, extra) if ghost else None
    )


def joint_values(response: Response, times: np.ndarray, magnify: float) -> dict[str, np.ndarray]:
    """Joint positions of the render pose at ``times``: s at true scale, deflections times X.

    Parameters
    ----------
    response : Response
        Signals in the paper's frame (y down).
    times : ndarray
        Frame times [time].
    magnify : float
        Deflection factor X [-].

    Notes
    -----
    Every joint of models/feeddrive.xml is defined so that its qpos is the paper's coordinate
    (h3 and h1 slide along world / base -z, i.e. down; the hinges turn about +y, which takes +x
    toward -z, like the paper's angles), so the pose is the signals themselves, phi being
    theta_M - theta_B.
    """
    t = response.time
    sig = response.signals

    def at(v: np.ndarray) -> np.ndarray:
        return np.interp(times, t, v)

    return {
        "s": at(sig["s"]),
        "h5": magnify * at(sig["h5"]),
        "h3": magnify * at(sig["h3"]),
        "theta_B": magnify * at(sig["theta_B"]),
        "h1": magnify * at(sig["h1"]),
        "phi": magnify * at(sig["theta_M"] - sig["theta_B"]),
    }
