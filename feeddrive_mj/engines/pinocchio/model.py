"""The MJCF file as Pinocchio reads it: the machine written in, ``pin.buildModelFromMJCF``.

Pinocchio parses ``models/feeddrive.xml`` itself (its own MJCF reader, not MuJoCo's compiler).
What it keeps and what it drops (Pinocchio 4.1.0; ``tests/test_pinocchio.py`` checks each):

- kept: the bodies ``base`` and ``table`` with their ``<inertial>`` (mass, centre, diagonal
  inertia), the joints, and the sites as operational frames (``nut``, ``cutting_point``, ...);
  a body with several joints becomes one composite joint (``Composite_h5``, ``Composite_s``)
  whose coordinates are MuJoCo's joints in the file's order;
- dropped: joint ``stiffness`` and ``springref``, the tendons (the right-hand springs), the
  actuator, ``<option gravity>`` (Pinocchio's default 9.81 stands until set); joint
  ``damping`` is read into ``model.damping`` but ``aba`` ignores it. ``scene.xml`` is beyond
  it (its ``<include>``).

So this engine takes from the parse the kinematic tree, the joint axes, the inertias and the
two points the forces act at (the frames ``nut`` and ``cutting_point``), and computes every
spring, damper, friction, cutting and thrust force from the Machine itself
(:mod:`.dynamics`), never from MuJoCo.

A machine other than the file's is written into a copy of the file first (:func:`mjcf_text`):
the two ``<inertial>`` elements and the two sites, by element name, each number the shortest
decimal that reads back as the same float; the rest of the file is left as it is.

Imports the standard library, numpy and pinocchio.
"""

from __future__ import annotations

import importlib.resources
import tempfile
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from feeddrive_mj.inputs.machine import Machine

#: The joints of the MJCF file by name, each one coordinate; the paper's coordinates (the
#: file's comments and docs/mujoco-model.md). Their order in the file is read, not assumed.
JOINTS = ("h5", "h3", "theta_B", "s", "h1", "phi")
#: The bodies, their parent first.
BODIES = ("base", "table")
#: The operational frames (MJCF sites) the forces act at.
FRAMES = ("nut", "cutting_point")
#: Pinocchio's one-coordinate joint models for an MJCF joint: (type, axis) -> class name.
#: An axis along a frame axis gets the aligned model, any other the unaligned one.
JOINT_CLASSES = {
    ("slide", (1.0, 0.0, 0.0)): "JointModelPX",
    ("slide", (0.0, 0.0, -1.0)): "JointModelPrismaticUnaligned",
    ("hinge", (0.0, 1.0, 0.0)): "JointModelRY",
}


class ModelError(RuntimeError):
    """The MJCF file is not the feed drive Pinocchio expects (one-line message)."""


def model_file() -> Path:
    """``models/feeddrive.xml``: the package data ``feeddrive_mj.models``, located from the
    installed package (never the working directory)."""
    path = Path(str(importlib.resources.files("feeddrive_mj.models"))).resolve() / "feeddrive.xml"
    if not path.is_file():
        raise ModelError(f"{path}: MJCF model not found (reinstall feeddrive-mj)")
    return path


def _num(x: float) -> str:
    return repr(float(x))


def _vec(*xs: float) -> str:
    return " ".join(_num(x) for x in xs)


def mjcf_text(machine: Machine, source: Path | None = None) -> str:
    """The MJCF file ``source`` (default :func:`model_file`) with ``machine`` written in.

    Sets, by element name: the ``<inertial>`` of body ``base`` (mass m, centre Q at L/2 on
    the guideway line, moments I_B) and of body ``table`` (mass M, centre P at (a, 0, H) from
    A, moments I_M), and the sites ``nut`` (a, 0, H - H_P) and ``cutting_point``
    (c, 0, H + H_W). The motion is planar: the x and z moments equal the y one, as in the file.
    """
    root = ET.parse(source or model_file()).getroot()
    mc = machine
    inertials = {
        "base": (mc.m, (mc.L / 2.0, 0.0, 0.0), mc.I_B),
        "table": (mc.M, (mc.a, 0.0, mc.H), mc.I_M),
    }
    for name, (mass, pos, inertia) in inertials.items():
        inertial = _named(root, "body", name).find("inertial")
        if inertial is None:
            raise ModelError(f"body {name!r}: no <inertial> in the MJCF file")
        inertial.set("mass", _num(mass))
        inertial.set("pos", _vec(*pos))
        inertial.set("diaginertia", _vec(inertia, inertia, inertia))
    sites = {"nut": (mc.a, 0.0, mc.H - mc.H_P), "cutting_point": (mc.c, 0.0, mc.H + mc.H_W)}
    for name, pos in sites.items():
        _named(root, "site", name).set("pos", _vec(*pos))
    return ET.tostring(root, encoding="unicode")


def _named(root: ET.Element, tag: str, name: str) -> ET.Element:
    element = root.find(f".//{tag}[@name='{name}']")
    if element is None:
        raise ModelError(f"{tag} {name!r}: not in the MJCF file")
    return element


def file_joints(text: str) -> list[tuple[str, str, tuple[float, ...]]]:
    """The joints of an MJCF text in file order: (name, type, axis)."""
    root = ET.fromstring(text)
    out = []
    for joint in root.iter("joint"):
        if joint.get("name") is None:
            continue  # a default class's joint
        axis = tuple(float(x) for x in joint.get("axis", "0 0 1").split())
        out.append((joint.get("name", ""), joint.get("type", "hinge"), axis))
    return out


@dataclass
class ParsedModel:
    """Pinocchio's model of one MJCF text, with the joints and frames by name.

    Attributes
    ----------
    model, data : pinocchio.Model, pinocchio.Data
        Gravity set to the machine's (world -z, the paper's +y).
    q : dict
        Joint name -> its index in Pinocchio's ``q`` (and ``v``: every joint has one of each).
    joint_ids : dict
        Body name -> the Pinocchio joint that moves it.
    frame_ids : dict
        :data:`FRAMES` -> Pinocchio frame id.
    """

    model: pin.Model
    data: pin.Data
    q: dict[str, int]
    joint_ids: dict[str, int]
    frame_ids: dict[str, int]


def parse(text: str, g: float) -> ParsedModel:
    """``pin.buildModelFromMJCF`` of the MJCF ``text``, checked against the file's joints.

    The parser reads files only: the text goes through a temporary file. Every joint of the
    file must be one coordinate of a Pinocchio joint of the matching kind (:data:`JOINT_CLASSES`),
    in the file's order, and the bodies and frames must exist.

    Raises
    ------
    ModelError
        A joint, body or frame missing or of another kind (one line naming it).
    """
    with tempfile.TemporaryDirectory(prefix="feeddrive-pinocchio-") as tmp:
        path = Path(tmp) / "feeddrive.xml"
        path.write_text(text, encoding="utf-8")
        model = pin.buildModelFromMJCF(str(path))
    model.gravity = pin.Motion(np.array([0.0, 0.0, -g]), np.zeros(3))
    joints = file_joints(text)
    names = [name for name, _, _ in joints]
    if sorted(names) != sorted(JOINTS):
        raise ModelError(f"joints: the MJCF file has {names}, expected {list(JOINTS)}")
    subjoints = []  # Pinocchio's one-coordinate joints in q order
    for jm in list(model.joints)[1:]:
        parts = list(jm.extract().joints) if jm.shortname() == "JointModelComposite" else [jm]
        start = jm.idx_q
        for k, part in enumerate(parts):
            subjoints.append((start + k, part.shortname(), part.nq, part.nv))
    if len(subjoints) != len(joints):
        raise ModelError(f"joints: Pinocchio made {len(subjoints)} coordinates of {names}")
    q = {}
    for (name, kind, axis), (iq, cls, nq, nv) in zip(joints, subjoints, strict=True):
        want = JOINT_CLASSES.get((kind, axis))
        if want is None or cls != want or nq != 1 or nv != 1:
            raise ModelError(f"joint {name!r}: {kind} along {axis} became {cls} (nq {nq})")
        q[name] = iq
    for name in BODIES + FRAMES:
        if not model.existFrame(name):
            raise ModelError(f"{name!r}: no such body or site in Pinocchio's model")
    joint_ids = {name: int(model.frames[model.getFrameId(name)].parentJoint) for name in BODIES}
    frame_ids = {name: int(model.getFrameId(name)) for name in FRAMES}
    return ParsedModel(model, model.createData(), q, joint_ids, frame_ids)


def build(machine: Machine) -> ParsedModel:
    """Pinocchio's model of the machine: :func:`mjcf_text` parsed by :func:`parse`."""
    return parse(mjcf_text(machine), machine.g)
