"""The servo drive's closed loop, linearised: its modes and its linear system at rest.

docs/modes.md, "A servo drive". About the closed loop's rest on the reference ``r = s``
(:meth:`~feeddrive_reference.servo.ServoModel.rest_state`), the corrected equations with the
table free, the drive and its loops (:func:`~feeddrive_reference.servo_equations.servo`) are
linearised by :meth:`~feeddrive_reference.servo.ServoModel.closed_loop_matrix`:

- :func:`closed_loop_modes`: the closed loop's oscillatory poles, sorted by frequency: the
  modal provider of a servo scenario (a shaper's ``mode = N`` is the N-th of them at s_end);
- :func:`closed_loop_systems`: the engine contract's
  :class:`~feeddrive_mj.contract.LinearSystem` of the closed loop at each position: ``A`` over
  the moving states (the seven positions h1, h3, h5, theta_M, theta_B, s, w = u - s, their
  rates, then z with an integral and F_m with a force lag), and two inputs and outputs at the
  cutting point: ``B``/``C`` a force along the paper's +y and the point's displacement along
  +y (as for the ideal drive), ``B_x``/``C_x`` a force along -x (the way f_cx acts) and the
  point's displacement along -x: the drive's dynamic stiffness seen at the tool.

Imports numpy and the reference's own modules only.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterable
from typing import Any

import numpy as np
from feeddrive_reference.linear import cutting_point, cutting_point_gradient
from feeddrive_reference.segments import hold_segments
from feeddrive_reference.servo import ServoModel, rest_values
from feeddrive_reference.servo_equations import SERVO_STATE_NAMES

from feeddrive_mj.contract import LinearSystem
from feeddrive_mj.linearization import modes_from_state_matrix

#: The closed loop's position coordinates, in state order (the table's travel s and the drive's
#: w = u - s after the machine's five).
SERVO_COORDINATES = SERVO_STATE_NAMES[:7]


def closed_loop_modes(scenario: Any, r: float) -> list[dict[str, Any]]:
    """The closed loop's oscillatory poles at rest on ``r`` [length], sorted by frequency.

    One entry per complex-conjugate pair (real poles are not modes): ``frequency`` (``|lambda|``)
    [rad/time], ``damped_frequency`` (``Im lambda``) [rad/time], ``damping_ratio``
    (``-Re lambda / |lambda|``) [-], as :func:`feeddrive_reference.linear_modes` gives them for
    the ideal drive.
    """
    A, _ = ServoModel(scenario).closed_loop_matrix(float(r))
    return modes_from_state_matrix(A)


def cutting_point_x_gradient(p: Any, y: np.ndarray, s: float) -> np.ndarray:
    """The gradient of :func:`cutting_point`'s x over (h1, h3, h5, theta_M, theta_B, s).

    ``x_cut = h5 + s cos thB - h1 sin thB + c cos thM + (H + H_W) sin thM`` [-, length].
    """
    h1, _, _, thm, thb = (float(v) for v in y[:5])
    up = p.H + p.H_W
    return np.array(
        [
            -math.sin(thb),
            0.0,
            1.0,
            -p.c * math.sin(thm) + up * math.cos(thm),
            -s * math.sin(thb) - h1 * math.cos(thb),
            math.cos(thb),
        ]
    )


def closed_loop_system(model: ServoModel, s: float) -> LinearSystem:
    """The closed loop's linear system at rest on ``r = s`` [length] (module docstring).

    ``B`` and ``B_x`` are differences of the right-hand side in the cutting force (the
    equations are affine in f_cx and f_cy: exact to rounding); ``C`` and ``C_x`` the analytic
    gradients of the cutting point's y and -x at the table's own travel (``r`` less the loop's
    static error without an integral), s included (the table is free).
    """
    sc = model.scenario
    A, idx = model.closed_loop_matrix(float(s))
    y0 = model.rest_state(float(s))
    held = hold_segments(float(s))[0]
    scale = model.scales()
    p = model.params
    df = float(scale[0] * (p.k1 + p.k2 + p.k3))

    def rhs_with(**force: float) -> np.ndarray:
        cut = dataclasses.replace(sc.cutting, **force)
        other = ServoModel(dataclasses.replace(sc, cutting=cut), compiled=model.compiled)
        return other.rhs(0.0, y0, held)[idx]

    fx, fy = sc.cutting.f_cx, sc.cutting.f_cy
    B = (rhs_with(f_cy=fy + df) - rhs_with(f_cy=fy - df)) / (2.0 * df)
    B_x = (rhs_with(f_cx=fx + df) - rhs_with(f_cx=fx - df)) / (2.0 * df)
    n = len(idx)
    C = np.zeros((1, n))
    C_x = np.zeros((1, n))
    travel = float(y0[5])  # the table's own s at rest (r less the loop's static error)
    C[0, :5] = cutting_point_gradient(p, y0, travel)
    C[0, 5] = math.sin(float(y0[4]))  # d y_cut / d s = sin theta_B (the table is free)
    C_x[0, :6] = -cutting_point_x_gradient(p, y0, travel)  # along -x, the way f_cx acts
    return {
        "s": float(s),
        "coordinates": SERVO_COORDINATES,
        "A": A,
        "B": B.reshape(-1, 1),
        "C": C,
        "B_x": B_x.reshape(-1, 1),
        "C_x": C_x,
        "controller": tuple(SERVO_STATE_NAMES[i] for i in idx[14:]),
        "equilibrium": rest_values(model, float(s)),
        "cutting_point": cutting_point(p, y0, travel),
    }


def closed_loop_systems(scenario: Any, positions: Iterable[float]) -> list[LinearSystem]:
    """:func:`closed_loop_system` at each position [length] (the engine contract's
    ``linear_systems`` for a scenario with ``[drive]``)."""
    model = ServoModel(scenario)
    return [closed_loop_system(model, float(s)) for s in positions]
