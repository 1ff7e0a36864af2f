"""``feeddrive modes`` and ``feeddrive video --mode``: the files read back, units, bad input.

The files are compared with the same map computed in-process (the outputs are deterministic and
written with 17 significant digits, so the comparison is exact).
"""

from __future__ import annotations

import csv
import json
import math
import os
from pathlib import Path

import numpy as np
import pytest

from feeddrive_mj import cli
from feeddrive_mj.analysis import modes as am
from feeddrive_mj.inputs.presets import preset
from feeddrive_mj.runs.modes import FRF_COLUMNS, MODES_COLUMNS, modes_at, modes_map
from tests.cli_helpers import assert_one_line_error, feeddrive

PAPER = preset("cycloidal-v0.01")
SI = preset("si-high-speed-axis")


def _rows(path: Path) -> tuple[list[str], list[dict[str, str]]]:
    with open(path, encoding="utf-8", newline="") as fh:
        reader = csv.DictReader(fh)
        return list(reader.fieldnames or []), list(reader)


def test_modes_command_writes_the_map(tmp_path: Path) -> None:
    out = tmp_path / "m"
    proc = feeddrive("modes", "--preset", "cycloidal-v0.01", "--positions", "5", "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    assert "mujoco vs reference:corrected: frequencies within" in proc.stdout
    want = modes_map(PAPER, positions=np.linspace(0.0, 0.8, 5))

    header, rows = _rows(out / "modes.csv")
    assert tuple(header) == MODES_COLUMNS
    assert len(rows) == 2 * 5 * 5  # engines x positions x modes
    for row in rows:
        s_index = want.positions.index(float(row["s"]))
        m = want.modes[row["engine"]][s_index][int(row["mode"]) - 1]
        assert float(row["frequency"]) == m.frequency  # rad/time: not an SI scenario
        assert float(row["damping_ratio"]) == m.damping_ratio
        assert row["label"] == m.label and row["label"] in am.COORDINATE_LABELS.values()

    doc = json.loads((out / "modes.json").read_text())
    assert doc["units"]["frequency"] == "rad/(sqrt(m/k2))" and not doc["units"]["si"]
    assert doc["coordinates"] == ["h5", "h3", "theta_B", "h1", "theta_M"]
    assert doc["positions"] == list(want.positions)
    for e in ("mujoco", "reference:corrected"):
        for key, s in (("s_start", 0.4), ("s_end", 0.8)):
            shapes = doc["shapes"][e][key]
            assert shapes["s"] == s and len(shapes["modes"]) == 5
            for got, m in zip(shapes["modes"], want.shapes[e][key], strict=True):
                assert list(got["shape"].values()) == list(m.shape)
                assert max(got["participation"].values()) == pytest.approx(1.0, rel=1e-12)
    assert doc["frf"]["positions"] == list(want.frf_positions)
    assert doc["agreement"]["mujoco vs reference:corrected"]["frequency"] <= 1e-6

    header, rows = _rows(out / "frf.csv")
    assert tuple(header) == FRF_COLUMNS
    assert len(rows) == 2 * len(want.frf_positions) * want.omega.size
    first = [r for r in rows if r["engine"] == "mujoco" and float(r["s"]) == 0.0]
    g = np.array([complex(float(r["real"]), float(r["imag"])) for r in first])
    np.testing.assert_array_equal(g, want.frf["mujoco"][0])
    mag = np.array([float(r["magnitude"]) for r in first])
    np.testing.assert_allclose(mag, np.abs(g), rtol=1e-15)

    import matplotlib.image as mpimg

    for stem in ("modes", "mode_shapes", "frf"):
        img = mpimg.imread(out / f"{stem}.png")
        assert img.ndim == 3 and min(img.shape[:2]) > 300, stem
        assert img[..., :3].std() > 0.05, f"{stem}.png is blank"
        assert (out / f"{stem}.svg").read_text().lstrip().startswith("<?xml"), stem


def test_si_scenario_writes_hertz_and_micrometres(tmp_path: Path, capsys, monkeypatch) -> None:
    from feeddrive_mj.viz import modes as viz_modes

    # the units of the files are checked here; the figures (most of the command's time) are
    # test_modes_command_writes_the_map's
    monkeypatch.setattr(viz_modes, "write_figures", lambda result, out: [])
    out = tmp_path / "si"
    code = cli.main(["modes", "--preset", "si-high-speed-axis", "--at", "0.2,0.45",
                     "--engines", "mujoco", "--out", str(out)])  # fmt: skip
    assert code == 0, capsys.readouterr().err
    want = modes_map(SI, positions=[0.2, 0.45], engines=("mujoco",))
    _, rows = _rows(out / "modes.csv")
    assert {r["engine"] for r in rows} == {"mujoco"} and len(rows) == 10
    for row in rows:
        m = want.modes["mujoco"][[0.2, 0.45].index(float(row["s"]))][int(row["mode"]) - 1]
        assert float(row["frequency"]) == pytest.approx(m.frequency / (2 * math.pi), rel=1e-15)
    doc = json.loads((out / "modes.json").read_text())
    assert (doc["units"]["frequency"], doc["units"]["receptance"]) == ("Hz", "µm/N")
    comp = doc["frf"]["static_compliance"]["mujoco"]
    assert comp == pytest.approx([1e6 * c for c in want.static_compliance()["mujoco"]], rel=1e-15)
    _, frf = _rows(out / "frf.csv")
    r0 = frf[0]
    g = want.frf["mujoco"][0][0]
    assert float(r0["frequency"]) == pytest.approx(want.omega[0] / (2 * math.pi), rel=1e-15)
    assert float(r0["magnitude"]) == pytest.approx(1e6 * abs(g), rel=1e-15)  # µm per N


@pytest.mark.parametrize(
    "args, fragments",
    [
        (["--at", "0.2,0.9"], ("at:", "0 <= s <= L - l = 0.8", "0.9")),
        (["--at", "0.2,x"], ("--at", "numbers separated by commas")),
        (["--positions", "1"], ("positions:", ">= 2")),
        (["--positions", "3", "--at", "0.1"], ("not allowed with argument",)),
    ],
)
def test_modes_bad_input_is_one_line(tmp_path: Path, capsys, args, fragments) -> None:
    argv = ["modes", "--preset", "cycloidal-v0.01", *args, "--out", str(tmp_path / "x")]
    try:
        code = cli.main(argv)
    except SystemExit as exc:  # argparse's own errors
        code = exc.code
    err = capsys.readouterr().err.strip()
    assert code == cli.EXIT_BAD_INPUT and len(err.splitlines()) == 1, err
    assert "Traceback" not in err
    for frag in fragments:
        assert frag in err, (frag, err)
    assert not (tmp_path / "x").exists(), "nothing is written on bad input"


def test_mode_video_bad_input_is_one_line(tmp_path: Path) -> None:
    mp4 = str(tmp_path / "v.mp4")
    proc = feeddrive("video", "--preset", "cycloidal-v0.01", "--mode", "2", "--out", mp4)
    assert_one_line_error(proc, "mode:", "--at")
    assert proc.returncode == cli.EXIT_BAD_INPUT
    proc = feeddrive("video", "--preset", "cycloidal-v0.01", "--mode", "9", "--at", "0.4",
                     "--out", mp4)  # fmt: skip
    assert_one_line_error(proc, "mode: must be a whole number in 1..5 at s = 0.4", "9")
    assert proc.returncode == cli.EXIT_BAD_INPUT and not os.path.exists(mp4)


def test_mode_video_shows_the_mode_periodically(tmp_path: Path, backend: str) -> None:
    import imageio_ffmpeg

    from feeddrive_mj.viz.video.mode import (
        PERIODS,
        SECONDS_PER_PERIOD,
        ModeVideoRenderer,
        render_mode_video,
    )
    from feeddrive_mj.viz.video.options import VideoOptions

    fps, size = 10, (320, 192)
    modes = modes_at(PAPER, 0.4)
    options = VideoOptions(size=size, fps=fps, progress=False)
    facts = render_mode_video(PAPER, 0.4, 5, modes, tmp_path / "m5.mp4", options)
    per_period = round(SECONDS_PER_PERIOD * fps)  # 15 frames: the default playback
    assert facts["frames"] == PERIODS * per_period + 1
    assert facts["mode"]["label"] == "table rotation" and facts["ghost"]
    m = modes["mujoco"][4]
    assert facts["speed"] == pytest.approx(2 * math.pi / m.damped_frequency / SECONDS_PER_PERIOD)
    n_frames, _ = imageio_ffmpeg.count_frames_and_secs(str(tmp_path / "m5.mp4"))
    assert n_frames == facts["frames"] and list(tmp_path.iterdir()) == [tmp_path / "m5.mp4"]
    with ModeVideoRenderer(PAPER, 0.4, 5, modes, size, fps=fps) as vr:
        views = [vr.render_view(k).astype(float) for k in (0, per_period // 2, per_period)]
    # one period later the machine is posed the same (the rounding of the pose only); half a
    # period later the magnified table rotation has turned the table the other way
    same = np.abs(views[2] - views[0]).mean()
    half = np.abs(views[1] - views[0]).mean()
    assert same < 0.01 and half > 0.5, (same, half)
