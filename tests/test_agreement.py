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

from feeddrive_mj.analysis.metrics import agreement, tracking_error
from feeddrive_mj.contract import SIGNALS
from feeddrive_mj.inputs.presets import PRESETS, PROGRAM_PRESETS, SERVO_PRESETS, preset
from feeddrive_mj.inputs.scenario import loads_scenario
from feeddrive_mj.runs.runner import run_many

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


def _paper(motion: str, extra: str = "", machine_edits: dict[str, str] | None = None) -> str:
    text = PRESETS["cycloidal-v0.01"].toml()
    head, rest = text.split("[motion]", 1)
    for key, value in (machine_edits or {}).items():
        lines = [ln for ln in head.splitlines() if not ln.startswith(f"{key} = ")]
        i = next(i for i, ln in enumerate(lines) if ln.startswith("[machine]"))
        lines.insert(i + 1, f"{key} = {value}")
        head = "\n".join(lines) + "\n"
    tail = rest.split("[cutting]", 1)[1].split("[simulation]", 1)[1]
    sim = tail.split("[units]", 1)
    return f"{head}[motion]\n{motion}\n{extra}\n[simulation]\n{sim[0].split(chr(10), 1)[1]}"


UNLIKE = {
    "reverse": loads_scenario(
        _paper('profile = "cycloidal"\ns_start = 0.7\ns_end = 0.2\nduration = 30.0\n').replace(
            "t_end = 120.0", "t_end = 70.0"
        ),
        name="reverse",
    ),
    "cutting": loads_scenario(
        _paper(
            'profile = "cycloidal"\ns_start = 0.4\ns_end = 0.8\nduration = 40.0\n',
            "[cutting]\nf_cx = 3e-6\nf_cy = 2e-6\n",
        ).replace("t_end = 120.0", "t_end = 70.0"),
        name="cutting",
    ),
    "off-centre-a-ne-b": loads_scenario(
        _paper(
            'profile = "asymmetric-cycloidal"\ns_start = 0.1\ns_end = 0.55\nduration = 30.0\n'
            "peak_fraction = 0.4\n",
            machine_edits={"a": "0.06", "b": "0.14", "I_M": "0.00025"},
        ).replace("t_end = 120.0", "t_end = 60.0"),
        name="off-centre-a-ne-b",
    ),
    "si-machine": loads_scenario(SI_MACHINE, name="si-machine"),
}

# Every preset but the programs beyond the paper (tests/test_program_agreement.py, at 1e-6).
# the servo presets are checked by tests/test_servo.py (their tracking error is the physics)
SCENARIOS = {
    **{n: preset(n) for n in PRESETS if n not in (*PROGRAM_PRESETS, *SERVO_PRESETS)},
    **UNLIKE,
}


@pytest.fixture(scope="module")
def results():
    """Every scenario on MuJoCo and the corrected reference, over two processes."""
    runs = run_many(SCENARIOS.values(), ["mujoco", "reference:corrected"], workers=2)
    return dict(zip(SCENARIOS, runs, strict=True))


def test_unlike_scenarios_are_unlike_the_paper() -> None:
    assert UNLIKE["reverse"].program().direction == -1
    assert UNLIKE["cutting"].cutting.f_cx > 0 and UNLIKE["cutting"].cutting.f_cy > 0
    m = UNLIKE["off-centre-a-ne-b"].machine
    assert m.a != m.b and UNLIKE["off-centre-a-ne-b"].motion.s_start != 0.4
    assert UNLIKE["si-machine"].machine.k1 > 1e6


@pytest.mark.parametrize("name", list(SCENARIOS))
@pytest.mark.slow
def test_history_agreement(results, name: str) -> None:
    res = results[name]
    agree = agreement(res.mujoco, res.reference, res.scenario)
    for sig in COMPARED:
        err = agree[sig]["nrmse"]
        assert err is not None, f"{name}: reference {sig} does not move"
        assert err <= NRMSE_TOL, f"{name}: NRMSE of {sig} is {err:.2e} > {NRMSE_TOL:g}"


@pytest.mark.parametrize("name", list(SCENARIOS))
@pytest.mark.slow
def test_peak_h1_agreement(results, name: str) -> None:
    res = results[name]
    agree = agreement(res.mujoco, res.reference, res.scenario)
    for window, err in agree["h1"]["peak_error"].items():
        assert err <= PEAK_H1_TOL, f"{name}: peak h1 ({window}) differs by {err:.2e}"


@pytest.mark.parametrize("name", list(SCENARIOS))
@pytest.mark.slow
def test_tracking(results, name: str) -> None:
    res = results[name]
    err = tracking_error(res.mujoco, res.scenario)["max_over_L"]
    assert err <= TRACK_TOL, f"{name}: |s - s_program| = {err:.2e} L > {TRACK_TOL:g} L"


@pytest.mark.parametrize("name", list(SCENARIOS))
@pytest.mark.slow
def test_equilibria_agree(results, name: str) -> None:
    """Both engines start from (and end at) the same static equilibrium."""
    res = results[name]
    scale = max(abs(v) for k, v in res.reference.equilibrium_start.items() if k in ("h1", "h3"))
    for key in ("h1", "h3", "h5"):
        for which in ("equilibrium_start", "equilibrium_end"):
            mj = getattr(res.mujoco, which)[key]
            ref = getattr(res.reference, which)[key]
            # same statics, up to the terms second order in the deflections that the corrected
            # reference may drop (relative size ~ deflection / L, below 1e-4 in every scenario
            # here): the same bound as the histories
            assert abs(mj - ref) <= EQ_TOL * scale, f"{name} {which} {key}: {mj} vs {ref}"


@pytest.mark.slow
def test_signals_are_finite_and_on_one_grid(results) -> None:
    for name, res in results.items():
        assert np.array_equal(res.mujoco.time, res.reference.time), name
        assert np.array_equal(res.mujoco.time, res.scenario.times()), name
        for sig, x in res.mujoco.signals.items():
            assert np.all(np.isfinite(x)), f"{name}: MuJoCo {sig} not finite"
        assert math.isclose(res.mujoco.time[-1], res.scenario.simulation.t_end, rel_tol=1e-12)
