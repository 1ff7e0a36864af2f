"""The video of a servo run (docs/video.md, "The servo drive"): the drive at u, the screw-nut
deflection magnified, e(t) in the panel; the ideal drive's video unchanged.

One MuJoCo + reference run of a short move on the servo-v0.01 drive (0.4 to 0.5 in 4 time
units, 8 in all) is shared by the module; the video only draws it.
Where no headless OpenGL backend works, the rendering tests skip with the backend's message
(CI must render).
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from feeddrive_mj.engines.mujoco.servo_model import build_servo_model
from feeddrive_mj.inputs.presets import preset
from feeddrive_mj.inputs.scenario import scenario_from_dict
from feeddrive_mj.results import Response
from feeddrive_mj.runs import RunResult
from feeddrive_mj.viz import style
from feeddrive_mj.viz.video import compare, drive, scene
from feeddrive_mj.viz.video.render import VideoRenderer
from tests.cli_helpers import assert_one_line_error, feeddrive

SIZE = (480, 270)
FPS = 10
#: Pixel tolerance of a drawn edge against the projection of its world position: the pixel
#: grid (0.5 px), MSAA edge blending cut at about half coverage by the colour threshold
#: (0.5 px) and the rasterisation rule (0.5 px), as tests/test_render.py's silhouettes.
EDGE_TOL_PX = 1.5
#: The magnified screw-nut deflection must move the collar against the nut by at least this
#: much over the checked frames [px], so the check sees u - xi and not only s.
MIN_DEFLECTION_SPREAD_PX = 6.0
#: Panel curves against the panel's own mapping (tests/test_render.py's PANEL_TOL_PX).
PANEL_TOL_PX = 1.5


def _servo_scenario(name: str = "servo-render-test", **drive_keys: float):
    d = preset("servo-v0.01").to_dict()
    d["motion"].update({"s_end": 0.5, "duration": 4.0})
    d["simulation"]["t_end"] = 8.0
    d["drive"].update(drive_keys)
    d["name"] = name
    return scenario_from_dict(d)


@pytest.fixture(scope="module")
def result() -> RunResult:
    from feeddrive_mj.runs.runner import run

    return run(_servo_scenario())


def _rot_y(theta: float) -> np.ndarray:
    c, s = math.cos(theta), math.sin(theta)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def _nut_x(q: dict, machine) -> float:
    """World x of the table's nut point T by plane geometry alone (paper frame to MuJoCo):
    D = (h5, 0, -h3), A = D + R(theta_B) (s, 0, -h1), T = A + R(theta_M) (a, 0, H - H_P)."""
    d = np.array([q["h5"], 0.0, -q["h3"]])
    a = d + _rot_y(q["theta_B"]) @ np.array([q["s"], 0.0, -q["h1"]])
    t = a + _rot_y(q["theta_M"]) @ np.array([machine.a, 0.0, machine.H - machine.H_P])
    return float(t[0])


# ------------------------------------------------------------------------------ geometry
def test_screw_nut_deflection_is_mujocos_own_transmission_length(result):
    """u - xi from the signals equals minus the length of the run model's screw_nut actuator
    (MuJoCo's site transmission from drive_nut to the table's nut) at the same coordinates."""
    sc, mj = result.scenario, result.mujoco
    model = build_servo_model(sc.machine, sc.drive, physics_only=True)
    data = mujoco.MjData(model)
    got = drive.screw_nut_deflection(mj.signals, sc.machine)
    act = model.actuator("screw_nut").id
    for k in np.linspace(0, mj.time.size - 1, 9).astype(int):
        sig = {n: mj.signals[n][k] for n in mj.signals}
        sig["phi"] = sig["theta_M"] - sig["theta_B"]
        for j in ("h5", "h3", "theta_B", "s", "h1", "phi", "u"):
            data.qpos[model.jnt_qposadr[model.joint(j).id]] = sig[j]
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        mujoco.mj_transmission(model, data)
        # MuJoCo's length is xi - u of two numbers of the travel's size (0.5): rounding 1e-16
        # each; the formula works in the small terms. 1e-14 is 1e-9 of the deflection.
        assert got[k] == pytest.approx(-data.actuator_length[act], abs=1e-14), k
    assert np.max(np.abs(got)) > 1e-5  # the run stretches the spring (the check is not 0 = 0)


def test_the_screw_nut_spring_joins_the_automatic_magnification(result):
    mj, machine = result.mujoco, result.scenario.machine
    d = scene.deflections(mj, machine)
    assert set(d) == {"h1", "h1 + l phi", "h3", "h3 + L theta_B", "h5", "u - xi"}
    ideal = Response(mj.engine, mj.time, {k: v for k, v in mj.signals.items() if k != "u"})
    assert "u - xi" not in scene.deflections(ideal, machine)  # the ideal drive has no such spring
    # A run whose screw-nut deflection is the largest spring deflection sets X by it.
    big = Response(mj.engine, mj.time, {**mj.signals, "u": mj.signals["u"] + 1e-3})
    x = scene.auto_magnification([big], machine)
    peak = float(np.max(np.abs(scene.deflections(big, machine)["u - xi"])))
    assert 0.025 * machine.l <= x * peak <= scene.AUTO_MAGNIFY_FRACTION * machine.l


# ------------------------------------------------------------------------------ rendering
def _purple(img: np.ndarray) -> np.ndarray:
    """Pixels of the drive's collar (style.DRIVE_RGB; nothing else in the scene is purple),
    also where seen through the translucent front rail."""
    rgb = img.astype(int)
    return (rgb[..., 0] - rgb[..., 1] > 50) & (rgb[..., 2] - rgb[..., 1] > 60)


@pytest.mark.usefixtures("backend")
def test_the_drive_collar_is_where_u_puts_it_with_the_deflection_magnified(result):
    sc, mj = result.scenario, result.mujoco
    machine = sc.machine
    dev = drive.screw_nut_deflection(mj.signals, machine)
    magnify = 0.04 * machine.l / float(np.max(np.abs(dev)))  # u - xi drawn up to 4 % of l
    with VideoRenderer(result, SIZE, fps=FPS, magnify=magnify, ghost=False, panel=False) as vr:
        m = vr.rm.model
        m.geom_rgba[m.geom("video/guideway_line").id, 3] = 0.0  # an occluder in front
        nut_half = m.geom_size[m.geom("nut_block").id, 0]
        collar_len = 2.0 * m.geom_size[m.geom("drive_collar").id, 1]
        errors, gaps = [], []
        view = vr.views[1]  # the close-up
        x0, y0, w, h = view.rect
        for k in np.linspace(0, vr.n_frames - 1, 7).astype(int):
            img = vr.render_view(int(k))[y0 : y0 + h, x0 : x0 + w]
            cols = np.nonzero(_purple(img).any(axis=0))[0]
            assert cols.size, f"frame {k}: the drive's collar is not visible"
            q = {n: vr.solid_q[n][k] for n in vr.solid_q}
            q["theta_M"] = q["theta_B"] + q["phi"]
            t = float(vr.times[k])
            true = {n: float(np.interp(t, mj.time, mj.signals[n])) for n in mj.signals}
            deflection = magnify * (true["u"] - (_nut_x(true, machine) - machine.a))
            face = _nut_x(q, machine) - nut_half - drive.REST_GAP * machine.l + deflection
            pts = np.array([[face - collar_len, 0.0, -0.01], [face, 0.0, -0.01]])
            want = vr.world_to_pixel(pts, view=1)[:, 0] - x0
            errors.append(np.abs(np.array([cols[0], cols[-1] + 1]) - want))
            gaps.append(deflection * h / m.cam_fovy[view.cam_id])
    err = float(np.max(errors))
    assert err <= EDGE_TOL_PX, f"collar edges off by {err:.2f} px: {np.round(errors, 2)}"
    assert np.ptp(gaps) > MIN_DEFLECTION_SPREAD_PX, f"u - xi moves the collar {np.ptp(gaps):.1f} px"


def _green_pixels(img: np.ndarray) -> int:
    """Pixels of the ghost's green (tests/test_render.py: nothing else in the scene is green)."""
    rgb = img.astype(int)
    return int(((rgb[..., 1] - rgb[..., 0] > 40) & (rgb[..., 1] - rgb[..., 2] > 25)).sum())


@pytest.mark.usefixtures("backend")
def test_the_ghost_drive_shows_where_the_engines_u_differ_and_hides_where_they_agree(result):
    machine = result.scenario.machine
    magnify = 100.0
    counts = {}
    for name, du in (("same", 0.0), ("shifted", 0.1 * machine.l / magnify)):
        responses = dict(result.responses)
        mj = responses["mujoco"]
        # the reference is MuJoCo's response, its drive moved by du (0.1 l drawn)
        responses["reference:corrected"] = Response(
            "reference:corrected", mj.time, {**mj.signals, "u": mj.signals["u"] + du}, mj.units
        )
        kw = dict(scenario=result.scenario, fps=FPS, magnify=magnify, panel=False)
        with VideoRenderer(responses, SIZE, **kw) as vr:
            assert vr.rm.ghost is not None and drive.DRIVE_JOINT in vr.rm.ghost
            counts[name] = _green_pixels(vr.render_view(vr.n_frames // 2))
    # The collar is ~ 10 x 21 px in the 480x270 close-up; moved by 0.1 l (24 px) its ghost
    # shows whole. Agreement leaves at most stray edge pixels.
    assert counts["shifted"] > 100, counts
    assert counts["same"] < 0.1 * counts["shifted"], counts


@pytest.mark.usefixtures("backend")
def test_the_panel_plots_the_following_error_of_each_engine(result):
    mj = result.mujoco
    ref = result.responses["reference:corrected"]
    lifted = dict(result.responses)
    shift = 0.4 * float(np.ptp(mj.signals["e"]))  # the two e traces and dots separate
    lifted["reference:corrected"] = Response(
        ref.engine, ref.time, {**ref.signals, "e": ref.signals["e"] + shift}, ref.units
    )
    ref = lifted["reference:corrected"]
    with VideoRenderer(lifted, (1280, 720), scenario=result.scenario, fps=FPS) as vr:
        panel = vr.panel
        k = vr.n_frames // 3
        t = float(vr.times[k])
        out = vr.frame(k)[vr.view_height :]
    assert [c.label for c in panel.second_curves] == ["MuJoCo", "reference (corrected)"]
    assert ("drive at u", style.DRIVE_RGB, 1.0) in panel.legend
    bg = panel.background.astype(int)
    blue = (bg[..., 2] - bg[..., 0] > 50) & (bg[..., 2] - bg[..., 1] > 25)
    green = (bg[..., 1] - bg[..., 0] > 40) & (bg[..., 1] - bg[..., 2] > 25)
    for tq in np.linspace(0.05, 0.95, 13) * float(mj.time[-1]):
        col = panel.t_to_col(tq, plot=1)
        for resp, mask, cols in ((mj, blue, 1), (ref, green, 4)):  # the reference is dashed
            row = panel.y_to_row(float(np.interp(tq, resp.time, resp.signals["e"])), plot=1)
            rows = np.nonzero(mask[:, col - cols : col + cols + 1].any(axis=1))[0]
            assert rows.size, f"no {resp.engine} e line at t = {tq:.2f}"
            assert np.min(np.abs(rows - row)) <= PANEL_TOL_PX, (resp.engine, tq, row, rows)
    # the cursor's dots on e: one per engine, in its colour, at (t, e(t)) of that engine
    col = panel.t_to_col(t, plot=1)
    for resp, color in ((mj, style.MUJOCO_RGB), (ref, style.GHOST_RGB)):
        u8 = np.round(np.asarray(color) * 255).astype(np.uint8)
        hit = np.all(out == u8, axis=-1) & np.any(out != panel.background, axis=-1)
        hit[:, : panel.t_to_col(0.0, plot=1)] = False  # the h1 plot's dots lie left of it
        rows, cols = np.nonzero(hit)
        want = panel.y_to_row(float(np.interp(t, resp.time, resp.signals["e"])), plot=1)
        assert rows.size, f"no {resp.engine} dot on e"
        assert (rows.min() + rows.max()) / 2 == want, (resp.engine, rows.min(), rows.max(), want)
        assert (cols.min() + cols.max()) / 2 == col


@pytest.mark.usefixtures("backend")
def test_an_ideal_run_draws_no_drive_and_one_plot():
    """The ideal drive's render model and panel are those of before the servo drive: no joint
    u, no collar, the front rail opaque, one plot (tests/test_render.py checks its frames)."""
    sc = preset("cycloidal-v0.04")
    rm = scene.build_render_model(sc.machine, SIZE)
    m = rm.model
    assert mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, drive.DRIVE_JOINT) < 0
    assert mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "drive_collar") < 0
    rail = m.geom("base_rail_front").id
    assert m.mat_rgba[m.geom_matid[rail], 3] == 1.0
    assert set(rm.solid) == {"s", *scene.DEFLECTION_JOINTS}
    servo = scene.build_render_model(sc.machine, SIZE, drive=preset("servo-v0.01").drive)
    assert set(servo.solid) == {"s", *scene.DEFLECTION_JOINTS, drive.DRIVE_JOINT}
    assert servo.model.geom_rgba[servo.model.geom("base_rail_front").id, 3] == (
        drive.FRONT_RAIL_ALPHA
    )


# ------------------------------------------------------------------------------ --compare
def test_after_stop_takes_the_screw_nut_deflection_from_its_rest(result):
    sc, mj = result.scenario, result.mujoco
    cut = compare.after_stop(mj, sc.motion.T, sc.simulation.t_end, sc.machine, sc.drive)
    keep = mj.time >= sc.motion.T - 1e-9
    want = drive.screw_nut_deflection(mj.signals, sc.machine)[keep]
    want = want - mj.equilibrium_end["f_P"] / sc.drive.k_a
    # rounding of u rebuilt from s (0.5) and small terms: 1e-16 of 0.5, a few times
    got = drive.screw_nut_deflection(cut.signals, sc.machine)
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-15)


@pytest.mark.slow
@pytest.mark.usefixtures("backend")
def test_a_servo_and_an_ideal_run_of_one_machine_compare(result, tmp_path):
    """--compare of a servo run beside the ideal drive's: each half drawn from its own scenario
    (the drive only in the servo half), e of the servo run in the panel."""
    from feeddrive_mj.runs.runner import run

    sc = result.scenario
    d = sc.to_dict()
    d.pop("drive")
    d["name"] = "ideal"
    ideal = run(scenario_from_dict(d), engines="mujoco")
    a, b = result, ideal
    facts = compare.render_comparison(
        a, b, tmp_path / "c.gif", compare.VideoOptions(size=(320, 180), fps=2, progress=False)
    )
    assert facts["frames"] >= 2 and (tmp_path / "c.gif").stat().st_size > 0
    runs = [compare.after_stop(r.mujoco, 4.0, 8.0, sc.machine, r.scenario.drive) for r in (a, b)]
    panel = compare._panel(a, b, runs, (320, 50), 1.0, 1.0, 4.0, 4.0, [1.0, 1.0])
    assert [c.label for c in panel.second_curves] == ["A: servo-render-test"]


# ------------------------------------------------------------------------------ command line
def test_a_real_pole_of_the_closed_loop_is_refused_as_a_mode_video(tmp_path):
    proc = feeddrive(
        "video", "--preset", "servo-v0.01", "--mode", "7", "--at", "0.4",
        "--out", str(tmp_path / "m.mp4"),
    )  # fmt: skip
    assert_one_line_error(proc, "mode: 7 at s = 0.4 is a real pole (integral)", "1..6")
    assert not list(tmp_path.iterdir())


@pytest.fixture(scope="module")
def closed_loop_modes():
    from feeddrive_mj.runs.modes import modes_at

    return modes_at(preset("servo-v0.01"), 0.4)


@pytest.mark.usefixtures("backend")
def test_the_drive_axial_mode_moves_the_collar_against_the_nut(closed_loop_modes):
    """Mode 6 of servo-v0.01 at 0.4 (the drive's axial mode, w dominant): the drawn collar's
    offset from the drawn nut is X (u - xi) of the mode's motion, by MuJoCo's kinematics of the
    drawn pose, and the collar's pixel edge moves with it."""
    from feeddrive_mj.viz.video.mode import AMPLITUDE, ModeVideoRenderer, mode_response

    sc = preset("servo-v0.01")
    with ModeVideoRenderer(sc, 0.4, 6, closed_loop_modes, SIZE, fps=FPS) as vr:
        assert vr.mode.label == "drive axial" and vr.servo
        m, d = vr.rm.model, vr.data
        m.geom_rgba[m.geom("video/guideway_line").id, 3] = 0.0
        # the mode's motion on the frame times, as the renderer was given it
        motion = mode_response("mujoco", vr.mode, 0.4, vr.times, AMPLITUDE * sc.machine.L, sc)
        resp_dev = vr.magnify * drive.screw_nut_deflection(motion.signals, sc.machine)
        edges, want = [], []
        view = vr.views[1]
        x0, y0, w, h = view.rect
        quarter = max(1, int(round(vr.period / 4 / (vr.speed / vr.fps))))
        for k in (0, quarter, 2 * quarter, 3 * quarter):
            img = vr.render_view(k)[y0 : y0 + h, x0 : x0 + w]
            gap = d.site_xpos[m.site("drive_nut").id, 0] - d.site_xpos[m.site("nut").id, 0]
            # MuJoCo's drawn sites against the formula: rounding of numbers of size 0.5
            assert gap == pytest.approx(resp_dev[k], abs=1e-12), k
            cols = np.nonzero(_purple(img).any(axis=0))[0]
            assert cols.size, f"frame {k}: no collar"
            edges.append(cols[-1] + 1.0)
            face = d.site_xpos[m.site("video/collar_face").id]
            want.append(vr.world_to_pixel(face[None, :], view=1)[0, 0] - x0)
    assert np.max(np.abs(np.array(edges) - np.array(want))) <= EDGE_TOL_PX, (edges, want)
    assert np.ptp(edges) > MIN_DEFLECTION_SPREAD_PX, edges


# imageio's legacy ffmpeg reader leaves closing its pipes to the garbage collector.
@pytest.mark.filterwarnings("ignore::pytest.PytestUnraisableExceptionWarning")
@pytest.mark.filterwarnings("ignore::ResourceWarning")
@pytest.mark.slow
@pytest.mark.usefixtures("backend")
def test_feeddrive_video_of_a_servo_scenario_writes_every_frame_with_the_drive(tmp_path):
    """The command runs both engines on a servo scenario and writes the video: every frame,
    the drive's purple collar in the decoded close-up."""
    import imageio.v2

    path = tmp_path / "servo.toml"
    path.write_text(_servo_scenario().to_toml())
    out = tmp_path / "servo.mp4"
    proc = feeddrive("video", str(path), "--out", str(out), "--size", "320x180", "--fps", "2")
    assert proc.returncode == 0, proc.stderr
    assert "wrote" in proc.stdout
    reader = imageio.v2.get_reader(str(out))
    frames = [f for f in reader]
    reader.close()
    speed = 0.6  # default_speed(8): the 1-1.2-1.5-... value nearest 8 / 12
    assert len(frames) == math.floor(8.0 * 2 / speed + 1e-9) + 1
    # H.264 blurs the colours: the collar's purple is checked with the mask's margins
    assert _purple(frames[len(frames) // 2]).sum() > 5, "no drive collar in the video"
