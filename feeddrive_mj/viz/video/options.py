"""The video's options: one object for every video, validation (one-line errors naming the
option) and the default speed.

:class:`VideoOptions` holds the options of every video (a run's, a mode's, a comparison's);
:func:`check_options` validates them with the output path and chooses the OpenGL backend
without rendering anything, so a caller can fail fast before it runs the engines (``feeddrive
video`` does), and every video checks them the same way.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from feeddrive_mj.viz.video.backend import select_backend
from feeddrive_mj.viz.video.encode import VideoOptionError, check_output_path

#: The default playback speed plays the whole run in about this long [s of video].
TARGET_VIDEO_SECONDS = 12.0
#: "Nice" mantissas for the default speed: t_end / speed stays within 10.4-13.9 s.
_SPEED_MANTISSAS = (1.0, 1.2, 1.5, 2.0, 2.5, 3.0, 4.0, 5.0, 6.0, 8.0, 10.0)
#: Limits of the options.
FPS_RANGE = (1, 120)
SIZE_RANGE = ((64, 3840), (64, 2160))
MAX_FRAMES = 100_000


def parse_size(size: str | Sequence[int]) -> tuple[int, int]:
    """Parse ``"WxH"`` (or a (W, H) pair) into a validated (width, height) in pixels.

    Raises
    ------
    VideoOptionError
        One line naming ``size``: both even integers within :data:`SIZE_RANGE`.
    """
    if isinstance(size, str):
        parts = size.lower().replace(" ", "").split("x")
        try:
            w, h = (int(p) for p in parts)
        except ValueError:
            raise VideoOptionError(
                f"size: must be WxH in pixels, e.g. 1280x720, got {size!r}"
            ) from None
    else:
        try:
            w, h = (int(v) for v in size)
        except (TypeError, ValueError):
            raise VideoOptionError(
                f"size: must be (width, height) in pixels, got {size!r}"
            ) from None
        if (w, h) != tuple(size):
            raise VideoOptionError(f"size: must be whole pixels, got {size!r}")
    (wmin, wmax), (hmin, hmax) = SIZE_RANGE
    if not (wmin <= w <= wmax and hmin <= h <= hmax):
        raise VideoOptionError(f"size: must lie within {wmin}x{hmin} .. {wmax}x{hmax}, got {w}x{h}")
    if w % 2 or h % 2:
        raise VideoOptionError(f"size: width and height must be even (H.264 yuv420p), got {w}x{h}")
    return w, h


def check_positive(name: str, value: Any, allow_none: bool = True) -> float | None:
    """``value`` as a float if it is a finite number > 0 (or None, if allowed).

    Raises
    ------
    VideoOptionError
        One line naming the option ``name``.
    """
    if value is None and allow_none:
        return None
    if (
        isinstance(value, bool)
        or not isinstance(value, int | float)
        or not math.isfinite(value)
        or value <= 0
    ):
        raise VideoOptionError(f"{name}: must be a finite number > 0, got {value!r}")
    return float(value)


def check_fps(fps: Any) -> int:
    """The frame rate as an int, if it is a whole number within :data:`FPS_RANGE`."""
    lo, hi = FPS_RANGE
    if (
        isinstance(fps, bool)
        or not isinstance(fps, int | float)
        or fps != int(fps)
        or not lo <= fps <= hi
    ):
        raise VideoOptionError(f"fps: must be a whole number in {lo}..{hi}, got {fps!r}")
    return int(fps)


@dataclass(frozen=True)
class VideoOptions:
    """The options of every video (a run's, a mode's, a comparison's), in one object.

    Parameters
    ----------
    magnify : float, optional
        Deflection factor X [-]; default automatic (:func:`~.scene.auto_magnification`).
    fps : int
        Frame rate [1/s], a whole number in :data:`FPS_RANGE`.
    size : (int, int) or "WxH"
        Frame size [px], both even, within :data:`SIZE_RANGE`.
    speed : float, optional
        Playback speed [time units per second of video]; default: each video's own.
    camera : str, optional
        One camera of models/scene.xml drawn alone; default the machine view over the close-up.
    progress : bool
        Show a progress bar on stderr.
    """

    magnify: float | None = None
    fps: int = 30
    size: tuple[int, int] | str = (1280, 720)
    speed: float | None = None
    camera: str | None = None
    progress: bool = True

    def checked(self) -> VideoOptions:
        """The options validated and normalised (size a pair, fps an int, floats); one line
        naming the option otherwise (:class:`VideoOptionError`)."""
        if self.camera is not None and (not isinstance(self.camera, str) or not self.camera):
            raise VideoOptionError(f"camera: must be a camera name, got {self.camera!r}")
        return VideoOptions(
            magnify=check_positive("magnify", self.magnify),
            fps=check_fps(self.fps),
            size=parse_size(self.size),
            speed=check_positive("speed", self.speed),
            camera=self.camera,
            progress=bool(self.progress),
        )

    @property
    def pixels(self) -> tuple[int, int]:
        """The frame size (width, height) [px] of checked options."""
        return parse_size(self.size)


def check_options(out: str | os.PathLike[str], options: VideoOptions) -> tuple[VideoOptions, str]:
    """Validate a video's output path and options and choose the OpenGL backend; nothing is
    rendered. A camera name is only checked for its type here: whether the scene has it is
    known once the render model is built.

    Returns
    -------
    (VideoOptions, str)
        The checked options (:meth:`VideoOptions.checked`) and the backend
        :func:`~feeddrive_mj.viz.video.backend.select_backend` chose.

    Raises
    ------
    VideoOptionError
        An invalid option (a ValueError; the message names the option).
    RenderBackendError
        No headless OpenGL backend works; the message says what to install.
    """
    check_output_path(out)
    checked = options.checked()
    return checked, select_backend()


def nice(x: float, mantissas: Sequence[float], mode: str) -> float:
    """A value ``m 10^k`` near ``x > 0``: the nearest (in log), or with ``mode="floor"`` the
    largest not above it."""
    e = math.floor(math.log10(x))
    cands = [m * 10.0**k for k in (e - 1, e, e + 1) for m in mantissas]
    if mode == "floor":
        v = max(c for c in cands if c <= x * (1 + 1e-12))
    else:
        v = min(cands, key=lambda c: abs(math.log(c / x)))
    return float(f"{v:.6g}")


def default_speed(t_end: float) -> float:
    """Default playback speed [time units per second of video].

    The run's ``t_end`` plays in about :data:`TARGET_VIDEO_SECONDS`: the speed is the 1-1.2-
    1.5-2-2.5-3-4-5-6-8 x 10^k value nearest to ``t_end / 12``, so the video lasts 10.4-13.9 s
    (the paper's presets, t_end = 60-120, give 12 s).
    """
    return nice(t_end / TARGET_VIDEO_SECONDS, _SPEED_MANTISSAS, "nearest")
