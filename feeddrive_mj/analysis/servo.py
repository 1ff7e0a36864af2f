"""A servo drive's tracking metrics: following error, settling time, motor force (docs/drive.md).

For a response with the servo signals (:data:`feeddrive_mj.contract.SERVO_SIGNALS`):

- ``following_error``: the peak ``|e|`` during the motion (t <= T), ``|e(T)|`` at the stop
  (the grid interpolated linearly at T) and the peak after the stop, ``e = s_ref - s``;
- ``settling_time``: after the stop, the time until ``|e|`` stays below the tolerance
  (``settle_tolerance`` times the travel, default :data:`SETTLE_TOLERANCE`), the crossing
  interpolated linearly between grid points; 0 when ``|e|`` is below it from T on, ``None``
  (``settled`` false) when it is still above at t_end;
- ``motor_force``: peak ``|F_m|`` and its RMS over the whole run.

Runs nothing; imports numpy and the results.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from feeddrive_mj.results import Response

#: Default settling tolerance, a fraction of the travel |s_end - s_start| [-].
SETTLE_TOLERANCE = 1e-3


def settling_time(t: np.ndarray, e: np.ndarray, T: float, band: float) -> float | None:
    """Time after ``T`` until ``|e|`` stays below ``band`` [time]; None if never on the grid."""
    after = t >= T
    ta, ea = t[after], np.abs(e[after])
    outside = np.nonzero(ea >= band)[0]
    if outside.size == 0:
        return 0.0
    k = int(outside[-1])
    if k == ea.size - 1:
        return None
    # linear crossing of |e| = band between grid points k and k + 1
    frac = (ea[k] - band) / (ea[k] - ea[k + 1])
    return float(ta[k] + frac * (ta[k + 1] - ta[k]) - T)


def servo_metrics(
    resp: Response, scenario: Any, settle_tolerance: float | None = None
) -> dict[str, Any]:
    """The servo block of one engine's summary (module docstring)."""
    tol = SETTLE_TOLERANCE if settle_tolerance is None else float(settle_tolerance)
    t, e, fm = resp.time, resp.signals["e"], resp.signals["F_m"]
    T = scenario.motion.T
    travel = abs(scenario.motion.s_end - scenario.motion.s_start)
    band = tol * travel
    motion, after = t <= T, t > T
    ts = settling_time(t, e, T, band)
    return {
        "following_error": {
            "motion_peak": float(np.max(np.abs(e[motion]))),
            "at_stop": float(abs(np.interp(T, t, e))),
            "after_stop_peak": float(np.max(np.abs(e[after]))) if after.any() else 0.0,
        },
        "settling": {
            "tolerance": tol,
            "band": band,
            "time": ts,
            "settled": ts is not None,
        },
        "motor_force": {
            "peak": float(np.max(np.abs(fm))),
            "rms": math.sqrt(float(np.mean(fm**2))),
        },
    }
