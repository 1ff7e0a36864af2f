"""The Pinocchio engine: what Pinocchio's parse of the MJCF file keeps, the forces against
MuJoCo's, the run and the modes against MuJoCo and the corrected reference, and a live check
that the MJCF file's inertias reach both rigid-body engines.

Skipped without the optional extra (``pip install -e '.[pinocchio]'``), unless the environment
variable FEEDDRIVE_REQUIRE_PINOCCHIO is set (CI sets it: there the extra is installed, and a
failed import fails the tests).
"""

from __future__ import annotations

import math
import os
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

if os.environ.get("FEEDDRIVE_REQUIRE_PINOCCHIO"):
    import pinocchio as pin
else:
    pin = pytest.importorskip("pinocchio", reason="the extra: pip install -e '.[pinocchio]'")

import mujoco  # noqa: E402

from feeddrive_mj import engines  # noqa: E402
from feeddrive_mj.analysis.metrics import nrmse  # noqa: E402
from feeddrive_mj.contract import SIGNALS  # noqa: E402
from feeddrive_mj.engines.mujoco import callback  # noqa: E402
from feeddrive_mj.engines.mujoco.engine import ScenarioEngine  # noqa: E402
from feeddrive_mj.engines.pinocchio import RTOL, PinocchioEngine  # noqa: E402
from feeddrive_mj.engines.pinocchio import model as pm  # noqa: E402
from feeddrive_mj.engines.pinocchio import simulate as ps  # noqa: E402
from feeddrive_mj.engines.pinocchio.dynamics import Dynamics  # noqa: E402
from feeddrive_mj.engines.pinocchio.statics import HeldMachine  # noqa: E402
from feeddrive_mj.inputs.presets import paper_machine, preset  # noqa: E402
from feeddrive_mj.runs.modes import modes_map  # noqa: E402

PAPER = preset("cycloidal-v0.01")
SI = preset("si-high-speed-axis")
#: A fast program on the paper machine: T = 4, 2 time units after the stop.
SHORT = PAPER.replace(motion={"duration": 4.0}, simulation={"t_end": 6.0})

#: Quantities of the two rigid-body libraries that are the same arithmetic on the same numbers
#: (mass matrix, bias forces, accelerations of the same generalized forces, the forces of the
#: Machine against MuJoCo's springs, tendons and callback): rounding of O(10) operations on
#: values of the largest term's size, ~1e-15 of it; 1e-12 leaves three orders.
ROUNDING_TOL = 1e-12
#: docs/metrics.md: NRMSE of every contract signal between any two engines.
NRMSE_TOL = 1e-6
#: Modal frequencies and damping ratios, Pinocchio against MuJoCo and the reference, relative:
#: each linearizes exact rigid-body mechanics by central differences of 1e-6 L (truncation
#: ~1e-12, rounding ~1e-16 / 1e-6 of the forces' scale ~1e-10 at worst); measured <= 1e-12.
FREQUENCY_TOL = 1e-9
#: The tracking bound of docs/metrics.md, |s - s_program| <= 1e-10 L; s'' = a is imposed at
#: every evaluation, so what is left is DOP853's quadrature of a(t), ~1e-15 L.
TRACK_TOL = 1e-10


def _file_text() -> str:
    return pm.model_file().read_text(encoding="utf-8")


def _mujoco_model() -> tuple[mujoco.MjModel, mujoco.MjData]:
    m = mujoco.MjModel.from_xml_path(str(pm.model_file()))
    return m, mujoco.MjData(m)


def _random_state(seed: int, nq: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    q = rng.normal(scale=1e-3, size=nq)
    q[3] = 0.5  # s (the file's joint order, checked below)
    return q, rng.normal(scale=1e-2, size=nq)


# --------------------------------------------------------------------------------------------
# What Pinocchio 4.1.0 makes of the MJCF file
# --------------------------------------------------------------------------------------------


def test_parse_keeps_bodies_inertias_and_joints_in_mujocos_order() -> None:
    parsed = pm.parse(_file_text(), paper_machine().g)
    model = parsed.model
    assert [model.names[j] for j in range(1, model.njoints)] == ["Composite_h5", "Composite_s"]
    m, _ = _mujoco_model()
    for name in pm.JOINTS:  # one coordinate per MJCF joint, at MuJoCo's qpos address
        assert parsed.q[name] == int(m.joint(name).qposadr[0]) == int(m.joint(name).dofadr[0])
    for body in pm.BODIES:
        inertia = model.inertias[parsed.joint_ids[body]]
        b = m.body(body)
        assert inertia.mass == b.mass[0]
        np.testing.assert_array_equal(inertia.lever, b.ipos)
        np.testing.assert_array_equal(np.diag(inertia.inertia), b.inertia)


def test_joint_axes_are_the_files() -> None:
    """At q = 0 (every body frame on the world's), the Jacobian columns are the MJCF axes."""
    parsed = pm.parse(_file_text(), paper_machine().g)
    model, data = parsed.model, parsed.data
    pin.computeJointJacobians(model, data, np.zeros(model.nv))
    J = pin.getJointJacobian(model, data, parsed.joint_ids["table"], pin.LOCAL_WORLD_ALIGNED)
    for name, kind, axis in pm.file_joints(_file_text()):
        column = J[:, parsed.q[name]]
        linear, angular = (axis, (0.0, 0.0, 0.0)) if kind == "slide" else ((0, 0, 0), axis)
        np.testing.assert_array_equal(column[:3], linear, err_msg=name)
        np.testing.assert_array_equal(column[3:], angular, err_msg=name)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_mass_matrix_bias_and_aba_equal_mujocos(seed: int) -> None:
    g = paper_machine().g
    parsed = pm.parse(_file_text(), g)
    model, data = parsed.model, parsed.data
    m, d = _mujoco_model()
    q, v = _random_state(seed, m.nq)
    d.qpos[:], d.qvel[:] = q, v
    rng = np.random.default_rng(seed + 10)
    d.qfrc_applied[:] = rng.normal(scale=1e-2, size=m.nv)
    mujoco.mj_forward(m, d)
    M_mj = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, d, M_mj)
    M = Dynamics(SHORT, parsed).mass_matrix(q)
    assert np.max(np.abs(M - M_mj)) <= ROUNDING_TOL * np.max(np.abs(M_mj))
    nle = pin.nonLinearEffects(model, data, q, v)
    assert np.max(np.abs(nle - d.qfrc_bias)) <= ROUNDING_TOL * np.max(np.abs(d.qfrc_bias))
    # the same generalized forces: MuJoCo's applied plus its passive (springs, dampers, tendons)
    qdd = pin.aba(model, data, q, v, d.qfrc_applied + d.qfrc_passive)
    assert np.max(np.abs(qdd - d.qacc)) <= ROUNDING_TOL * np.max(np.abs(d.qacc))


def test_what_the_parse_drops_and_ignores() -> None:
    path = str(pm.model_file())
    raw = pin.buildModelFromMJCF(path)
    # <option gravity="0 0 -1e-06"> is ignored: Pinocchio's default stands
    np.testing.assert_array_equal(raw.gravity.linear, [0.0, 0.0, -9.81])
    raw.gravity = pin.Motion.Zero()
    data = raw.createData()
    q, v = _random_state(0, raw.nq)
    # no joint stiffness or springref, no tendons, no actuator: a deflected machine at rest
    # with no gravity and no generalized force does not accelerate
    np.testing.assert_array_equal(pin.aba(raw, data, q, np.zeros(raw.nv), np.zeros(raw.nv)), 0.0)
    # joint damping is read (h5, h3, h1: 0.02) but aba leaves it out
    m, _ = _mujoco_model()
    np.testing.assert_array_equal(raw.damping, m.dof_damping)
    with_damping = pin.aba(raw, data, q, v, np.zeros(raw.nv)).copy()
    raw.damping[:] = 0.0
    np.testing.assert_array_equal(pin.aba(raw, data, q, v, np.zeros(raw.nv)), with_damping)
    # the sites are kept, as operational frames at the file's positions
    for name in ("nut", "cutting_point", "table_left_end", "base_right_end"):
        frame = raw.frames[raw.getFrameId(name)]
        assert frame.type == pin.FrameType.OP_FRAME
        np.testing.assert_array_equal(frame.placement.translation, m.site(name).pos)
    # scene.xml (an <include> of the machine) is beyond the parser
    with pytest.raises(RuntimeError):
        pin.buildModelFromMJCF(str(pm.model_file().with_name("scene.xml")))


def test_the_paper_machine_writes_the_file_as_it_is() -> None:
    """The checked-in file is the paper machine: writing it in changes no number (the sites'
    heights are sums, H - H_P and H + H_W, that round in the last bit)."""
    written = pm.parse(pm.mjcf_text(paper_machine()), 1e-6).model
    as_is = pm.parse(_file_text(), 1e-6).model
    for a, b in zip(written.inertias, as_is.inertias, strict=True):
        assert a == b
    for a, b in zip(written.frames, as_is.frames, strict=True):
        assert a.name == b.name and a.parentJoint == b.parentJoint
        np.testing.assert_allclose(a.placement.homogeneous, b.placement.homogeneous, atol=1e-17)


def test_another_machine_reaches_the_parse() -> None:
    mc = SI.machine
    parsed = pm.build(mc)
    model = parsed.model
    base = model.inertias[parsed.joint_ids["base"]]
    table = model.inertias[parsed.joint_ids["table"]]
    assert (base.mass, table.mass) == (mc.m, mc.M)
    np.testing.assert_array_equal(base.lever, [mc.L / 2.0, 0.0, 0.0])
    np.testing.assert_array_equal(table.lever, [mc.a, 0.0, mc.H])
    np.testing.assert_array_equal(np.diag(base.inertia), [mc.I_B] * 3)
    np.testing.assert_array_equal(np.diag(table.inertia), [mc.I_M] * 3)
    nut = model.frames[parsed.frame_ids["nut"]].placement.translation
    cut = model.frames[parsed.frame_ids["cutting_point"]].placement.translation
    np.testing.assert_array_equal(nut, [mc.a, 0.0, mc.H - mc.H_P])
    np.testing.assert_array_equal(cut, [mc.c, 0.0, mc.H + mc.H_W])
    np.testing.assert_array_equal(model.gravity.linear, [0.0, 0.0, -mc.g])


def test_a_file_pinocchio_reads_otherwise_is_refused() -> None:
    text = _file_text().replace('name="h1" type="slide" axis="0 0 -1"', 'name="h1" type="hinge"')
    with pytest.raises(pm.ModelError, match="joint 'h1'"):
        pm.parse(text, 1e-6)


# --------------------------------------------------------------------------------------------
# The forces of the Machine against MuJoCo's model and callback
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_accelerations_and_thrust_equal_mujocos(seed: int) -> None:
    """Springs, dampers, friction, cutting and the thrust: Pinocchio's accelerations and f_P
    at a random moving state equal what MuJoCo's callback makes at every RK4 stage."""
    sc = SHORT.replace(cutting={"f_cx": 2e-4, "f_cy": -3e-4})
    eng = ScenarioEngine(sc, path="python")
    m, d = eng.model, eng.data
    q, v = _random_state(seed, m.nq)
    d.qpos[:], d.qvel[:] = q, v
    d.time = 0.3
    eng.set_piece(0)
    with callback.control_callback(eng.callback):
        mujoco.mj_forward(m, d)
    dyn = Dynamics(sc, pm.build(sc.machine))
    program = sc.program()
    a = program.evaluate(d.time, piece=0)[2]
    qdd, f_p, n_load = dyn.accelerations(q, v, a, sc.machine.mu * program.sliding_sign(0))
    assert abs(f_p - d.actuator_force[eng.i_thrust]) <= ROUNDING_TOL * abs(f_p)
    assert abs(n_load + d.qfrc_passive[eng.v["h1"]]) <= ROUNDING_TOL * abs(n_load)
    assert np.max(np.abs(qdd - d.qacc)) <= ROUNDING_TOL * np.max(np.abs(d.qacc))
    assert abs(qdd[dyn.i_s] - a) <= 1e-16 * max(1.0, np.max(np.abs(qdd)))


@pytest.mark.parametrize("seed", [0, 1])
def test_friction_pair_is_force_on_s_and_moment_on_phi(seed: int) -> None:
    """The pair at the guideway point, through Pinocchio's Jacobians, is F on s and F h1 on
    phi and nothing on the base (the closed form of docs/mujoco-model.md)."""
    dyn = Dynamics(SHORT, pm.build(SHORT.machine))
    q, _ = _random_state(seed, dyn.nv)
    dyn.kinematics(q)
    F = 1e-3
    tau = dyn.point_forces(q, F)
    want = np.zeros(dyn.nv)
    want[dyn.i["s"]] = F
    want[dyn.i["phi"]] = F * q[dyn.i["h1"]]
    assert np.max(np.abs(tau - want)) <= ROUNDING_TOL * F


# --------------------------------------------------------------------------------------------
# The run, the statics and the modes
# --------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def short_runs() -> dict[str, dict]:
    return {name: engines.get(name).simulate(SHORT) for name in ("reference:corrected", "mujoco")}


@pytest.fixture(scope="module")
def short_pinocchio() -> dict:
    return PinocchioEngine().simulate(SHORT)


def test_run_tracks_the_program_from_its_equilibrium(short_pinocchio) -> None:
    info = short_pinocchio["info"]
    assert info["tracking_error"] <= TRACK_TOL
    # s'' = a to the rounding of the affine solve (|a| <= 2e-1 here)
    assert info["acceleration_error"] <= 1e-13
    # Newton stops at rounding: |qdd| ~ eps * k x / m ~ 1e-16 * 1e-6
    assert info["equilibrium_residual_start"] <= 1e-17
    assert info["equilibrium_residual_end"] <= 1e-17
    assert info["rtol"] == RTOL and info["pinocchio_version"] == pin.__version__


def test_three_way_agreement_on_a_short_run(short_pinocchio, short_runs) -> None:
    for other, out in short_runs.items():
        for name in SIGNALS:
            err = nrmse(short_pinocchio["signals"][name], out["signals"][name])
            assert err is not None and err <= NRMSE_TOL, f"{name} against {other}: {err:.2e}"


@pytest.mark.parametrize("sc", [PAPER, SI], ids=["paper", "si"])
def test_modes_agree_at_41_positions(sc) -> None:
    r = modes_map(sc, engines=("reference:corrected", "mujoco", "pinocchio"))
    assert len(r.positions) == 41
    for other in ("reference:corrected", "mujoco"):
        for s, mine, theirs in zip(r.positions, r.modes["pinocchio"], r.modes[other], strict=True):
            assert len(mine) == len(theirs) == 5, f"s = {s}"
            for a, b in zip(mine, theirs, strict=True):
                where = f"{other}, s = {s:g}, mode {a.number}"
                assert abs(a.frequency / b.frequency - 1) <= FREQUENCY_TOL, where
                assert abs(a.damping_ratio / b.damping_ratio - 1) <= FREQUENCY_TOL, where
                assert a.label == b.label, where


def test_statics_with_cutting_force_balance() -> None:
    """The held machine under gravity and a cutting force: the table's total horizontal load
    is carried by the thrust and the base's by the horizontal support (exact identities)."""
    sc = SHORT.replace(cutting={"f_cx": 3e-6, "f_cy": 2e-6})
    held = HeldMachine(sc)
    q, residual = held.equilibrium(0.5)
    eq = held.values(q)
    mc = sc.machine
    assert residual <= 1e-17
    # world x: the cutting force -f_cx and the thrust f_P on the table, the support k3 h5 on
    # the base, the guideway's reactions internal; the ground's screw takes f_P
    assert abs(eq["f_P"] - sc.cutting.f_cx - mc.k3 * eq["h5"]) <= ROUNDING_TOL * sc.cutting.f_cx


# --------------------------------------------------------------------------------------------
# The commands: the runner, the report's agreement, the video's ghost, design
# --------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def three_engine_run():
    import feeddrive_mj

    return feeddrive_mj.run(SHORT, engines="reference,mujoco,pinocchio")


def test_the_report_and_the_summary_gain_pinocchio_columns(three_engine_run) -> None:
    from feeddrive_mj.paper.report import scenario_table

    want = ["mujoco vs reference:corrected", "pinocchio vs reference:corrected"]
    want.append("pinocchio vs mujoco")
    assert list(scenario_table(three_engine_run)["agreement"]) == want
    assert list(three_engine_run.summary()["agreement"]) == want
    pair = three_engine_run.agreement().pair("pinocchio", "mujoco")
    assert pair.worst_nrmse(list(SIGNALS)) <= NRMSE_TOL


def test_reproduce_keeps_the_judged_engines() -> None:
    from feeddrive_mj.paper.experiments import ENGINES, run_engines

    assert run_engines(None) == ENGINES
    names = run_engines("mujoco,reference,pinocchio")
    assert names == ("mujoco", "reference:corrected", "pinocchio")
    with pytest.raises(ValueError, match="engines: reproduce judges the claims on"):
        run_engines("reference,pinocchio")


def test_pinocchio_is_the_ghost_over_mujocos_machine(three_engine_run) -> None:
    from feeddrive_mj.viz.finished import Finished, ghost_response, mujoco_response

    responses = three_engine_run.responses
    assert mujoco_response(three_engine_run).engine == "mujoco"
    assert ghost_response(three_engine_run).engine == "pinocchio"
    without = {k: v for k, v in responses.items() if k != "pinocchio"}
    assert ghost_response(Finished(SHORT, without)).engine == "reference:corrected"


@pytest.mark.slow
def test_design_ranks_on_pinocchio_as_on_the_reference() -> None:
    from feeddrive_mj.design.job import run_design
    from feeddrive_mj.design.settings import Settings

    settings = Settings(
        bases=("cycloidal",), shapers=("ZV",), frequency_errors=(0.1,), end_fractions=(0.5,),
        textbook_errors=(),
    )  # fmt: skip
    doc, _, _ = run_design(
        "cycloidal-v0.04", "reference,pinocchio", settings, workers=2, progress=False
    )
    assert doc["engines"] == ["reference:corrected", "pinocchio"]
    assert doc["ranking"]["pinocchio"] == doc["ranking"]["reference:corrected"]


# --------------------------------------------------------------------------------------------
# The check is live: an inertia changed in a copy of the MJCF file
# --------------------------------------------------------------------------------------------


def _edited_copy(tmp_path) -> str:
    """The MJCF file with the table's inertia about y 1.5 times the machine's I_M."""
    root = ET.parse(pm.model_file()).getroot()
    inertial = root.find(".//body[@name='table']/inertial")
    i_m = paper_machine().I_M
    inertial.set("diaginertia", f"{i_m!r} {1.5 * i_m!r} {i_m!r}")
    path = tmp_path / "feeddrive.xml"
    path.write_text(ET.tostring(root, encoding="unicode"), encoding="utf-8")
    return str(path)


def test_an_inertia_edited_in_the_file_moves_both_rigid_body_engines(tmp_path, monkeypatch):
    """Both engines built from the edited copy (the scenario still says I_M): they agree with
    each other as before and move away from the reference together."""
    from feeddrive_mj.engines.mujoco import engine as mj_engine
    from feeddrive_mj.engines.mujoco import linear as mj_linear

    path = _edited_copy(tmp_path)
    text = Path(path).read_text(encoding="utf-8")
    monkeypatch.setattr(pm, "build", lambda machine: pm.parse(text, machine.g))

    def mujoco_from_copy(machine, **_):
        spec = mujoco.MjSpec.from_file(path)
        spec.option.gravity = [0.0, 0.0, -machine.g]
        return spec.compile()

    monkeypatch.setattr(mj_engine, "build_model", mujoco_from_copy)
    monkeypatch.setattr(mj_linear, "build_model", mujoco_from_copy)
    s = SHORT.motion.s_end
    pin_f = [x["frequency"] for x in PinocchioEngine().linear_modes(SHORT, s)]
    mj_f = [x["frequency"] for x in engines.get("mujoco").linear_modes(SHORT, s)]
    ref_f = [x["frequency"] for x in engines.get("reference:corrected").linear_modes(SHORT, s)]
    np.testing.assert_allclose(pin_f, mj_f, rtol=FREQUENCY_TOL)
    # the pitch mode of the table (the highest) falls by about sqrt(1.5): far beyond 1e-9
    assert pin_f[-1] / ref_f[-1] < 1.0 - 0.1
    pin_run = PinocchioEngine().simulate(SHORT)
    mj_run = engines.get("mujoco").simulate(SHORT)
    ref_run = engines.get("reference:corrected").simulate(SHORT)
    for name in ("theta_M", "h1", "N"):
        together = nrmse(pin_run["signals"][name], mj_run["signals"][name])
        apart = nrmse(pin_run["signals"][name], ref_run["signals"][name])
        assert together <= NRMSE_TOL, f"{name}: {together:.2e}"
        assert apart >= 1e-3, f"{name}: {apart:.2e} (the edit did not reach the engines)"


# --------------------------------------------------------------------------------------------
# Without the extra
# --------------------------------------------------------------------------------------------


def test_missing_pinocchio_is_one_line_naming_the_extra(monkeypatch) -> None:
    import sys

    for name in list(sys.modules):
        if name == "pinocchio" or name.startswith(("pinocchio.", "feeddrive_mj.engines.pinocchio")):
            monkeypatch.delitem(sys.modules, name)
    monkeypatch.setitem(sys.modules, "pinocchio", None)  # import pinocchio raises ImportError
    monkeypatch.setattr(engines, "_CACHE", {})
    assert "pinocchio" not in engines.installed() and "mujoco" in engines.installed()
    with pytest.raises(ValueError, match=r"pip install -e '\.\[pinocchio\]'") as err:
        engines.get("pinocchio")
    assert "\n" not in str(err.value)


def test_a_servo_drive_is_refused_before_anything_runs() -> None:
    import feeddrive_mj

    with pytest.raises(ValueError, match="drive: engine pinocchio does not model a servo drive"):
        feeddrive_mj.run("servo-v0.01", engines="reference,pinocchio")


def test_a_diverging_run_is_a_one_line_error(monkeypatch) -> None:
    make = ps._piece_rhs

    def poisoned(dyn, series, mu_sgn):
        rhs = make(dyn, series, mu_sgn)
        return lambda t, y: rhs(t, y) * (math.nan if t > 1.0 else 1.0)

    monkeypatch.setattr(ps, "_piece_rhs", poisoned)
    with pytest.raises(ps.PinocchioSimulationError, match="Pinocchio run diverged after t = ") as e:
        PinocchioEngine().simulate(SHORT)
    assert "\n" not in str(e.value) and repr(SHORT.name) in str(e.value)
