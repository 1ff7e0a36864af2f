"""Modes of a servo scenario (docs/modes.md, "A servo drive"): the closed loop's poles.

The modal provider that resolves a shaper's ``mode = N``, each engine's closed-loop
linearization, the labels, the receptances, the closed-form and free-response checks.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from feeddrive_reference import ServoModel, linear_modes
from feeddrive_reference.linear import cutting_point
from feeddrive_reference.servo_linear import closed_loop_modes
from scipy.optimize import curve_fit

from feeddrive_mj.analysis import modes as am
from feeddrive_mj.analysis import servo_modes as asm
from feeddrive_mj.checks import ScenarioError
from feeddrive_mj.runs.modes import modes_map
from feeddrive_mj.runs.scenarios import loads_scenario, preset
from tests.cli_helpers import feeddrive


def _shaped_servo(mode: int) -> str:
    text = preset("servo-v0.01").to_toml()
    shaper = f'[motion.shaper]\ntype = "ZV"\nmode = {mode}\n\n[cutting]'
    return text.replace("[cutting]", shaper)


# ------------------------------------------------------------------------- the modal provider
def test_a_servo_shaper_tunes_to_the_closed_loop_mode() -> None:
    """servo-v0.01 with a ZV shaper on mode 5 gets the closed loop's fifth oscillatory pole at
    s_end (the table's pitch with the drive: 21.16 rad/time), not the ideal drive's held
    table's (21.74): the screw-nut spring lowers it by 2.7 %, far beyond any rounding."""
    sc = loads_scenario(_shaped_servo(5))
    (spec,) = sc.motion.shapers
    unshaped = dataclasses.replace(sc, motion=dataclasses.replace(sc.motion, shapers=()))
    closed = closed_loop_modes(unshaped, 0.8)
    assert (spec.frequency, spec.damping_ratio) == (
        closed[4]["frequency"],
        closed[4]["damping_ratio"],
    )
    assert spec.frequency == pytest.approx(21.161, rel=1e-4)
    open_loop = linear_modes(unshaped, 0.8, variant="corrected")[4]["frequency"]
    assert abs(spec.frequency / open_loop - 1.0) > 0.02
    # the drive's axial mode is the closed loop's sixth: the ideal drive has five
    axial = loads_scenario(_shaped_servo(6)).motion.shapers[0]
    assert axial.frequency == pytest.approx(38.309, rel=1e-4)
    with pytest.raises(ScenarioError, match=r"^motion\.shaper\.mode: the machine has 6 ") as err:
        loads_scenario(_shaped_servo(7))
    assert "\n" not in str(err.value)


# ------------------------------------------------------------------------- the closed loop's poles
def rigid(sc, **drive):
    """The machine made rigid (springs 1e6 x stiffer, no friction) and a stiff screw (its axial
    mode at 3.7e4 rad/time): one mass M + m_d under the loops."""
    mc = sc.machine
    stiff = {k: getattr(mc, k) * 1e6 for k in ("k1", "k2", "k3")}
    machine = dataclasses.replace(mc, mu=0.0, **stiff)
    return dataclasses.replace(
        sc, machine=machine, drive=dataclasses.replace(sc.drive, k_a=5e7, c_a=0.0, **drive)
    )


@pytest.mark.parametrize(
    ("drive", "labels"),
    [
        ({"T_i": None}, ["position loop", "velocity loop"]),
        ({}, ["integral", "position loop", "velocity loop"]),
        ({"tau_c": 0.02}, ["integral", "position loop", "velocity loop", "current lag"]),
    ],
    ids=["P", "PI", "PI-lag"],
)
def test_rigid_mass_poles_of_modes_are_the_closed_form_ones(drive, labels) -> None:
    """One rigid mass m_t = M + m_d under the loops, y = u: the roots of
    m_t T_i lam^3 (1 + tau_c lam) + K_v (T_i lam^2 + (T_i K_p + 1) lam + K_p) (PI; P: the
    quadratic m_t lam^2 + K_v lam + K_v K_p), every one real here. Both engines' `modes` give
    them, labelled by participation, to 1e-6: the stiff springs shift a pole lam by about
    (|lam| / omega)^2 of the nearest stiff mode omega, at most 1.4e-6 for the lag's pole at 43
    against the axial mode (measured: 2.0e-7 there, <= 2.8e-8 for the others)."""
    sc = rigid(preset("servo-v0.01"), **drive)
    dr = sc.drive
    m_t = sc.machine.M + dr.m_d
    if dr.T_i is None:
        coeffs = np.array([m_t, dr.K_v, dr.K_v * dr.K_p])
    else:
        mass = np.polymul([m_t * dr.T_i, 0.0, 0.0, 0.0], [dr.tau_c, 1.0])
        coeffs = np.polyadd(
            mass, [dr.K_v * dr.T_i, dr.K_v * (dr.T_i * dr.K_p + 1), dr.K_v * dr.K_p]
        )
    closed = np.sort(np.abs(np.roots(coeffs)))
    assert np.all(np.roots(coeffs).imag == 0.0)
    result = modes_map(sc, positions=[0.4])
    for engine, (poles,) in result.modes.items():
        slow = [m for m in poles if m.kind == "real"]  # the machine's modes are 1e2 above
        assert [m.label for m in slow] == labels, engine
        f = np.array([m.frequency for m in slow])
        assert np.allclose(f, closed, rtol=1e-6, atol=0.0), (engine, f / closed - 1)
        assert all(m.damping_ratio == 1.0 for m in slow)


@pytest.fixture(scope="module")
def servo_map():
    """servo-v0.01's closed loop at three positions on both engines."""
    return modes_map(preset("servo-v0.01"), positions=[0.0, 0.4, 0.8])


@pytest.mark.parametrize("name", ["servo-v0.01", "si-servo-axis"])
def test_engines_agree_on_the_closed_loop(servo_map, name) -> None:
    """Each engine linearises its own model (the reference's equations; MuJoCo's servo.xml with
    its activations through mj_forward): frequencies and damping ratios agree to 1e-7
    (measured on the 41-position maps: 4.2e-10 and 1.3e-9 on servo-v0.01, 7.0e-11 and 7.5e-10
    on si-servo-axis: the central differences' rounding, ~1e-8 of a step), the labels are the
    same, and both static compliances to 1e-7 (measured <= 2.7e-9)."""
    if name != "servo-v0.01":
        servo_map = modes_map(preset(name), positions=[0.0, 0.2, 0.9])
    (pair,) = servo_map.agreement().values()
    assert pair["frequency"] <= 1e-7 and pair["damping_ratio"] <= 1e-7, pair
    assert pair["positions_with_other_mode_count"] == 0
    ref, mj = servo_map.modes["reference:corrected"], servo_map.modes["mujoco"]
    assert [[m.label for m in ms] for ms in ref] == [[m.label for m in ms] for ms in mj]
    for horizontal in (False, True):
        g = servo_map.static_compliance(horizontal)
        assert np.allclose(g["mujoco"], g["reference:corrected"], rtol=1e-7, atol=0.0)


def test_servo_modes_are_labelled_and_numbered(servo_map) -> None:
    """At s = 0.4: the ideal drive's five machine modes (labels as for the held table), the
    drive's axial mode, then the loop's three real poles; oscillatory poles by frequency."""
    modes = servo_map.modes["reference:corrected"][1]
    assert [m.label for m in modes] == [
        "base vertical", "base rotation", "base horizontal", "table vertical",
        "table rotation", "drive axial", "integral", "position loop", "velocity loop",
    ]  # fmt: skip
    osc = [m.frequency for m in modes if m.kind == "oscillatory"]
    assert osc == sorted(osc) and len(osc) == 6
    held = am.modes_of(am_held_system(), preset("cycloidal-v0.01").machine)
    assert [m.label for m in held] == [m.label for m in modes[:5]]
    axial = modes[5]
    assert dict(axial.participation_factors)["w"] > 0.5  # u - s dominates the axial mode
    # the SI axis's integral pairs with its velocity loop: one oscillatory pair, mode 1
    si = modes_map(preset("si-servo-axis"), positions=[0.2], engines="reference").modes
    assert [m.label for m in si["reference:corrected"][0]] == [
        "velocity loop", "base horizontal", "base vertical", "base rotation", "drive axial",
        "table vertical", "table rotation", "position loop", "current lag",
    ]  # fmt: skip


def am_held_system():
    from feeddrive_reference import linear_systems

    return linear_systems(preset("cycloidal-v0.01"), [0.4])[0]


@pytest.mark.parametrize("loaded", [False, True], ids=["PI-unloaded", "P-loaded"])
def test_static_compliances_are_those_of_the_rest_under_a_cutting_force(loaded: bool) -> None:
    """G(0) of both receptances, on both engines, equals the change of the closed loop's rest
    under +/- a small cutting force, its cutting point measured from that rest (the travel s
    included): to 1e-7 (the rest's Newton converges to 1e-13 of its scales; the difference's
    step is 1e-6 of the load). Loaded and without an integral the table rests f_P / (K_p K_v)
    short of r: the output's gradient is taken at the table's own s (at r it erred by 1.6e-3)."""
    sc = preset("servo-v0.01")
    if loaded:
        sc = dataclasses.replace(
            sc,
            cutting=dataclasses.replace(sc.cutting, f_cx=1e-2, f_cy=1e-2),
            drive=dataclasses.replace(sc.drive, T_i=None),
        )
    result = modes_map(sc, positions=[0.4])
    df = 1e-6 * (1.0 + 1e4 * sc.cutting.f_cx)

    def cut_at(**force):
        pushed = {k: getattr(sc.cutting, k) + v for k, v in force.items()}
        other = dataclasses.replace(sc, cutting=dataclasses.replace(sc.cutting, **pushed))
        model = ServoModel(other)
        y = model.rest_state(0.4)
        return cutting_point(model.params, y, float(y[5]))

    dy = (cut_at(f_cy=df)[1] - cut_at(f_cy=-df)[1]) / (2 * df)
    dx = -(cut_at(f_cx=df)[0] - cut_at(f_cx=-df)[0]) / (2 * df)  # along -x, the way f_cx acts
    for engine in result.engines:
        (g_y,) = result.static_compliance()[engine]
        (g_x,) = result.static_compliance(True)[engine]
        assert g_y == pytest.approx(dy, rel=1e-7), engine
        assert g_x == pytest.approx(dx, rel=1e-7), engine
    assert 0.0 < dx < dy or loaded  # unloaded: the screw is stiffer than the guideways


def test_poles_of_modes_match_a_simulated_free_response() -> None:
    """MuJoCo released from its rest displaced along the real part of mode k's own
    eigenvector (the drive's axial mode, and the table's pitch) rings as Re(v e^{lam t}) of
    that mode alone: a fit of e^{sigma t} (a cos(omega t) + b sin(omega t)) to the drive's lead
    w = u - s recovers the pole `modes` gives, sigma = -zeta omega_n and omega = omega_d, to
    2e-6 (measured: 3.5e-8 and 3e-13 for the axial mode, 3.5e-7 and 8e-9 for the pitch: RK4's
    error over 100 steps a period; the amplitude 1e-7 L keeps the response linear)."""
    from feeddrive_mj.engines.mujoco import servo as mj_servo
    from feeddrive_mj.engines.mujoco import servo_linear
    from feeddrive_mj.engines.mujoco.callback import control_callback
    from feeddrive_mj.engines.mujoco.stepping import run

    sc = preset("servo-v0.01")
    eng = mj_servo.ServoEngine(sc)
    with control_callback(eng.callback):
        system = servo_linear.closed_loop_system(eng, 0.4)
        modes = asm.closed_loop_modes(system, sc.machine)
        lam, vec = np.linalg.eig(system["A"])
        m, d = eng.model, eng.data
        x_rest = np.concatenate([d.qpos, d.qvel, d.act])
        for label in ("drive axial", "table rotation"):
            mode = next(x for x in modes if x.label == label)
            k = int(np.argmin(np.abs(lam - complex(-mode.damping_ratio * mode.frequency,
                                                      mode.damped_frequency))))  # fmt: skip
            v = vec[:, k] / np.max(np.abs(vec[: m.nq, k])) * 1e-7 * sc.machine.L
            x0 = x_rest + v.real
            d.qpos[:], d.qvel[:], d.act[:] = x0[: m.nq], x0[m.nq : m.nq + m.nv], x0[m.nq + m.nv :]
            period = 2 * np.pi / mode.damped_frequency
            times = np.arange(0, 301) * (3 * period / 300)
            eng.set_hold(0.4)
            d.time = 0.0
            rec, *_ = run(eng, times, 6, None)
            w = rec[:, eng.q["u"]] - rec[:, eng.q["s"]]
            w = w - (x_rest[eng.q["u"]] - x_rest[eng.q["s"]])

            def ring(t, a, b, sigma, omega):
                return np.exp(sigma * t) * (a * np.cos(omega * t) + b * np.sin(omega * t))

            scale = np.max(np.abs(w))
            p0 = (w[0] / scale, 0.0, -mode.damping_ratio * mode.frequency, mode.damped_frequency)
            (a, b, sigma, omega), _ = curve_fit(ring, times, w / scale, p0=p0)
            assert sigma == pytest.approx(-mode.damping_ratio * mode.frequency, rel=2e-6), label
            assert omega == pytest.approx(mode.damped_frequency, rel=2e-6), label


# ------------------------------------------------------------------------- bad input
def test_pinocchio_and_the_as_printed_reference_refuse_a_servo_map_in_one_line(tmp_path) -> None:
    """Neither models the servo drive: the map is refused before anything is computed."""
    sc = preset("servo-v0.01")
    for engines in ("reference,mujoco,pinocchio", "reference:as-printed"):
        name = engines.split(",")[-1]
        with pytest.raises(ScenarioError, match=f"^drive: engine {name} does not model") as err:
            modes_map(sc, positions=[0.4], engines=engines)
        assert "\n" not in str(err.value)
    out = tmp_path / "m"
    done = feeddrive(
        "modes", "--preset", "servo-v0.01", "--engines", "reference,mujoco,pinocchio",
        "--at", "0.4", "--out", str(out),
    )  # fmt: skip
    assert done.returncode == 2
    assert done.stderr.strip().splitlines() == [
        "feeddrive: error: drive: engine pinocchio does not model a servo drive yet (it "
        "describes the ideal drive); remove [drive] to use it on the ideal drive "
        "(docs/drive.md, Not yet)"
    ]
    assert not out.exists()


# ------------------------------------------------------------------------- outputs
def test_servo_map_files_carry_the_poles_and_the_horizontal_receptance(
    tmp_path, monkeypatch
) -> None:
    """modes.csv: every pole with its label (SI: Hz); frf.csv: the horizontal receptance's
    columns after the vertical one's, exact round trip of the result's numbers; modes.json:
    each pole's kind and participation factors, the horizontal static compliance (µm/N);
    report.html names the closed loop. (The figures are test_modes_outputs' subject.)"""
    import csv
    import json

    from feeddrive_mj.viz import modes as viz_modes

    monkeypatch.setattr(viz_modes, "write_figures", lambda result, out: [])
    sc = preset("si-servo-axis")
    result = modes_map(sc, positions=[0.2], engines="mujoco")
    out = tmp_path / "m"
    result.write(out)
    rows = list(csv.DictReader((out / "modes.csv").read_text().splitlines()))
    assert len(rows) == 9
    first = rows
    assert [r["label"] for r in first] == [m.label for m in result.modes["mujoco"][0]]
    assert "drive axial" in {r["label"] for r in first} and "current lag" in {
        r["label"] for r in first
    }
    axial = next(r for r in first if r["label"] == "drive axial")
    assert float(axial["frequency"]) == pytest.approx(172.29, rel=1e-4)  # Hz
    with (out / "frf.csv").open() as fh:
        reader = csv.reader(fh)
        header = next(reader)
        body = list(reader)
    assert header[-4:] == ["magnitude_x", "phase_x", "real_x", "imag_x"]
    g_x = result.frf_x["mujoco"][0] * 1e6  # µm/N
    got = np.array([complex(float(r[-2]), float(r[-1])) for r in body[: g_x.size]])
    assert np.array_equal(got, g_x)
    doc = json.loads((out / "modes.json").read_text())
    poles = doc["map"]["mujoco"][0]["modes"]
    assert {p["kind"] for p in poles} == {"oscillatory", "real"}
    assert all(abs(sum(p["participation_factors"].values()) - 1.0) < 1e-12 for p in poles)
    (g0,) = result.static_compliance(True)["mujoco"][:1]
    assert doc["frf"]["x"]["static_compliance"]["mujoco"][0] == g0 * 1e6
    assert "closed loop" in (out / "report.html").read_text()


@pytest.mark.slow
def test_a_servo_modes_video_animates_a_closed_loop_pole(tmp_path) -> None:
    """`video --mode` on a servo scenario animates the closed loop's oscillatory pole
    (tests/test_servo_video.py checks the frames and the refusal of a real pole)."""
    out = tmp_path / "mode.gif"
    done = feeddrive(
        "video", "--preset", "servo-v0.01", "--mode", "2", "--at", "0.4", "--out", str(out),
        "--size", "160x90", "--fps", "5",
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert "mode 2: base rotation" in done.stdout
    assert out.stat().st_size > 0


def test_an_unstable_loop_is_refused_in_one_line_naming_the_gain() -> None:
    """Table feedback with servo-v0.01's K_v = 1 puts the axial mode right of the axis: its
    receptance would not be a response, so the map is refused as a run is (docs/drive.md)."""
    base = preset("servo-v0.01")
    sc = dataclasses.replace(base, drive=dataclasses.replace(base.drive, feedback="table"))
    with pytest.raises(ScenarioError, match=r"^drive\.K_v: the closed loop is unstable") as err:
        modes_map(sc, positions=[0.2], engines="mujoco")
    assert "\n" not in str(err.value)
