"""A servo drive's closed loop checked before a run: stable at both ends of the travel.

The corrected reference's closed loop (:class:`feeddrive_reference.ServoModel`) linearised
about its rest at ``r = s_start`` and at ``r = s_end``; a pole right of the imaginary axis
(:func:`feeddrive_reference.servo.unstable_pole`) refuses the run with one line naming the
``drive.*`` gain whose change moves that pole furthest right (the largest
``d Re(pole) / d ln(gain)`` over :data:`~feeddrive_reference.servo.GAIN_KEYS`) and the pole.
docs/drive.md, "Stability".
"""

from __future__ import annotations

import dataclasses

import numpy as np

from feeddrive_mj.checks import ScenarioError
from feeddrive_mj.inputs.scenario import Scenario

#: Relative change of a gain for the sensitivity of the rightmost pole [-].
GAIN_STEP = 1e-3


def _rightmost(scenario: Scenario, r: float) -> complex:
    from feeddrive_reference.servo import ServoModel

    poles = ServoModel(scenario).poles(r)
    return complex(poles[int(np.argmax(poles.real))])


def culprit(scenario: Scenario, r: float) -> tuple[str, float]:
    """The ``drive.*`` key whose relative increase moves the rightmost pole right fastest, and
    that rate ``d Re(pole) / d ln(key)`` [1/time]; if every increase moves it left, the key
    that moves it left fastest (a negative rate: raising it stabilizes)."""
    from feeddrive_reference.servo import GAIN_KEYS

    base = _rightmost(scenario, r).real
    drive = scenario.drive
    assert drive is not None
    rates: dict[str, float] = {}
    for key in GAIN_KEYS:
        value = getattr(drive, key)
        if value is None or value == 0.0:
            continue
        changed = dataclasses.replace(
            scenario, drive=dataclasses.replace(drive, **{key: value * (1.0 + GAIN_STEP)})
        )
        rates[f"drive.{key}"] = (_rightmost(changed, r).real - base) / GAIN_STEP
    worst = max(rates, key=lambda k: rates[k])
    if rates[worst] > 0.0:
        return worst, rates[worst]
    best = min(rates, key=lambda k: rates[k])
    return best, rates[best]


def check_stability(scenario: Scenario) -> None:
    """Refuse a servo scenario whose closed loop is unstable at s_start or s_end (one line).

    A scenario without ``[drive]`` passes unchecked.
    """
    if scenario.drive is None:
        return
    from feeddrive_reference.servo import ServoModel

    model = ServoModel(scenario)
    for r in (scenario.motion.s_start, scenario.motion.s_end):
        check_poles(scenario, r, model.poles(r))


def check_poles(scenario: Scenario, r: float, poles: np.ndarray) -> None:
    """Refuse (one line naming the culprit gain, :func:`culprit`) a closed loop at rest on
    ``r`` whose ``poles`` [1/time] have one right of the imaginary axis
    (:func:`feeddrive_reference.servo.unstable_pole`): a modes map checks each engine's poles
    at every position with it."""
    from feeddrive_reference.servo import unstable_pole

    pole = unstable_pole(np.asarray(poles))
    if pole is None:
        return
    key, rate = culprit(scenario, r)
    way = "lower" if rate > 0 else "raise"
    raise ScenarioError(
        f"{key}: the closed loop is unstable at s = {r:g}: pole {pole.real:.4g} "
        f"{'+' if pole.imag >= 0 else '-'} {abs(pole.imag):.4g}j [1/time] has a positive "
        f"real part; {way} {key} (or see docs/drive.md, Stability)"
    )
