"""Streaming video encoder: raw RGB frames piped into the ffmpeg that imageio-ffmpeg ships.

Frames are written to a temporary file beside the target (``.NAME.partial-PID.EXT``) and the
file is renamed into place only after ffmpeg exits cleanly, so a failed or interrupted render
never leaves a half-made file under the final name. ffmpeg encodes in its own process while
Python renders the next frame, which uses the second CPU core.

MP4: H.264 (libx264, ``-preset veryfast -crf 20``, yuv420p, ``+faststart``), playable
everywhere. GIF: ffmpeg's gif encoder with a per-frame palette (``palettegen=stats_mode=single``
and ``paletteuse=new=1``), so no frame is buffered in memory.
"""

from __future__ import annotations

import contextlib
import os
import subprocess
import sys
import tempfile
from collections.abc import Iterable
from fractions import Fraction
from pathlib import Path

import numpy as np

#: Output formats by file suffix.
FORMATS = (".mp4", ".gif")
#: libx264 constant-rate factor (lower is better; 18-23 is visually near lossless).
X264_CRF = 20
#: libx264 preset: ``veryfast`` keeps up with the renderer on a 2-core machine.
X264_PRESET = "veryfast"
#: Seconds ffmpeg may take to finish the file after the last frame.
FINISH_TIMEOUT_S = 120.0


class VideoOptionError(ValueError):
    """An invalid video option; the message is one line naming the option."""


class EncoderError(RuntimeError):
    """ffmpeg failed; the message is one line with its last error output."""


def check_output_path(out: str | os.PathLike[str]) -> Path:
    """Validate the output path: a .mp4 or .gif file in an existing directory."""
    path = Path(out)
    if path.suffix.lower() not in FORMATS:
        raise VideoOptionError(f"out: must end in {' or '.join(FORMATS)}, got {str(path)!r}")
    if path.is_dir():
        raise VideoOptionError(f"out: {str(path)!r} is a directory")
    if not path.parent.exists():
        raise VideoOptionError(f"out: directory {str(path.parent)!r} does not exist")
    return path


def temporary_path(path: Path) -> Path:
    """The temporary name the file is written under before the final rename."""
    return path.with_name(f".{path.stem}.partial-{os.getpid()}{path.suffix}")


def ffmpeg_command(
    path: Path, size: tuple[int, int], fps: float, metadata: dict[str, str] | None = None
) -> list[str]:
    """The ffmpeg command line that reads raw rgb24 frames on stdin and writes ``path``.

    ``metadata`` (MP4 only; GIF has no metadata fields) becomes container tags, e.g. ``title``
    and ``comment`` (the provenance of the run).
    """
    import imageio_ffmpeg

    w, h = size
    rate = str(Fraction(fps).limit_denominator(1001))
    cmd = [
        imageio_ffmpeg.get_ffmpeg_exe(),
        "-nostdin",
        "-y",
        "-loglevel",
        "error",
        "-f",
        "rawvideo",
        "-pix_fmt",
        "rgb24",
        "-s",
        f"{w}x{h}",
        "-r",
        rate,
        "-i",
        "-",
        "-an",
    ]
    if path.suffix.lower() == ".gif":
        cmd += [
            "-filter_complex",
            "[0:v]split[a][b];[a]palettegen=stats_mode=single[p];[b][p]paletteuse=new=1",
            "-loop",
            "0",
            "-f",
            "gif",
        ]
    else:
        cmd += [
            "-c:v",
            "libx264",
            "-preset",
            X264_PRESET,
            "-crf",
            str(X264_CRF),
            "-pix_fmt",
            "yuv420p",
            "-movflags",
            "+faststart",
        ]
        for key, value in (metadata or {}).items():
            cmd += ["-metadata", f"{key}={value}"]
        cmd += ["-f", "mp4"]
    return [*cmd, str(path)]


class VideoWriter:
    """Context manager: ``with VideoWriter(path, (w, h), fps) as vw: vw.write(frame)``.

    Parameters
    ----------
    path : path-like
        Final file name, ``.mp4`` or ``.gif``.
    size : (int, int)
        Frame width and height [px]; both even (yuv420p).
    fps : float
        Frame rate [1/s].

    On a clean exit the temporary file is renamed to ``path``; on any exception (including
    KeyboardInterrupt) ffmpeg is killed and the temporary file removed.
    """

    def __init__(
        self,
        path: str | os.PathLike[str],
        size: tuple[int, int],
        fps: float,
        metadata: dict[str, str] | None = None,
    ) -> None:
        self.path = check_output_path(path)
        self.size = size
        self.fps = fps
        self.metadata = dict(metadata or {})
        self.tmp = temporary_path(self.path)
        self.frames = 0
        self._proc: subprocess.Popen[bytes] | None = None
        self._log = None

    def __enter__(self) -> VideoWriter:
        self._log = tempfile.TemporaryFile()
        try:
            self._proc = subprocess.Popen(
                ffmpeg_command(self.tmp, self.size, self.fps, self.metadata),
                stdin=subprocess.PIPE,
                stdout=subprocess.DEVNULL,
                stderr=self._log,
                start_new_session=True,  # a Ctrl-C in the terminal reaches Python, not ffmpeg
            )
        except BaseException as exc:  # __exit__ does not run when __enter__ raises
            self._log.close()
            self._log = None
            if isinstance(exc, OSError):
                raise EncoderError(f"cannot start ffmpeg: {exc}") from None
            raise
        return self

    def write(self, frame: np.ndarray) -> None:
        """Append one (height, width, 3) uint8 RGB frame."""
        w, h = self.size
        if frame.shape != (h, w, 3) or frame.dtype != np.uint8:
            raise ValueError(
                f"frame: expected ({h}, {w}, 3) uint8, got {frame.shape} {frame.dtype}"
            )
        assert self._proc is not None and self._proc.stdin is not None
        try:
            self._proc.stdin.write(np.ascontiguousarray(frame).data)
        except (BrokenPipeError, OSError):
            raise EncoderError(
                f"ffmpeg stopped while writing frame {self.frames}: {self._error_text()}"
            ) from None
        self.frames += 1

    def _error_text(self) -> str:
        if self._proc is not None and self._proc.poll() is None:
            with contextlib.suppress(subprocess.TimeoutExpired):
                self._proc.wait(5)
        if self._log is None:
            return "no output"
        self._log.seek(0)
        lines = [ln.strip() for ln in self._log.read().decode(errors="replace").splitlines()]
        lines = [ln for ln in lines if ln]
        return lines[-1] if lines else "no error output"

    def finish(self) -> None:
        """Close ffmpeg's input, wait for it and rename the file into place."""
        assert self._proc is not None and self._proc.stdin is not None
        try:
            self._proc.stdin.close()
        except (BrokenPipeError, OSError):
            pass
        try:
            rc = self._proc.wait(FINISH_TIMEOUT_S)
        except subprocess.TimeoutExpired:
            self._proc.kill()
            raise EncoderError(f"ffmpeg did not finish within {FINISH_TIMEOUT_S:g} s") from None
        if rc != 0:
            raise EncoderError(f"ffmpeg failed (exit status {rc}): {self._error_text()}")
        if self.frames == 0:
            raise EncoderError("no frames were written")
        os.replace(self.tmp, self.path)

    def abort(self) -> None:
        """Kill ffmpeg and remove the temporary file."""
        if self._proc is not None:
            if self._proc.poll() is None:
                self._proc.kill()
            with contextlib.suppress(Exception):
                if self._proc.stdin is not None:
                    self._proc.stdin.close()
            with contextlib.suppress(Exception):
                self._proc.wait(10)
        with contextlib.suppress(FileNotFoundError):
            self.tmp.unlink()

    def __exit__(self, exc_type, exc, tb) -> None:
        try:
            if exc_type is None:
                try:
                    self.finish()
                except BaseException:
                    self.abort()
                    raise
            else:
                self.abort()
        finally:
            if self._log is not None:
                self._log.close()
                self._log = None


def encode(
    path: Path,
    size: tuple[int, int],
    fps: int,
    frames: Iterable[np.ndarray],
    total: int,
    metadata: dict[str, str] | None = None,
    progress: bool = True,
) -> int:
    """Write ``frames`` (``total`` of them, each (height, width, 3) uint8) into ``path`` with a
    progress bar on stderr: the one encode loop of every video (a run's, a mode's, a
    comparison's). Returns the number of frames written."""
    from tqdm import tqdm

    bar = tqdm(total=total, desc=f"video {path.name}", unit="frame", file=sys.stderr,
               disable=not progress, dynamic_ncols=True)  # fmt: skip
    try:
        with VideoWriter(path, size, fps, metadata) as writer:
            for frame in frames:
                writer.write(frame)
                bar.update(1)
            bar.set_postfix_str("encoding")
        return writer.frames
    finally:
        bar.close()
