"""Which modes a residual vibration is made of: the state after the stop in the modal basis.

After the stop the table is held and friction is off (sgn(0) = 0), so the machine vibrates
freely about its static equilibrium at s_end and, to first order, ``x(t) - x_eq = sum_k c_k
v_k exp(lambda_k (t - T))`` with the eigenpairs ``(lambda_k, v_k)`` of the linearization at
s_end (:meth:`feeddrive_reference.ReferenceModel.state_matrix`, the corrected equations). The
coefficients ``c`` are the state deviation at the stop solved in the eigenvector basis, so the
share of each mode in each signal's residual vibration is exact for the linear model, whatever
engine measured the state: mode k adds an oscillation of amplitude ``|2 c_k v_jk|`` to signal j
(a complex-conjugate pair counted once).

This is how the design finds "the modes that dominate the residual vibration at s_end"
(:func:`contributions`, :func:`dominant_modes`) and how it measures a shaper's residual ratio
on one mode (:func:`mode_amplitude`), the quantity the textbook robustness curve predicts.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from feeddrive_mj.contract import STATES
from feeddrive_mj.inputs.scenario import Scenario

#: The state, in the reference's order (positions, then rates); every name is an engine signal.
STATE = STATES


@dataclass(frozen=True)
class ModalBasis:
    """The oscillatory modes of the held machine at one table position.

    Attributes
    ----------
    s : float
        Table position [length].
    eigenvalues : ndarray, complex
        ``lambda_k`` with ``Im lambda_k > 0``, sorted by ``|lambda_k|`` (the mode numbers of
        ``mode = N``: mode N is entry N - 1) [rad/time].
    eigenvectors : ndarray, complex, (10, n)
        The matching right eigenvectors (columns).
    solve : ndarray, complex, (10, 10)
        Inverse of the full eigenvector matrix (every eigenvalue), for :func:`coefficients`.
    order : ndarray of int
        Column of each oscillatory mode in the full eigen decomposition.
    """

    s: float
    eigenvalues: np.ndarray
    eigenvectors: np.ndarray
    solve: np.ndarray
    order: np.ndarray

    @property
    def frequencies(self) -> np.ndarray:
        """Undamped natural frequencies ``|lambda_k|`` [rad/time]."""
        return np.abs(self.eigenvalues)

    @property
    def damping_ratios(self) -> np.ndarray:
        """``-Re lambda_k / |lambda_k|`` [-]."""
        return -self.eigenvalues.real / np.abs(self.eigenvalues)

    def modes(self) -> list[dict[str, float]]:
        """Mode number, frequency [rad/time] and damping ratio [-] of each mode."""
        return [
            {"mode": k + 1, "frequency": float(w), "damping_ratio": float(z)}
            for k, (w, z) in enumerate(zip(self.frequencies, self.damping_ratios, strict=True))
        ]


def modal_basis(scenario: Scenario, s: float) -> ModalBasis:
    """The modal basis of the scenario's machine held at ``s`` (corrected reference)."""
    from feeddrive_reference import ReferenceModel

    model = ReferenceModel(scenario, "corrected")
    A = model.state_matrix(s)
    lam, vec = np.linalg.eig(A)
    keep = [k for k in np.argsort(np.abs(lam), kind="stable") if lam[k].imag > 0.0]
    order = np.array(keep, dtype=int)
    return ModalBasis(
        s=float(s),
        eigenvalues=lam[order],
        eigenvectors=vec[:, order],
        solve=np.linalg.inv(vec),
        order=order,
    )


def state_at(
    t: np.ndarray, signals: Mapping[str, np.ndarray], T: float
) -> tuple[float, np.ndarray]:
    """The state on the first grid point at or after ``T``: ``(t_k, state)`` (:data:`STATE`)."""
    k = int(np.searchsorted(t, T - 1e-9 * max(1.0, abs(T)), side="left"))
    if k >= t.size:
        raise ValueError(f"state_at: no grid point at or after T = {T:g}")
    return float(t[k]), np.array([float(signals[name][k]) for name in STATE])


def deviation(state: np.ndarray, equilibrium: Mapping[str, float]) -> np.ndarray:
    """A state's deviation from a static equilibrium (positions from ``equilibrium``, rates 0)."""
    eq = np.array([float(equilibrium[name]) for name in STATE[:5]] + [0.0] * 5)
    return np.asarray(state, dtype=float) - eq


def coefficients(basis: ModalBasis, dev: np.ndarray, t_state: float, T: float) -> np.ndarray:
    """Modal coefficients ``c_k`` of a deviation from equilibrium, referred back to time ``T``.

    ``dev`` (:func:`deviation`, from the run's own equilibrium at s_end) is measured at
    ``t_state >= T`` in the free vibration after the stop; each mode is propagated back by
    ``exp(-lambda_k (t_state - T))``.
    """
    c_all = basis.solve @ np.asarray(dev, dtype=float)
    c = c_all[basis.order]
    return c * np.exp(-basis.eigenvalues * (t_state - T))


def contributions(basis: ModalBasis, c: np.ndarray, names: Sequence[str]) -> dict[str, list[float]]:
    """Amplitude ``|2 c_k v_jk|`` that mode k adds to each signal j [signal units]."""
    out = {}
    for name in names:
        j = STATE.index(name)
        out[name] = [float(abs(2.0 * ck * basis.eigenvectors[j, k])) for k, ck in enumerate(c)]
    return out


def mode_amplitude(basis: ModalBasis, c: np.ndarray, k: int) -> float:
    """Size of mode k's vibration, ``|c_k|`` scaled by its eigenvector's largest position
    component (so that it reads as a length-like amplitude) [-]."""
    v = basis.eigenvectors[:5, k]
    return float(abs(c[k]) * np.max(np.abs(v)))


def shares(contrib: Mapping[str, Sequence[float]]) -> dict[str, list[float]]:
    """Each mode's fraction of each signal's summed modal amplitude [-] (rows sum to 1)."""
    out = {}
    for name, amps in contrib.items():
        total = math.fsum(amps)
        out[name] = [a / total if total > 0.0 else 0.0 for a in amps]
    return out


def dominant_modes(share: Mapping[str, Sequence[float]], n: int) -> list[int]:
    """The ``n`` modes (indices) with the largest summed share over the signals, largest first
    (ties by mode number)."""
    names = list(share)
    n_modes = len(share[names[0]]) if names else 0
    weight = [math.fsum(share[name][k] for name in names) for k in range(n_modes)]
    order = sorted(range(n_modes), key=lambda k: (-weight[k], k))
    return order[:n]
