"""The reference's linear system with the table held: state matrix, cutting-point input and output.

:func:`linear_system` gives the engine contract's
:class:`~feeddrive_mj.contract.LinearSystem` at one position, from the reference's own
equations (:mod:`feeddrive_reference.equations`, through :class:`ReferenceModel`):

- ``A``: :meth:`ReferenceModel.state_matrix` (central differences of the right-hand side
  about the static equilibrium, the table held, sgn(0) = 0);
- ``B``: the change of the held right-hand side per unit of the cutting force f_cy (a force
  along +y at the cutting point, eq 15); the equations are affine in f_cy, so the central
  difference is exact to rounding;
- ``C``: the gradient of the cutting point's y coordinate (:func:`cutting_point`, the
  geometry of docs/conventions.md) with respect to the five coordinates, differentiated by
  hand (:func:`cutting_point_gradient`): a difference quotient would lose digits to the
  point's offset H + H_W, which is large against the deflections.

Imports numpy and the reference's own modules only.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterable

import numpy as np
from feeddrive_reference.equations import Parameters
from feeddrive_reference.integration import ReferenceModel, hold_segments

from feeddrive_mj.contract import COORDINATES, LinearSystem
from feeddrive_mj.contract import ScenarioLike as Scenario

#: The reference's position coordinates are the contract's COORDINATES, in state order.


def cutting_point(p: Parameters, y: np.ndarray, s: float) -> tuple[float, float]:
    """The cutting point ``A + c t_M - (H + H_W) n_M`` in the paper's frame [length].

    ``A = D + s t_B + h1 n_B``, ``D = (h5, h3)``, ``t = (cos, sin)``, ``n = (-sin, cos)`` of
    theta_B and theta_M (docs/conventions.md, "Bodies, coordinates and points").

    Parameters
    ----------
    p : Parameters
        The machine (c, H, H_W) [length].
    y : array_like
        State (at least the five coordinates, :data:`STATE_NAMES` order).
    s : float
        Position of A along the base [length].
    """
    h1, h3, h5, thm, thb = (float(v) for v in y[:5])
    up = p.H + p.H_W
    x_a = h5 + s * math.cos(thb) - h1 * math.sin(thb)
    y_a = h3 + s * math.sin(thb) + h1 * math.cos(thb)
    return (
        x_a + p.c * math.cos(thm) + up * math.sin(thm),
        y_a + p.c * math.sin(thm) - up * math.cos(thm),
    )


def cutting_point_gradient(p: Parameters, y: np.ndarray, s: float) -> np.ndarray:
    """The gradient of :func:`cutting_point`'s y over (h1, h3, h5, theta_M, theta_B) [-, length].

    ``y_cut = h3 + s sin thB + h1 cos thB + c sin thM - (H + H_W) cos thM``.
    """
    h1, _, _, thm, thb = (float(v) for v in y[:5])
    up = p.H + p.H_W
    return np.array(
        [
            math.cos(thb),
            1.0,
            0.0,
            p.c * math.cos(thm) + up * math.sin(thm),
            s * math.cos(thb) - h1 * math.sin(thb),
        ]
    )


def linear_system(model: ReferenceModel, s: float) -> LinearSystem:
    """The linearization about the static equilibrium at ``s`` [length] (module docstring).

    Parameters
    ----------
    model : ReferenceModel
        The machine, its cutting force and the variant of the equations.
    s : float
        Held position of A along the base [length].
    """
    sc = model.scenario
    y0 = model.static_state(s)
    A = model.state_matrix(s)
    # The equations are affine in f_cy: any step is exact; the machine's load scale keeps
    # the difference far above the rounding of the equilibrium's own forces.
    scale = model.scales()
    df = float(scale[0] * (model.params.k1 + model.params.k2 + model.params.k3))
    held = hold_segments(s)[0]

    def rhs_with(f_cy: float) -> np.ndarray:
        cut = dataclasses.replace(sc.cutting, f_cy=f_cy)
        other = ReferenceModel(dataclasses.replace(sc, cutting=cut), model.variant, model.fixes)
        return other.rhs(0.0, y0, held)

    f_cy = sc.cutting.f_cy
    B = ((rhs_with(f_cy + df) - rhs_with(f_cy - df)) / (2.0 * df)).reshape(-1, 1)
    C = np.zeros((1, 10))
    C[0, :5] = cutting_point_gradient(model.params, y0, s)
    return {
        "s": float(s),
        "coordinates": COORDINATES,
        "A": A,
        "B": B,
        "C": C,
        "equilibrium": model.static_equilibrium(s),
        "cutting_point": cutting_point(model.params, y0, s),
    }


def linear_systems(
    scenario: Scenario,
    positions: Iterable[float],
    variant: str = "corrected",
    fixes: Iterable[str] | None = None,
) -> list[LinearSystem]:
    """The reference's linear system at each position (see :func:`linear_system`).

    Parameters
    ----------
    scenario : Scenario
        Machine and cutting force.
    positions : iterable of float
        Held positions of A along the base [length].
    variant : str
        One of :data:`~feeddrive_reference.errata.VARIANTS`.
    fixes : iterable of str, optional
        Erratum fixes for ``"as-printed"``.
    """
    model = ReferenceModel(scenario, variant, fixes)
    return [linear_system(model, float(s)) for s in positions]
