"""Modes of a servo scenario (docs/modes.md, "A servo drive"): the closed loop's poles.

The modal provider that resolves a shaper's ``mode = N``, each engine's closed-loop
linearization, the labels, the receptances, the closed-form and free-response checks.
"""

from __future__ import annotations

import dataclasses

import pytest
from feeddrive_reference import linear_modes
from feeddrive_reference.servo_linear import closed_loop_modes

from feeddrive_mj.checks import ScenarioError
from feeddrive_mj.runs.scenarios import loads_scenario, preset


def _shaped_servo(mode: int) -> str:
    text = preset("servo-v0.01").to_toml()
    shaper = f'[motion.shaper]\ntype = "ZV"\nmode = {mode}\n\n[cutting]'
    return text.replace("[cutting]", shaper)


# ------------------------------------------------------------------------- the modal provider
def test_a_servo_shaper_tunes_to_the_closed_loop_mode() -> None:
    """servo-v0.01 with a ZV shaper on mode 5 gets the closed loop's fifth oscillatory pole at
    s_end (the table's pitch with the drive: 21.16 rad/time), not the ideal drive's held
    table's (21.74): the screw-nut spring lowers it by 2.7 %, far beyond any rounding."""
    sc = loads_scenario(_shaped_servo(5))
    (spec,) = sc.motion.shapers
    unshaped = dataclasses.replace(sc, motion=dataclasses.replace(sc.motion, shapers=()))
    closed = closed_loop_modes(unshaped, 0.8)
    assert (spec.frequency, spec.damping_ratio) == (
        closed[4]["frequency"],
        closed[4]["damping_ratio"],
    )
    assert spec.frequency == pytest.approx(21.161, rel=1e-4)
    open_loop = linear_modes(unshaped, 0.8, variant="corrected")[4]["frequency"]
    assert abs(spec.frequency / open_loop - 1.0) > 0.02
    # the drive's axial mode is the closed loop's sixth: the ideal drive has five
    axial = loads_scenario(_shaped_servo(6)).motion.shapers[0]
    assert axial.frequency == pytest.approx(38.309, rel=1e-4)
    with pytest.raises(ScenarioError, match=r"^motion\.shaper\.mode: the machine has 6 ") as err:
        loads_scenario(_shaped_servo(7))
    assert "\n" not in str(err.value)
