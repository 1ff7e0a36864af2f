"""Two programs side by side on one machine: ``feeddrive video --compare A.toml B.toml``.

The video shows what a design is about, the residual vibration after the stop: it starts at
the later of the two stops and runs to the earlier ``t_end``. Each half of the frame is the
default two-view layout (:mod:`.layout`) of one finished MuJoCo run, the left A, the right B,
each marked by a strip in its colour; the panel below plots both runs' h1 in one plot, in the
same colours, against the time since the stop.

Both machines are drawn with the same factor X, and what X multiplies is each run's deviation
from its own static equilibrium at s_end (the vibration; the static sag is left out, so that a
factor large enough to show a residual vibration of 1e-10 does not draw the sag as metres).
The automatic X draws the larger of the two runs' deviations in the window as 5 % of the
table length (:func:`.scene.auto_magnification` on both at once).
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import replace
from typing import Any

import numpy as np

from feeddrive_mj.checks import ScenarioError
from feeddrive_mj.contract import COORDINATES
from feeddrive_mj.inputs.scenario import Scenario
from feeddrive_mj.provenance import provenance
from feeddrive_mj.results import Response
from feeddrive_mj.viz.finished import FinishedRun, mujoco_response
from feeddrive_mj.viz.style import COMPARE_RGB, axis_label
from feeddrive_mj.viz.video.encode import VideoOptionError, VideoWriter, check_output_path
from feeddrive_mj.viz.video.options import check_fps, check_options, default_speed, parse_size
from feeddrive_mj.viz.video.panel import Curve, Panel
from feeddrive_mj.viz.video.render import PANEL_FRACTION, VideoRenderer
from feeddrive_mj.viz.video.scene import magnification

#: The deflections drawn as deviations from the equilibrium at s_end (s stays true scale).
DEVIATED = COORDINATES
#: Height of the colour strip that marks each half [fraction of the frame height].
STRIP_FRACTION = 0.008


def check_comparable(a: Scenario, b: Scenario) -> None:
    """Two scenarios can be compared: the same machine.

    Raises
    ------
    ScenarioError
        One line naming the first machine key that differs.
    """
    ma, mb = a.machine.__dict__, b.machine.__dict__
    for key in ma:
        if ma[key] != mb[key]:
            raise ScenarioError(
                f"compare: the two scenarios must have the same machine; machine.{key} is "
                f"{ma[key]!r} in {a.name} and {mb[key]!r} in {b.name}"
            )


def check_size(size: tuple[int, int] | str) -> tuple[int, int]:
    """The frame size of a comparison: a valid size whose width divides into two even halves.

    Raises
    ------
    VideoOptionError
        One line naming ``size``.
    """
    w, h = parse_size(size)
    if w % 4:
        raise VideoOptionError(f"size: --compare needs a width divisible by 4, got {w}")
    return w, h


def after_stop(resp: Response, t_start: float, t_end: float) -> Response:
    """The response on ``t_start <= t <= t_end``, times counted from ``t_start``, deflections
    as deviations from the equilibrium at s_end."""
    t = resp.time
    keep = (t >= t_start - 1e-9) & (t <= t_end + 1e-9)
    signals = {k: v[keep] for k, v in resp.signals.items()}
    for name in DEVIATED:
        signals[name] = signals[name] - resp.equilibrium_end[name]
    return replace(resp, time=t[keep] - t_start, signals=signals)


def _window(a: FinishedRun, b: FinishedRun) -> tuple[float, float]:
    t_start = max(a.scenario.motion.T, b.scenario.motion.T)
    t_end = min(a.scenario.simulation.t_end, b.scenario.simulation.t_end)
    if not t_end > t_start:
        raise ScenarioError(
            f"compare: nothing to show after the stop: the later stop is at {t_start:g} and the "
            f"earlier t_end at {t_end:g}"
        )
    return t_start, t_end


def render_comparison(
    a: FinishedRun,
    b: FinishedRun,
    out: str | os.PathLike[str],
    *,
    magnify: float | None = None,
    fps: int = 30,
    size: tuple[int, int] | str = (1280, 720),
    speed: float | None = None,
    camera: str | None = None,
    progress: bool = True,
) -> dict[str, Any]:
    """Render two finished runs (each with a ``"mujoco"`` response) side by side.

    The options are those of :func:`~.render.render_video`; the width must be divisible by 4
    (two halves of even width). Returns ``path``, ``frames``, ``fps``, ``magnification``,
    ``speed``, ``t_start`` (the stop the video starts at), ``size`` and ``backend``.
    """
    backend = check_options(out, magnify=magnify, fps=fps, size=size, speed=speed, camera=camera)
    check_comparable(a.scenario, b.scenario)
    path, (w, h), fps_i = check_output_path(out), check_size(size), check_fps(fps)
    t_start, t_end = _window(a, b)
    runs = [after_stop(mujoco_response(r), t_start, t_end) for r in (a, b)]
    x, _ = magnification(runs, a.scenario.machine, magnify)
    speed = speed if speed is not None else default_speed(t_end - t_start)
    panel_h = 2 * int(round(h * PANEL_FRACTION / 2))
    halves = [
        VideoRenderer(
            {"mujoco": r},
            (w // 2, h - panel_h),
            scenario=f.scenario,
            magnify=x,
            fps=fps_i,
            speed=speed,
            camera=camera,
            ghost=False,
            panel=False,
        )
        for r, f in zip(runs, (a, b), strict=True)
    ]
    try:
        n = min(vr.n_frames for vr in halves)
        panel = _panel(a, b, runs, (w, panel_h), x, speed, t_start, t_end - t_start)
        meta = {
            "title": f"feeddrive-mj: {a.scenario.name} vs {b.scenario.name}",
            "comment": json.dumps(
                {"A": provenance(a.scenario), "B": provenance(b.scenario)}, sort_keys=True
            ),
        }
        _encode(halves, panel, path, (w, h), fps_i, n, meta, progress)
    finally:
        for vr in halves:
            vr.close()
    return {
        "path": str(path),
        "frames": n,
        "fps": fps_i,
        "magnification": x,
        "speed": speed,
        "t_start": t_start,
        "size": (w, h),
        "backend": backend,
    }


def _panel(a, b, runs, size, x, speed, t_start, duration) -> Panel:
    sc = a.scenario
    curves = [
        Curve(f"A: {f.scenario.name}", r.time, r.signals["h1"], rgb)
        for f, r, rgb in zip((a, b), runs, COMPARE_RGB, strict=True)
    ]
    lines = [
        "A (left) against B (right)",
        f"deviations from rest \u00d7 {x:.3g}",
        f"t = 0 at the stop, T = {t_start:g}; {speed:g} {sc.units.time}/s",
    ]
    legend = [
        (f"A: {a.scenario.name}", COMPARE_RGB[0], 1.0),
        (f"B: {b.scenario.name}", COMPARE_RGB[1], 1.0),
    ]
    y_label = axis_label(runs[0], "h1").replace("$h_1$", "$h_1 - h_{1,eq}$")
    return Panel(*size, curves, duration, lines, legend, t_unit=sc.units.time, y_label=y_label)


def compose(halves: list[np.ndarray], panel: np.ndarray, strip: int) -> np.ndarray:
    """One frame: the two halves side by side over the panel, each half marked at its top by
    a strip of its colour."""
    frame = np.concatenate([np.concatenate(halves, axis=1), panel], axis=0)
    x0 = 0
    for img, rgb in zip(halves, COMPARE_RGB, strict=True):
        frame[:strip, x0 : x0 + img.shape[1]] = np.round(np.asarray(rgb) * 255).astype(np.uint8)
        x0 += img.shape[1]
    return frame


def _encode(halves, panel, path, size, fps, n, meta, progress) -> None:
    from tqdm import tqdm

    w, h = size
    strip = max(2, int(math.ceil(STRIP_FRACTION * h)))
    panel_img = np.empty((panel.height, w, 3), dtype=np.uint8)
    with (
        VideoWriter(path, size, fps, meta) as writer,
        tqdm(total=n, desc=f"video {path.name}", unit="frame", disable=not progress) as bar,
    ):
        for k in range(n):
            views = [vr.frame(k) for vr in halves]
            panel.draw(panel_img, float(halves[0].times[k]))
            writer.write(compose(views, panel_img, strip))
            bar.update(1)
