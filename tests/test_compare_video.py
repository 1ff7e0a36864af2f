"""``feeddrive video --compare``: two programs side by side after the stop, one magnification.

Two MuJoCo runs of a shortened cycloidal-v0.04 (T = 20, 10 time units after the stop), the
cycloid and the same move with a ZVD shaper near the base's pitch, are shared by the module.
Where no headless OpenGL backend works, the rendering test skips with the backend's message
(CI must render).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from feeddrive_mj.inputs.presets import preset
from feeddrive_mj.runs.runner import run_many
from feeddrive_mj.viz.style import COMPARE_RGB
from feeddrive_mj.viz.video import compare
from feeddrive_mj.viz.video.options import VideoOptions
from feeddrive_mj.viz.video.scene import MAX_AUTO_ROTATION, auto_magnification, max_rotation

SIZE = (320, 180)
FPS = 5


@pytest.fixture(scope="module")
def runs():
    base = preset("cycloidal-v0.04").replace(simulation={"t_end": 30.0}, name="cycloid")
    data = base.to_dict()
    data["name"] = "shaped"
    # ZVD near the base's pitch (2.14 rad/time), undamped design: its delay is 2 pi / 2.14
    data["motion"] = {
        **data["motion"],
        "shaper": {"type": "ZVD", "frequency": 2.14},
        "duration": 20.0 - 2 * math.pi / 2.14,
    }
    from feeddrive_mj.inputs.scenario import scenario_from_dict

    return run_many([base, scenario_from_dict(data)], ["mujoco"], workers=2)


def test_after_stop_counts_time_from_the_stop_and_removes_the_rest_state(runs):
    r = runs[0].responses["mujoco"]
    cut = compare.after_stop(r, 20.0, 30.0)
    assert cut.time[0] == pytest.approx(0.0, abs=1e-12) and cut.time[-1] == pytest.approx(10.0)
    k = int(np.searchsorted(r.time, 25.0))
    for name in compare.DEVIATED:
        assert cut.signals[name][k - int(np.searchsorted(r.time, 20.0))] == pytest.approx(
            r.signals[name][k] - r.equilibrium_end[name], rel=0, abs=1e-24
        )
    assert np.array_equal(cut.signals["s"], r.signals["s"][r.time >= 20.0 - 1e-9])


def test_compose_puts_the_halves_side_by_side_and_marks_them():
    left = np.full((10, 8, 3), 10, np.uint8)
    right = np.full((10, 8, 3), 200, np.uint8)
    panel = np.zeros((4, 16, 3), np.uint8)
    frame = compare.compose([left, right], panel, strip=2)
    assert frame.shape == (14, 16, 3)
    a, b = (np.round(np.asarray(c) * 255).astype(np.uint8) for c in COMPARE_RGB)
    assert (frame[:2, :8] == a).all() and (frame[:2, 8:] == b).all()
    assert (frame[2:10, :8] == 10).all() and (frame[2:10, 8:] == 200).all()
    assert (frame[10:] == 0).all()


def test_the_comparison_video(backend, runs, tmp_path):
    import imageio_ffmpeg

    a, b = runs
    out = tmp_path / "cmp.mp4"
    options = VideoOptions(size=SIZE, fps=FPS, progress=False)
    facts = compare.render_comparison(a, b, out, options)
    # both machines drawn with one factor, from what is shown after the stop
    assert facts["t_start"] == pytest.approx(20.0, rel=1e-12)
    devs = [compare.after_stop(r.responses["mujoco"], facts["t_start"], 30.0) for r in runs]
    assert facts["magnification"] == compare.compare_magnification(devs, a.scenario.machine)
    assert set(facts["peaks"]) == {"A", "B"}
    n = int(math.floor(10.0 * FPS / facts["speed"] + 1e-9)) + 1
    assert facts["frames"] == n
    frames, _ = imageio_ffmpeg.count_frames_and_secs(str(out))
    assert frames == n
    reader = imageio_ffmpeg.read_frames(str(out))
    meta = next(reader)
    first = next(reader)
    reader.close()
    assert meta["size"] == SIZE
    img = np.frombuffer(first, np.uint8).reshape(SIZE[1], SIZE[0], 3).astype(int)
    colours = [np.round(np.asarray(c) * 255) for c in COMPARE_RGB]
    for k, half in enumerate((img[1, 10:150], img[1, 170:310])):
        # H.264's yuv420p (BT.601 conversion, chroma subsampling) shifts a saturated colour by
        # up to ~15 levels per channel, far less than A's and B's colours differ (~100): each
        # strip pixel is nearer its own half's colour than the other's
        dist = [np.linalg.norm(half - c, axis=1) for c in colours]
        assert np.all(dist[k] < dist[1 - k]), k


def test_the_magnification_shows_the_stiller_run_and_the_traces_are_labelled_a_and_b(runs):
    # the design's question is the residual vibration: one factor X for both halves, chosen
    # from what is shown after the stop so that the stiller run's residual is visible
    a, b = runs
    machine = a.scenario.machine
    devs = [compare.after_stop(r.responses["mujoco"], 20.0, 30.0) for r in runs]
    peaks = [compare.peak_deviation(d, machine) for d in devs]
    assert peaks[1] < peaks[0] / 5  # the shaped move (B) is the stiller
    x = compare.compare_magnification(devs, machine)
    loud = auto_magnification(devs, machine)  # what the louder run alone would allow
    still = auto_magnification([devs[1]], machine)  # B's deviation drawn as 5 % of l
    cap = MAX_AUTO_ROTATION / max_rotation(devs)  # the louder run may not turn further
    assert loud < x <= still and x <= cap
    assert x == still or x >= 0.4 * cap  # B's own factor unless the rotation bound holds it
    assert compare.compare_magnification(devs, machine, magnify=3.0) == 3.0  # a given X stays
    panel = compare._panel(a, b, devs, (320, 60), x, 1.0, 20.0, 10.0, peaks)
    assert [c.label for c in panel.curves] == ["A: cycloid", "B: shaped"]
    assert [entry[0] for entry in panel.legend] == ["A: cycloid", "B: shaped"]
