"""Property-based tests (hypothesis): every scenario written reads back equal, and any input to
the parser gives a valid Scenario or a one-line ScenarioError naming the key, never another
exception (docs/reliability.md).

The examples are bounded (``max_examples``) and run without deadlines, so the file takes a few
seconds; hypothesis runs derandomized (tests/conftest.py), so every run tries the same
examples.
"""

from __future__ import annotations

import copy
import functools
import math
import tomllib
from typing import Any

import numpy as np
from hypothesis import HealthCheck, given, reject, settings
from hypothesis import strategies as st

from feeddrive_mj.checks import ScenarioError
from feeddrive_mj.inputs import toml_text
from feeddrive_mj.inputs.presets import PRESETS
from feeddrive_mj.inputs.scenario import Scenario, loads_scenario, scenario_from_dict
from feeddrive_mj.inputs.validate import SECTIONS
from feeddrive_mj.runs import budget
from feeddrive_mj.runs.scenarios import preset

SETTINGS = settings(
    max_examples=150, deadline=None, suppress_health_check=[HealthCheck.filter_too_much]
)
ENGINES = ["mujoco", "reference:corrected", "reference:as-printed"]

#: Any text a label may hold: control characters, quotes, backslashes, any plane (hypothesis'
#: text() has no lone surrogates, which a UTF-8 file cannot hold and the checks refuse).
labels = st.text(min_size=1, max_size=30).filter(lambda s: s.strip())


@functools.cache
def _preset_dict(name: str) -> dict[str, Any]:
    """A preset as a dict, built once (examples edit a deep copy)."""
    return preset(name).to_dict()


def preset_dict(name: str) -> dict[str, Any]:
    return copy.deepcopy(_preset_dict(name))


@st.composite
def scenarios(draw: st.DrawFn) -> Scenario:
    """Valid scenarios around the paper's machine, with any labels and odd floats."""
    d = preset_dict(draw(st.sampled_from(list(PRESETS))))
    m = d["machine"]
    for key in ("m", "M", "I_B", "I_M", "k1", "k2", "k3"):
        m[key] *= draw(st.floats(0.5, 2.0))
    for key in ("H", "H_P", "H_W", "c1", "c2", "c3", "mu"):
        m[key] = draw(st.sampled_from([0.0, m[key], m[key] * draw(st.floats(0.1, 10.0))]))
    m["L"] = draw(st.floats(0.5, 2.0))
    m["a"], m["b"] = (m["L"] * draw(st.floats(0.01, 0.3)) for _ in range(2))
    m["c"] = (m["a"] + m["b"]) * draw(st.floats(0.0, 1.0))
    room = m["L"] - m["a"] - m["b"]
    s0, s1 = (room * draw(st.floats(0.0, 1.0)) for _ in range(2))
    profile = draw(st.sampled_from(["cycloidal", "constant-acceleration", "asymmetric-cycloidal"]))
    motion: dict[str, Any] = {"profile": profile, "s_start": s0, "s_end": s1}
    if draw(st.booleans()):
        motion["duration"] = draw(st.floats(5.0, 200.0))
    else:
        motion["v_max"] = draw(st.floats(1e-4, 0.05))
    if profile == "asymmetric-cycloidal":
        motion["peak_fraction"] = draw(st.floats(0.05, 0.95))
    d["motion"] = motion
    d["cutting"] = {"f_cx": draw(st.floats(-1e-3, 1e-3)), "f_cy": draw(st.floats(-1e-3, 1e-3))}
    d["simulation"] = {"t_end": 1.0}  # set once T is known
    d["units"] = {k: draw(labels) for k in draw(st.sets(st.sampled_from(["length", "time"])))}
    d["name"] = draw(labels)
    try:
        T = scenario_from_dict({**d, "simulation": {"t_end": 1e6}}).motion.T
        d["simulation"] = {"t_end": T * draw(st.floats(1.01, 3.0))}
        if draw(st.booleans()):
            d["simulation"]["rtol"] = draw(st.floats(1e-12, 1e-6))
        return scenario_from_dict(d)
    except ScenarioError:  # e.g. no travel, or loads beyond the model
        reject()


@SETTINGS
@given(scenarios())
def test_every_scenario_written_reads_back_equal(sc: Scenario) -> None:
    text = sc.to_toml()
    tomllib.loads(text)  # valid TOML, whatever the labels hold
    assert loads_scenario(text, name="x") == sc
    est = budget.estimate(sc, ENGINES)  # derived quantities exist for every valid scenario
    assert est.samples == sc.n_output() and math.isfinite(est.memory)
    assert sc.output_step() == sc.timestep() * sc.substeps()


@SETTINGS
@given(st.text(max_size=200))
def test_any_string_value_round_trips_through_toml(value: str) -> None:
    assert tomllib.loads(f"x = {toml_text.value(value)}\n")["x"] == value


# ------------------------------------------------------------------ arbitrary input
scalars = (
    st.none()
    | st.booleans()
    | st.integers()
    | st.integers(min_value=10**300)
    | st.floats()
    | st.floats(width=32).map(np.float32)
    | st.integers(-(2**31), 2**31 - 1).map(np.int64)
    | st.text(max_size=8)
    | st.datetimes()
)
values = st.recursive(
    scalars,
    lambda inner: (
        st.lists(inner, max_size=3) | st.dictionaries(st.text(max_size=6), inner, max_size=3)
    ),
    max_leaves=6,
)
KEYS = {
    "machine": list(preset_dict("cycloidal-v0.01")["machine"]),
    "motion": ["profile", "s_start", "s_end", "duration", "v_max", "peak_fraction"],
    "cutting": ["f_cx", "f_cy"],
    "simulation": ["t_end", "output_step", "timestep", "rtol"],
    "units": ["length", "time", "force", "mass"],
}


@st.composite
def mutated(draw: st.DrawFn) -> dict[str, Any]:
    """A preset's dict with a few keys set to anything, removed, or added, or sections replaced."""
    d = preset_dict(draw(st.sampled_from(list(PRESETS))))
    for _ in range(draw(st.integers(1, 3))):
        section = draw(st.sampled_from([*KEYS, "name", "extra"]))
        kind = draw(st.sampled_from(["set", "drop", "add", "replace"]))
        if section in ("name", "extra") or kind == "replace":
            d[section] = draw(values)
        elif not isinstance(d.get(section), dict):
            continue
        elif kind == "drop":
            d[section].pop(draw(st.sampled_from(KEYS[section])), None)
        else:
            key = (
                draw(st.sampled_from(KEYS[section])) if kind == "set" else draw(st.text(max_size=6))
            )
            d[section][key] = draw(values)
    return d


def assert_names_the_key(msg: str, data: Any) -> None:
    """One line whose subject (before the first ': ') is a section, a key or the source."""
    assert "\n" not in msg, repr(msg)
    subject = msg.split(": ", 1)[0]
    known = ("<string>", "scenario", "name", "budget", *SECTIONS, *(f"[{s}]" for s in SECTIONS))
    unknown = set(data) if isinstance(data, dict) else set()
    assert subject.startswith(known) or any(repr(k) == subject or k == subject for k in unknown), (
        msg
    )


@SETTINGS
@given(mutated())
def test_any_data_gives_a_scenario_or_a_one_line_error(data: dict[str, Any]) -> None:
    try:
        sc = scenario_from_dict(data)
    except ScenarioError as exc:
        assert_names_the_key(str(exc), data)
        return
    assert loads_scenario(sc.to_toml(), name=sc.name) == sc
    budget.estimate(sc, ENGINES)


LITERALS = st.sampled_from(
    ["nan", "inf", "-inf", "-0.0", "0", "1e400", "1e-400", "9" * 40, "0x1F", '"x"', "'a\\b'",
     '"\\u0000"', "true", "[1, 2]", "{a = 1}", "1979-05-27", "07:32:00", "[[1], ['a']]", ""]
)  # fmt: skip


@st.composite
def edited_text(draw: st.DrawFn) -> str:
    """A preset's file with a few lines' values replaced by odd TOML literals or any text."""
    lines = PRESETS[draw(st.sampled_from(list(PRESETS)))].toml().splitlines()
    for _ in range(draw(st.integers(1, 3))):
        i = draw(st.integers(0, len(lines) - 1))
        key = lines[i].split("=")[0].strip() if "=" in lines[i] else draw(st.text(max_size=5))
        tail = draw(LITERALS | st.text(max_size=12))
        lines[i] = f"{key} = {tail}" if draw(st.integers(0, 3)) else draw(st.text(max_size=20))
    return "\n".join(lines)


@SETTINGS
@given(edited_text() | st.text(max_size=300))
def test_any_text_gives_a_scenario_or_a_one_line_error(text: str) -> None:
    try:
        loads_scenario(text)
    except ScenarioError as exc:
        try:
            data = tomllib.loads(text.removeprefix("\ufeff"))
        except tomllib.TOMLDecodeError:
            data = None
        assert_names_the_key(str(exc), data)
