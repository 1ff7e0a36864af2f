"""Checks of a finished run: a result that breaks a stated bound is an error, never a success.

After every run (docs/reliability.md, "After a run"):

- every signal of every engine is finite;
- no deflection (h1, h3, h5, and L times theta_M, theta_B) exceeds ``DEFLECTION_BOUND * L``:
  beyond it the run has left what the model describes (it diverged);
- each simulator (MuJoCo) followed its program: ``max |s - s_program| <= TRACKING_BOUND * D``,
  D the travel (the ideal drive; with a servo drive the following error is the physics, and
  the check is that it stays below ``DEFLECTION_BOUND * L``: beyond that the loop diverged);
- each simulator and the judging reference (the corrected one) agree: the NRMSE of the five
  deflections taken together (:func:`deflection_nrmse`) is at most ``AGREEMENT_BOUND``.

A failure raises :class:`RunCheckError` naming the key responsible: ``simulation.timestep``
when the user set the step, else the motion key that sets the program's time scale.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from feeddrive_mj import engines as engine_registry
from feeddrive_mj.analysis.metrics import tracking_error
from feeddrive_mj.contract import COORDINATES, SIGNALS
from feeddrive_mj.inputs.scenario import Scenario
from feeddrive_mj.inputs.timescales import DEFLECTION_BOUND
from feeddrive_mj.results import Response

if TYPE_CHECKING:
    from feeddrive_mj.runs.result import RunResult

#: Largest tracking error of MuJoCo's table as a fraction of the travel,
#: ``max |s - s_program| / D`` (the paper's presets: up to 7e-14; a program resolved by
#: PROGRAM_MIN_STEPS steps per time scale: up to 4.2e-6; by 6 steps: 4.3e-4;
#: docs/reliability.md). An error of 1e-5 of the travel moves the moment arms by that much: the
#: deflections, which the agreement check judges, change far less than AGREEMENT_BOUND.
TRACKING_BOUND = 1e-5
#: Largest NRMSE of the deflections, MuJoCo against the corrected reference: the agreement
#: threshold of docs/convergence.md (the paper's presets: 5e-9 to 3e-8).
AGREEMENT_BOUND = 1e-4
#: The deflections (the contract's coordinates), and whether each is an angle (compared as L
#: times the angle).
DEFLECTIONS = {k: SIGNALS[k][1] == "rad" for k in COORDINATES}


class RunCheckError(RuntimeError):
    """A finished run broke a stated bound (one line naming the key responsible)."""


def responsible_key(scenario: Scenario) -> str:
    """The key a failed check names: the user's time step, or the program's scale key."""
    if scenario.simulation.timestep is not None:
        return "simulation.timestep"
    return scenario.program_scales().key


def deflections(resp: Response, L: float) -> np.ndarray:
    """The five deflections as lengths, one row each (angles times L)."""
    return np.stack([resp.signals[k] * (L if angle else 1.0) for k, angle in DEFLECTIONS.items()])


def deflection_nrmse(x: Response, ref: Response, L: float) -> float | None:
    """``RMS(x - ref) / RMS(ref - ref(0))`` over the five deflections together; None if the
    reference does not move. A signal that hardly moves cannot dominate it (unlike the
    per-signal NRMSE)."""
    qx, qr = deflections(x, L), deflections(ref, L)
    denom = math.sqrt(float(np.mean((qr - qr[:, :1]) ** 2)))
    if denom == 0.0:
        return None
    return math.sqrt(float(np.mean((qx - qr) ** 2))) / denom


def check_result(result: RunResult) -> None:
    """Raise :class:`RunCheckError` if the run breaks a bound of the module docstring."""
    sc = result.scenario
    L = sc.machine.L
    key = responsible_key(sc)
    for name, resp in result.responses.items():
        for signal in resp.names:
            bad = ~np.isfinite(resp.signals[signal])
            if bad.any():
                t = float(resp.time[int(np.argmax(bad))])
                raise RunCheckError(f"{key}: {name}: {signal} is not finite from t = {t:.6g}")
        q = np.abs(deflections(resp, L))
        worst = float(np.max(q)) if q.size else 0.0
        if not worst <= DEFLECTION_BOUND * L:
            k, i = np.unravel_index(int(np.argmax(q)), q.shape)
            raise RunCheckError(
                f"{key}: {name} diverged: {list(DEFLECTIONS)[k]} reached {worst / L:.3g} L at "
                f"t = {float(resp.time[i]):.6g}, beyond {DEFLECTION_BOUND:g} L"
            )
    servo = sc.drive is not None
    if servo:
        _check_following_error(result, sc.time_scale()[1])
    top = engine_registry.judge(result.responses)
    for sim in engine_registry.simulators(result.responses):
        label = engine_registry.spec(sim).label
        travel = abs(sc.motion.s_end - sc.motion.s_start)
        err = tracking_error(result.responses[sim], sc)["max_abs"] / travel
        if not servo and not err <= TRACKING_BOUND:
            raise RunCheckError(
                f"{key}: the {label} table left its program: tracking error {err:.3g} of the "
                f"travel > {TRACKING_BOUND:g} (time step {sc.timestep():.3g}, the program's "
                f"shortest time scale {sc.program_scales().tau:.3g})"
            )
        ref = None if top is None else result.responses[top]
        nrmse = None if ref is None else deflection_nrmse(result.responses[sim], ref, L)
        if nrmse is not None and not nrmse <= AGREEMENT_BOUND:
            raise RunCheckError(
                f"{key}: {label} and the {engine_registry.spec(top).label} disagree: "
                f"deflection NRMSE {nrmse:.3g} > {AGREEMENT_BOUND:g} (time step "
                f"{sc.timestep():.3g})"
            )


def _check_following_error(result: RunResult, key: str) -> None:
    """A servo run's following error stays below ``DEFLECTION_BOUND * L``: beyond it the
    closed loop diverged (the table would have left the base)."""
    L = result.scenario.machine.L
    for name, resp in result.responses.items():
        e = np.abs(resp.signals["e"])
        i = int(np.argmax(e))
        if not e[i] <= DEFLECTION_BOUND * L:
            raise RunCheckError(
                f"{key}: {name} diverged: the following error reached {e[i] / L:.3g} L at "
                f"t = {float(resp.time[i]):.6g}, beyond {DEFLECTION_BOUND:g} L"
            )
