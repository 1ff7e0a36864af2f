"""Two programs side by side on one machine: ``feeddrive video --compare A.toml B.toml``.

The video shows what a design is about, the residual vibration after the stop: it starts at
the later of the two stops and runs to the earlier ``t_end``. Each half of the frame is the
default two-view layout (:mod:`.layout`) of one finished MuJoCo run, the left A, the right B,
each marked by a strip in its colour; the panel below plots both runs' h1 in one plot, in the
same colours, against the time since the stop.

Both machines are drawn with the same factor X, and what X multiplies is each run's deviation
from its own static equilibrium at s_end (the vibration; the static sag is left out, so that a
factor large enough to show a residual vibration of 1e-10 does not draw the sag as metres).
The automatic X comes from what the video shows, the deviations after the stop: it draws the
stiller run's largest deviation as 5 % of the table length (:func:`compare_magnification`),
so that a design's residual of 1e-10 beside the paper's program's 1e-8 is visible, and the
louder run larger by their ratio, within the rotation bound. The panel labels the traces A
and B and gives both peaks.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Iterator, Sequence
from dataclasses import replace
from typing import Any

import numpy as np

from feeddrive_mj.checks import ScenarioError
from feeddrive_mj.contract import COORDINATES
from feeddrive_mj.inputs.drive import Drive
from feeddrive_mj.inputs.scenario import Machine, Scenario
from feeddrive_mj.provenance import provenance
from feeddrive_mj.results import Response
from feeddrive_mj.viz.finished import FinishedRun, mujoco_response
from feeddrive_mj.viz.style import COMPARE_RGB, axis_label
from feeddrive_mj.viz.video.drive import nut_offset, screw_nut_deflection
from feeddrive_mj.viz.video.encode import VideoOptionError, check_output_path, encode
from feeddrive_mj.viz.video.options import (
    VideoOptions,
    check_options,
    default_speed,
    nice,
    parse_size,
)
from feeddrive_mj.viz.video.panel import Curve, Panel
from feeddrive_mj.viz.video.render import PANEL_FRACTION, VideoRenderer
from feeddrive_mj.viz.video.scene import (
    MAX_AUTO_ROTATION,
    auto_magnification,
    deflections,
    magnification,
    max_rotation,
)

#: The deflections drawn as deviations from the equilibrium at s_end (s stays true scale).
DEVIATED = COORDINATES
#: The two programs' labels, left and right.
LABELS = ("A", "B")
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


def after_stop(
    resp: Response,
    t_start: float,
    t_end: float,
    machine: Machine | None = None,
    drive: Drive | None = None,
) -> Response:
    """The response on ``t_start <= t <= t_end``, times counted from ``t_start``, deflections
    as deviations from the equilibrium at s_end.

    A servo run's screw-nut deflection u - xi too (given its machine and drive): its rest
    value is ``f_P / k_a`` of the equilibrium (no velocity at rest), and ``u`` is set so that
    u - xi of the deviated coordinates is the deviation (:func:`~.drive.screw_nut_deflection`).
    """
    servo = resp.servo and machine is not None and drive is not None
    t = resp.time
    keep = (t >= t_start - 1e-9) & (t <= t_end + 1e-9)
    signals = {k: v[keep] for k, v in resp.signals.items()}
    if servo:
        dev = screw_nut_deflection(signals, machine) - resp.equilibrium_end["f_P"] / drive.k_a
    for name in DEVIATED:
        signals[name] = signals[name] - resp.equilibrium_end[name]
    if servo:
        signals["u"] = signals["s"] + nut_offset(signals, machine) + dev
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
    options: VideoOptions | None = None,
) -> dict[str, Any]:
    """Render two finished runs (each with a ``"mujoco"`` response) side by side.

    The options are those of :func:`~.render.render_video` (:class:`~.options.VideoOptions`);
    the width must be divisible by 4 (two halves of even width). Returns ``path``, ``frames``,
    ``fps``, ``magnification``, ``speed``, ``t_start`` (the stop the video starts at), ``size``,
    ``backend`` and ``peaks`` (each run's largest deviation after the stop, A and B).
    """
    opt, backend = check_options(out, options or VideoOptions())
    check_comparable(a.scenario, b.scenario)
    path, (w, h) = check_output_path(out), check_size(opt.pixels)
    t_start, t_end = _window(a, b)
    machine = a.scenario.machine
    runs = [after_stop(mujoco_response(r), t_start, t_end, machine, r.scenario.drive)
            for r in (a, b)]  # fmt: skip
    x = compare_magnification(runs, a.scenario.machine, opt.magnify)
    speed = opt.speed if opt.speed is not None else default_speed(t_end - t_start)
    panel_h = 2 * int(round(h * PANEL_FRACTION / 2))
    halves = [
        VideoRenderer({"mujoco": r}, (w // 2, h - panel_h), scenario=f.scenario, magnify=x,
                      fps=opt.fps, speed=speed, camera=opt.camera, ghost=False, panel=False)
        for r, f in zip(runs, (a, b), strict=True)
    ]  # fmt: skip
    try:
        n = min(vr.n_frames for vr in halves)
        peaks = [peak_deviation(r, a.scenario.machine) for r in runs]
        panel = _panel(a, b, runs, (w, panel_h), x, speed, t_start, t_end - t_start, peaks)
        meta = {
            "title": f"feeddrive-mj: {a.scenario.name} vs {b.scenario.name}",
            "comment": json.dumps(
                {"A": provenance(a.scenario), "B": provenance(b.scenario)}, sort_keys=True
            ),
        }
        encode(path, (w, h), opt.fps, _frames(halves, panel, (w, h), n), n, meta, opt.progress)
    finally:
        for vr in halves:
            vr.close()
    return {
        "path": str(path),
        "frames": n,
        "fps": opt.fps,
        "magnification": x,
        "speed": speed,
        "t_start": t_start,
        "size": (w, h),
        "backend": backend,
        "peaks": dict(zip(LABELS, peaks, strict=True)),
    }


def peak_deviation(resp: Response, machine: Machine) -> float:
    """The largest spring deflection of a run as shown (deviations after the stop) [length]."""
    return max(float(np.max(np.abs(v))) for v in deflections(resp, machine).values())


def compare_magnification(
    runs: Sequence[Response], machine: Machine, magnify: float | None = None
) -> float:
    """The one factor X both halves are drawn with, from what the video shows: each run's
    deviations after the stop.

    The automatic X makes the stiller run's residual vibration visible: it is
    :func:`~.scene.auto_magnification` of that run alone (its largest deviation drawn as
    :data:`~.scene.AUTO_MAGNIFY_FRACTION` of the table length), capped so that no magnified
    rotation of either run exceeds :data:`~.scene.MAX_AUTO_ROTATION`; the other run is drawn
    larger by the ratio of their residuals. A given ``magnify`` is checked against both.
    """
    if magnify is None:
        peaks = [peak_deviation(r, machine) for r in runs]
        still = [r for r, p in zip(runs, peaks, strict=True) if p > 0.0]
        if still:
            stillest = min(still, key=lambda r: peak_deviation(r, machine))
            x = auto_magnification([stillest], machine)
            rot = max_rotation(runs)
            if rot > 0.0 and x * rot > MAX_AUTO_ROTATION:
                x = MAX_AUTO_ROTATION / rot
                x = nice(x, (1.0, 2.0, 2.5, 5.0), "floor") if x >= 1.0 else x
            magnify = x
    return magnification(runs, machine, magnify)[0]


def _panel(a, b, runs, size, x, speed, t_start, duration, peaks) -> Panel:
    sc = a.scenario
    names = [f"{label}: {f.scenario.name}" for label, f in zip(LABELS, (a, b), strict=True)]
    curves = [
        Curve(name, r.time, r.signals["h1"], rgb)
        for name, r, rgb in zip(names, runs, COMPARE_RGB, strict=True)
    ]
    lines = [
        "A (left) against B (right)",
        f"deviations from rest \u00d7 {x:.3g} (peak A {peaks[0]:.2g}, B {peaks[1]:.2g})",
        f"t = 0 at the stop, T = {t_start:g}; {speed:g} {sc.units.time}/s",
    ]
    legend = [(name, rgb, 1.0) for name, rgb in zip(names, COMPARE_RGB, strict=True)]
    y_label = axis_label(runs[0], "h1").replace("$h_1$", "$h_1 - h_{1,eq}$")
    # a servo run's following error beside h1 (the ideal drive has none: its table is on the
    # program)
    errors = [
        Curve(c.label, r.time, r.signals["e"], c.color)
        for c, r in zip(curves, runs, strict=True)
        if r.servo
    ]
    second = (errors, axis_label(runs[0], "e")) if errors else None
    return Panel(*size, curves, duration, lines, legend, t_unit=sc.units.time, y_label=y_label,
                 second=second)  # fmt: skip


def compose(halves: list[np.ndarray], panel: np.ndarray, strip: int) -> np.ndarray:
    """One frame: the two halves side by side over the panel, each half marked at its top by
    a strip of its colour."""
    frame = np.concatenate([np.concatenate(halves, axis=1), panel], axis=0)
    x0 = 0
    for img, rgb in zip(halves, COMPARE_RGB, strict=True):
        frame[:strip, x0 : x0 + img.shape[1]] = np.round(np.asarray(rgb) * 255).astype(np.uint8)
        x0 += img.shape[1]
    return frame


def _frames(halves, panel, size, n) -> Iterator[np.ndarray]:
    """The comparison's frames in order."""
    w, h = size
    strip = max(2, int(math.ceil(STRIP_FRACTION * h)))
    panel_img = np.empty((panel.height, w, 3), dtype=np.uint8)
    for k in range(n):
        views = [vr.frame(k) for vr in halves]
        panel.draw(panel_img, float(halves[0].times[k]))
        yield compose(views, panel_img, strip)
