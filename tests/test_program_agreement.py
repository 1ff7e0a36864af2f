"""Acceptance for the programs beyond the paper: MuJoCo against the corrected reference on every
new preset (polynomial, trapezoidal, S-curve, a tabulated move that reverses, a shaped
constant-acceleration program, two shapers in turn) and on a reversing tabulated move shaped and
run backwards.

Thresholds. On the contract signals h1, h3, h5, theta_M, theta_B and f_P both engines'
discretisation errors are ~1e-8 in NRMSE (docs/convergence.md; measured here at most 5e-8), so
1e-6 leaves a margin of 20 and still catches a wrong thrust or a missed breakpoint (either shows
at 1e-4 or more). N and the rates, at the reference's default rtol 3e-13 (docs/metrics.md), are
held to the same 1e-6 (measured here: N up to 6.7e-7 on polynomial7-v0.01, the reference's own
tolerance error on that preset's nearly constant N; the rates up to 2.3e-7, MuJoCo's step error).
"""

from __future__ import annotations

import numpy as np
import pytest

from feeddrive_mj import engines
from feeddrive_mj.analysis.metrics import agreement, tracking_error
from feeddrive_mj.inputs.presets import PAPER_PRESETS, PRESETS, PROGRAM_PRESETS
from feeddrive_mj.runs.runner import run_many
from feeddrive_mj.runs.scenarios import preset, scenario_from_dict

CONTRACT = ("h1", "h3", "h5", "theta_M", "theta_B", "f_P")
CONTRACT_TOL = 1e-6
N_TOL = 1e-6  # docs/metrics.md: every contract signal
RATES = ("h1_dot", "h3_dot", "h5_dot", "theta_M_dot", "theta_B_dot")
RATE_TOL = 1e-6  # docs/metrics.md: every contract signal
TRACK_TOL = 1e-10  # docs/metrics.md: |s - s_program| <= 1e-10 L

NEW_PRESETS = list(PROGRAM_PRESETS)
#: The third engine when its extra is installed (CI installs it), held to the same thresholds
#: against the reference and against MuJoCo (measured: N on polynomial7-v0.01 4.5e-7 against the
#: reference, 2.7e-7 against MuJoCo, at Pinocchio's rtol 1e-13).
THIRD = [e for e in engines.installed() if e == "pinocchio"]
THREE_WAY = [(e, against) for e in THIRD for against in ("reference:corrected", "mujoco")]

#: Backwards, with a back-off: 0.7 -> 0.5 -> 0.56 -> 0.2 over T = 30.
REVERSE_MOVE = "t,s\n0,0.7\n6,0.62\n12,0.5\n16,0.53\n20,0.56\n25,0.3\n30,0.2\n"


def _scenarios(folder) -> dict:
    """The new presets and the shaped backwards move (its move file written to ``folder``)."""
    (folder / "back.csv").write_text(REVERSE_MOVE)
    # the tabulated preset with its move file, shaper and window replaced, as data: a key the
    # preset stops having fails instead of leaving the scenario as it was
    d = preset("tabulated-reversal").to_dict()
    assert d["motion"]["profile"] == "tabulated" and "t_end" in d["simulation"]
    d["name"] = "shaped-backwards"
    d["motion"] = {**d["motion"], "file": str(folder / "back.csv"),
                   "shaper": [{"type": "ZVD", "mode": 1}]}  # fmt: skip
    d["simulation"] = {**d["simulation"], "t_end": 80.0}
    return {**{n: preset(n) for n in NEW_PRESETS}, "shaped-backwards": scenario_from_dict(d)}


#: The default tier's case: the shaper given by its mode on a program whose acceleration jumps
#: (the cheapest new preset to run); the slow tier runs the others.
FAST = ("constant-acceleration-v0.01-zv",)
ALL = [*NEW_PRESETS, "shaped-backwards"]


def _param(name: str):
    return name if name in FAST else pytest.param(name, marks=pytest.mark.slow)


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    """The slow tier's cases on MuJoCo and the corrected reference, over two processes."""
    scenarios = _scenarios(tmp_path_factory.mktemp("move"))
    scenarios = {n: sc for n, sc in scenarios.items() if n not in FAST}
    runs = run_many(scenarios.values(), ["mujoco", "reference:corrected"], workers=2)
    return dict(zip(scenarios, runs, strict=True))


@pytest.fixture(scope="module")
def fast_results():
    """The default tier's cases on MuJoCo and the corrected reference."""
    runs = run_many([preset(n) for n in FAST], ["mujoco", "reference:corrected"], workers=1)
    return dict(zip(FAST, runs, strict=True))


@pytest.fixture
def res(request, name: str):
    """The run of the test's case, from the fixture of its tier."""
    return request.getfixturevalue("fast_results" if name in FAST else "results")[name]


@pytest.mark.slow
def test_every_new_preset_is_here_and_the_cases_are_what_they_claim(results, fast_results):
    assert len(NEW_PRESETS) == 7 and not set(NEW_PRESETS) & set(PAPER_PRESETS)
    assert set(NEW_PRESETS) <= set(PRESETS)
    back = results["shaped-backwards"].scenario.program()
    assert back.direction == -1 and set(back.signs) == {-1.0, 0.0, 1.0}
    assert set(results["tabulated-reversal"].scenario.program().signs) == {-1.0, 0.0, 1.0}
    assert len(results["cycloidal-v0.04-zvd-ei"].scenario.motion.shapers) == 2
    assert fast_results["constant-acceleration-v0.01-zv"].scenario.program().acceleration_jumps


@pytest.mark.parametrize("name", [_param(n) for n in ALL])
def test_mujoco_agrees_with_the_reference(res, name: str) -> None:
    agree = agreement(res.mujoco, res.reference, res.scenario)
    for sig, tol in [*((s, CONTRACT_TOL) for s in CONTRACT), ("N", N_TOL),
                     *((s, RATE_TOL) for s in RATES)]:  # fmt: skip
        err = agree[sig]["nrmse"]
        assert err is not None, f"{name}: reference {sig} does not move"
        assert err <= tol, f"{name}: NRMSE of {sig} is {err:.2e} > {tol:g}"
    track = tracking_error(res.mujoco, res.scenario)["max_over_L"]
    assert track <= TRACK_TOL, f"{name}: |s - s_program| = {track:.2e} L"
    # one grid, and the same program (the resolved shapers) in both engines' s
    assert np.array_equal(res.mujoco.time, res.reference.time)
    s_prog = res.scenario.program().evaluate(res.reference.time)[0]
    assert np.max(np.abs(res.reference.signals["s"] - s_prog)) == 0.0


def _jump(t: np.ndarray, x: np.ndarray, tb: float, n: int = 8) -> tuple[float, float]:
    """Jump of x at tb and x's mean value there: a least-squares fit of a cubic plus a step at
    tb to the n grid points on each side (the smooth part shared by both sides)."""
    k = int(np.searchsorted(t, tb, side="right"))
    dt = t[k - n : k + n] - tb
    basis = np.array([np.ones_like(dt), dt, dt**2, dt**3, (dt > 0).astype(float)]).T
    c, *_ = np.linalg.lstsq(basis, x[k - n : k + n], rcond=None)
    return float(c[4]), float(c[0] + 0.5 * c[4])


@pytest.mark.parametrize("name", [_param(n) for n in ("tabulated-reversal", "shaped-backwards")])
def test_friction_changes_sign_where_the_table_reverses(res, name: str) -> None:
    """At each zero of V inside the move the guideway friction mu N sgn(V) flips, and the thrust
    jumps there, by the same amount in both engines.

    The jump is measured by a fit of a cubic plus a step over 0.08 time units around the zero.
    It is mu N (sgn after - sgn before) times a factor near 1: the thrust acts at the nut, so a
    change of it also pitches the table, whose mass centre lies H above the guideway; with the
    paper's H, H_P and I_M the factor is 1 + O(M H H_P / I_M) (measured: 1.03). The two engines'
    jumps agree to the engines' f_P agreement.
    """
    prog = res.scenario.program()
    pieces = prog.pieces
    flips = [i for i in range(1, len(pieces) - 1) if prog.signs[i] == -prog.signs[i - 1] != 0.0]
    assert flips
    mu = res.scenario.machine.mu
    for i in flips:
        tb = pieces[i].t0
        jumps = {}
        for resp in (res.mujoco, res.reference):
            jump, _ = _jump(resp.time, resp.signals["f_P"], tb)
            _, n = _jump(resp.time, resp.signals["N"], tb)
            jumps[resp.engine] = jump
            friction = mu * n * (prog.signs[i] - prog.signs[i - 1])
            assert 0.9 < jump / friction < 1.1, (resp.engine, tb, jump / friction)
        assert jumps["mujoco"] == pytest.approx(jumps["reference:corrected"], rel=1e-3)


@pytest.fixture(scope="module")
def third_results(tmp_path_factory):
    """Every case on the third engine, over two processes."""
    scenarios = _scenarios(tmp_path_factory.mktemp("move"))
    runs = run_many(scenarios.values(), THIRD, workers=2)
    return {name: run.responses for name, run in zip(scenarios, runs, strict=True)}


# The first of these sets up the Pinocchio runs (about a minute of CPU time over two workers on
# an idle machine; 312 s of wall time on the 2-core machine shared by seven jobs, past the
# suite's 300 s): 900 s keeps the guard against a hung run.
@pytest.mark.timeout(900)
@pytest.mark.parametrize("pair", THREE_WAY, ids="{0[0]} vs {0[1]}".format)
@pytest.mark.parametrize("name", ALL)
@pytest.mark.slow
def test_three_way_agreement(third_results, res, name: str, pair: tuple[str, str]) -> None:
    sc, responses = res.scenario, {**res.responses, **third_results[name]}
    engine, against = pair
    agree = agreement(responses[engine], responses[against], sc)
    for sig, tol in [*((s, CONTRACT_TOL) for s in CONTRACT), ("N", N_TOL),
                     *((s, RATE_TOL) for s in RATES)]:  # fmt: skip
        err = agree[sig]["nrmse"]
        assert err is not None and err <= tol, f"{name}: NRMSE of {sig} is {err} > {tol:g}"
    track = tracking_error(responses[engine], sc)["max_over_L"]
    assert track <= TRACK_TOL, f"{name}: |s - s_program| = {track:.2e} L"
