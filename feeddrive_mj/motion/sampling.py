"""A program sampled piece by piece, and its facts (move time, peak speed, acceleration, jerk).

What the program figure (:mod:`feeddrive_mj.viz.program`), the design's ranking (the peak
jerk) and its programs figure read; numpy only, no drawing.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from feeddrive_mj.motion import MotionProgram

#: Samples per piece for the curves and the peaks (each piece's ends included).
SAMPLES_PER_PIECE = 400
#: The most samples a drawing takes over all pieces (a tabulated move of 100 000 rows has as
#: many pieces): each piece then gets fewer, and never fewer than its two ends and its middle.
MAX_SAMPLES = 400_000


def sampled(program: MotionProgram, t_end: float) -> dict[str, np.ndarray]:
    """``t, s, V, a, jerk`` sampled piece by piece on ``[0, t_end]``, each piece from its own
    formula (both one-sided values at a breakpoint, so the jumps show)."""
    parts: dict[str, list[np.ndarray]] = {k: [] for k in ("t", "s", "v", "a", "jerk")}
    per_piece = max(3, min(SAMPLES_PER_PIECE, MAX_SAMPLES // max(1, len(program.pieces))))
    for i, piece in enumerate(program.pieces):
        lo, hi = piece.t0, min(piece.t1, t_end)
        if hi <= lo:
            break
        t = np.linspace(lo, hi, per_piece)
        s, v, a = program.evaluate(t, piece=i)
        for key, x in zip(parts, (t, s, v, a, piece.acceleration_series().jerk(t)), strict=True):
            parts[key].append(np.broadcast_to(x, t.shape))
    return {k: np.concatenate(v) for k, v in parts.items()}


def facts(program: MotionProgram) -> dict[str, Any]:
    """Move time, peak speed (the program's), peak |a| and |jerk| (on the piece samples)."""
    curves = sampled(program, program.duration)
    return {
        "profile": program.profile,
        "move_time": program.duration,
        "peak_speed": program.v_max,
        "peak_acceleration": float(np.max(np.abs(curves["a"]))),
        "peak_jerk": float(np.max(np.abs(curves["jerk"]))),
        "breakpoints": len(program.breakpoints),
    }
