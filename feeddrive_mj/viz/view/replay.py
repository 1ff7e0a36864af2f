"""What a replay shows at each moment: the playback clock and the poses of the two machines.

Plain Python and numpy (no MuJoCo, no browser), so the rules are tested directly:

- :class:`ReplayClock`: play, pause, seek, speed. The replay time is computed from the last
  anchor (``t = t_anchor + speed * (now - wall_anchor)``), never summed frame by frame; it
  stops (and pauses) at the run's end.
- :class:`ReplayState`: the clock plus the magnification X and whether the ghost shows,
  shared between the viewer's controls (the viewer thread) and the loop that poses the
  machine (the caller's thread) under one lock.
- :class:`Poses`: the joint values of the solid machine (MuJoCo) and of the ghost (the
  reference) at a time t and a factor X, from :func:`feeddrive_mj.viz.video.scene.joint_values`
  at X = 1 (the deflections are linear in X, the travel s is not magnified).
"""

from __future__ import annotations

import math
import threading
from dataclasses import dataclass, field

import numpy as np

from feeddrive_mj.results import Response
from feeddrive_mj.viz.video.scene import DEFLECTION_JOINTS, joint_values

#: Lowest magnification the controls offer, as a fraction of the automatic factor [-].
MIN_MAGNIFY_FRACTION = 1e-3
#: Playback speeds the controls offer, relative to the default speed [-].
SPEED_RANGE = (0.01, 100.0)


@dataclass
class ReplayClock:
    """Playback of the interval [t_start, t_end] at ``speed`` time units per wall second."""

    t_start: float
    t_end: float
    speed: float
    playing: bool = False
    _anchor_t: float = field(default=0.0, init=False)
    _anchor_wall: float = field(default=0.0, init=False)

    def __post_init__(self) -> None:
        if not (math.isfinite(self.t_start) and math.isfinite(self.t_end)):
            raise ValueError("replay: the run's times must be finite")
        if not self.t_end > self.t_start:
            raise ValueError(f"replay: the run must last, got t {self.t_start:g} .. {self.t_end:g}")
        if not self.speed > 0:
            raise ValueError(f"speed: must be > 0, got {self.speed:g}")
        self._anchor_t = self.t_start

    def time(self, now: float) -> float:
        """The replay time at wall time ``now`` [s]; at the end it pauses there."""
        if not self.playing:
            return self._anchor_t
        t = self._anchor_t + self.speed * (now - self._anchor_wall)
        if t >= self.t_end:
            self._anchor_t, self.playing = self.t_end, False
            return self.t_end
        return t

    def play(self, now: float) -> None:
        """Start (from the start again if at the end)."""
        t = self.time(now)
        self._anchor_t = self.t_start if t >= self.t_end else t
        self._anchor_wall = now
        self.playing = True

    def pause(self, now: float) -> None:
        """Hold the current time."""
        self._anchor_t = self.time(now)
        self.playing = False

    def seek(self, t: float, now: float) -> None:
        """Jump to ``t`` (clamped to the run), keeping play or pause."""
        self._anchor_t = min(max(float(t), self.t_start), self.t_end)
        self._anchor_wall = now

    def set_speed(self, speed: float, now: float) -> None:
        """Change the speed from now on (the time shown does not jump)."""
        if not speed > 0:
            raise ValueError(f"speed: must be > 0, got {speed:g}")
        self._anchor_t = self.time(now)
        self._anchor_wall = now
        self.speed = float(speed)


@dataclass
class ReplayState:
    """The replay's shared state: the clock, the factor X, the ghost on or off (one lock)."""

    clock: ReplayClock
    magnify: float
    magnify_range: tuple[float, float]
    ghost: bool
    lock: threading.Lock = field(default_factory=threading.Lock)


class Poses:
    """Joint values of the solid machine and of the ghost at (t, X) (see the module docstring).

    Parameters
    ----------
    solid : Response
        The MuJoCo run, drawn as the machine.
    ghost : Response, optional
        The reference run, drawn as the translucent ghost.
    """

    def __init__(self, solid: Response, ghost: Response | None) -> None:
        self.time = np.asarray(solid.time, dtype=float)
        self._solid = joint_values(solid, self.time, 1.0)
        self._ghost = joint_values(ghost, self.time, 1.0) if ghost is not None else None

    @staticmethod
    def _at(
        values: dict[str, np.ndarray], time: np.ndarray, t: float, x: float
    ) -> dict[str, float]:
        out = {}
        for name, v in values.items():
            q = float(np.interp(t, time, v))
            out[name] = q * x if name in DEFLECTION_JOINTS else q
        return out

    def solid(self, t: float, magnify: float) -> dict[str, float]:
        """The machine's joints at time t, deflections times X."""
        return self._at(self._solid, self.time, t, magnify)

    def ghost(self, t: float, magnify: float) -> dict[str, float] | None:
        """The ghost's joints at time t (None without a reference)."""
        return None if self._ghost is None else self._at(self._ghost, self.time, t, magnify)
