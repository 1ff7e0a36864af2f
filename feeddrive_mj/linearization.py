"""Linearization shared by both engines: central-difference Jacobians and modes.

Both engines linearize about a static equilibrium with the table held; this module holds the
one definition of the finite difference and of the post-processing of the eigenvalues, so the
two sides can only differ in the model they differentiate. Imports numpy only.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

#: The simulators' free coordinates with the table held (every joint but ``s``), in state order;
#: the last is the joint ``phi = theta_M - theta_B``. The MuJoCo and Pinocchio engines linearize
#: in these (they may not import each other, so the one definition lives here).
HELD_COORDINATES = ("h5", "h3", "theta_B", "h1", "phi")

#: Central-difference step of a length coordinate, in units of L, and of an angle [rad]: the
#: model is linear at that scale to ~1e-12 (deflections of 1e-4 L, angles of 1e-6), and the
#: rounding of the differences stays below 1e-10 relative.
HELD_STEP = 1e-6

#: Newton iterations of a held equilibrium at most (it converges in two or three).
MAX_NEWTON = 12

#: A servo drive's closed loop (docs/modes.md, "A servo drive"): the central-difference step of
#: the table's speed s' at most this fraction of the friction's velocity scale v_s. Friction is
#: ``mu N tanh(s' / v_s)``, odd in s', so the difference's error on its slope is
#: ``(step / v_s)^2 / 3``, 3e-9 relative; a step near v_s would see tanh saturate and lose
#: friction's damping (on si-servo-axis a step of 0.84 v_s moved the loop's poles by 1.2 %).
SERVO_RATE_STEP_OF_VS = 1e-4


def held_steps(L: float) -> np.ndarray:
    """The central-difference steps of :data:`HELD_COORDINATES` for a base of length ``L``."""
    return np.array([HELD_STEP * L, HELD_STEP * L, HELD_STEP, HELD_STEP * L, HELD_STEP])


def central_jacobian(
    f: Callable[[np.ndarray], np.ndarray], x: np.ndarray, steps: Sequence[float]
) -> np.ndarray:
    """Central-difference Jacobian of ``f`` at ``x`` in its first ``len(steps)`` components.

    Column j is ``(f(x + h_j e_j) - f(x - h_j e_j)) / (2 h_j)``; ``f`` may keep state (it is
    called with fresh copies of ``x`` and must not modify them).

    Parameters
    ----------
    f : callable
        Maps a state vector to a vector.
    x : ndarray
        The point of linearization.
    steps : sequence of float
        Step ``h_j`` of each differentiated component (same units as ``x[j]``).
    """
    cols = []
    for j, h in enumerate(steps):
        xp = x.copy()
        xm = x.copy()
        xp[j] += h
        xm[j] -= h
        cols.append((f(xp) - f(xm)) / (2.0 * h))
    return np.column_stack(cols)


def newton_to_rounding(
    residual: Callable[[np.ndarray], np.ndarray],
    x0: np.ndarray,
    steps: Sequence[float],
    max_iter: int,
) -> tuple[np.ndarray, float]:
    """Newton's method on ``residual(x) = 0`` with a :func:`central_jacobian`, iterated until the
    residual stops falling (rounding reached) or ``max_iter`` steps.

    The static equilibria of the engines with the table held: each engine's residual is its
    free coordinates' accelerations.

    Returns
    -------
    x : ndarray
        The iterate with the smallest ``max |residual|`` (a copy).
    residual : float
        That ``max |residual|``.
    """
    x = np.array(x0, dtype=float)
    r = residual(x)
    best = (x.copy(), float(np.max(np.abs(r))))
    for _ in range(max_iter):
        jac = central_jacobian(residual, x, steps)
        x = x - np.linalg.solve(jac, r)
        r = residual(x)
        res = float(np.max(np.abs(r)))
        if res < best[1]:
            best = (x.copy(), res)
        else:  # no further progress: rounding reached
            break
    return best


def oscillatory_eigenpairs(A: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The eigenvalues with ``Im lambda > 0`` of ``A`` and their eigenvectors, by ``|lambda|``.

    One per complex-conjugate pair: the oscillatory modes of ``dx/dt = A x``. Overdamped (real)
    eigenvalues are left out.

    Returns
    -------
    lam : ndarray, complex, (k,)
        Eigenvalues [1/time], sorted by ``|lambda|`` (stable sort).
    vec : ndarray, complex, (2n, k)
        The matching right eigenvectors (columns), as ``numpy.linalg.eig`` scales them.
    """
    lam, vec = np.linalg.eig(A)
    order = [k for k in np.argsort(np.abs(lam), kind="stable") if lam[k].imag > 0.0]
    return lam[order], vec[:, order]


def modes_from_state_matrix(
    A: np.ndarray,
    coordinates: Sequence[str] | None = None,
    scale: Sequence[float] | None = None,
) -> list[dict[str, Any]]:
    """Oscillatory modes of ``dx/dt = A x`` (x = positions, then rates), sorted by frequency.

    One mode per complex-conjugate eigenvalue pair (``Im lambda > 0``); overdamped (real)
    eigenvalues are not modes and are left out.

    Parameters
    ----------
    A : ndarray, (2n, 2n)
        Continuous-time state matrix.
    coordinates : sequence of str, optional
        Names of the n positions; when given, each mode carries its ``shape``.
    scale : sequence of float, optional
        Divides each position's amplitude before normalising the shape (e.g. L for lengths, so
        that lengths and angles compare); default 1.

    Returns
    -------
    list of dict
        ``frequency`` (undamped, ``|lambda|``) [rad/time], ``damped_frequency`` (``Im lambda``)
        [rad/time], ``damping_ratio`` (``-Re lambda / |lambda|``) [-] and, with
        ``coordinates``, ``shape``: ``|amplitude|`` per coordinate, largest 1.
    """
    lam, vec = oscillatory_eigenpairs(A)
    modes = []
    for k in range(lam.size):
        mode: dict[str, Any] = {
            "frequency": float(abs(lam[k])),
            "damped_frequency": float(lam[k].imag),
            "damping_ratio": float(-lam[k].real / abs(lam[k])),
        }
        if coordinates is not None:
            n = len(coordinates)
            s = np.ones(n) if scale is None else np.asarray(scale, dtype=float)
            amp = np.abs(vec[:n, k]) / s
            amp = amp / amp.max()
            mode["shape"] = {name: float(x) for name, x in zip(coordinates, amp, strict=True)}
        modes.append(mode)
    return modes
