"""Offscreen video (feeddrive_mj.viz.video): backend, options, frames, geometry, ghost, panel,
files.

One MuJoCo + reference run of a shortened cycloidal-v0.04 scenario is shared by the module; the
video only draws it (it never runs an engine). Where no headless OpenGL backend works, the
rendering tests skip with the backend's message.
"""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

from feeddrive_mj.inputs.presets import preset
from feeddrive_mj.results import Response
from feeddrive_mj.runs import RunResult
from feeddrive_mj.viz import style
from feeddrive_mj.viz.video import backend as render_backend
from feeddrive_mj.viz.video import scene
from feeddrive_mj.viz.video.backend import RenderBackendError, probe_backend, select_backend
from feeddrive_mj.viz.video.encode import VideoOptionError
from feeddrive_mj.viz.video.options import VideoOptions, check_options, default_speed, parse_size
from feeddrive_mj.viz.video.render import VideoRenderer, render_video

#: Small frames keep the module fast; the geometry checks scale with the pixel size.
SIZE = (480, 270)
FPS = 10

#: Pixel tolerance of the table's silhouette against the projection of its corners. The
#: silhouette extreme is a box corner, so the only errors are the pixel grid (0.5 px), MSAA
#: edge blending that the colour threshold cuts at about half coverage (0.5 px) and the
#: renderer's rasterisation rule (0.5 px): 1.5 px. A wrong sign of h1 (or h1 not magnified)
#: moves the table by more than MIN_H1_SPREAD_PX, which the test makes sure of.
POSITION_TOL_PX = 1.5
#: The magnified h1 must move the table by at least this much over the checked frames [px],
#: so the position check is sensitive to h1 and not only to s.
MIN_H1_SPREAD_PX = 6.0


@pytest.fixture(scope="module")
def result() -> RunResult:
    from feeddrive_mj.runs.runner import run

    sc = preset("cycloidal-v0.04").replace(simulation={"t_end": 30.0}, name="render-test")
    return run(sc)


def _offset_reference(result: RunResult, dh1: float) -> dict[str, Response]:
    """The run's responses with the reference replaced by MuJoCo's, h1 shifted by ``dh1``."""
    mj = result.mujoco
    sig = dict(mj.signals)
    sig["h1"] = sig["h1"] + dh1
    ref = Response("reference:corrected", mj.time, sig, mj.units)
    return {"mujoco": mj, "reference:corrected": ref}


# ------------------------------------------------------------------------------ no GL needed
def test_probe_times_out_instead_of_hanging():
    t0 = time.perf_counter()
    reason = probe_backend("egl", timeout=1.0, code="import time; time.sleep(60)")
    elapsed = time.perf_counter() - t0
    assert reason is not None and "did not finish" in reason, reason
    assert elapsed < 10.0, f"the probe took {elapsed:.1f} s despite a 1 s timeout"


def test_probe_reports_a_failing_backend_in_one_line():
    reason = probe_backend("egl", code="raise SystemExit('no EGL display here')")
    assert reason == "no EGL display here"


def test_backend_error_names_the_packages(monkeypatch):
    monkeypatch.setattr(render_backend, "_selected", None)
    monkeypatch.setattr(render_backend, "_probe_cache", {"egl": "broken", "osmesa": "gone"})
    monkeypatch.delenv("MUJOCO_GL", raising=False)
    monkeypatch.delenv("PYOPENGL_PLATFORM", raising=False)
    with pytest.raises(RenderBackendError, match="libegl1.*libosmesa6") as info:
        select_backend()
    assert "\n" not in str(info.value)


@pytest.mark.parametrize(
    ("kwargs", "option"),
    [
        ({"size": "1280"}, "size"),
        ({"size": (641, 360)}, "size"),
        ({"size": (16, 16)}, "size"),
        ({"fps": 0}, "fps"),
        ({"fps": 2.5}, "fps"),
        ({"magnify": -1.0}, "magnify"),
        ({"speed": float("nan")}, "speed"),
        ({"out": "clip.avi"}, "out"),
        ({"camera": ""}, "camera"),
    ],
)
def test_bad_options_are_one_line_errors_naming_the_option(tmp_path, result, kwargs, option):
    out = tmp_path / kwargs.pop("out", "clip.mp4")
    # check_options (what `feeddrive video` calls before running the engines) and render_video
    # refuse the same options with the same message, before any frame or file exists.
    with pytest.raises(VideoOptionError, match=f"^{option}: ") as checked:
        check_options(out, VideoOptions(**kwargs))
    with pytest.raises(VideoOptionError, match=f"^{option}: ") as info:
        render_video(result, out, VideoOptions(progress=False, **kwargs))
    assert str(info.value) == str(checked.value)
    assert "\n" not in str(info.value)
    assert not list(tmp_path.iterdir())


def test_parse_size_and_default_speed():
    assert parse_size("1280x720") == (1280, 720)
    assert parse_size((320, 180)) == (320, 180)
    for t_end in (60.0, 80.0, 120.0, 7.0, 1000.0):
        seconds = t_end / default_speed(t_end)
        assert 10.0 <= seconds <= 15.0, (t_end, seconds)
    assert default_speed(120.0) == 10.0


def test_an_encoder_that_cannot_start_is_an_encoder_error(tmp_path, monkeypatch):
    from feeddrive_mj.viz.video import encode as render_encode

    monkeypatch.setattr(
        render_encode, "ffmpeg_command", lambda *a, **k: [str(tmp_path / "no-such-ffmpeg")]
    )
    writer = render_encode.VideoWriter(tmp_path / "clip.mp4", (64, 64), 10)
    with pytest.raises(render_encode.EncoderError, match="^cannot start ffmpeg"):
        with writer:
            pass  # pragma: no cover
    assert writer._log is None, "the ffmpeg log file was left open"
    assert not list(tmp_path.iterdir())


# ------------------------------------------------------------------------------ rendering
@pytest.mark.usefixtures("backend")
def test_frames_are_not_blank_and_are_deterministic(result):
    with VideoRenderer(result, SIZE, fps=FPS) as vr:
        k = vr.n_frames // 2
        a = vr.frame(k).copy()
        b = vr.frame(0).copy()
    with VideoRenderer(result, SIZE, fps=FPS) as vr2:
        a2 = vr2.frame(k).copy()
    view = a[: vr.view_height]
    assert view.std() > 10.0, "the 3D view is (nearly) uniform"
    assert len(np.unique(view.reshape(-1, 3), axis=0)) > 50, "the 3D view has too few colours"
    assert not np.array_equal(a, b), "frames at different times are identical"
    np.testing.assert_array_equal(a, a2, err_msg="same run and options gave different frames")


def _rot_y(theta: float) -> np.ndarray:
    """Rotation about world +y (MuJoCo hinge axis 0 1 0): +theta takes +x toward -z."""
    c, s = math.cos(theta), math.sin(theta)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def _table_slab_corners(vr: VideoRenderer, k: int) -> np.ndarray:
    """World corners of the table slab at frame k, from the signals by plane geometry alone.

    Paper frame (y down) to MuJoCo (z up): D = (X h5, 0, -X h3); A = D + R(X theta_B) (s, 0,
    -X h1); a table point p = A + R(X theta_M) p_table. The slab's box in the table frame is
    read from the compiled model (geometry, not a computed pose).
    """
    import mujoco

    sig = vr.solid_q  # s true scale, deflections already times X (scene.joint_values)
    m = vr.rm.model
    gid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "table_slab")
    centre, half = m.geom_pos[gid], m.geom_size[gid]
    theta_b = sig["theta_B"][k]
    theta_m = theta_b + sig["phi"][k]
    d = np.array([sig["h5"][k], 0.0, -sig["h3"][k]])
    a = d + _rot_y(theta_b) @ np.array([sig["s"][k], 0.0, -sig["h1"][k]])
    signs = np.array([[i, j, n] for i in (-1, 1) for j in (-1, 1) for n in (-1, 1)], float)
    local = centre + signs * half
    return a + local @ _rot_y(theta_m).T


def _blue_mask(img: np.ndarray) -> np.ndarray:
    """Pixels of the table's blue (table_mat 0.2 0.45 0.75); nothing else in the scene is blue."""
    rgb = img.astype(int)
    return (rgb[..., 2] - rgb[..., 0] > 60) & (rgb[..., 2] - rgb[..., 1] > 15)


@pytest.mark.usefixtures("backend")
def test_table_is_where_the_simulation_says(result):
    mj = result.mujoco
    amp = float(np.max(np.abs(mj.signals["h1"] - mj.signals["h1"][0])))
    # Magnify so that h1 moves the table by about 4 % of l: many pixels, small rotations.
    magnify = 0.04 * result.scenario.machine.l / amp
    with VideoRenderer(result, SIZE, fps=FPS, magnify=magnify, ghost=False, panel=False) as vr:
        assert len(vr.views) == 2
        # The world-fixed guideway line is drawn in front of the machine and can cross the
        # table's lower corners (here the right end dips to z = 0): hide it, as an occluder.
        vr.rm.model.geom_rgba[vr.rm.model.geom("video/guideway_line").id, 3] = 0.0
        errors, tops = [], {0: [], 1: []}
        for k in np.linspace(0, vr.n_frames - 1, 7).astype(int):
            image = vr.render_view(int(k))
            corners = _table_slab_corners(vr, int(k))
            for i, view in enumerate(vr.views):
                x0, y0, w, h = view.rect
                mask = np.zeros(image.shape[:2], bool)
                mask[y0 : y0 + h, x0 : x0 + w] = _blue_mask(image[y0 : y0 + h, x0 : x0 + w])
                assert mask.sum() > 30, f"frame {k}, view {view.name}: the table is not visible"
                cols = np.nonzero(mask.any(axis=0))[0]
                rows = np.nonzero(mask.any(axis=1))[0]
                # pixel i covers [i, i + 1): the silhouette spans [first, last + 1)
                got = np.array([cols[0], cols[-1] + 1, rows[0], rows[-1] + 1], float)
                px = vr.world_to_pixel(corners, view=i)
                want = np.array([px[:, 0].min(), px[:, 0].max(), px[:, 1].min(), px[:, 1].max()])
                # the close-up crops the table at the view's edges only if it were too wide
                inside = (want[:2] > x0 + 1) & (want[:2] < x0 + w - 1)
                err = np.abs(got - want)
                errors.append(np.where(np.r_[inside, True, True], err, 0.0))
                tops[i].append(want[2])
        err = float(np.max(errors))
        assert err <= POSITION_TOL_PX, (
            f"table silhouette off by {err:.2f} px: {np.round(errors, 2)}"
        )
        spread = np.ptp(tops[1])
        assert spread > MIN_H1_SPREAD_PX, f"h1 moves the table by {spread:.1f} px only"


def _green_pixels(img: np.ndarray) -> int:
    """Pixels of the ghost's green (nothing else in the scene is green)."""
    rgb = img.astype(int)
    return int(((rgb[..., 1] - rgb[..., 0] > 40) & (rgb[..., 1] - rgb[..., 2] > 25)).sum())


@pytest.mark.usefixtures("backend")
def test_ghost_shows_where_the_engines_differ_and_hides_where_they_agree(result):
    l = result.scenario.machine.l  # noqa: E741 - the paper's symbol
    magnify = 1.0e3
    # Same response for both engines: the ghost lies inside the solid.
    same = _offset_reference(result, 0.0)
    # The reference lifted by 10 % of l (after magnification), h1 < 0 is away from the base.
    lifted = _offset_reference(result, -0.10 * l / magnify)
    counts = {}
    for name, res in (("same", same), ("lifted", lifted)):
        kw = dict(scenario=result.scenario, fps=FPS, magnify=magnify, panel=False)
        with VideoRenderer(res, SIZE, **kw) as vr:
            counts[name] = _green_pixels(vr.render_view(vr.n_frames // 2))
    # The slab is ~ 0.2 x 0.008 L, ~ 70 x 3 px here; lifted by 0.02 L (~ 7 px) it shows a band of
    # several hundred pixels. Agreement leaves at most stray edge pixels.
    assert counts["lifted"] > 150, counts
    assert counts["same"] < 0.1 * counts["lifted"], counts


#: Pixel tolerance of a panel curve against the panel's own time/value-to-pixel mapping: the
#: rounding of the column (0.5 px, up to a few px in rows on steep stretches, so the rows of
#: the three nearest columns are searched), of the row (0.5 px) and the line's half width
#: (0.6 px at 1280x720): 1.5 px.
PANEL_TOL_PX = 1.5


def _blue(img: np.ndarray) -> np.ndarray:
    """Pixels of the panel's MuJoCo line (style.MUJOCO_RGB, antialiased over light grey)."""
    rgb = img.astype(int)
    return (rgb[..., 2] - rgb[..., 0] > 50) & (rgb[..., 2] - rgb[..., 1] > 25)


@pytest.mark.usefixtures("backend")
def test_panel_plots_h1_of_each_engine_and_puts_the_cursor_on_it(result):
    # The reference is lifted by 40 % of MuJoCo's h1 range, so the two traces and dots separate.
    mj = result.mujoco
    h1 = mj.signals["h1"]
    responses = _offset_reference(result, -0.4 * float(np.ptp(h1)))
    ref = responses["reference:corrected"]
    with VideoRenderer(responses, (1280, 720), scenario=result.scenario, fps=FPS) as vr:
        panel = vr.panel
        k = vr.n_frames // 3
        t = float(vr.times[k])
        frame = vr.frame(k)
    assert [c.label for c in panel.curves] == ["MuJoCo", "reference (corrected)"]  # registry labels
    out = frame[vr.view_height :]
    bg = panel.background
    t_end = float(mj.time[-1])
    # The static plot: each engine's line passes through its h1 at the panel's own mapping
    # (away from the legend, in the upper right).
    blue = _blue(bg)
    rgb = bg.astype(int)
    green = (rgb[..., 1] - rgb[..., 0] > 40) & (rgb[..., 1] - rgb[..., 2] > 25)
    for tq in np.linspace(0.05, 0.65, 13) * t_end:
        col = panel.t_to_col(tq)
        for resp, mask, cols in ((mj, blue, 1), (ref, green, 4)):  # the reference is dashed
            row = panel.y_to_row(float(np.interp(tq, resp.time, resp.signals["h1"])))
            rows = np.nonzero(mask[:, col - cols : col + cols + 1].any(axis=1))[0]
            assert rows.size, f"no {resp.engine} line at t = {tq:.2f}"
            assert np.min(np.abs(rows - row)) <= PANEL_TOL_PX, (resp.engine, tq, row, rows)
    # The cursor: one dot per engine, in its exact colour, centred on (t, h1(t)) of that engine.
    col = panel.t_to_col(t)
    changed = np.any(out != bg, axis=-1)
    for resp, color in ((mj, style.MUJOCO_RGB), (ref, style.GHOST_RGB)):
        u8 = np.round(np.asarray(color) * 255).astype(np.uint8)
        rows, cols = np.nonzero(changed & np.all(out == u8, axis=-1))
        want = panel.y_to_row(float(np.interp(t, resp.time, resp.signals["h1"])))
        assert rows.size > 0, f"no {resp.engine} dot"
        assert (rows.min() + rows.max()) / 2 == want, (resp.engine, rows.min(), rows.max(), want)
        assert (cols.min() + cols.max()) / 2 == col, (resp.engine, cols.min(), cols.max(), col)


# imageio's legacy ffmpeg reader leaves closing its pipes to the garbage collector.
@pytest.mark.filterwarnings("ignore::pytest.PytestUnraisableExceptionWarning")
@pytest.mark.filterwarnings("ignore::ResourceWarning")
@pytest.mark.slow
def test_video_file_has_the_expected_frames_and_fps(backend, result, tmp_path):
    import imageio.v2
    import imageio_ffmpeg

    out = tmp_path / "clip.mp4"
    facts = render_video(result, out, VideoOptions(size=SIZE, fps=FPS, speed=3.0, progress=False))
    assert facts["path"] == str(out) and out.exists()
    assert facts["frames"] == math.floor(30.0 * FPS / 3.0) + 1 == 101
    assert facts["backend"] == backend
    assert list(tmp_path.iterdir()) == [out], "a temporary file was left behind"
    reader = imageio.v2.get_reader(out, format="FFMPEG")
    try:
        meta = reader.get_meta_data()
        frames = [np.asarray(f) for f in reader]
    finally:
        reader.close()
    assert meta["codec"] == "h264"
    assert meta["fps"] == pytest.approx(FPS)
    assert len(frames) == facts["frames"]
    n_counted, seconds = imageio_ffmpeg.count_frames_and_secs(str(out))
    assert n_counted == facts["frames"]
    assert seconds == pytest.approx(facts["frames"] / FPS, abs=1.5 / FPS)
    assert frames[0].shape == (SIZE[1], SIZE[0], 3)
    # H.264 is lossy: the decoded first frame matches the rendered one to within a few levels.
    with VideoRenderer(result, SIZE, fps=FPS, speed=3.0) as vr:
        first = vr.frame(0).astype(float)
    assert np.mean(np.abs(frames[0] - first)) < 4.0
    # the file records what produced it: the scenario and the package versions
    import json
    import re
    import subprocess

    tags = subprocess.run(
        [imageio_ffmpeg.get_ffmpeg_exe(), "-v", "error", "-i", str(out), "-f", "ffmetadata", "-"],
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    comment = next(line for line in tags.splitlines() if line.startswith("comment="))
    # ffmetadata escapes '=', ';', '#', '\\' and newlines with a backslash
    prov = json.loads(re.sub(r"\\(.)", r"\1", comment.removeprefix("comment=")))
    assert prov["scenario"]["name"] == result.scenario.name
    assert prov["package_versions"]["mujoco"] != "not installed"


@pytest.mark.usefixtures("backend")
def test_gif_output(result, tmp_path):
    import imageio.v3 as iio

    out = tmp_path / "clip.gif"
    facts = render_video(
        result, out, VideoOptions(size=(160, 90), fps=5, speed=6.0, progress=False)
    )
    frames = iio.imread(out, index=None)
    assert frames.shape[0] == facts["frames"] == 26
    assert frames.shape[1:3] == (90, 160)


@pytest.mark.usefixtures("backend")
def test_the_responses_and_their_scenario_draw_the_same_video_as_the_run(result):
    # The two accepted forms of a finished run: an object with .scenario and .responses (here a
    # RunResult) and the responses with their scenario. They must give the same frames.
    frames = []
    for run, kw in ((result, {}), (dict(result.responses), {"scenario": result.scenario})):
        with VideoRenderer(run, (160, 90), fps=5, speed=6.0, **kw) as vr:
            frames.append([vr.frame(k).copy() for k in (0, vr.n_frames // 2)])
    np.testing.assert_array_equal(frames[0], frames[1])


def test_a_run_is_given_in_one_of_two_forms_only(result):
    responses = dict(result.responses)
    with pytest.raises(TypeError, match="^scenario: a mapping of responses needs"):
        VideoRenderer(responses, SIZE)
    with pytest.raises(TypeError, match="^scenario: a mapping of responses needs"):
        VideoRenderer(responses, SIZE, scenario="cycloidal-v0.04")  # a name is not resolved here
    with pytest.raises(TypeError, match="^scenario: given twice"):
        VideoRenderer(result, SIZE, scenario=result.scenario)
    with pytest.raises(TypeError, match="^run: must have .scenario and .responses"):
        VideoRenderer("cycloidal-v0.04", SIZE)
    ref_only = {"reference:corrected": result.reference}
    with pytest.raises(ValueError, match="^responses: a 'mujoco' response is needed"):
        VideoRenderer(ref_only, SIZE, scenario=result.scenario)


@pytest.mark.usefixtures("backend")
def test_video_is_titled_by_the_scenario_it_is_given(result, tmp_path):
    import imageio_ffmpeg

    out = tmp_path / "named.mp4"
    renamed = result.scenario.replace(name="renamed-for-the-title")
    facts = render_video(
        dict(result.responses),
        out,
        VideoOptions(size=(160, 90), fps=5, speed=6.0, progress=False),
        scenario=renamed,
    )
    assert facts["ghost"] is True
    assert list(tmp_path.iterdir()) == [out]
    tags = _ffmetadata(imageio_ffmpeg.get_ffmpeg_exe(), out)
    assert "title=feeddrive-mj: renamed-for-the-title\n" in tags


def _ffmetadata(ffmpeg: str, path) -> str:
    import subprocess

    cmd = [ffmpeg, "-v", "error", "-i", str(path), "-f", "ffmetadata", "-"]
    return subprocess.run(cmd, capture_output=True, text=True, check=True).stdout


@pytest.mark.parametrize("error", [RuntimeError("render failed"), KeyboardInterrupt()])
@pytest.mark.usefixtures("backend")
def test_a_failing_render_leaves_no_file(result, tmp_path, monkeypatch, error):
    original = VideoRenderer.frame

    def failing(self, k, out=None):
        if k == 5:
            raise error
        return original(self, k, out)

    monkeypatch.setattr(VideoRenderer, "frame", failing)
    out = tmp_path / "clip.mp4"
    with pytest.raises(type(error)):
        render_video(result, out, VideoOptions(size=SIZE, fps=FPS, progress=False))
    assert not out.exists()
    assert not list(tmp_path.iterdir()), "a temporary file was left behind"


@pytest.mark.usefixtures("backend")
def test_unknown_camera_names_the_option(result, tmp_path):
    with pytest.raises(VideoOptionError, match="^camera: unknown camera 'nope'"):
        render_video(
            result, tmp_path / "c.mp4", VideoOptions(size=SIZE, camera="nope", progress=False)
        )
    assert not list(tmp_path.iterdir())


@pytest.mark.usefixtures("backend")
def test_automatic_magnification_and_rotation_limit(result):
    with VideoRenderer(result, SIZE, fps=FPS, panel=False) as vr:
        x = vr.magnify
        assert vr.max_magnified_rotation <= scene.MAX_AUTO_ROTATION
    l = result.scenario.machine.l  # noqa: E741
    d_max = max(
        float(np.max(np.abs(v)))
        for r in (result.mujoco, result.reference)
        for v in scene.deflections(r, result.scenario.machine).values()
    )
    # 1-2-2.5-5 rounding down: the largest deflection is drawn as 2.5-5 % of l (unless the
    # rotation cap bit, which the assertion above covers).
    assert x * d_max <= scene.AUTO_MAGNIFY_FRACTION * l * (1 + 1e-9)
    assert x * d_max >= 0.5 * scene.AUTO_MAGNIFY_FRACTION * l * (1 - 1e-9) or (
        vr.max_magnified_rotation > 0.5 * scene.MAX_AUTO_ROTATION
    )
    with pytest.raises(VideoOptionError, match="^magnify: "):
        VideoRenderer(result, SIZE, fps=FPS, magnify=1e4 * x)


@pytest.mark.usefixtures("backend")
def test_scene_closeup_camera_follows_s_only(result):
    # models/scene.xml's closeup uses mode="track" (follows the table, magnified h1 included);
    # the video re-anchors it: its world offset from (s, 0, 0) is constant, so h1 shows.
    with VideoRenderer(result, SIZE, fps=FPS, ghost=False, panel=False, camera="closeup") as vr:
        cid = vr.views[0].cam_id
        offsets, table_z = [], []
        for k in np.linspace(0, vr.n_frames - 1, 7).astype(int):
            vr.pose(int(k))
            offsets.append(vr.data.cam_xpos[cid] - [vr.solid_q["s"][k], 0.0, 0.0])
            table_z.append(vr.data.xpos[vr.rm.model.body("table").id][2])
        assert np.ptp(offsets, axis=0).max() < 1e-12 * result.scenario.machine.L
        assert np.ptp(table_z) > 0.01 * result.scenario.machine.l  # the magnified h1 moves it
