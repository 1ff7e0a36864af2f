"""The held table in MuJoCo: static equilibrium and the modes about it.

With the table held at ``s`` the callback imposes ``s'' = 0`` through f_P and no friction
(``sgn = 0``, :meth:`~feeddrive_mj.engines.mujoco.engine.ScenarioEngine.set_hold`); the free
coordinates are :data:`~feeddrive_mj.engines.mujoco.engine.FREE_JOINTS`. The modes come from
MuJoCo's own linearization with the callback out of the way
(:mod:`feeddrive_mj.engines.mujoco.linear`). The finite differences and the eigenvalue
post-processing are the ones shared with the reference engine
(:mod:`feeddrive_mj.linearization`).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from feeddrive_mj.contract import EQUILIBRIUM_KEYS
from feeddrive_mj.engines.mujoco.callback import control_callback
from feeddrive_mj.engines.mujoco.engine import FREE_JOINTS, ScenarioEngine
from feeddrive_mj.engines.mujoco.linear import HeldMachine
from feeddrive_mj.inputs.scenario import Scenario
from feeddrive_mj.linearization import (
    modes_from_state_matrix,
    newton_to_rounding,
)


def equilibrium(engine: ScenarioEngine, s: float, max_iter: int = 12) -> tuple[np.ndarray, float]:
    """Put ``engine`` in the static equilibrium with the table held at ``s``.

    Newton on ``qacc = 0`` for the free coordinates with a central-difference Jacobian (the
    callback, which must be installed, holds ``s'' = 0`` through f_P), iterated until the
    residual stops falling. Leaves the data at the equilibrium, forwarded.

    Returns
    -------
    qpos : ndarray
        The equilibrium's qpos (a copy).
    residual : float
        ``max |qacc|`` of the free coordinates there [length/time^2, rad/time^2].
    """
    d, free_q = engine.data, engine.free_q
    engine.set_hold()
    d.qpos[:] = 0.0
    d.qvel[:] = 0.0
    d.qpos[engine.q["s"]] = s
    d.time = 0.0
    steps = engine.perturbations()

    def residual(x: np.ndarray) -> np.ndarray:
        d.qpos[free_q] = x
        return engine.qacc_free()

    x, res = newton_to_rounding(residual, d.qpos[free_q].copy(), steps, max_iter)
    d.qpos[free_q] = x
    engine.qacc_free()
    return d.qpos.copy(), res


def equilibrium_values(engine: ScenarioEngine) -> dict[str, float]:
    """The contract's equilibrium keys of the engine's current (held, forwarded) state."""
    ps = engine.fd.paper_state()
    return {k: ps[k] for k in EQUILIBRIUM_KEYS}


def static_equilibrium(scenario: Scenario, s: float) -> dict[str, float]:
    """Static equilibrium with the table held at ``s`` (zero velocity, no friction).

    Gravity and the scenario's cutting force act; f_P is the thrust that holds ``s``.

    Parameters
    ----------
    scenario : Scenario
        Machine and cutting force.
    s : float
        Position of A along the base [length].

    Returns
    -------
    dict
        ``EQUILIBRIUM_KEYS`` (h1, h3, h5, theta_M, theta_B, f_P, N) and ``residual``, the
        largest |qacc| of the free coordinates left by Newton's method.
    """
    engine = ScenarioEngine(scenario)
    with control_callback(engine.callback):
        _, residual = equilibrium(engine, s)
        out = equilibrium_values(engine)
    out["residual"] = residual
    return out


def linear_modes(scenario: Scenario, s: float) -> list[dict[str, Any]]:
    """Oscillatory modes of the linearization about the static equilibrium, table held at s.

    The linearization is MuJoCo's own, with the control callback out of the way
    (:mod:`feeddrive_mj.engines.mujoco.linear`).

    Parameters
    ----------
    scenario : Scenario
        Machine and cutting force.
    s : float
        Position of A along the base, held [length].

    Returns
    -------
    list of dict
        :func:`feeddrive_mj.linearization.modes_from_state_matrix`, sorted by frequency:
        ``frequency``, ``damped_frequency``, ``damping_ratio`` and ``shape`` (``|amplitude|``
        per coordinate of :data:`~feeddrive_mj.engines.mujoco.engine.FREE_JOINTS`, lengths in
        units of L, largest 1; the last key is the joint ``phi``, not the contract's
        ``theta_M``). Overdamped (real) eigenvalues are not modes and are left out.
    """
    A = HeldMachine(scenario).system(s)["A"]
    L = scenario.machine.L
    return modes_from_state_matrix(A, FREE_JOINTS, (L, L, 1.0, L, 1.0))
