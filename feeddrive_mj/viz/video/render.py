"""Offscreen video of a finished run: the machine with magnified deflections, the reference as a
ghost, and a panel with the h1 traces.

>>> import feeddrive_mj
>>> from feeddrive_mj.viz.video.render import VideoOptions, render_video
>>> result = feeddrive_mj.run("cycloidal-v0.04")                    # doctest: +SKIP
>>> render_video(result, "out/v004.mp4", VideoOptions(fps=30))      # doctest: +SKIP
{'path': 'out/v004.mp4', 'frames': 361, 'fps': 30, 'magnification': 1000.0, ...}

The video draws a run that is already finished and never runs an engine: it takes the
responses (``"mujoco"`` poses the machine; a second simulator's response (Pinocchio), else a
reference response, if present, the ghost: :func:`~feeddrive_mj.viz.finished.ghost_response`) with
their scenario, or any object with ``.scenario`` and ``.responses``
(:class:`~feeddrive_mj.viz.finished.FinishedRun`, e.g. a ``RunResult``). What a frame shows
(docs/video.md):

- The 3D views (:mod:`.layout`) of the render model (:mod:`.scene`): the machine of
  ``models/scene.xml`` posed from the MuJoCo run with every deflection multiplied by one factor
  X, and the reference as a translucent ghost, same X.
- A panel (:mod:`.panel`): h1 of both engines against time with a cursor, the time, the
  scenario name, the magnification, the playback speed and a legend; for a servo run also
  the following error e of both engines beside h1, and the drive body at u in the views
  (:mod:`.drive`).
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Iterator, Mapping
from typing import TYPE_CHECKING, Any

import numpy as np

from feeddrive_mj.provenance import provenance
from feeddrive_mj.viz.finished import (
    FinishedRun,
    as_finished,
    ghost_response,
    mujoco_response,
)
from feeddrive_mj.viz.style import (
    DRIVE_RGB,
    GHOST_ALPHA,
    GHOST_RGB,
    GUIDEWAY_LINE_RGB,
    LABEL_BOX_RGBA,
    LABEL_TEXT_COLOR,
    MUJOCO_RGB,
    axis_label,
    engine_label,
)
from feeddrive_mj.viz.video.backend import OffscreenRenderer
from feeddrive_mj.viz.video.drive import DRIVE_JOINT, drive_pose
from feeddrive_mj.viz.video.encode import VideoOptionError, check_output_path, encode
from feeddrive_mj.viz.video.layout import layout_views, world_to_pixel
from feeddrive_mj.viz.video.options import (
    MAX_FRAMES,
    VideoOptions,
    check_fps,
    check_options,
    check_positive,
    default_speed,
    parse_size,
)
from feeddrive_mj.viz.video.panel import Curve, Panel
from feeddrive_mj.viz.video.scene import build_render_model, joint_values, magnification

if TYPE_CHECKING:
    from feeddrive_mj.inputs.scenario import Scenario
    from feeddrive_mj.results import Response

__all__ = ["PANEL_FRACTION", "VideoOptions", "VideoRenderer", "render_video"]

#: Fraction of the frame height used by the information panel under the 3D view.
PANEL_FRACTION = 0.28


class VideoRenderer:
    """Renders the frames of a video of one finished run (the machine, its ghost and the panel).

    Parameters
    ----------
    run : FinishedRun or mapping of Response
        The run: its ``"mujoco"`` response poses the machine; a second simulator's response
        (Pinocchio), else its reference response (the corrected variant if both were run), if
        any, the ghost. A mapping of responses by engine name needs ``scenario``.
    size : (int, int) or "WxH"
        Frame width and height [px].
    scenario : Scenario, optional
        The scenario of a mapping of responses (not allowed with a FinishedRun).
    magnify : float, optional
        Deflection factor X [-]; default :func:`~.scene.auto_magnification`. No magnified
        rotation may exceed :data:`~.scene.MAX_ROTATION`.
    fps : int
        Frame rate [1/s].
    speed : float, optional
        Playback speed [time units per second of video]; default :func:`~.options.default_speed`.
    camera : str, optional
        One camera of models/scene.xml to draw alone; default: the machine view over the
        close-up view.
    ghost, panel : bool
        Draw the reference ghost / the information panel (the benchmark turns both off).
    """

    def __init__(
        self,
        run: FinishedRun | Mapping[str, Response],
        size: tuple[int, int] | str = (1280, 720),
        *,
        scenario: Scenario | None = None,
        magnify: float | None = None,
        fps: int = 30,
        speed: float | None = None,
        camera: str | None = None,
        ghost: bool = True,
        panel: bool = True,
    ) -> None:
        import mujoco

        finished = as_finished(run, scenario)
        mj = mujoco_response(finished)
        self.size = parse_size(size)
        self.fps = check_fps(fps)
        sc = finished.scenario
        self.scenario = sc
        t_end = float(mj.time[-1])
        self.speed = check_positive("speed", speed) or default_speed(t_end)
        self.n_frames = int(math.floor(t_end * self.fps / self.speed + 1e-9)) + 1
        if self.n_frames > MAX_FRAMES:
            raise VideoOptionError(
                f"speed: {self.speed:g} gives {self.n_frames} frames (at most {MAX_FRAMES}); "
                "raise --speed or lower --fps"
            )
        self.times = np.arange(self.n_frames) * (self.speed / self.fps)
        reference = ghost_response(finished) if ghost else None
        drawn = [mj] + ([reference] if reference is not None else [])
        self.magnify, self.max_magnified_rotation = magnification(drawn, sc.machine, magnify)
        w, h = self.size
        self.panel_height = 2 * int(round(h * PANEL_FRACTION / 2)) if panel else 0
        self.view_height = h - self.panel_height

        #: A servo run: the drive body drawn at u, e(t) in the panel (docs/video.md).
        self.servo = sc.drive is not None and DRIVE_JOINT in mj.signals
        self.rm = build_render_model(
            sc.machine,
            (w, self.view_height),
            ghost=reference is not None,
            drive=sc.drive if self.servo else None,
        )
        m = self.rm.model
        self.data = mujoco.MjData(m)
        self.solid_q = self._joint_values(mj)
        self.ghost_q = self._joint_values(reference) if reference is not None else None
        if self.servo and self.ghost_q is not None and DRIVE_JOINT not in self.ghost_q:
            self.ghost_q[DRIVE_JOINT] = self.solid_q[DRIVE_JOINT]  # a reference without u
        #: The true-scale travel at the frame times, which the close-up follows.
        self.follow_s = np.interp(self.times, mj.time, mj.signals["s"])
        s_range = (self.follow_s.min(), self.follow_s.max())
        self.views, self._follow_offset = layout_views(
            m, self.data, (w, self.view_height), camera, sc.machine, s_range, self.rm.solid["s"]
        )
        self._labels = [_Label(v.label, v.rect, h) for v in self.views if v.label]
        self.panel = self._build_panel(mj, reference) if panel else None
        self.renderer = OffscreenRenderer(m, w, self.view_height)
        self.renderer.scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = 0
        self.renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SKYBOX] = 0
        # Shadow maps triple llvmpipe's frame time (230 vs 70 ms at 1280x720) and add little
        # to an edge-on view: off, for the 60 s budget of benchmarks/bench_video.py.
        self.renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = 0
        self.backend = self.renderer.backend

    def _joint_values(self, resp: Response) -> dict[str, np.ndarray]:
        """One engine's render pose at the frame times (:func:`~.scene.joint_values`, and a
        servo run's drive, :func:`~.drive.drive_pose`); a subclass may draw its own."""
        q = joint_values(resp, self.times, self.magnify)
        if self.servo and DRIVE_JOINT in resp.signals:
            q[DRIVE_JOINT] = drive_pose(resp, self.times, q, self.magnify, self.scenario.machine)
        return q

    def _build_panel(self, mj: Response, reference: Response | None) -> Panel:
        """The information panel (a subclass may draw its own)."""
        return _make_panel(self, mj, reference)

    # ------------------------------------------------------------------ per frame
    def pose(self, k: int) -> None:
        """Set the render-only MjData (and the following camera) to frame ``k``."""
        import mujoco

        q = self.data.qpos
        for name, adr in self.rm.solid.items():
            q[adr] = self.solid_q[name][k]
        if self.rm.ghost is not None and self.ghost_q is not None:
            for name, adr in self.rm.ghost.items():
                q[adr] = self.ghost_q[name][k]
        m = self.rm.model
        for v in self.views:
            if v.follow:
                m.cam_pos[v.cam_id, 0] = self.follow_s[k] + self._follow_offset
        mujoco.mj_kinematics(m, self.data)
        mujoco.mj_camlight(m, self.data)
        if m.ntendon:
            mujoco.mj_comPos(m, self.data)
            mujoco.mj_tendon(m, self.data)

    def render_view(self, k: int, out: np.ndarray | None = None) -> np.ndarray:
        """The 3D area of frame ``k`` (every view): (view_height, width, 3) uint8."""
        self.pose(k)
        img = self.renderer.render(self.data, [(v.cam_id, v.rect) for v in self.views], out)
        for lab in self._labels:
            lab.draw(img)
        return img

    def frame(self, k: int, out: np.ndarray | None = None) -> np.ndarray:
        """Frame ``k`` (0 .. n_frames - 1): the 3D views over the panel, (height, width, 3)."""
        w, h = self.size
        if out is None:
            out = np.empty((h, w, 3), dtype=np.uint8)
        self.render_view(k, out[: self.view_height])
        if self.panel is not None:
            self.panel.draw(out[self.view_height :], float(self.times[k]))
        return out

    def frames(self) -> Iterator[np.ndarray]:
        """Every frame in order (the same buffer, refilled: copy it to keep one)."""
        buf = np.empty((self.size[1], self.size[0], 3), dtype=np.uint8)
        for k in range(self.n_frames):
            yield self.frame(k, buf)

    def world_to_pixel(self, points: np.ndarray, view: int = 0) -> np.ndarray:
        """Project world points (n, 3) into the 3D area: (n, 2) pixel (column, row) [px].

        For the camera of ``views[view]`` as posed by the last :meth:`pose`; continuous
        coordinates, pixel ``i`` covering ``[i, i + 1)``.
        """
        return world_to_pixel(self.rm.model, self.data, self.views[view], points)

    def close(self) -> None:
        """Free the GL context."""
        self.renderer.close()

    def __enter__(self) -> VideoRenderer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class _Label:
    """A caption pre-rendered once (matplotlib) and alpha-blended into its small box per frame."""

    def __init__(self, text: str, rect: tuple[int, int, int, int], frame_height: int) -> None:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure

        px = max(9.0, 15.0 * frame_height / 720.0)
        dpi = 100.0
        w_px, h_px = int(px * 0.62 * len(text) + 2 * px), int(px * 1.9)
        fig = Figure(figsize=(w_px / dpi, h_px / dpi), dpi=dpi)
        fig.patch.set_alpha(0.0)
        FigureCanvasAgg(fig)
        fig.text(
            0.5 * px / w_px,
            0.5,
            text,
            ha="left",
            va="center",
            fontsize=px * 72 / dpi,
            color=LABEL_TEXT_COLOR,
            bbox=dict(boxstyle="round,pad=0.25", fc=LABEL_BOX_RGBA, lw=0),
        )
        fig.canvas.draw()
        rgba = np.asarray(fig.canvas.buffer_rgba()).astype(np.float32) / 255.0
        x, y, w, h = rect
        self.x, self.y = x + int(px * 0.4), y + int(px * 0.3)
        rgba = rgba[: max(0, min(h_px, h - int(px * 0.3))), : max(0, min(w_px, w - int(px * 0.4)))]
        self.alpha = rgba[..., 3:4]
        self.premult = rgba[..., :3] * self.alpha * 255.0

    def draw(self, img: np.ndarray) -> None:
        hh, ww = self.alpha.shape[:2]
        box = img[self.y : self.y + hh, self.x : self.x + ww]
        box[...] = (box * (1.0 - self.alpha) + self.premult).astype(np.uint8)


def _format_factor(x: float) -> str:
    if x >= 1000 and float(x).is_integer():
        return f"{int(x):,}".replace(",", "\u2009")  # thin space: 10 000
    return f"{x:.3g}"


def _make_panel(vr: VideoRenderer, mj: Response, reference: Response | None) -> Panel:
    sc = vr.scenario
    solid = engine_label(mj.engine)
    curves = [Curve(solid, mj.time, mj.signals["h1"], MUJOCO_RGB)]
    legend = [(f"{solid} (solid)", MUJOCO_RGB, 1.0)]
    if reference is not None:
        ghost = engine_label(reference.engine)
        curves.append(Curve(ghost, reference.time, reference.signals["h1"], GHOST_RGB, dashed=True))
        legend.append((f"{ghost} (ghost)", GHOST_RGB, GHOST_ALPHA))
    legend.append(("undeformed guideway", GUIDEWAY_LINE_RGB, 1.0))
    second = None
    if vr.servo and "e" in mj.signals:  # the following error beside h1, of each engine
        legend.append(("drive at u", DRIVE_RGB, 1.0))
        drawn = [mj] + ([reference] if reference is not None else [])
        errors = [
            _error_curve(c, r) for c, r in zip(curves, drawn, strict=True) if "e" in r.signals
        ]
        second = (errors, axis_label(mj, "e"))
    lines = [
        sc.name,
        f"deflections \u00d7 {_format_factor(vr.magnify)}, travel s true scale",
        f"playback: {vr.speed:g} {sc.units.time} per second",
    ]
    return Panel(
        vr.size[0],
        vr.panel_height,
        curves,
        float(mj.time[-1]),
        lines,
        legend,
        t_unit=sc.units.time,
        y_label=axis_label(mj, "h1"),
        t_travel=sc.motion.T,
        second=second,
    )


def _error_curve(h1: Curve, resp: Response) -> Curve:
    """The following error e of one engine, drawn as its h1 curve is."""
    return Curve(h1.label, resp.time, resp.signals["e"], h1.color, dashed=h1.dashed)


# --------------------------------------------------------------------------------------------
# The API
# --------------------------------------------------------------------------------------------


def render_video(
    run: FinishedRun | Mapping[str, Response],
    out: str | os.PathLike[str],
    options: VideoOptions | None = None,
    *,
    scenario: Scenario | None = None,
) -> dict[str, Any]:
    """Render a finished run offscreen into an MP4 (H.264) or GIF file.

    Parameters
    ----------
    run : FinishedRun or mapping of Response
        What to show: an object with ``.scenario`` and ``.responses`` (e.g. the ``RunResult``
        of ``feeddrive_mj.run(...)``), or the responses by engine name with
        ``scenario``. The ``"mujoco"`` response is required; a reference response is drawn as
        the ghost. Nothing is run here.
    out : path
        ``FILE.mp4`` or ``FILE.gif``. Written to a temporary name beside it and renamed on
        success; nothing is left under either name on failure or KeyboardInterrupt.
    options : VideoOptions, optional
        Magnification, frame rate, size, speed, camera, progress bar
        (:class:`~.options.VideoOptions`; default its defaults).
    scenario : Scenario, optional
        The scenario of a mapping of responses; the video's title and provenance describe it.

    Returns
    -------
    dict
        ``path``, ``frames``, ``fps``, ``magnification``, ``speed``, ``duration_s`` (video
        length [s]), ``size``, ``camera``, ``backend``, ``max_magnified_rotation`` [rad],
        ``ghost`` (whether the reference was drawn).

    Raises
    ------
    VideoOptionError
        An invalid option (a ValueError; the message names the option). To fail before running
        the engines, call :func:`~.options.check_options` first.
    RenderBackendError
        No headless OpenGL backend works; the message says what to install.
    EncoderError
        ffmpeg failed.
    """
    finished = as_finished(run, scenario)
    opt, backend = check_options(out, options or VideoOptions())
    path, sc = check_output_path(out), finished.scenario
    with VideoRenderer(finished, opt.pixels, magnify=opt.magnify, fps=opt.fps, speed=opt.speed,
                       camera=opt.camera) as vr:  # fmt: skip
        meta = {
            "title": f"feeddrive-mj: {sc.name}",
            "comment": json.dumps(provenance(sc), sort_keys=True),
        }
        encode(path, vr.size, vr.fps, vr.frames(), vr.n_frames, meta, opt.progress)
        return {
            "path": str(path),
            "frames": vr.n_frames,
            "fps": vr.fps,
            "magnification": vr.magnify,
            "speed": vr.speed,
            "duration_s": vr.n_frames / vr.fps,
            "size": vr.size,
            "camera": opt.camera if opt.camera is not None else "machine+closeup",
            "backend": backend,
            "max_magnified_rotation": vr.max_magnified_rotation,
            "ghost": vr.rm.ghost is not None,
        }
