"""Acceptance: MuJoCo against the corrected reference, on the paper presets and on scenarios
unlike the paper's (reverse travel, another machine in SI units, a cutting force, an off-centre
start with a != b).

Thresholds (docs/metrics.md, "Thresholds"). The corrected reference is exact planar rigid-body
mechanics, as the MuJoCo model is (docs/derivation.md), so what separates the engines is numerical:
MuJoCo's RK4 step error and the reference's DOP853 tolerance. At the defaults both are below 1e-6
NRMSE on every contract signal, N and the rates included (the largest: N on off-centre-a-ne-b,
3.9e-7, MuJoCo's step error: it falls 16x when the step is halved; the reference's own error is
<= 1.5e-7, docs/convergence-reference.md). So every signal must agree to 1e-6, and the h1 peak
to 1e-4 (a peak is one sample: its error is not averaged).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from feeddrive_mj import engines
from feeddrive_mj.analysis.metrics import agreement, tracking_error
from feeddrive_mj.contract import SIGNALS
from feeddrive_mj.inputs.presets import PRESETS, PROGRAM_PRESETS, SERVO_PRESETS
from feeddrive_mj.inputs.scenario import Scenario, loads_scenario
from feeddrive_mj.runs.runner import run_many
from feeddrive_mj.runs.scenarios import preset, scenario_from_dict

#: docs/metrics.md: NRMSE of every contract signal. The measured worst is 3.9e-7 (N,
#: off-centre-a-ne-b: MuJoCo's own RK4 step error, order 4), so 1e-6 leaves a factor 2.5.
NRMSE_TOL = 1e-6
PEAK_H1_TOL = 1e-4  # docs/metrics.md: relative peak error of h1
TRACK_TOL = 1e-10  # docs/metrics.md: |s - s_program| <= 1e-10 L
EQ_TOL = 1e-4  # static equilibria, relative to the static sag (see test_equilibria_agree)
COMPARED = tuple(SIGNALS)  # every contract signal: s, v, a, states, f_P, N, the five rates

# A machine-tool axis in SI units (kg, m, s, N): a 120 kg table on a 600 kg, 1.2 m bed.
SI_MACHINE = """
name = "si-machine"
[machine]
m = 600.0          # kg
M = 120.0          # kg
L = 1.2            # m
a = 0.2            # m
b = 0.2            # m
c = 0.3            # m
H = 0.08           # m
H_P = 0.1          # m
H_W = 0.05         # m
I_B = 80.0         # kg m^2 (600 kg over 1.2 m: m L^2 / 12 = 72, plus the bed's depth)
I_M = 6.4          # kg m^2 (120 kg slab 0.4 m long: M l^2 / 12 = 1.6, with a deep saddle)
k1 = 4.0e7         # N/m per guideway interface
k2 = 5.0e7         # N/m per foundation support
k3 = 8.0e7         # N/m horizontal foundation
c1 = 2.0e4         # N s/m
c2 = 4.0e4         # N s/m
c3 = 4.0e4         # N s/m
mu = 0.05
g = 9.81           # m/s^2
[motion]
profile = "constant-acceleration"
s_start = 0.1
s_end = 0.7
v_max = 1.0        # m/s (60 m/min): T = 1.2 s
[simulation]
t_end = 1.6
[units]
length = "m"
time = "s"
force = "N"
mass = "kg"
"""


def _unlike(
    name: str,
    motion: dict[str, object],
    t_end: float,
    cutting: dict[str, float] | None = None,
    machine: dict[str, float] | None = None,
) -> Scenario:
    """The paper's machine (cycloidal-v0.01) with its own move, observation window, cutting
    force and machine edits: every section built from data, so a key that the preset stops
    having fails here instead of leaving the scenario as it was."""
    d = preset("cycloidal-v0.01").to_dict()
    unknown = set(machine or {}) - set(d["machine"])
    assert not unknown, f"not machine keys: {unknown}"
    d.update(name=name, motion=motion, cutting=cutting or {})
    d["machine"] = {**d["machine"], **(machine or {})}
    d["simulation"] = {**d["simulation"], "t_end": t_end}
    return scenario_from_dict(d)


UNLIKE = {
    "reverse": _unlike(
        "reverse", {"profile": "cycloidal", "s_start": 0.7, "s_end": 0.2, "duration": 30.0}, 70.0
    ),
    "cutting": _unlike(
        "cutting",
        {"profile": "cycloidal", "s_start": 0.4, "s_end": 0.8, "duration": 40.0},
        70.0,
        cutting={"f_cx": 3e-6, "f_cy": 2e-6},
    ),
    "off-centre-a-ne-b": _unlike(
        "off-centre-a-ne-b",
        {
            "profile": "asymmetric-cycloidal",
            "s_start": 0.1,
            "s_end": 0.55,
            "duration": 30.0,
            "peak_fraction": 0.4,
        },
        60.0,
        machine={"a": 0.06, "b": 0.14, "I_M": 0.00025},
    ),
    "si-machine": loads_scenario(SI_MACHINE, name="si-machine"),
}

# Every preset but the programs beyond the paper (tests/test_program_agreement.py, at 1e-6).
# the servo presets are checked by tests/test_servo.py (their tracking error is the physics)
SCENARIOS = {
    **{n: preset(n) for n in PRESETS if n not in (*PROGRAM_PRESETS, *SERVO_PRESETS)},
    **UNLIKE,
}
#: The third engine when its extra is installed (CI installs it): Pinocchio's reading of the MJCF
#: file, held to the same thresholds against the corrected reference and against MuJoCo.
THIRD = [e for e in engines.installed() if e == "pinocchio"]
THREE_WAY = [(e, against) for e in THIRD for against in ("reference:corrected", "mujoco")]
#: The default tier's scenarios: a paper preset and the scenario of the worst measured NRMSE
#: (N on off-centre-a-ne-b), the two shortest runs of their kind; the slow tier runs the rest.
FAST = ("cycloidal-v0.04", "off-centre-a-ne-b")
NAMES = [n if n in FAST else pytest.param(n, marks=pytest.mark.slow) for n in SCENARIOS]


def _run(names) -> dict:
    runs = run_many([SCENARIOS[n] for n in names], ["mujoco", "reference:corrected"], workers=2)
    return dict(zip(names, runs, strict=True))


@pytest.fixture(scope="module")
def fast_results():
    """The default tier's scenarios on MuJoCo and the corrected reference."""
    return _run(FAST)


@pytest.fixture(scope="module")
def slow_results():
    """Every other scenario on MuJoCo and the corrected reference, over two processes."""
    return _run([n for n in SCENARIOS if n not in FAST])


@pytest.fixture(scope="module")
def third_results():
    """Every scenario on the third engine, over two processes."""
    runs = run_many(SCENARIOS.values(), THIRD, workers=2)
    return {name: run.responses for name, run in zip(SCENARIOS, runs, strict=True)}


@pytest.fixture
def res(request, name: str):
    """The run of the test's scenario, from the fixture of its tier."""
    return request.getfixturevalue("fast_results" if name in FAST else "slow_results")[name]


def test_unlike_scenarios_are_unlike_the_paper() -> None:
    assert UNLIKE["reverse"].program().direction == -1
    assert UNLIKE["cutting"].cutting.f_cx > 0 and UNLIKE["cutting"].cutting.f_cy > 0
    m = UNLIKE["off-centre-a-ne-b"].machine
    assert m.a != m.b and UNLIKE["off-centre-a-ne-b"].motion.s_start != 0.4
    assert UNLIKE["si-machine"].machine.k1 > 1e6


@pytest.mark.parametrize("name", NAMES)
def test_history_agreement(res, name: str) -> None:
    agree = agreement(res.mujoco, res.reference, res.scenario)
    for sig in COMPARED:
        err = agree[sig]["nrmse"]
        assert err is not None, f"{name}: reference {sig} does not move"
        assert err <= NRMSE_TOL, f"{name}: NRMSE of {sig} is {err:.2e} > {NRMSE_TOL:g}"


@pytest.mark.parametrize("name", NAMES)
def test_peak_h1_agreement(res, name: str) -> None:
    agree = agreement(res.mujoco, res.reference, res.scenario)
    for window, err in agree["h1"]["peak_error"].items():
        assert err <= PEAK_H1_TOL, f"{name}: peak h1 ({window}) differs by {err:.2e}"


@pytest.mark.parametrize("name", NAMES)
def test_tracking(res, name: str) -> None:
    err = tracking_error(res.mujoco, res.scenario)["max_over_L"]
    assert err <= TRACK_TOL, f"{name}: |s - s_program| = {err:.2e} L > {TRACK_TOL:g} L"


@pytest.mark.parametrize("name", NAMES)
def test_equilibria_agree(res, name: str) -> None:
    """Both engines start from (and end at) the same static equilibrium."""
    scale = max(abs(v) for k, v in res.reference.equilibrium_start.items() if k in ("h1", "h3"))
    for key in ("h1", "h3", "h5"):
        for which in ("equilibrium_start", "equilibrium_end"):
            mj = getattr(res.mujoco, which)[key]
            ref = getattr(res.reference, which)[key]
            # same statics, up to the terms second order in the deflections that the corrected
            # reference may drop (relative size ~ deflection / L, below 1e-4 in every scenario
            # here): the same bound as the histories
            assert abs(mj - ref) <= EQ_TOL * scale, f"{name} {which} {key}: {mj} vs {ref}"


@pytest.mark.parametrize("name", NAMES)
def test_signals_are_finite_and_on_one_grid(res, name: str) -> None:
    assert np.array_equal(res.mujoco.time, res.reference.time), name
    assert np.array_equal(res.mujoco.time, res.scenario.times()), name
    for sig, x in res.mujoco.signals.items():
        assert np.all(np.isfinite(x)), f"{name}: MuJoCo {sig} not finite"
    assert math.isclose(res.mujoco.time[-1], res.scenario.simulation.t_end, rel_tol=1e-12)


# The first of these sets up the Pinocchio runs (about a minute of CPU time over two workers on
# an idle machine; 312 s of wall time on the 2-core machine shared by seven jobs, past the
# suite's 300 s): 900 s keeps the guard against a hung run.
@pytest.mark.timeout(900)
@pytest.mark.parametrize("pair", THREE_WAY, ids="{0[0]} vs {0[1]}".format)
@pytest.mark.parametrize("name", list(SCENARIOS))
@pytest.mark.slow
def test_three_way_agreement(third_results, res, name: str, pair: tuple[str, str]) -> None:
    """Pinocchio against the corrected reference and against MuJoCo: every contract signal to
    NRMSE_TOL, the h1 peaks to PEAK_H1_TOL, its own tracking to TRACK_TOL and its equilibria to
    EQ_TOL, as MuJoCo against the reference (measured: <= 3.9e-7, N against MuJoCo on
    off-centre-a-ne-b, MuJoCo's step error)."""
    sc = res.scenario
    responses = {**res.responses, **third_results[name]}
    engine, against = pair
    resp, other = responses[engine], responses[against]
    agree = agreement(resp, other, sc)
    for sig in COMPARED:
        err = agree[sig]["nrmse"]
        assert err is not None and err <= NRMSE_TOL, f"{name}: {sig} {err}"
    for window, err in agree["h1"]["peak_error"].items():
        assert err <= PEAK_H1_TOL, f"{name}: peak h1 ({window}) differs by {err:.2e}"
    track = tracking_error(resp, sc)["max_over_L"]
    assert track <= TRACK_TOL, f"{name}: |s - s_program| = {track:.2e} L"
    scale = max(abs(v) for k, v in other.equilibrium_start.items() if k in ("h1", "h3"))
    for which in ("equilibrium_start", "equilibrium_end"):
        for key in ("h1", "h3", "h5"):
            a, b = getattr(resp, which)[key], getattr(other, which)[key]
            assert abs(a - b) <= EQ_TOL * scale, f"{name} {which} {key}: {a} vs {b}"
