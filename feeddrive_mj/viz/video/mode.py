"""Offscreen video of one linear mode: ``feeddrive video --mode N --at S``.

The machine of ``models/scene.xml`` with the table held at S oscillates along mode N of
MuJoCo's linearization (the solid machine) and of the reference's (the translucent ghost, where
the engines agree hidden inside the solid): every mode coordinate moves as
``a Re(shape e^{j omega_d t})`` about the static equilibrium, at constant amplitude for
:data:`PERIODS` periods of the damped frequency ``omega_d``. The shape is the mode's
normalised shape (:class:`feeddrive_mj.analysis.modes.Mode`), ``a`` = :data:`AMPLITUDE` L;
the equilibrium's own sag is not drawn. Deflections are magnified as in a run's video
(:func:`~.scene.auto_magnification`); the panel gives the mode's number, label, frequency,
damping ratio and period, and plots its dominant coordinate against time in periods.

The views, the render model, the ghost, the panel and the encoder are the run video's
(:class:`~.render.VideoRenderer`, :mod:`.scene`, :mod:`.layout`, :mod:`.panel`, :mod:`.encode`);
the mode is given as plain data (each engine's modes at S), no engine is run here.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from feeddrive_mj.analysis.modes import Mode, display_units
from feeddrive_mj.analysis.servo_modes import SERVO_COORDINATES
from feeddrive_mj.contract import MODE_COORDINATES
from feeddrive_mj.inputs.scenario import Scenario
from feeddrive_mj.provenance import provenance
from feeddrive_mj.results import Response
from feeddrive_mj.viz.finished import Finished
from feeddrive_mj.viz.style import (
    DRIVE_RGB,
    GHOST_ALPHA,
    GHOST_RGB,
    GUIDEWAY_LINE_RGB,
    MUJOCO_RGB,
    SYMBOLS,
)
from feeddrive_mj.viz.video.drive import DRIVE_JOINT, drive_pose
from feeddrive_mj.viz.video.encode import VideoOptionError, check_output_path, encode
from feeddrive_mj.viz.video.options import (
    VideoOptions,
    check_fps,
    check_options,
    check_positive,
    nice,
)
from feeddrive_mj.viz.video.panel import Curve, Panel
from feeddrive_mj.viz.video.render import VideoRenderer, _format_factor
from feeddrive_mj.viz.video.scene import AUTO_MAGNIFY_FRACTION, auto_magnification, joint_values

#: Periods of the mode shown.
PERIODS = 4
#: Default playback: one period lasts this long [s of video].
SECONDS_PER_PERIOD = 1.5
#: The drawn motion moves the mode's dominant body end by this much (before magnification) [L]:
#: the paper's vibrations are of this order, so the automatic magnification is a run video's.
AMPLITUDE = 1e-6
#: Mode coordinates that are lengths (the others are angles); s and w of a closed loop.
_LENGTHS = ("h5", "h3", "h1", "s", "w")
#: The panel's label of a closed-loop mode's travel and drive coordinate.
_LOOP_SYMBOLS = {"s": r"$s - S$", "w": r"$w = u - s$"}


def _mode_magnification(responses: Sequence[Response], machine: Any, s: float) -> float:
    """The automatic X of a mode's video: :func:`~.scene.auto_magnification`, and for a
    closed-loop mode also at most :data:`~.scene.AUTO_MAGNIFY_FRACTION` l for the travel's
    motion about S (rounded down to a 1-2-2.5-5 value, as X is)."""
    x = auto_magnification(responses, machine)
    ds = max(float(np.max(np.abs(r.signals["s"] - s))) for r in responses)
    if ds > 0.0:
        x = min(x, nice(AUTO_MAGNIFY_FRACTION * machine.l / ds, (1.0, 2.0, 2.5, 5.0), "floor"))
    return x


def check_mode(modes: Mapping[str, Sequence[Mode]], number: Any, s: float) -> int:
    """``number`` as an int if MuJoCo has that oscillatory mode at ``s`` (1 = the slowest).

    A servo drive's closed loop numbers its real poles after the oscillatory ones
    (:mod:`feeddrive_mj.analysis.servo_modes`); they do not oscillate and are refused.

    Raises
    ------
    VideoOptionError
        One line naming ``mode`` and the allowed numbers.
    """
    ms = modes["mujoco"]
    n = sum(1 for m in ms if getattr(m, "kind", "oscillatory") == "oscillatory")
    if isinstance(number, bool) or not isinstance(number, int) or not 1 <= number <= len(ms):
        raise VideoOptionError(
            f"mode: must be a whole number in 1..{n} at s = {s:g}, got {number!r}"
        )
    if number > n:
        raise VideoOptionError(
            f"mode: {number} at s = {s:g} is a real pole ({ms[number - 1].label}), which does not "
            f"oscillate; the oscillatory modes are 1..{n}"
        )
    return int(number)


def mode_response(
    engine: str, mode: Mode, s: float, times: np.ndarray, amplitude: float, scenario: Scenario
) -> Response:
    """The mode's motion about the equilibrium as a labelled response (table held at ``s``).

    Signals ``s, v, a`` (held: s, 0, 0), the five mode coordinates and their rates; the loads
    ``f_P`` and ``N`` are not part of a mode and are absent. A servo drive's closed-loop mode
    (its shape over :data:`~feeddrive_mj.analysis.servo_modes.SERVO_COORDINATES`) moves the
    table's travel about ``s`` (``s``, ``v``) and the drive (``w`` = u - s and ``u``) too.
    """
    phase = np.exp(1j * mode.damped_frequency * times)
    shape = np.asarray(mode.shape) + 1j * np.asarray(mode.shape_imag)
    sig: dict[str, np.ndarray] = {
        "s": np.full(times.shape, float(s)),
        "v": np.zeros(times.shape),
        "a": np.zeros(times.shape),
    }
    for name, c in zip(MODE_COORDINATES, shape[: len(MODE_COORDINATES)], strict=True):
        sig[name] = amplitude * (c * phase).real
        sig[f"{name}_dot"] = amplitude * (1j * mode.damped_frequency * c * phase).real
    if len(shape) == len(SERVO_COORDINATES):  # a closed-loop mode: the table and the drive move
        motion = {
            n: amplitude * (c * phase).real for n, c in zip(SERVO_COORDINATES, shape, strict=True)
        }
        sig["s"] = float(s) + motion["s"]
        sig["v"] = amplitude * (1j * mode.damped_frequency * shape[5] * phase).real
        sig["w"] = motion["w"]
        sig[DRIVE_JOINT] = sig["s"] + motion["w"]
    info = {"mode": mode.to_dict(), "amplitude": amplitude, "s": float(s)}
    return Response(engine, times, sig, scenario.units, info=info)


class ModeVideoRenderer(VideoRenderer):
    """Frames of a mode video (see the module docstring); options as :class:`VideoRenderer`.

    Parameters
    ----------
    scenario : Scenario
        The machine (its name and units label the frame).
    s : float
        Held table position [length].
    number : int
        Mode number at ``s`` (1 = the slowest).
    modes : mapping of str to sequence of Mode
        Each engine's modes at ``s``: ``"mujoco"`` (the solid) is required, a reference (the
        ghost) optional.
    periods : int
        Periods shown.
    """

    def __init__(
        self,
        scenario: Scenario,
        s: float,
        number: int,
        modes: Mapping[str, Sequence[Mode]],
        size: tuple[int, int] | str = (1280, 720),
        *,
        magnify: float | None = None,
        fps: int = 30,
        speed: float | None = None,
        camera: str | None = None,
        periods: int = PERIODS,
    ) -> None:
        number = check_mode(modes, number, s)
        self.mode = modes["mujoco"][number - 1]
        self.s_held = float(s)
        self.period = period = 2.0 * math.pi / self.mode.damped_frequency
        speed = check_positive("speed", speed) or period / SECONDS_PER_PERIOD
        fps = check_fps(fps)
        n = int(math.floor(periods * period * fps / speed + 1e-9)) + 1
        times = np.arange(n) * (speed / fps)  # exactly the frame times of VideoRenderer
        amplitude = AMPLITUDE * scenario.machine.L
        responses = {
            e: mode_response(e, ms[number - 1], s, times, amplitude, scenario)
            for e, ms in modes.items()
            if len(ms) >= number
        }
        self.periods = periods
        if magnify is None and any("w" in r.signals for r in responses.values()):
            magnify = _mode_magnification(list(responses.values()), scenario.machine, s)
        super().__init__(
            Finished(scenario, responses), size, magnify=magnify, fps=fps, speed=speed,
            camera=camera,
        )  # fmt: skip

    def _joint_values(self, resp: Response) -> dict[str, np.ndarray]:
        """The pose: a closed-loop mode's travel about S is magnified as the deflections are (a
        mode has no travel to draw at true scale; the held table's is S exactly), then the
        drive as in a run's video."""
        q = joint_values(resp, self.times, self.magnify)
        q["s"] = self.s_held + self.magnify * (q["s"] - self.s_held)
        if self.servo and DRIVE_JOINT in resp.signals:
            q[DRIVE_JOINT] = drive_pose(resp, self.times, q, self.magnify, self.scenario.machine)
        return q

    def _build_panel(self, mj: Response, reference: Response | None) -> Panel:
        sc, m = self.scenario, self.mode
        du = display_units(sc.units)
        name = "s" if m.dominant == "s_dot" else m.dominant  # a loop's mode: its travel s - S
        factor = du.displacement_factor if name in _LENGTHS else 1.0
        unit = du.displacement if name in _LENGTHS else "rad"
        cycles = mj.time / self.period  # the panel's time axis counts periods
        held = self.s_held if name == "s" else 0.0
        curves = [Curve("MuJoCo", cycles, factor * (mj.signals[name] - held), MUJOCO_RGB)]
        legend = [("MuJoCo (solid)", MUJOCO_RGB, 1.0)]
        if reference is not None:
            y = factor * (reference.signals[name] - held)
            curves.append(Curve("reference", cycles, y, GHOST_RGB, dashed=True))
            legend.append(("reference (ghost)", GHOST_RGB, GHOST_ALPHA))
        legend.append(("undeformed guideway", GUIDEWAY_LINE_RGB, 1.0))
        if self.servo:
            legend.append(("drive at u", DRIVE_RGB, 1.0))
        lines = [
            f"{sc.name}: mode {m.number}, {m.label}",
            f"f = {du.frequency_of(m.frequency):.5g} {du.frequency}, "
            f"\u03b6 = {m.damping_ratio:.3g}",
            f"held at s = {self.s_held:g} {du.length}, {self.periods} periods, deflections "
            f"\u00d7 {_format_factor(self.magnify)}",
            f"period {self.period:.4g} {sc.units.time}, played in {self.period / self.speed:.3g} s",
        ]
        return Panel(
            self.size[0], self.panel_height, curves, float(cycles[-1]), lines, legend,
            t_unit="periods", y_label=f"{_LOOP_SYMBOLS.get(name, SYMBOLS.get(name))} [{unit}]",
        )  # fmt: skip

    def frame(self, k: int, out: np.ndarray | None = None) -> np.ndarray:
        """Frame ``k``: the 3D views over the panel, whose cursor counts periods."""
        w, h = self.size
        if out is None:
            out = np.empty((h, w, 3), dtype=np.uint8)
        self.render_view(k, out[: self.view_height])
        if self.panel is not None:
            self.panel.draw(out[self.view_height :], float(self.times[k]) / self.period)
        return out


def render_mode_video(
    scenario: Scenario,
    s: float,
    number: int,
    modes: Mapping[str, Sequence[Mode]],
    out: str | os.PathLike[str],
    options: VideoOptions | None = None,
) -> dict[str, Any]:
    """Render mode ``number`` at table position ``s`` offscreen into an MP4 or GIF file.

    Parameters
    ----------
    scenario : Scenario
        The machine.
    s : float
        Held table position [length].
    number : int
        Mode number at ``s`` (1 = the slowest).
    modes : mapping of str to sequence of Mode
        Each engine's modes at ``s`` (``feeddrive_mj.runs.modes.modes_at``); ``"mujoco"``
        required, a reference drawn as the ghost.
    out : path
        ``FILE.mp4`` or ``FILE.gif``, written atomically.
    options : VideoOptions, optional
        As :func:`~.render.render_video`; ``speed`` defaults to one period per
        :data:`SECONDS_PER_PERIOD` seconds.

    Returns
    -------
    dict
        ``path``, ``frames``, ``fps``, ``magnification``, ``speed``, ``duration_s``,
        ``size``, ``mode`` (number, label, frequency [rad/time], damping ratio), ``s``,
        ``ghost``, ``backend``.
    """
    opt, backend = check_options(out, options or VideoOptions())
    path = check_output_path(out)
    with ModeVideoRenderer(scenario, s, number, modes, opt.pixels, magnify=opt.magnify,
                           fps=opt.fps, speed=opt.speed, camera=opt.camera) as vr:  # fmt: skip
        meta = {
            "title": f"feeddrive-mj: {scenario.name}, mode {vr.mode.number} at s = {s:g}",
            "comment": json.dumps(provenance(scenario), sort_keys=True),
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
            "mode": {
                "number": vr.mode.number,
                "label": vr.mode.label,
                "frequency": vr.mode.frequency,
                "damping_ratio": vr.mode.damping_ratio,
            },
            "s": float(s),
            "ghost": vr.rm.ghost is not None,
            "backend": backend,
        }
