"""Scenario files: parsing, validation with one-line errors, presets, round trips, pickling."""

from __future__ import annotations

import dataclasses
import math
import pickle
import subprocess
import sys

import pytest

from feeddrive_mj.inputs.presets import (
    PAPER_PRESETS,
    PRESETS,
    PROGRAM_PRESETS,
    paper_machine,
)
from feeddrive_mj.inputs.scenario import (
    MACHINE_FIELDS,
    OUTPUT_POINTS_PER_PERIOD,
    RK4_STEPS_PER_PERIOD,
    ScenarioError,
    loads_scenario,
)
from feeddrive_mj.runs.scenarios import preset

BASE = PRESETS["cycloidal-v0.01"].toml()


def edit(section: str, key: str, value: str | None) -> str:
    """The baseline scenario text with ``section.key`` set to ``value`` (None: removed).

    A key that the baseline lacks is added right under the section's header.
    """
    out, current, found = [], None, False
    for line in BASE.splitlines():
        stripped = line.strip()
        if stripped.startswith("["):
            current = stripped.split("]")[0].strip("[")
        if current == section and stripped.split("=")[0].strip() == key:
            found = True
            if value is not None:
                out.append(f"{key} = {value}")
            continue
        out.append(line)
    if not found and value is not None:
        i = next(i for i, line in enumerate(out) if line.startswith(f"[{section}]"))
        out.insert(i + 1, f"{key} = {value}")
    return "\n".join(out) + "\n"


def test_paper_machine_values() -> None:
    m = paper_machine()
    # docs/conventions.md: Section 3 values, k2 = 1 by the scaling, M = 12 I_M / l^2, mu = 0.1
    assert (m.m, m.k2, m.L, m.k1, m.k3, m.I_M, m.I_B, m.g) == (1, 1, 1, 5, 5, 2e-4, 0.1, 1e-6)
    assert m.M == pytest.approx(12 * m.I_M / m.l**2, rel=1e-12)
    assert m.mu == 0.1 and m.l == pytest.approx(0.2)


@pytest.mark.parametrize("name", list(PRESETS))
def test_presets_round_trip_and_pickle(name: str) -> None:
    sc = preset(name)
    # the file records a resolved mode by its frequency and damping ratio (the mode number as
    # a comment): it reads back as the same scenario but for that record
    unnumbered = tuple(dataclasses.replace(s, mode=None) for s in sc.motion.shapers)
    again = loads_scenario(sc.to_toml(), name=name)
    assert again == dataclasses.replace(
        sc, motion=dataclasses.replace(sc.motion, shapers=unnumbered)
    )
    assert pickle.loads(pickle.dumps(sc)) == sc
    if name in PAPER_PRESETS + PROGRAM_PRESETS:  # the rule of docs/conventions.md
        # a shaper given by mode: its frequency, hence T, from the modes when it loaded
        assert sc.simulation.t_end >= sc.motion.T + 40, "observe at least 40 after the stop"


def test_si_preset_is_si_and_not_a_paper_scenario() -> None:
    from feeddrive_mj.analysis.modes import is_si

    assert "si-high-speed-axis" in PRESETS and "si-high-speed-axis" not in PAPER_PRESETS
    sc = preset("si-high-speed-axis")
    assert is_si(sc.units) and not is_si(preset(PAPER_PRESETS[0]).units)
    # ten periods of the slowest mode (the bed's sway, sqrt(k3 / m) = 35.6 Hz) after the stop
    f_sway = (sc.machine.k3 / sc.machine.m) ** 0.5 / (2 * 3.141592653589793)
    assert sc.simulation.t_end - sc.motion.T >= 10 / f_sway


def test_speed_presets_share_the_travel() -> None:
    for name, vmax, T in (
        ("cycloidal-v0.01", 0.01, 80),
        ("cycloidal-v0.02", 0.02, 40),
        ("cycloidal-v0.04", 0.04, 20),
    ):
        p = preset(name).program()
        assert p.v_max == pytest.approx(vmax, rel=1e-12) and p.duration == T


def test_v_max_gives_the_duration() -> None:
    text = BASE.replace("duration = 80.0", "v_max = 0.02")
    assert loads_scenario(text).motion.T == pytest.approx(40.0, rel=1e-12)


def test_time_grid_is_built_by_multiplication() -> None:
    sc = preset("cycloidal-v0.01")
    t = sc.times()
    dt = sc.output_step()
    assert t[0] == 0.0 and t[-1] == pytest.approx(sc.simulation.t_end, abs=1e-12)
    assert all(t[k] == k * dt for k in (1, 7, 1234, len(t) - 1))
    assert sc.output_step() == pytest.approx(sc.timestep() * sc.substeps(), rel=1e-15)


def test_default_steps_resolve_the_fastest_uncoupled_period() -> None:
    sc = preset("cycloidal-v0.01")
    w = sc.machine.natural_frequency_bound()
    # the table's heave-pitch trace bound: 2 k1/M + k1 (a^2 + b^2)/I_M = 166.7 + 500
    assert w == pytest.approx(math.sqrt(2 * 5 / 0.06 + 5 * 0.02 / 2e-4), rel=1e-12)
    assert sc.fastest_period / sc.timestep() >= RK4_STEPS_PER_PERIOD
    assert sc.fastest_period / sc.output_step() >= OUTPUT_POINTS_PER_PERIOD


# ------------------------------------------------------------------------------ bad input
BAD = [
    (edit("machine", "M", "-0.06"), "machine.M: must be a finite number > 0"),
    (edit("machine", "I_M", "0.0"), "machine.I_M: must be a finite number > 0"),
    (edit("machine", "k1", "nan"), "machine.k1: must be a finite number > 0"),
    (edit("machine", "L", "inf"), "machine.L: must be a finite number > 0"),
    (edit("machine", "c2", "-1e-3"), "machine.c2: must be a finite number >= 0"),
    (edit("machine", "mu", "-0.1"), "machine.mu: must be a finite number >= 0"),
    (edit("machine", "H", '"high"'), "machine.H: must be a finite number"),
    (edit("machine", "H_P", "-0.02"), "machine.H_P: must be a finite number >= 0"),
    (edit("machine", "c", "0.25"), "machine.c: the cutting point must lie on the table"),
    (edit("machine", "k2", None), "machine.k2: missing key"),
    (edit("machine", "zeta", "1.0"), "machine.zeta: unknown key"),
    (edit("machine", "a", "0.95"), "table length l = a + b"),
    (edit("motion", "s_end", "0.85"), "motion.s_end: the table must stay on the base"),
    (edit("motion", "s_start", "-0.1"), "motion.s_start: the table must stay on the base"),
    (edit("motion", "profile", '"trapezoid"'), "motion.profile: must be one of"),
    (edit("motion", "v_max", "0.01"), "exactly one of motion.duration and motion.v_max"),
    (edit("motion", "duration", None), "exactly one of motion.duration and motion.v_max"),
    (edit("motion", "peak_fraction", "0.3"), "motion.peak_fraction: not a key of profile"),
    (edit("motion", "s_end", "0.4"), "motion.s_end: must differ"),
    (edit("simulation", "t_end", "50.0"), "simulation.t_end: must exceed the travel time"),
    (edit("simulation", "t_end", None), "simulation.t_end: missing key"),
    (edit("simulation", "timestep", "0.001"), "simulation.timestep: give simulation.output_step"),
    (edit("cutting", "f_cz", "1.0"), "cutting.f_cz: unknown key"),
    (BASE + "\n[extra]\nx = 1\n", "extra: unknown section"),
    ("[machine\n", "not valid TOML"),
]


@pytest.mark.parametrize("text, message", BAD, ids=[m for _, m in BAD])
def test_bad_input_is_one_line_naming_the_key(text: str, message: str) -> None:
    with pytest.raises(ScenarioError) as info:
        loads_scenario(text)
    msg = str(info.value)
    assert message in msg, msg
    assert "\n" not in msg, f"error must be one line: {msg!r}"


def test_asymmetric_requires_peak_fraction() -> None:
    text = BASE.replace('profile = "cycloidal"', 'profile = "asymmetric-cycloidal"')
    with pytest.raises(ScenarioError, match="motion.peak_fraction: required"):
        loads_scenario(text)


def test_every_machine_key_is_documented_and_required() -> None:
    for key in MACHINE_FIELDS:
        with pytest.raises(ScenarioError, match=f"machine.{key}: missing key"):
            loads_scenario(edit("machine", key, None))


def test_replace_validates() -> None:
    sc = preset("cycloidal-v0.01")
    assert sc.replace(machine={"M": 0.12}).machine.M == 0.12
    with pytest.raises(ScenarioError, match="machine.M"):
        sc.replace(machine={"M": -1.0})


def test_inputs_import_no_mujoco() -> None:
    code = (
        "import sys, feeddrive_mj, feeddrive_mj.inputs.scenario, feeddrive_mj.inputs.presets;"
        "feeddrive_mj.preset('cycloidal-v0.01');"
        "assert 'mujoco' not in sys.modules, 'inputs imported mujoco'"
    )
    subprocess.run([sys.executable, "-c", code], check=True)
