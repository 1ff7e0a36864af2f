"""feeddrive design: the candidates, the metrics and the score on synthetic data, the modal
decomposition, the must-show claims on a reduced candidate set (both engines), robustness and
the textbook check, the optimizer's contract, best.toml, and the command line's errors.

The full design of cycloidal-v0.01 (45 candidates) is benchmarks/bench_design.py's; here the
reduced set keeps the paper's four programs and the polynomial of order 7, each unshaped and
with the two-mode shaper, which holds the best candidate of the full set (the slow tier). The
design's mechanics (scores from residuals, best.toml, the optimizer's contract) are checked on a
short move with the reference alone (``small``).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from feeddrive_mj.checks import ScenarioError
from feeddrive_mj.design import effects
from feeddrive_mj.design.batch import Measured, measure
from feeddrive_mj.design.candidates import BASES, Mode, build, with_given
from feeddrive_mj.design.job import run_design
from feeddrive_mj.design.modal import STATE, coefficients, contributions, modal_basis, shares
from feeddrive_mj.design.optimize import parametrize
from feeddrive_mj.design.plan import Plan, plan_candidates
from feeddrive_mj.design.ranking import against, agreement, order, peak_jerk, score
from feeddrive_mj.design.report import design
from feeddrive_mj.design.robustness import Condition, conditions, scaled_stiffness
from feeddrive_mj.design.settings import RANKED, SHAPERS, Numerics, Settings, numerics
from feeddrive_mj.inputs.presets import preset
from feeddrive_mj.inputs.scenario import load_scenario
from tests.cli_helpers import feeddrive

PAPER = ("cycloidal", "constant-acceleration", "asymmetric-r0.25", "asymmetric-r0.75")
#: The optimizer's evaluations in the short design (the mechanics, not the optimum, are checked).
SMALL_EVALUATIONS = 3
#: A relative tolerance on times built from sums of segment times and shaper delays: rounding
#: of a few additions of numbers ~80 (1e-13 relative would do; 1e-9 leaves room, and any wrong
#: time is off by far more, a fraction of a shaper's period ~0.1).
TIME_RTOL = 1e-9


@pytest.fixture(scope="module")
def scenario():
    return preset("cycloidal-v0.01")


@pytest.fixture(scope="module")
def basis(scenario):
    return modal_basis(scenario, scenario.motion.s_end)


@pytest.fixture(scope="module")
def modes(basis):
    """The paper machine's two dominant residual modes (mode 2, the base's pitch, and mode 5,
    the table's pitch; design.json of the full run records them)."""
    return tuple(
        Mode(k + 1, float(basis.frequencies[k]), float(basis.damping_ratios[k])) for k in (1, 4)
    )


# ------------------------------------------------------------------------------ candidates


@pytest.mark.parametrize("travel, T", [((0.4, 0.8), 80.0), ((0.7, 0.1), 33.0)])
def test_candidates_have_the_same_travel_and_move_time(modes, travel, T):
    cands = build(*travel, T, modes, None, SHAPERS)
    assert len(cands) == len(BASES) * (1 + len(SHAPERS))
    assert len({c.name for c in cands}) == len(cands)
    for c in cands:
        prog = c.program()
        assert (prog.s_start, prog.s_end) == travel, c.name
        # exactly T: an end an ulp past an output sample would put that sample on the moving
        # side of the stop (candidates.motion_for)
        assert prog.duration == T, (c.name, prog.duration)
        s, v, a = prog.evaluate(np.array([0.0, T, T + 1.0]))
        assert s[0] == travel[0] and np.allclose(s[1:], travel[1], rtol=0, atol=1e-12), c.name
        assert np.allclose(v[1:], 0.0, atol=1e-15) and np.allclose(a[1:], 0.0, atol=1e-15)
        assert (c.shaper == "none") == ("shaper" not in c.motion)
        assert c.paper == (c.base in PAPER and c.shaper == "none")


def test_the_tuned_s_curve_spends_whole_periods_of_the_dominant_mode_in_each_jerk(modes):
    tuned = next(c for c in build(0.4, 0.8, 80.0, modes, ("s-curve-tuned",)) if c.shaper == "none")
    t_j = tuned.motion["a_max"] / tuned.motion["j_max"]
    k = t_j / modes[0].damped_period
    # 80 / 3 / (2 * 2.94) = 4.5: four periods fit
    assert abs(k - 4.0) < 1e-12


def test_the_given_program_is_marked_or_added(scenario, modes):
    cands = with_given(build(0.4, 0.8, 80.0, modes, ("cycloidal", "polynomial-7")), scenario)
    assert [c.name for c in cands if c.given] == ["cycloidal"]
    other = preset("polynomial5-v0.01")  # given by v_max: not one of the generated tables
    cands = with_given(build(0.4, 0.8, other.motion.T, modes, ("cycloidal",)), other)
    assert cands[0].given and cands[0].name == "given"
    assert cands[0].motion == other.motion.to_dict()


# ------------------------------------------------------------------------------ metrics


def _output(t, h1, f_p, T):
    """An engine output whose h1 and f_P are given; the other signals sit at equilibrium."""
    eq0 = {k: 0.0 for k in ("h1", "h3", "h5", "theta_M", "theta_B", "f_P", "N")}
    eq1 = {**eq0, "h1": 10.0, "h3": -1.0}
    names = [*STATE, "f_P", "s", "v", "a", "N"]
    sig = {n: np.where(t <= T, eq0.get(n, 0.0), eq1.get(n, 0.0)) for n in names}
    sig["h1"], sig["f_P"] = np.asarray(h1, float), np.asarray(f_p, float)
    return {"t": t, "signals": sig, "equilibrium_start": eq0, "equilibrium_end": eq1}


def test_measure_by_hand():
    t = np.arange(6.0)
    # during the move (t <= 2) from 0; after it (t > 2) from 10
    out = _output(t, [0.0, 0.5, -0.7, 10.2, 9.7, 10.1], [0.0, 2.0, -3.0, 5.0, 0.0, 0.0], T=2.0)
    m = measure(out, 2.0, keep=True)
    assert m.residual["h1"] == pytest.approx(0.3, abs=1e-15)
    assert m.during["h1"] == pytest.approx(0.7, abs=1e-15)
    assert m.peak_thrust == 3.0  # the 5.0 comes after the stop
    assert m.residual["h3"] == 0.0 and m.t_state == 2.0
    assert m.deviation[STATE.index("h1")] == pytest.approx(-10.7)


def test_score_order_and_agreement_by_hand():
    given, floors = {"h1": 2.0, "h3": 4.0}, {"h1": 0.5, "h3": 0.0}
    # h1 below its floor counts as the floor: (0.5 / 2 * 1 / 4)^(1/2)
    assert score({"h1": 0.1, "h3": 1.0}, given, floors, ["h1", "h3"]) == pytest.approx(0.25)
    assert score({"h1": 1.0, "h3": 1.0}, given, floors, ["h1", "h3"]) == pytest.approx(
        math.sqrt(0.5 * 0.25)
    )
    assert score(given, given, floors, ["h1", "h3"]) == pytest.approx(1.0)
    with pytest.raises(ValueError, match="h3"):
        score({"h1": 1.0, "h3": 1.0}, {"h1": 1.0, "h3": 0.0}, {}, ["h1", "h3"])
    assert order({"b": 1.0, "a": 1.0, "c": 0.5}) == ["c", "a", "b"]
    a = agreement(["w", "x", "y", "z"], ["w", "y", "x", "z"], top=2)
    # one discordant pair of six: tau = (5 - 1) / 6
    assert not a["same_top"] and a["first_difference"] == 2
    assert a["kendall_tau"] == pytest.approx(4 / 6)
    assert agreement(["w", "x", "y"], ["w", "x", "y"])["same_top"]
    got = against({"h1": 1.0}, [{"h1": 4.0}, {"h1": 3.0}], ["h1"])
    assert got["h1"] == {"paper_best": 3.0, "best": 1.0, "ratio": 3.0}


def test_peak_jerk_is_unbounded_where_the_acceleration_jumps(modes):
    by = {c.name: c.program() for c in build(0.4, 0.8, 80.0, modes, None, ("ZV",))}
    for name in ("constant-acceleration", "trapezoidal", "trapezoidal+ZV"):
        assert peak_jerk(by[name]) == math.inf, name
    # the cycloid's a = (v_max / 2) w sin(w t): its jerk peaks at t = 0 at (v_max / 2) w^2
    w = 2 * math.pi / 80.0
    assert peak_jerk(by["cycloidal"]) == pytest.approx(0.5 * 0.01 * w * w, rel=1e-12)
    assert math.isfinite(peak_jerk(by["polynomial-7+ZV"]))


def _kept(t, x, eq):
    m = np.zeros(10)
    sig = {n: np.asarray(x, float) + eq for n in ("h1", "h3", "h5", "theta_M", "theta_B", "f_P")}
    res = {n: float(np.max(np.abs(np.asarray(x)[t > 1.0]))) for n in (*RANKED, "theta_B")}
    return Measured(res, res, 0.0, 1.0, m, t, sig, {n: eq for n in sig}, 0.0)


def test_effects_decompose_by_hand():
    t = np.linspace(0.0, 3.0, 31)
    program = np.where(t > 1.0, 2.0 * np.exp(-(t - 1.0)), 0.0)
    friction = np.where(t > 1.0, 0.5 * np.sin(7.0 * t), 0.0)
    full, off = _kept(t, program + friction, 1.0), _kept(t, program, -3.0)
    parts = effects.decompose(full, [(effects.FRICTION, off)], 1.0, ["h1"])
    after = t > 1.0
    assert parts["h1"][effects.FRICTION] == pytest.approx(np.max(np.abs(friction[after])))
    assert parts["h1"]["program"] == pytest.approx(np.max(np.abs(program[after])))
    assert effects.floors(parts)["h1"] == parts["h1"][effects.FRICTION]
    assert effects.set_by_effects(parts) == {}
    quiet = {"h5": {"total": 1.0, effects.FRICTION: 0.9, "program": 0.1}}
    assert effects.set_by_effects(quiet) == {"h5": effects.FRICTION}


# ------------------------------------------------------------------------------ modes


def test_one_mode_decomposes_into_itself(basis):
    k, c = 1, 3e-9 * np.exp(0.7j)
    v = basis.eigenvectors[:, k]
    lam = basis.eigenvalues[k]
    # the free vibration of mode k alone, observed 1.3 time units after the stop
    state = 2.0 * (c * v * np.exp(lam * 1.3)).real
    got = coefficients(basis, state, 81.3, 80.0)
    assert abs(got[k] - c) <= 1e-9 * abs(c)
    assert np.all(np.abs(np.delete(got, k)) <= 1e-9 * abs(c))
    share = shares(contributions(basis, got, ["h3", "theta_M"]))
    assert share["h3"][k] == pytest.approx(1.0, abs=1e-9)


def test_scaled_stiffness_scales_every_frequency(scenario):
    undamped = scenario.replace(machine={"c1": 0.0, "c2": 0.0, "c3": 0.0})
    w0 = modal_basis(undamped, 0.8).frequencies
    for e in (-0.2, 0.1):
        w = modal_basis(undamped.replace(machine=scaled_stiffness(undamped, e)), 0.8).frequencies
        # the central-difference linearization is good to ~1e-10 (docs/convergence.md)
        np.testing.assert_allclose(w, (1.0 + e) * w0, rtol=1e-8)


def test_settings_refuse_bad_values():
    with pytest.raises(ScenarioError, match="frequency errors"):
        Settings(frequency_errors=(0.6,))
    with pytest.raises(ScenarioError, match="end fractions"):
        Settings(end_fractions=(1.0,))
    with pytest.raises(ScenarioError, match="shaper"):
        Settings(shapers=("ZVDDD",))


def test_numerics_resolve_the_fastest_mode_of_the_stiffest_machine(scenario, basis):
    num = numerics(scenario.machine, float(basis.frequencies.min()), Settings())
    # 2 pi / (25.8 * 1.2) / 40 = 0.00507 -> 0.005; one RK4 step per output step; the window
    # two periods of the slowest mode, 2 * 4.58, but at least 10
    assert (num.output_step, num.timestep, num.window) == (0.005, 0.005, 10.0)


# ------------------------------------------------------------------------------ the design


@pytest.fixture(scope="module")
def reduced(tmp_path_factory):
    """A design of cycloidal-v0.01 on both engines: the paper's programs and polynomial-7,
    unshaped and with the two-mode shaper; no robustness; the optimizer with 6 evaluations."""
    out = tmp_path_factory.mktemp("design")
    settings = Settings(
        bases=(*PAPER, "polynomial-7"),
        shapers=("2-mode",),
        robustness=False,
        optimize_evaluations=6,
    )
    written = design("cycloidal-v0.01", out, settings=settings, optimize=True, workers=2,
                     progress=False)  # fmt: skip
    return out, written, json.loads((out / "design.json").read_text(encoding="utf-8"))


@pytest.fixture(scope="module")
def small(tmp_path_factory):
    """The design's mechanics on a short move (cycloidal-v0.04, T = 20): the reference only,
    cycloidal and polynomial-7, unshaped and with the two-mode shaper, the optimizer with 3
    evaluations (the must-show claims need the paper's programs on both engines: ``reduced``)."""
    out = tmp_path_factory.mktemp("design-small")
    settings = Settings(
        bases=("cycloidal", "polynomial-7"),
        shapers=("2-mode",),
        robustness=False,
        optimize_evaluations=SMALL_EVALUATIONS,
    )
    written = design("cycloidal-v0.04", out, "reference", settings, optimize=True, workers=1,
                     progress=False)  # fmt: skip
    return out, written, json.loads((out / "design.json").read_text(encoding="utf-8"))


@pytest.mark.slow
def test_must_show_best_against_the_papers_best(reduced):
    _, _, doc = reduced
    assert doc["not_ranked"] == {"h5": {"set_by": "friction"}}
    assert doc["agreement"]["same_top"], doc["ranking"]
    for engine, a in doc["against_paper"].items():
        assert a["best"].endswith("+2-mode"), a["best"]
        # the claims: h3 at least 10x and h1 at least 5x below the paper's best
        assert a["signals"]["h3"]["ratio"] >= 10.0, (engine, a)
        assert a["signals"]["h1"]["ratio"] >= 5.0, (engine, a)
        # h1 as low as the physics allows: the best's h1 is friction's, its own part < 10 %
        h1 = doc["best_effects"][a["best"]][engine]["h1"]
        assert h1["program"] < 0.1 * h1["total"] and h1["friction"] > 0.9 * h1["total"]


def test_design_json_scores_follow_from_its_residuals(small):
    _, _, doc = small
    for engine in doc["engines"]:
        scores = {}
        for row in doc["candidates"]:
            got = row["engines"][engine]
            scores[row["name"]] = score(
                got["residual"], doc["given_residual"][engine], doc["floors"][engine],
                doc["ranked_signals"],
            )  # fmt: skip
            assert got["score"] == scores[row["name"]]
            assert math.isclose(row["T"], doc["T_move"], rel_tol=TIME_RTOL)
        assert doc["ranking"][engine] == order(scores)
        given = next(r for r in doc["candidates"] if r["given"])
        assert given["engines"][engine]["score"] == pytest.approx(1.0, rel=1e-14)


def test_best_toml_loads_and_runs(small):
    from feeddrive_mj.runs.runner import run

    out, written, doc = small
    assert {"best.toml", "best-paper.toml", "design.md", "design.json"} <= set(written)
    best = load_scenario(out / "best.toml")
    assert best.machine == preset("cycloidal-v0.04").machine
    assert math.isclose(best.motion.T, doc["T_move"], rel_tol=TIME_RTOL)
    # rerun on the design's own output grid and reference tolerance (best.toml leaves both to
    # the defaults, whose grid samples the peaks elsewhere: up to (w dt)^2 / 8 ~ 1e-3 apart)
    num = doc["numerics"]
    best = best.replace(
        simulation={"rtol": num["reference_rtol"], "output_step": num["output_step"]}
    )
    r = run(best, engines="reference").reference
    after = (r.time > best.motion.T) & (
        r.time <= best.motion.T + doc["numerics"]["window_after_stop"]
    )
    e = doc["deciding_engine"]
    if "best-fixed.toml" in written:  # the optimizer's program won: best.toml is the tuned one
        expected = doc["optimization"]["engines"][e]["residual"]
    else:
        best_row = next(row for row in doc["candidates"] if row["name"] == doc["ranking"][e][0])
        expected = best_row["engines"][e]["residual"]
    for n in ("h1", "h3", "theta_M"):
        got = float(np.max(np.abs(r.signals[n][after] - r.equilibrium_end[n])))
        # the same grid (0.005) and rtol as the design's: only the numba/Python and process
        # differences remain, bit-identical or at rounding; 1e-3 is far above them and far
        # below any difference between two candidates' residuals
        assert got == pytest.approx(expected[n], rel=1e-3), n


def test_the_optimizer_never_returns_worse_than_its_start(small):
    _, _, doc = small
    opt = doc["optimization"]
    assert opt["evaluations"] <= SMALL_EVALUATIONS + 1
    # Nelder-Mead keeps its best vertex; the start is one of them
    assert opt["objective"] <= opt["objective_start"] == opt["history"][0]
    assert opt["objective_fixed"] == opt["objective_start"]  # the best fixed is the start
    for engine, v in opt["engines"].items():
        fixed = next(r for r in doc["candidates"] if r["name"] == opt["start"])
        assert v["gain"] == pytest.approx(fixed["engines"][engine]["score"] / v["score"])


def test_the_parametric_program_starts_at_the_candidate(scenario, modes):
    settings = Settings(bases=("polynomial-7", "s-curve"), shapers=("2-mode",))
    cands = plan_candidates(scenario, modes, settings)
    num = Numerics(0.01, 0.005, 1e-8, 20.0)
    plan = Plan(scenario, ("reference:corrected",), "reference:corrected", num, settings,
                modes, tuple(cands), ())  # fmt: skip
    for c in cands:
        if c.given:
            continue
        p = parametrize(c, plan)
        again = p.make(p.x0)
        if c.shaper == "none" and c.base == "s-curve":
            for key in ("v_max", "a_max", "j_max"):
                assert again.motion[key] == pytest.approx(c.motion[key], rel=1e-12)
        elif c.shaper != "none":
            assert again.motion == c.motion
        assert math.isclose(again.program().duration, 80.0, rel_tol=TIME_RTOL)


# ------------------------------------------------------------------------------ robustness


@pytest.mark.slow
def test_robustness_and_the_textbook_check_on_one_shaper():
    settings = Settings(
        bases=("cycloidal",), shapers=("ZV",), frequency_errors=(0.1,), end_fractions=(0.5,),
        textbook_errors=(),
    )  # fmt: skip
    doc, plan, _ = run_design("cycloidal-v0.01", "reference", settings, workers=2, progress=False)
    rob = doc["robustness"]
    assert [c["key"] for c in rob["conditions"]] == [c.key for c in conditions((0.1,), (0.5,))]
    for key in ("frequency+0.1", "end+0.5"):
        # normalised by the given program on the same machine and move
        assert rob["candidates"]["cycloidal"][key]["score"] == pytest.approx(1.0, rel=1e-14)
    moved = plan.at(Condition("end", 0.5))
    shaped = moved["cycloidal+ZV"]
    assert shaped.motion["s_end"] == pytest.approx(0.6)
    assert shaped.motion["shaper"] == plan.candidates[1].motion["shaper"]
    assert math.isclose(shaped.program().duration, 80.0, rel_tol=TIME_RTOL)
    rows = {r["frequency_error"]: r for r in doc["textbook"]["shapers"]["ZV"]["rows"]}
    assert set(rows) == {0.0, 0.1}
    for e, r in rows.items():
        # the mode's residual ratio follows the textbook: friction's stop adds 1.2e-10 to a
        # mode amplitude of 1.8e-8 (0.7 % of it), the mode's shift with s a little more
        assert abs(r["modal"] - r["textbook"]) <= 0.01, (e, r)


# ------------------------------------------------------------------------------ command line


def _cli(*args: str, cwd: Path | None = None):
    return feeddrive(*args, cwd=cwd)


@pytest.mark.parametrize(
    "args, fragment",
    [
        (["design", "--preset", "nope", "--out", "x"], "preset"),
        (["design", "--preset", "cycloidal-v0.01", "--out", "x", "--optimize", "--optimize-band",
          "0.7"], "--optimize-band: must be a number in [0, 0.5)"),
        (["design", "--out", "x"], "SCENARIO.toml"),
        (["video", "--compare", "cycloidal-v0.01", "nope.toml", "--out", "v.mp4"], "nope.toml"),
        (["video", "--compare", "cycloidal-v0.01", "cycloidal-v0.04", "--out", "v.mp4",
          "--size", "642x360"], "divisible by 4"),
    ],
)  # fmt: skip
def test_bad_input_is_one_line_and_exit_2(tmp_path, args, fragment):
    proc = _cli(*args, cwd=tmp_path)
    assert proc.returncode == 2, proc.stderr
    err = proc.stderr.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err and fragment in err, err
    assert not (tmp_path / "x").exists() and not (tmp_path / "v.mp4").exists()


def test_compare_refuses_two_machines(tmp_path):
    text = preset("cycloidal-v0.04").to_toml().replace("k1 = 5.0", "k1 = 6.0")
    (tmp_path / "other.toml").write_text(text)
    proc = _cli("video", "--compare", "cycloidal-v0.04", "other.toml", "--out", "v.mp4",
                cwd=tmp_path)  # fmt: skip
    assert proc.returncode == 2 and "machine.k1" in proc.stderr, proc.stderr


@pytest.mark.slow
def test_the_robust_optimizer_judges_the_band(tmp_path):
    settings = Settings(
        bases=("polynomial-7",), shapers=("2-mode",), robustness=False, optimize_evaluations=2,
        optimize_band=0.1,
    )  # fmt: skip
    written = design("cycloidal-v0.01", tmp_path, "reference", settings, optimize=True, workers=2,
                     progress=False)  # fmt: skip
    doc = json.loads(written["design.json"].read_text(encoding="utf-8"))
    opt = doc["optimization"]
    assert opt["band"] == 0.1 and opt["start"] == "polynomial-7+2-mode"
    # the objective is the worst score over -10 %, 0, +10 %: for the start it is at least its
    # nominal score, and Nelder-Mead never returns worse than the start
    nominal = next(r for r in doc["candidates"] if r["name"] == opt["start"])
    assert opt["objective_fixed"] >= nominal["engines"]["reference:corrected"]["score"]
    assert opt["objective"] <= opt["objective_start"]
    assert ("best-fixed.toml" in written) == (opt["objective_gain"] > 1.0)
