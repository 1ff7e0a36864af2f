"""The MuJoCo model of the feed drive: loading ``models/*.xml`` and applying a Machine to it.

``models/feeddrive.xml`` holds the paper's machine
(:func:`feeddrive_mj.inputs.presets.paper_machine`) with each number's source in a comment;
``models/scene.xml`` includes it and adds a floor, lights and cameras. The one source of truth
for every number is the :class:`~feeddrive_mj.inputs.scenario.Machine`: :func:`apply_machine`
rewrites every physical number
(masses, inertias, points, stiffness, damping, tendon coefficients, gravity, mu) and every
visual size by element name, and ``tests/test_model.py`` checks that the checked-in XML is
exactly what it gives for the paper machine. The mapping between the model and the paper is
``docs/mujoco-model.md``.

Element names used by the rest of the project (keep them stable):

- bodies ``base``, ``table``; joints ``h5``, ``h3``, ``theta_B`` (base), ``s``, ``h1``, ``phi``
  (table), each one's qpos being the paper's coordinate;
- fixed tendons ``support_right`` (h3 + L theta_B) and ``interface_right`` (h1 + l phi);
  drawing-only spatial tendons ``spring_support_left``, ``spring_support_right``,
  ``spring_support_horizontal``;
- actuator ``thrust`` (f_P, along world x at site ``nut``); sites ``nut``, ``cutting_point``,
  ``base_left_end`` (D), ``base_right_end``, ``base_mass_centre`` (Q), ``table_left_end`` (A),
  ``table_right_end``, ``table_mass_centre`` (P);
- numeric ``mu``; keyframe ``home``; cameras ``closeup`` (machine), ``side`` and ``overview``
  (scene).
"""

from __future__ import annotations

import importlib.resources
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from feeddrive_mj.engines.mujoco.callback import compile_without_callback
from feeddrive_mj.inputs.scenario import Machine

#: Names of the joints in the model, base first; each qpos is the paper's coordinate.
JOINTS = ("h5", "h3", "theta_B", "s", "h1", "phi")

#: The spatial tendons that only draw the support springs (no stiffness, damping or limit).
DRAWN_TENDONS = ("spring_support_left", "spring_support_right", "spring_support_horizontal")

#: The sites the physics reads: the thrust's transmission (``nut``, ``screw_ref``) and the
#: cutting force's point of application (read by the control callback).
PHYSICS_SITES = ("nut", "screw_ref", "cutting_point")
#: The servo model's physics site besides those: the screw-nut spring's end on the drive.
SERVO_SITES = ("drive_nut",)

#: The servo model's joints (``models/servo.xml``): the machine's, then the drive coordinate.
SERVO_JOINTS = (*JOINTS, "u")

#: Visual constants: fractions of L (base, supports, cross-section) or of l (table).
_BASE_HALF_WIDTH = 0.07  # bed and table half width [L]
_RAIL_Y = 0.05  # rail centre lines at y = -/+ 0.05 L [L]
_RAIL_HALF = (0.02, 0.015)  # rail half width, half height [L]
_BED_HALF_HEIGHT = 0.01  # bed plate under the rails and the channel [L]
_BASE_DEPTH = 0.05  # base bottom at z = -0.05 L [L]
_SPRING_LENGTH = 0.05  # support springs' drawn length [L]
_PEDESTAL = (0.03, 0.05, 0.01)  # pedestal half sizes [L]
_SCREW_RADIUS = 0.006  # ball screw [L]
_TABLE_GAP = 0.07  # table underside above the guideway line (visual only) [l]
_TABLE_HALF_THICK = 0.02  # table slab half thickness [l]
_SPRING_DEPTH = 0.05  # interface springs' hidden part below the rail tops [l]
_SPRING_RADIUS = 0.02  # interface springs' radius [l]
_SITE_SIZE = 0.004  # marker sites [L]
_TENDON_WIDTH = 0.004  # drawn support springs [L]


class ModelFileError(FileNotFoundError):
    """The model files are missing (one-line message naming the path)."""


def models_dir() -> Path:
    """The folder of the MJCF files: the package data ``feeddrive_mj.models`` (the
    repository's ``models/``), located from the installed package, never the working directory.

    Raises
    ------
    ModelFileError
        If ``feeddrive.xml`` is not in it.
    """
    # package data, located by importlib.resources (not an import of feeddrive_mj.models, which
    # lives outside the feeddrive_mj source folder and which import-linter cannot resolve)
    path = Path(str(importlib.resources.files("feeddrive_mj.models"))).resolve()
    if not (path / "feeddrive.xml").is_file():
        raise ModelFileError(
            f"{path / 'feeddrive.xml'}: MuJoCo model not found (the package data "
            "feeddrive_mj.models is incomplete; reinstall feeddrive-mj)"
        )
    return path


def model_path(scene: bool = False, servo: bool = False) -> Path:
    """Path of ``models/feeddrive.xml`` (``models/scene.xml`` with ``scene=True``,
    ``models/servo.xml`` with ``servo=True``)."""
    name = "servo.xml" if servo else "scene.xml" if scene else "feeddrive.xml"
    path = models_dir() / name
    if not path.is_file():
        raise ModelFileError(f"{path}: MuJoCo model not found")
    return path


def load_spec(scene: bool = False, servo: bool = False) -> mujoco.MjSpec:
    """The checked-in model as an ``MjSpec`` (the paper's machine), machine or scene, or the
    machine with the servo drive of ``models/servo.xml``."""
    return mujoco.MjSpec.from_file(str(model_path(scene, servo)))


def build_model(
    machine: Machine, scene: bool = False, physics_only: bool = False
) -> mujoco.MjModel:
    """Compile the model for ``machine``.

    Parameters
    ----------
    machine : Machine
        The machine parameters (any consistent units).
    scene : bool
        Include the floor, lights and cameras of ``models/scene.xml``.
    physics_only : bool
        Strip everything that only draws or observes (:func:`strip_to_physics`): the model the
        runs step. The dynamics are bit-identical (``tests/test_model.py``).
    """
    spec = load_spec(scene)
    apply_machine(spec, machine)
    if physics_only:
        strip_to_physics(spec)
    return compile_without_callback(spec)  # compiles even while a run's callback is installed


def strip_to_physics(spec: mujoco.MjSpec) -> mujoco.MjSpec:
    """Delete the elements that do not act: geoms, the drawing tendons, sensors, cameras,
    lights, materials and every site but :data:`PHYSICS_SITES` (and the servo model's
    :data:`SERVO_SITES`).

    Geoms have no mass and no contacts, the drawing tendons no stiffness, damping or limit, so
    the dynamics are unchanged; MuJoCo no longer computes their positions and sensor values at
    every stage. Bodies, joints, the physical tendons, the actuator, ``mu`` and the ``home``
    keyframe stay, under the same names. Modifies ``spec`` in place and returns it.
    """
    for element in [
        *spec.sensors,  # first: sensors refer to tendons and sites
        *spec.geoms,
        *(spec.tendon(name) for name in DRAWN_TENDONS),
        *spec.cameras,
        *spec.lights,
        *(site for site in spec.sites if site.name not in (*PHYSICS_SITES, *SERVO_SITES)),
        *spec.materials,
    ]:
        spec.delete(element)
    return spec


# One table of every number taken from the machine, element by element.
# long: split, the layout of one element would be spread over several functions.
def layout(machine: Machine) -> dict[str, dict[str, dict[str, Any]]]:
    """Every number the model takes from ``machine``, by element kind and name.

    Returns
    -------
    dict
        ``{kind: {name: {attribute: value}}}`` with kinds ``body``, ``joint``, ``geom``,
        ``site``, ``tendon``, ``camera``, ``light``; plus ``other`` (gravity, mu, the home
        keyframe, the visual defaults, statistic). Lengths in the machine's units.
    """
    mc = machine
    L, l, a, H = mc.L, mc.l, mc.a, mc.H
    z_nut = H - mc.H_P  # nut, and the screw axis, relative to the guideway line [length]
    z_cut = H + mc.H_W  # cutting point [length]
    # The slab floats a visual gap above the guideway line (z = 0, the rail tops, where the
    # physics puts A): the magnified h1 (drawn up to 5 % of l) must not sink it into the rails.
    z_bottom = _TABLE_GAP * l
    z_slab = z_bottom + _TABLE_HALF_THICK * l  # slab centre (0.09 l) [length]
    z_top = z_slab + _TABLE_HALF_THICK * l
    tiny = 1e-3 * l  # smallest drawn half size [length]
    bed_z = -(_BASE_DEPTH - _BED_HALF_HEIGHT) * L
    pedestal_z = -(_BASE_DEPTH + _SPRING_LENGTH + _PEDESTAL[2]) * L
    anchor_z = -(_BASE_DEPTH + _SPRING_LENGTH) * L
    rail_z = -_RAIL_HALF[1] * L
    yf = -_RAIL_Y * L  # front (camera side) rail

    def interface(x: float, y: float) -> dict[str, Any]:
        # From the slab's underside down into the rail (hidden there), so that the visible part
        # always spans rail top to table: gap - h1 (and gap - h1 - l phi at the right end).
        return {
            "size": [_SPRING_RADIUS * l, 0, 0],
            "fromto": [x, y, z_bottom, x, y, -_SPRING_DEPTH * l],
        }

    def span(z0: float, z1: float) -> tuple[float, float]:
        """Half height and centre of a box spanning z0..z1 (at least ``tiny``)."""
        return max(abs(z1 - z0) / 2.0, tiny), (z0 + z1) / 2.0

    bracket_half, bracket_z = span(z_nut, z_slab)
    work_half, work_z = span(z_top, z_cut)

    return {
        "body": {
            "base": {"mass": mc.m, "ipos": [L / 2.0, 0.0, 0.0], "inertia": [mc.I_B] * 3},
            "table": {"mass": mc.M, "ipos": [a, 0.0, H], "inertia": [mc.I_M] * 3},
        },
        "joint": {
            "h5": {"stiffness": [mc.k3, 0, 0], "damping": [mc.c3, 0, 0]},
            "h3": {"stiffness": [mc.k2, 0, 0], "damping": [mc.c2, 0, 0]},
            "h1": {"stiffness": [mc.k1, 0, 0], "damping": [mc.c1, 0, 0]},
        },
        "tendon": {
            # name: (stiffness, damping, [(joint, coef), ...]); re-created in this order.
            "support_right": {"k": mc.k2, "c": mc.c2, "path": [("h3", 1.0), ("theta_B", L)]},
            "interface_right": {"k": mc.k1, "c": mc.c1, "path": [("h1", 1.0), ("phi", l)]},
        },
        "geom": {
            "ball_screw": {
                "size": [_SCREW_RADIUS * L, 0, 0],
                "fromto": [0.0, 0.0, z_nut, L, 0.0, z_nut],
            },
            "motor": {"size": [0.03 * L, 0.02 * L, 0.02 * L], "pos": [-0.036 * L, 0.0, z_nut]},
            "screw_bearing": {
                "size": [0.006 * L, 0.015 * L, 0.015 * L],
                "pos": [L + 0.012 * L, 0.0, z_nut],
            },
            "pedestal_left": {"size": [p * L for p in _PEDESTAL], "pos": [0.0, 0.0, pedestal_z]},
            "pedestal_right": {"size": [p * L for p in _PEDESTAL], "pos": [L, 0.0, pedestal_z]},
            "wall": {"size": [0.01 * L, 0.02 * L, 0.06 * L], "pos": [-0.09 * L, yf, -0.06 * L]},
            "base_bed": {
                "size": [L / 2.0, _BASE_HALF_WIDTH * L, _BED_HALF_HEIGHT * L],
                "pos": [L / 2.0, 0.0, bed_z],
            },
            "base_rail_front": {
                "size": [L / 2.0, _RAIL_HALF[0] * L, _RAIL_HALF[1] * L],
                "pos": [L / 2.0, yf, rail_z],
            },
            "base_rail_back": {
                "size": [L / 2.0, _RAIL_HALF[0] * L, _RAIL_HALF[1] * L],
                "pos": [L / 2.0, -yf, rail_z],
            },
            "table_slab": {
                "size": [l / 2.0, _BASE_HALF_WIDTH * L, _TABLE_HALF_THICK * l],
                "pos": [l / 2.0, 0.0, z_slab],
            },
            "interface_left_spring_front": interface(0.0, yf),
            "interface_left_spring_back": interface(0.0, -yf),
            "interface_right_spring_front": interface(l, yf),
            "interface_right_spring_back": interface(l, -yf),
            "nut_block": {"size": [0.04 * l, 0.015 * L, 0.012 * L], "pos": [a, 0.0, z_nut]},
            "nut_bracket": {"size": [0.02 * l, 0.01 * L, bracket_half], "pos": [a, 0.0, bracket_z]},
            "workpiece": {"size": [0.1 * l, 0.03 * L, work_half], "pos": [mc.c, 0.0, work_z]},
            "floor": {"pos": [0.0, 0.0, pedestal_z - _PEDESTAL[2] * L]},  # scene only
        },
        "site": {
            "anchor_support_left": {"pos": [0.0, 0.0, anchor_z]},
            "anchor_support_right": {"pos": [L, 0.0, anchor_z]},
            "anchor_support_horizontal": {"pos": [-0.08 * L, yf, rail_z]},
            "screw_ref": {"pos": [0.0, 0.0, z_nut]},
            "base_left_end": {"pos": [0.0, 0.0, 0.0]},
            "base_right_end": {"pos": [L, 0.0, 0.0]},
            "base_mass_centre": {"pos": [L / 2.0, 0.0, 0.0]},
            "attach_support_left": {"pos": [0.0, 0.0, -_BASE_DEPTH * L]},
            "attach_support_right": {"pos": [L, 0.0, -_BASE_DEPTH * L]},
            "attach_support_horizontal": {"pos": [0.0, yf, rail_z]},
            "table_left_end": {"pos": [0.0, 0.0, 0.0]},
            "table_right_end": {"pos": [l, 0.0, 0.0]},
            "table_mass_centre": {"pos": [a, 0.0, H]},
            "nut": {"pos": [a, 0.0, z_nut]},
            "cutting_point": {"pos": [mc.c, 0.0, z_cut]},
        },
        "camera": {
            "closeup": {"pos": [l / 2.0, -1.5 * l, z_slab]},
            "side": {"pos": [L / 2.0, -1.1 * L, 0.15 * L]},  # scene only
            "overview": {"pos": [1.2 * L, -0.9 * L, 0.45 * L]},  # scene only
        },
        "light": {
            "key_light": {"pos": [L / 2.0, -L, 1.5 * L]},  # scene only
            "fill_light": {"pos": [L / 2.0, L, L]},  # scene only
        },
        "other": {
            "gravity": [0.0, 0.0, -mc.g],
            "mu": mc.mu,
            "home_s": (L - l) / 2.0,  # table centred: the paper's start s = 0.4 L
            "site_size": [_SITE_SIZE * L, 0.005, 0.005],
            "attachment_site_size": [0.75 * _SITE_SIZE * L, 0.005, 0.005],
            "tendon_width": _TENDON_WIDTH * L,
            "stat_center": [L / 2.0, 0.0, -0.03 * L],  # scene only
            "stat_extent": 0.7 * L,  # scene only
        },
    }


def apply_machine(spec: mujoco.MjSpec, machine: Machine) -> mujoco.MjSpec:
    """Set every number of ``spec`` that depends on the machine, by element name.

    Works on the machine (``load_spec()``) and on the scene (``load_spec(scene=True)``);
    scene-only elements are skipped when absent.

    Parameters
    ----------
    spec : mujoco.MjSpec
        A spec loaded with :func:`load_spec`; modified in place.
    machine : Machine
        The machine parameters.

    Returns
    -------
    mujoco.MjSpec
        ``spec``, for chaining.
    """
    lay = layout(machine)
    for name, attrs in lay["body"].items():
        body = spec.body(name)
        body.explicitinertial = True
        body.mass = attrs["mass"]
        body.ipos = attrs["ipos"]
        body.inertia = attrs["inertia"]
    for name, attrs in lay["joint"].items():
        joint = spec.joint(name)
        joint.stiffness = attrs["stiffness"]
        joint.damping = attrs["damping"]
    for name, attrs in lay["geom"].items():
        geom = spec.geom(name)
        if geom is None:  # scene-only element, machine loaded alone
            continue
        for key, value in attrs.items():
            setattr(geom, key, value)
    for name, attrs in lay["site"].items():
        spec.site(name).pos = attrs["pos"]
    for kind in ("camera", "light"):
        for name, attrs in lay[kind].items():
            element = getattr(spec, kind)(name)
            if element is not None:
                element.pos = attrs["pos"]

    # The physical fixed tendons: MjsWrap coefficients are read-only, so re-create them (they
    # are the last tendons of feeddrive.xml, so re-adding them in order keeps every tendon id).
    default = spec.find_default("feeddrive")
    for name in lay["tendon"]:
        spec.delete(spec.tendon(name))
    for name, attrs in lay["tendon"].items():
        tendon = spec.add_tendon(
            default=default,
            name=name,
            stiffness=[attrs["k"], 0.0, 0.0],
            damping=[attrs["c"], 0.0, 0.0],
            springlength=[0.0, 0.0],
        )
        for joint, coef in attrs["path"]:
            tendon.wrap_joint(joint, coef)

    other = lay["other"]
    spec.option.gravity = other["gravity"]
    spec.numeric("mu").data = [other["mu"]]
    default.site.size = other["site_size"]
    default.tendon.width = other["tendon_width"]
    spec.find_default("attachment").site.size = other["attachment_site_size"]
    home = spec.key("home")
    qpos = np.zeros(len(JOINTS))
    qpos[joint_order(spec).index("s")] = other["home_s"]
    home.qpos = qpos
    if spec.geom("floor") is not None:
        spec.stat.center = other["stat_center"]
        spec.stat.extent = other["stat_extent"]
    return spec


def joint_order(spec: mujoco.MjSpec) -> list[str]:
    """Joint names in qpos order (all joints are 1-dof and in body order; checked by a test)."""
    return [j.name for j in spec.joints]
