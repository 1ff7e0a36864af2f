"""feeddrive design on a servo drive (docs/design.md, "A servo drive").

The settling order checked against the runs' own summaries (a second path: ``feeddrive_mj.run``
and ``analysis.servo.servo_metrics`` on the same candidate scenarios), the closed-loop modes the
shapers tune to, an unstable gain refused before any run, the cost estimate of a servo run, the
ordering rule by hand, and the ideal drive's design untouched by the servo parts. The design of
servo-v0.01 with every candidate is the slow tier's.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import feeddrive_mj
from feeddrive_mj.checks import ScenarioError
from feeddrive_mj.design.candidates import replace_sections
from feeddrive_mj.design.report import design
from feeddrive_mj.design.servo import closed_loop_poles, modes_at, settle_order
from feeddrive_mj.design.settings import Settings
from feeddrive_mj.inputs.presets import preset
from feeddrive_mj.runs import budget
from tests.cli_helpers import feeddrive

SERVO = "servo-v0.01"
REF = "reference:corrected"
#: A band at which the candidates' settling times differ: every program of servo-v0.01 stops with
#: |e| of 1.4e-5 to 3.4e-5 of the travel (docs/drive.md), inside the default 1e-3.
TIGHT = 1e-5


@pytest.fixture(scope="module")
def short(tmp_path_factory):
    """servo-v0.01 (the cycloid, given) against the paper's asymmetric cycloid, unshaped and with
    ZV, on the reference alone, no robustness, the tight band."""
    out = tmp_path_factory.mktemp("design-servo")
    settings = Settings(
        bases=("asymmetric-r0.25",), shapers=("ZV",), robustness=False, settle_tolerance=TIGHT
    )
    design(SERVO, out, "reference", settings, workers=1, progress=False)
    return out, json.loads((out / "design.json").read_text(encoding="utf-8"))


@pytest.mark.slow
def test_the_settling_order_is_what_the_runs_summaries_say(short):
    """Each candidate rerun as a plain run on the design's numerics: its summary's servo block
    (settling time at the same band, following error) is the design's, and sorting the
    summaries gives the design's order. Tolerances: the same engine, scenario and numerics, so
    the numbers are equal to rounding (the settling crossing interpolated on the same grid:
    1e-9 of a time unit); the order must be exactly the same."""
    out, doc = short
    num, tol = doc["numerics"], doc["settings"]["settle_tolerance"]
    assert tol == TIGHT
    sim = {
        "t_end": doc["T_move"] + num["window_after_stop"],
        "output_step": num["output_step"],
        "timestep": num["mujoco_timestep"],
        "rtol": num["reference_rtol"],
    }
    summaries = {}
    for row in doc["candidates"]:
        sc = replace_sections(preset(SERVO), motion=row["motion"], simulation=sim)
        res = feeddrive_mj.run(sc, "reference")
        res.settle_tolerance = tol
        s = res.summary()["engines"][REF]["servo"]
        mine = row["engines"][REF]["servo"]
        assert s["settling"]["time"] is not None and mine["settled"]
        assert math.isclose(mine["settling_time"], s["settling"]["time"], abs_tol=1e-9)
        fe = s["following_error"]
        assert mine["following_error"]["motion_peak"] == pytest.approx(fe["motion_peak"], 1e-12)
        assert mine["following_error"]["at_stop"] == pytest.approx(fe["at_stop"], rel=1e-12)
        summaries[row["name"]] = {
            "settling_time": s["settling"]["time"],
            "following_error": {"after_stop_peak": fe["after_stop_peak"]},
        }
    order = doc["settling"]["order"][REF]
    assert order == settle_order(summaries)
    times = [summaries[n]["settling_time"] for n in order]
    assert times == sorted(times) and times[0] < times[-1]  # the band separates them
    ranks = {r["name"]: r["engines"][REF]["settling_rank"] for r in doc["candidates"]}
    assert [n for n, _ in sorted(ranks.items(), key=lambda kv: kv[1])] == order
    text = (out / "design.md").read_text(encoding="utf-8")
    assert "## Ranking by settling time" in text and f"**{order[0]}**" in text
    assert "textbook" not in doc  # no textbook check on a servo drive


@pytest.mark.slow
def test_the_shapers_tune_to_closed_loop_modes(short):
    """The dominant modes are closed-loop modes at s_end (their frequencies are poles of the
    closed loop, to rounding), and the ZV candidates are tuned to the first of them."""
    _, doc = short
    poles = closed_loop_poles(preset(SERVO), doc["travel"][1])
    for m in doc["dominant_modes"]:
        assert np.min(np.abs(np.abs(poles) - m["frequency"])) < 1e-12 * m["frequency"]
    first = doc["dominant_modes"][0]
    zv = next(r for r in doc["candidates"] if r["shaper"] == "ZV")
    assert zv["motion"]["shaper"][0]["frequency"] == first["frequency"]
    assert zv["motion"]["shaper"][0]["damping_ratio"] == first["damping_ratio"]


def test_closed_loop_modes_are_the_poles():
    """modes_at (the modal provider, what a shaper's ``mode = N`` resolves to): the oscillatory
    closed-loop poles at s, by frequency, the poles the fit uses (the same matrix's
    eigenvalues: equal to 1e-12 relative, rounding of two eigen solvers); the table's pitch
    moves from the held machine's 21.74 rad/time to 21.16 when the table is on the drive."""
    sc = preset(SERVO)
    modes = modes_at(sc, 0.8)
    freqs = [m["frequency"] for m in modes]
    assert freqs == sorted(freqs) and len(modes) == 6
    osc = [p for p in closed_loop_poles(sc, 0.8) if p.imag > 0]
    assert np.allclose(freqs, [abs(p) for p in osc], rtol=1e-12, atol=0.0)
    assert all(0.0 < m["damping_ratio"] < 1.0 for m in modes)
    assert modes[4]["frequency"] == pytest.approx(21.16, abs=0.01)


def test_an_unstable_gain_is_refused_before_any_run(tmp_path):
    """Table feedback with servo-v0.01's K_v = 1 puts the axial mode's pole right of the axis
    (docs/drive.md): the design stops with one line naming the gain, exit 2, nothing written."""
    text = preset(SERVO).to_toml().replace('feedback = "motor"', 'feedback = "table"')
    path = tmp_path / "unstable.toml"
    path.write_text(text, encoding="utf-8")
    out = tmp_path / "out"
    r = feeddrive("design", str(path), "--out", str(out), "--engines", "reference")
    assert r.returncode == 2, r.stderr
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and "drive.K_v" in lines[0] and "unstable" in lines[0], r.stderr
    assert not out.exists() or not any(out.iterdir())


def test_optimize_is_refused_on_a_servo_drive(tmp_path):
    r = feeddrive("design", "--preset", SERVO, "--out", str(tmp_path / "o"), "--optimize")
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert r.returncode == 2 and len(lines) == 1 and "--optimize" in lines[0], r.stderr


def test_bad_settle_tolerance_is_one_line(tmp_path):
    r = feeddrive("design", "--preset", SERVO, "--out", str(tmp_path / "o"),
                  "--settle-tolerance", "-1")  # fmt: skip
    assert r.returncode == 2 and "--settle-tolerance" in r.stderr
    with pytest.raises(ScenarioError, match="settle_tolerance"):
        Settings(settle_tolerance=0.0)


@pytest.mark.parametrize("rtol", [1e-8, pytest.param(1e-6, marks=pytest.mark.slow)])
def test_the_servo_cost_estimate_bounds_the_run(rtol):
    """The reference's cost hook on a servo run: an upper estimate within a factor 2 at the
    design's two tolerances (measured 1.1-1.2, feeddrive_mj/engines/costs.py), where the ideal
    drive's rule (the machine's modes only, its own tolerance law) was 1.5 times low at 1e-8
    and 13 times low at the default rtol."""
    sc = replace_sections(preset(SERVO), simulation={"t_end": 120.0, "rtol": rtol})
    res = feeddrive_mj.run(sc, "reference")
    nfev = res.reference.info["nfev"]
    est = budget.estimate(sc, [REF]).reference_fev
    assert nfev <= est <= 2 * nfev, (rtol, nfev, est)


def test_the_design_cost_is_checked_before_the_first_run(tmp_path):
    """A budget below the design's estimate: one line before any run, the folder left empty."""
    r = feeddrive("design", "--preset", SERVO, "--out", str(tmp_path / "o"), "--budget", "1e-4")
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert r.returncode == 2 and len(lines) == 1 and "--budget" in lines[0], r.stderr


def test_the_settling_order_by_hand():
    rows = {
        "late": {"settling_time": 2.0, "following_error": {"after_stop_peak": 1e-5}},
        "never": {"settling_time": None, "following_error": {"after_stop_peak": 1e-6}},
        "inside-b": {"settling_time": 0.0, "following_error": {"after_stop_peak": 3e-7}},
        "inside-a": {"settling_time": 0.0, "following_error": {"after_stop_peak": 2e-7}},
        "early": {"settling_time": 0.5, "following_error": {"after_stop_peak": 9e-5}},
    }
    assert settle_order(rows) == ["inside-a", "inside-b", "early", "late", "never"]


def test_the_ideal_design_has_no_servo_part(tmp_path):
    """Without [drive] the design's output has none of the servo keys, the held machine's modes
    and the textbook section (whose content is the ideal design's, unchanged)."""
    settings = Settings(bases=("cycloidal",), shapers=("ZV",), frequency_errors=(0.1,),
                        end_fractions=(), textbook_errors=(), confirm=0)  # fmt: skip
    design("cycloidal-v0.04", tmp_path, "reference", settings, workers=1, progress=False)
    doc = json.loads((tmp_path / "design.json").read_text(encoding="utf-8"))
    assert "settling" not in doc and "settle_tolerance" not in doc["settings"]
    assert all("servo" not in e for r in doc["candidates"] for e in r["engines"].values())
    assert doc["textbook"]["shapers"]
    assert [m["number"] for m in doc["dominant_modes"]] == [2, 5]
    assert "settling" not in (tmp_path / "design.md").read_text(encoding="utf-8")


@pytest.mark.slow
@pytest.mark.timeout(900)  # 45 servo candidates on SciPy DOP853 and MuJoCo's Python path
def test_the_full_servo_design_finds_what_the_docs_say(tmp_path):
    """Every candidate of servo-v0.01, the tight band, the reference ranking and MuJoCo
    confirming (docs/design.md, "servo-v0.01"): the fastest to settle is the asymmetric cycloid
    with the two-mode shaper, 1.25 against the paper's fastest 2.41; MuJoCo orders its reruns
    as the reference does, by score and by settling time. Thresholds: the settling ratio
    measured 1.92 (need > 1.5: a wrong settling measure or shaper tuning moves it by far more);
    the engines' settling times measured within 1.5e-8 (their NRMSE ~1e-7 over a decay of
    time constant 3: 1e-6 bounds it with margin)."""
    settings = Settings(robustness=False, settle_tolerance=TIGHT, confirm=2)
    design(SERVO, tmp_path, settings=settings, workers=2, progress=False)
    doc = json.loads((tmp_path / "design.json").read_text(encoding="utf-8"))
    a = doc["settling"]["against_paper"][REF]
    assert a["fastest"] == "asymmetric-r0.25+2-mode" and a["fastest_paper"] == "asymmetric-r0.25"
    assert a["settling_time_paper"] / a["settling_time"] > 1.5, a
    assert doc["ranking"][REF][0] == a["fastest"]  # also the quietest
    c = doc["confirmation"]
    assert c["same_order"] and c["same_settling_order"], c
    assert c["max_settling_difference"] < 1e-6
    assert [m["number"] for m in doc["dominant_modes"]] == [2, 5]


@pytest.mark.slow
def test_both_engines_rank_by_settling_time(tmp_path):
    """``--engines reference,mujoco``: every candidate on both, each engine's settling order,
    the two compared. Threshold: the engines' settling times measured within 1.5e-8 on this
    machine (NRMSE ~1e-7 of the following error): 1e-6."""
    settings = Settings(bases=("asymmetric-r0.25",), shapers=("ZV",), robustness=False,
                        settle_tolerance=TIGHT)  # fmt: skip
    design(SERVO, tmp_path, "reference,mujoco", settings, workers=2, progress=False)
    doc = json.loads((tmp_path / "design.json").read_text(encoding="utf-8"))
    st = doc["settling"]
    assert st["order"]["mujoco"] == st["order"][REF] and st["agreement"]["kendall_tau"] == 1.0
    assert st["agreement"]["engines"] == ["mujoco", REF]
    for r in doc["candidates"]:
        a, b = (r["engines"][e]["servo"]["settling_time"] for e in ("mujoco", REF))
        assert abs(a - b) < 1e-6, (r["name"], a, b)
    assert "By settling time the engines agree" in (tmp_path / "design.md").read_text("utf-8")
