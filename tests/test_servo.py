"""The servo drive (docs/drive.md): input, model, rest, poles, stability, both engines agreeing.

Short moves keep the default tier fast (a 2-time-unit cycloid on the servo-v0.01 drive: ~1 s
per engine); the full programs and the SI axis are ``slow``.
"""

from __future__ import annotations

import dataclasses
import math

import feeddrive_reference as fr
import mujoco
import numpy as np
import pytest
from feeddrive_reference.servo_equations import SERVO_STATE_NAMES

from feeddrive_mj.analysis.metrics import nrmse
from feeddrive_mj.analysis.servo import servo_metrics, settling_time
from feeddrive_mj.checks import ScenarioError
from feeddrive_mj.contract import SERVO_SIGNALS, SIGNALS
from feeddrive_mj.engines.mujoco import model as fm
from feeddrive_mj.engines.mujoco import servo as mj_servo
from feeddrive_mj.engines.mujoco.servo_model import build_servo_model
from feeddrive_mj.engines.stability import check_stability
from feeddrive_mj.inputs.presets import SERVO_PRESETS, paper_machine, preset
from feeddrive_mj.inputs.scenario import scenario_from_dict
from feeddrive_mj.results import Response
from feeddrive_mj.runs.acceptance import RunCheckError, check_result
from feeddrive_mj.runs.result import RunResult

#: MuJoCo against the corrected reference, NRMSE per signal: the issue's acceptance threshold.
SERVO_NRMSE = 1e-6
#: The signals the acceptance threshold covers.
CHECKED = ("h1", "h3", "h5", "theta_M", "theta_B", "s", "u", "f_P", "F_m", "e")

#: The table-feedback drive that is stable: with y = s the axial mode sits inside the loop
#: (non-collocated), and servo-v0.01's K_v = 1 drives it unstable (test below); K_v = 0.5 with
#: c_a = 0.2 keeps every pole left (the rightmost at -0.010 rad/time, a base mode).
TABLE_FEEDBACK = {"feedback": "table", "K_v": 0.5, "c_a": 0.2}

#: Drive variants of the agreement test: both feedbacks, with and without integral, lag and
#: feedforward.
VARIANTS = {
    "motor-PI": {},
    "motor-P": {"T_i": None},
    "motor-lag-aff": {"tau_c": 0.05, "k_aff": 1.0},
    "motor-no-ff": {"k_vff": 0.0},
    "table-PI": TABLE_FEEDBACK,
    "table-P-lag": {**TABLE_FEEDBACK, "T_i": None, "tau_c": 0.05},
}


def servo_scenario(
    drive: dict | None = None,
    motion: dict | None = None,
    t_end: float = 4.0,
    base: str = "servo-v0.01",
    cutting: dict | None = None,
):
    """servo-v0.01 (or ``base``) with drive keys replaced (None removes a key), a short move."""
    d = preset(base).to_dict()
    for key, value in (drive or {}).items():
        if value is None:
            d["drive"].pop(key, None)
        else:
            d["drive"][key] = value
    d["motion"].update(motion if motion is not None else {"s_end": 0.45, "duration": 2.0})
    d["simulation"]["t_end"] = t_end
    if cutting:
        d["cutting"] = cutting
    return scenario_from_dict(d)


def both(sc):
    return fr.simulate(sc), mj_servo.simulate_servo(sc)


def worst_nrmse(ref, mj) -> dict[str, float]:
    return {k: nrmse(mj["signals"][k], ref["signals"][k]) for k in CHECKED}


# ------------------------------------------------------------------------------ input
@pytest.mark.parametrize(
    ("key", "value", "words"),
    [
        ("k_a", 0.0, "drive.k_a: must be a finite number > 0"),
        ("m_d", -1.0, "drive.m_d: must be a finite number > 0"),
        ("K_p", 0.0, "drive.K_p: must be a finite number > 0"),
        ("K_v", -2.0, "drive.K_v: must be a finite number > 0"),
        ("friction_velocity", 0.0, "drive.friction_velocity: must be a finite number > 0"),
        ("c_a", -0.1, "drive.c_a: must be a finite number >= 0"),
        ("c_d", -0.1, "drive.c_d: must be a finite number >= 0"),
        ("tau_c", -1.0, "drive.tau_c: must be a finite number >= 0"),
        ("T_i", 0.0, "drive.T_i: must be a finite number > 0"),
        ("feedback", "scale", "drive.feedback: must be one of motor, table"),
        ("type", "ideal", "drive.type: must be one of servo"),
        ("k_p", 1.0, "drive.k_p: unknown key"),
    ],
)
def test_bad_drive_is_one_line_naming_the_key(key, value, words) -> None:
    d = preset("servo-v0.01").to_dict()
    d["drive"][key] = value
    with pytest.raises(ScenarioError) as err:
        scenario_from_dict(d)
    assert str(err.value).startswith(words) and "\n" not in str(err.value)


@pytest.mark.parametrize("key", ["k_a", "c_a", "m_d", "c_d", "feedback", "K_p", "K_v", "tau_c"])
def test_missing_drive_key_is_named(key) -> None:
    d = preset("servo-v0.01").to_dict()
    del d["drive"][key]
    with pytest.raises(ScenarioError, match=f"^drive.{key}: missing key"):
        scenario_from_dict(d)


def test_drive_round_trips_and_is_absent_from_ideal_scenarios() -> None:
    sc = preset("servo-v0.01")
    again = scenario_from_dict(sc.to_dict())
    assert again == sc and again.drive.T_i == 3.0
    no_integral = servo_scenario({"T_i": None})
    assert "T_i" not in no_integral.to_dict()["drive"] and not no_integral.drive.integral
    assert "[drive]" in sc.to_toml()
    ideal = preset("cycloidal-v0.01")
    assert (
        ideal.drive is None and "drive" not in ideal.to_dict() and "[drive]" not in ideal.to_toml()
    )


def test_time_step_resolves_the_drive() -> None:
    """The axial mode (period 0.172) is servo-v0.01's fastest clock: it sets the steps."""
    sc = preset("servo-v0.01")
    tau, key = sc.time_scale()
    omega = sc.drive.axial_frequency(sc.machine.M)
    assert key == "drive.k_a" and tau == pytest.approx(2 * math.pi / omega, rel=1e-15)
    si = preset("si-servo-axis")
    assert si.time_scale() == (2 * math.pi * si.drive.tau_c, "drive.tau_c")


# ------------------------------------------------------------------------------ model
def test_servo_xml_is_the_source_of_truth() -> None:
    """models/servo.xml holds servo-v0.01's numbers: compiled as it is (less the ideal thrust
    that apply_drive removes) it equals build_model with that drive, every numeric array but
    the home keyframe (the included file's key cannot name u; apply_drive sets u there)."""
    spec = fm.load_spec(servo=True)
    spec.delete(spec.sensor("thrust_force"))
    spec.delete(spec.actuator("thrust"))
    as_is = spec.compile()
    applied = build_servo_model(paper_machine(), preset("servo-v0.01").drive)
    for name in dir(as_is):
        value = getattr(as_is, name)
        if name.startswith(("_", "key_")) or not isinstance(value, np.ndarray):
            continue
        if value.dtype.kind in "fiub":
            other = getattr(applied, name)
            assert value.shape == other.shape, name
            assert np.allclose(value, other, rtol=1e-12, atol=1e-15), name
    assert applied.key("home").qpos[applied.joint("u").qposadr[0]] == 0.4


def test_servo_xml_compiles_steps_and_names_everything() -> None:
    m = mujoco.MjModel.from_xml_path(str(fm.model_path(servo=True)))
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, 0)
    for _ in range(10):
        mujoco.mj_step(m, d)
    assert not d.warning.number.any()
    for i in range(m.nu):
        assert mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_ACTUATOR, i)
    assert {"screw_nut", "motor", "velocity_integral"} <= {m.actuator(i).name for i in range(m.nu)}


def test_screw_nut_actuator_is_the_spring_law() -> None:
    """The bias actuator's force is k_a (u - xi) + c_a (u' - xi') with xi the nut's world x
    less a, and it acts as +f_P along x at the nut and -f_P on u (its moment)."""
    sc = servo_scenario()
    eng = mj_servo.ServoEngine(sc)
    m, d = eng.model, eng.data
    rng = np.random.default_rng(3)
    d.qpos[:] = rng.normal(0, 1e-3, m.nq)
    d.qpos[eng.q["s"]], d.qpos[eng.q["u"]] = 0.41, 0.4102
    d.qvel[:] = rng.normal(0, 1e-2, m.nv)
    mujoco.mj_forward(m, d)
    i = eng.i_screw
    xi = d.site_xpos[m.site("nut").id, 0] - sc.machine.a
    jac = np.zeros((3, m.nv))
    mujoco.mj_jacSite(m, d, jac, None, m.site("nut").id)
    dxi = float(jac[0] @ d.qvel)
    u, du = d.qpos[eng.q["u"]], d.qvel[eng.v["u"]]
    f_p = sc.drive.k_a * (u - xi) + sc.drive.c_a * (du - dxi)
    assert d.actuator_force[i] == pytest.approx(f_p, rel=1e-9)
    assert d.qfrc_actuator[eng.v["u"]] == pytest.approx(-f_p + d.actuator_force[eng.i_motor])


# ------------------------------------------------------------------------------ rest
@pytest.mark.parametrize("integral", [True, False], ids=["PI", "P"])
def test_rest_state_carries_the_static_load(integral: bool) -> None:
    """A cutting force f_cx loads the drive at rest: with an integral y = s_start exactly and
    z carries it (K_v z / T_i = f_P); without, r - y = f_P / (K_p K_v). Both engines."""
    sc = servo_scenario({} if integral else {"T_i": None}, cutting={"f_cx": 2e-3, "f_cy": 0.0})
    dr = sc.drive
    model = fr.ServoModel(sc)
    y = model.rest_state(0.4)
    f_p = model.servo_solve(y.tolist(), 0.4, 0.0, 0.0)[9]
    # the screw-nut spring holds the cut, and the normal load's x component on the tilted base
    # (N sin theta_B ~ 1e-11 here, 4e-9 of f_cx)
    assert f_p == pytest.approx(2e-3, rel=1e-7)
    u = y[5] + y[6]
    if integral:
        assert u == pytest.approx(0.4, abs=1e-15)
        assert dr.K_v * y[SERVO_STATE_NAMES.index("z")] / dr.T_i == pytest.approx(f_p, rel=1e-12)
    else:
        assert 0.4 - u == pytest.approx(f_p / (dr.K_p * dr.K_v), rel=1e-9)
    eng = mj_servo.ServoEngine(sc)
    from feeddrive_mj.engines.mujoco.callback import control_callback

    with control_callback(eng.callback):
        residual = eng.rest(0.4)
    # Newton stops at rounding: |qacc| against the load's acceleration f_cx / M = 0.033
    assert residual < 1e-12
    assert eng.data.qpos[eng.q["u"]] == pytest.approx(u, abs=1e-13)
    assert eng.data.qpos[eng.q["s"]] == pytest.approx(y[5], abs=1e-13)


# ------------------------------------------------------------------------------ agreement
@pytest.mark.parametrize("variant", ["motor-PI", "table-P-lag"])
def test_engines_agree_on_a_short_move(variant: str) -> None:
    sc = servo_scenario(VARIANTS[variant])
    ref, mj = both(sc)
    err = worst_nrmse(ref, mj)
    assert max(err.values()) <= SERVO_NRMSE, err
    assert set(ref["signals"]) == set(mj["signals"]) == {*SIGNALS, *SERVO_SIGNALS}
    assert mj["info"]["mujoco_path"] == mj_servo.SERVO_PATH_NOTE


PROGRAMS = {
    "cycloidal-forward": {"s_start": 0.4, "s_end": 0.6, "duration": 10.0},
    "cycloidal-reverse": {"s_start": 0.6, "s_end": 0.4, "duration": 10.0},
    "polynomial7-reverse": {
        "profile": "polynomial", "s_start": 0.7, "s_end": 0.45, "order": 7, "v_max": 0.03,
    },
    "s-curve-forward": {
        "profile": "s-curve", "s_start": 0.4, "s_end": 0.6, "v_max": 0.04, "a_max": 0.01,
        "j_max": 0.01,
    },
}  # fmt: skip


#: Each drive variant on one or two programs (forward and reverse moves of four programs):
#: every variant, program and direction is covered without the full product's cost.
CASES = [
    ("motor-PI", "cycloidal-forward"),
    ("motor-PI", "polynomial7-reverse"),
    ("motor-P", "cycloidal-reverse"),
    ("motor-lag-aff", "s-curve-forward"),
    ("motor-no-ff", "polynomial7-reverse"),
    ("table-PI", "cycloidal-reverse"),
    ("table-P-lag", "s-curve-forward"),
    ("table-P-lag", "cycloidal-forward"),
]


@pytest.mark.slow
@pytest.mark.parametrize(("variant", "program"), CASES)
def test_engines_agree(variant: str, program: str) -> None:
    """Both feedbacks, with and without integral, lag and feedforward, forward and reverse
    moves of several programs: NRMSE <= 1e-6 on every checked signal."""
    motion = {"profile": "cycloidal", **PROGRAMS[program]}
    if motion["profile"] != "cycloidal":
        motion.pop("duration", None)
    d = preset("servo-v0.01").to_dict()
    d["motion"] = motion
    d["simulation"]["t_end"] = 30.0
    d["drive"].update({k: v for k, v in VARIANTS[variant].items() if v is not None})
    for k in [k for k, v in VARIANTS[variant].items() if v is None]:
        d["drive"].pop(k)
    ref, mj = both(scenario_from_dict(d))
    err = worst_nrmse(ref, mj)
    assert max(err.values()) <= SERVO_NRMSE, err


@pytest.mark.slow
@pytest.mark.parametrize("name", SERVO_PRESETS)
def test_presets_agree(name: str) -> None:
    ref, mj = both(preset(name))
    err = worst_nrmse(ref, mj)
    assert max(err.values()) <= SERVO_NRMSE, err


# ------------------------------------------------------------------------------ poles
def test_unstable_loop_is_refused_naming_the_gain() -> None:
    """Table feedback with servo-v0.01's K_v = 1: the axial mode goes unstable (+2.04 rad/time
    at 38.8 rad/time); the line names drive.K_v (its increase moves the pole right fastest)."""
    sc = servo_scenario({"feedback": "table"})
    with pytest.raises(ScenarioError) as err:
        check_stability(sc)
    text = str(err.value)
    assert text.startswith("drive.K_v: the closed loop is unstable at s = 0.4: pole 2.039 + 38.75j")
    assert "\n" not in text
    check_stability(servo_scenario(TABLE_FEEDBACK))  # the stable variant passes


def rigid(sc, **drive):
    """The machine made rigid (springs 1e4 x stiffer, no friction) and a stiff screw."""
    mc = sc.machine
    stiff = {k: getattr(mc, k) * 1e4 for k in ("k1", "k2", "k3")}
    machine = dataclasses.replace(mc, mu=0.0, **stiff)
    return dataclasses.replace(
        sc, machine=machine, drive=dataclasses.replace(sc.drive, k_a=5e5, c_a=0.0, **drive)
    )


@pytest.mark.parametrize("integral", [False, True], ids=["P", "PI"])
def test_rigid_mass_poles_are_the_closed_form_ones(integral: bool) -> None:
    """One rigid mass m_t = M + m_d under the ideal loops: m_t lam^2 + K_v lam + K_v K_p = 0
    (P), m_t T_i lam^3 + K_v T_i lam^2 + K_v (T_i K_p + 1) lam + K_v K_p = 0 (PI). The
    machine's springs and k_a sit 1e2 above the loop in frequency, so the loop's poles move by
    O(1e-4) relative: compared at 1e-3."""
    sc = rigid(servo_scenario({} if integral else {"T_i": None}))
    dr = sc.drive
    m_t = sc.machine.M + dr.m_d
    if integral:
        coeffs = [m_t * dr.T_i, dr.K_v * dr.T_i, dr.K_v * (dr.T_i * dr.K_p + 1), dr.K_v * dr.K_p]
    else:
        coeffs = [m_t, dr.K_v, dr.K_v * dr.K_p]
    closed = np.sort_complex(np.roots(coeffs))
    poles = fr.ServoModel(sc).poles(0.4)
    slow = np.sort_complex(poles[np.abs(poles) < 10 * np.max(np.abs(closed))])
    # the base's own modes (h5, h3, theta_B at ~100-250 rad/time) are far above: left out
    assert slow.size == closed.size
    assert np.allclose(slow, closed, rtol=1e-3)


def test_poles_match_the_decay_of_a_free_response() -> None:
    """MuJoCo released from rest + a drive offset (reference held): its response is the
    reference's closed loop exp(A t) x0 to 1e-6 of the offset (small amplitude: linear)."""
    from scipy.linalg import expm

    from feeddrive_mj.engines.mujoco.callback import control_callback
    from feeddrive_mj.engines.mujoco.stepping import run

    sc = servo_scenario({"T_i": None, "tau_c": 0.05})
    model = fr.ServoModel(sc)
    A, idx = model.closed_loop_matrix(0.4)
    y0 = model.rest_state(0.4)
    offset = 1e-6
    x0 = np.zeros(len(idx))
    x0[idx.index(6)] = offset  # w = u - s: the drive pushed ahead of the table
    times = np.arange(0, 201) * 0.01
    eng = mj_servo.ServoEngine(sc)
    with control_callback(eng.callback):
        eng.rest(0.4)
        eng.data.qpos[eng.q["u"]] += offset
        rec, *_ = run(eng, times, 6, None)
    u_mj = rec[:, eng.q["u"]]
    lin = np.array([(expm(A * t) @ x0) for t in times])
    u_lin = y0[5] + y0[6] + lin[:, idx.index(5)] + lin[:, idx.index(6)]
    assert np.max(np.abs(u_mj - u_lin)) <= 1e-6 * offset * 50


# ------------------------------------------------------------------------------ outputs
def test_settling_time_on_a_known_decay() -> None:
    t = np.arange(0, 1001) * 0.01
    e = np.where(t < 2.0, 1.0, np.exp(-(t - 2.0)))
    # |e| = exp(-(t - 2)) crosses 1e-2 at t = 2 + ln 100, linearly interpolated on a 0.01 grid
    assert settling_time(t, e, 2.0, 1e-2) == pytest.approx(math.log(100.0), abs=1e-4)
    assert settling_time(t, e, 2.0, 2.0) == 0.0
    assert settling_time(t, e, 2.0, 1e-9) is None


def test_servo_response_round_trips_through_csv_and_summary(tmp_path) -> None:
    sc = servo_scenario()
    out = fr.simulate(sc)
    resp = Response.from_engine("reference:corrected", out, sc.units)
    assert resp.servo and resp.names[-4:] == tuple(SERVO_SIGNALS)
    path = resp.to_csv(tmp_path / "r.csv")
    back = Response.from_csv(path, "reference:corrected")
    for k in resp.names:
        assert np.array_equal(back.signals[k], resp.signals[k]), k
    assert np.array_equal(resp["e"], resp["s_ref"] - resp["s"])
    m = servo_metrics(resp, sc)
    fe = m["following_error"]
    assert 0 < fe["at_stop"] <= fe["motion_peak"] and m["settling"]["band"] == pytest.approx(5e-5)
    assert m["motor_force"]["peak"] >= m["motor_force"]["rms"] > 0


def test_checks_pass_the_following_error_and_catch_divergence() -> None:
    sc = servo_scenario()
    out = fr.simulate(sc)
    resp = Response.from_engine("reference:corrected", out, sc.units)
    check_result(RunResult(sc, {"reference:corrected": resp}))  # e ~ 1e-3: physics, no error
    bad = dataclasses.replace(resp, signals={**resp.signals, "e": resp["e"] * 1e6})
    with pytest.raises(RunCheckError, match="diverged: the following error reached"):
        check_result(RunResult(sc, {"reference:corrected": bad}))


def test_compiled_and_python_servo_rhs_are_bit_identical() -> None:
    sc = servo_scenario()
    a = fr.ServoModel(sc, compiled=True)
    b = fr.ServoModel(sc, compiled=False)
    seg = fr.program_segments(sc.program())[1]
    y = a.rest_state(0.4) + np.random.default_rng(1).normal(0, 1e-6, 16)
    fa, args_a = a.segment_rhs(seg)
    fb, args_b = b.segment_rhs(seg)
    assert np.array_equal(fa(0.7, y, *args_a), fb(0.7, y, *args_b))


def test_a_servo_run_writes_its_folder(tmp_path) -> None:
    """feeddrive_mj.run on a servo scenario: stability checked, both engines, the after-run
    checks pass, the CSVs carry the servo columns, summary.json the servo block (the settling
    tolerance given), response.png the e and F_m panels."""
    import json

    from feeddrive_mj.runs.runner import run

    result = run(servo_scenario())
    result.settle_tolerance = 2e-3
    written = result.write(tmp_path / "out")
    header = written["mujoco.csv"].read_text(encoding="ascii").splitlines()[0].split(",")
    assert header[-4:] == list(SERVO_SIGNALS)
    summary = json.loads(written["summary.json"].read_text(encoding="utf-8"))
    for name in ("mujoco", "reference:corrected"):
        block = summary["engines"][name]["servo"]
        assert block["settling"]["tolerance"] == 2e-3
        assert block["following_error"]["motion_peak"] > 0
    assert "tracking_error" not in summary  # the following error is the servo block's
    assert summary["parameters"]["drive"]["k_a"] == 50.0
    assert written["response.png"].stat().st_size > 0


#: A loose tolerance's run against one at rtol 1e-10, NRMSE over the deflections, s, u, f_P and
#: e: at rtol 1e-6 the measured truncation error is 2.6e-6 on si-servo-axis (every path), so
#: 2e-5 bounds it with room and is still far below a run that went wrong (order 1).
LOOSE_RUN_NRMSE = 2e-5


@pytest.mark.parametrize(
    ("integrator", "compiled"), [("scipy", False), ("scipy", True), ("cyrk", True)]
)
def test_a_trial_stage_off_the_solution_is_rejected_not_raised(integrator, compiled) -> None:
    """At rtol 1e-6 a trial stage of an oversized step on si-servo-axis lands where the servo's
    ``f_P(a=1) - f_P(a=0)`` vanishes: every right-hand side gives NaN there (the kernels'
    error model, the Python one by catching the division), the step is rejected, and the run
    ends on the solution with no warning (pytest turns warnings into errors)."""
    sc = preset("si-servo-axis")
    fine = fr.simulate_servo(sc, 1e-10)["signals"]
    out = fr.simulate_servo(sc, 1e-6, integrator=integrator, compiled=compiled)["signals"]
    for key in ("h1", "h3", "s", "u", "f_P", "e"):
        assert nrmse(out[key], fine[key]) <= LOOSE_RUN_NRMSE, key
