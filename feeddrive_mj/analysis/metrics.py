"""Agreement metrics between engines: windows, peaks, NRMSE, relative errors, tracking.

Definitions (docs/metrics.md):

- Windows: ``motion`` = [0, T]; ``after_stop_10`` = (T, T + 10 time units]; ``after_stop`` =
  (T, t_end]. The "10 time units" is in the scenario's time unit (the paper's "just after the
  stop"); it is clipped to t_end.
- Peak of a signal in a window: the largest ``|x(t) - x_ref|`` on the output grid, where the
  baseline ``x_ref`` is the engine's static equilibrium at s_start during the motion and at
  s_end after the stop (deflections and loads), s_start / s_end for ``s``, and 0 for rates.
- NRMSE of engine X against reference R: ``RMS(x_X - x_R) / RMS(x_R - x_R(0))`` over the whole
  grid. ``None`` where the reference does not move.
- Relative peak error: ``|peak_X - peak_R| / peak_R`` per window.
- Tracking error: ``max |s(t) - s_program(t)|`` of the MuJoCo run, also divided by L.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from feeddrive_mj.contract import EQUILIBRIUM_KEYS
from feeddrive_mj.inputs.scenario import Scenario
from feeddrive_mj.results import Response

#: Length of the "just after the stop" window, in the scenario's time unit (docs/conventions.md).
AFTER_STOP_SHORT = 10.0
WINDOWS = ("motion", "after_stop_10", "after_stop")


def window_masks(t: np.ndarray, scenario: Scenario) -> dict[str, np.ndarray]:
    """Boolean masks of the three windows on the grid ``t``."""
    T = scenario.motion.T
    return {
        "motion": t <= T,
        "after_stop_10": (t > T) & (t <= T + AFTER_STOP_SHORT),
        "after_stop": t > T,
    }


def baseline(resp: Response, name: str, window: str, scenario: Scenario) -> float:
    """The value a signal's peak is measured from (see module docstring)."""
    motion = window == "motion"
    if name in EQUILIBRIUM_KEYS:
        eq = resp.equilibrium_start if motion else resp.equilibrium_end
        return float(eq[name])
    if name in ("s", "s_ref", "u"):
        return scenario.motion.s_start if motion else scenario.motion.s_end
    return 0.0


def peaks(resp: Response, scenario: Scenario) -> dict[str, dict[str, dict[str, float]]]:
    """Peak amplitude and its time, per signal and window."""
    masks = window_masks(resp.time, scenario)
    out: dict[str, dict[str, dict[str, float]]] = {}
    for name in resp.names:
        x = resp.signals[name]
        per = {}
        for w, mask in masks.items():
            if not mask.any():
                continue
            dev = np.abs(x[mask] - baseline(resp, name, w, scenario))
            i = int(np.argmax(dev))
            per[w] = {"peak": float(dev[i]), "t": float(resp.time[mask][i])}
        out[name] = per
    return out


def nrmse(x: np.ndarray, ref: np.ndarray) -> float | None:
    """``RMS(x - ref) / RMS(ref - ref[0])``; None if the reference does not move."""
    denom = math.sqrt(float(np.mean((ref - ref[0]) ** 2)))
    if denom == 0.0:
        return None
    return math.sqrt(float(np.mean((x - ref) ** 2))) / denom


def rel_error(x: float, ref: float) -> float | None:
    """``|x - ref| / |ref|``; None if ref is 0."""
    return None if ref == 0.0 else abs(x - ref) / abs(ref)


def agreement(x: Response, ref: Response, scenario: Scenario) -> dict[str, Any]:
    """NRMSE and relative peak errors of ``x`` against ``ref``, per signal."""
    if x.time.shape != ref.time.shape or not np.array_equal(x.time, ref.time):
        raise ValueError(f"{x.engine} and {ref.engine} are not on the same time grid")
    px, pr = peaks(x, scenario), peaks(ref, scenario)
    out: dict[str, Any] = {}
    for name in x.names:
        out[name] = {
            "nrmse": nrmse(x.signals[name], ref.signals[name]),
            "peak_error": {
                w: rel_error(px[name][w]["peak"], pr[name][w]["peak"]) for w in px[name]
            },
        }
    return out


def tracking(t: np.ndarray, s: np.ndarray, scenario: Scenario) -> dict[str, float]:
    """Largest ``|s(t) - s_program(t)|`` on a grid, absolute [length] and relative to L [-]."""
    s_prog = scenario.program().evaluate(t)[0]
    err = float(np.max(np.abs(s - s_prog)))
    return {"max_abs": err, "max_over_L": err / scenario.machine.L}


def tracking_error(resp: Response, scenario: Scenario) -> dict[str, float]:
    """:func:`tracking` of an engine's response (its own s against the program)."""
    return tracking(resp.time, resp.signals["s"], scenario)
