"""Reliability, class by class (docs/reliability.md): never a wrong result with exit 0, bounded
cost, errors that name the key or file, output folders that never mix, interrupts never lost.

The property-based tests (round trips, arbitrary input to the parser) are in
tests/test_properties.py. Engine runs here use a 0.01-time-unit move observed for 0.5 time
units, a few thousand RK4 steps each.
"""

from __future__ import annotations

import dataclasses
import json
import os
import re
import signal
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import feeddrive_mj
from feeddrive_mj.checks import MAGNITUDE_RANGE, ScenarioError
from feeddrive_mj.inputs.machine import MACHINE_FIELDS
from feeddrive_mj.inputs.presets import PAPER_PRESETS, PRESETS
from feeddrive_mj.inputs.scenario import Scenario, load_scenario, scenario_from_dict
from feeddrive_mj.inputs.sections import RK4_STEPS_PER_PERIOD
from feeddrive_mj.inputs.timescales import PROGRAM_MIN_STEPS
from feeddrive_mj.inputs.validate import RTOL_RANGE
from feeddrive_mj.runs import budget, interrupts, output
from feeddrive_mj.runs.acceptance import TRACKING_BOUND, RunCheckError, check_result
from feeddrive_mj.runs.result import RunResult
from feeddrive_mj.runs.scenarios import preset

ROOT = Path(__file__).resolve().parents[1]


def short_dict(**motion: Any) -> dict[str, Any]:
    """The paper's machine, a cycloid of T = 0.01 over D = 1e-5 (from s = 0.4), t_end = 0.5.

    Its time scale (0.01) is 24 times shorter than the machine's fastest period (0.243), and the
    old default step (1/600, from the machine alone) gave it 6 steps; its impulse loads the
    machine by about 6e-3 L (inputs.timescales.load_deflection), well within the bound.
    """
    d = preset("cycloidal-v0.01").to_dict()
    d["name"] = "short"
    d["motion"] = {"profile": "cycloidal", "s_start": 0.4, "s_end": 0.40001, "duration": 0.01}
    d["motion"].update(motion)
    d["simulation"] = {"t_end": 0.5}
    return d


def short(**motion: Any) -> Scenario:
    return scenario_from_dict(short_dict(**motion))


def with_steps(sc: Scenario, h: float) -> Scenario:
    """``sc`` with output step and time step ``h``, bypassing validation (the old defaults)."""
    sim = dataclasses.replace(sc.simulation, output_step=h, timestep=h)
    return dataclasses.replace(sc, simulation=sim)


def one_line(exc: BaseException, *fragments: str) -> None:
    msg = str(exc)
    assert "\n" not in msg, f"not one line: {msg!r}"
    for f in fragments:
        assert f in msg, f"{f!r} not in {msg!r}"


# ----------------------------------------------------------------- 1. never a wrong result
def test_default_step_resolves_the_programs_time_scale() -> None:
    sc = short()
    tau = sc.program_scales().tau
    assert tau == pytest.approx(0.01, rel=1e-12)  # the cycloid's period (its wave)
    assert sc.time_scale() == (tau, "motion.duration")
    assert tau / sc.timestep() >= RK4_STEPS_PER_PERIOD  # the machine alone gave 6
    assert tau / sc.output_step() >= 32
    # the paper's presets keep their steps (their programs are 20 time units or longer)
    for name in PAPER_PRESETS:
        assert preset(name).timestep() == pytest.approx(1 / 600, rel=1e-15)


@pytest.mark.parametrize(
    "motion, key",
    [
        ({}, "motion.duration"),
        ({"duration": None, "v_max": 0.002}, "motion.v_max"),
        (
            {"profile": "asymmetric-cycloidal", "duration": 0.1, "peak_fraction": 0.05},
            "motion.peak_fraction",
        ),
    ],
)
def test_a_timestep_that_does_not_resolve_the_program_is_refused(motion, key) -> None:
    d = short_dict(**motion)
    d["motion"] = {k: v for k, v in d["motion"].items() if v is not None}
    d["simulation"].update(output_step=1 / 600, timestep=1 / 600)
    with pytest.raises(ScenarioError) as info:
        scenario_from_dict(d)
    one_line(info.value, "simulation.timestep", key, f"{PROGRAM_MIN_STEPS} steps")


def test_a_run_that_leaves_its_program_is_an_error_naming_the_key() -> None:
    """The old default step (6 per program time scale) leaves the program by 4e-4 of the
    travel (RK4: error ~ N^-4); the run fails naming the step. At the new default it tracks
    within the bound, and so does a user step of PROGRAM_MIN_STEPS per scale (3.4e-6)."""
    coarse = with_steps(short(), 0.01 / 6)
    with pytest.raises(RunCheckError) as info:
        feeddrive_mj.run(coarse, engines="mujoco")
    one_line(info.value, "simulation.timestep", "left its program")
    ok = feeddrive_mj.run(short())  # checked: raises on a broken bound
    err = feeddrive_mj.run(coarse, engines="mujoco", check=False).mujoco
    track = np.max(np.abs(err["s"] - coarse.program().evaluate(err.time)[0])) / 1e-5
    assert track > 10 * TRACKING_BOUND  # the old default was wrong: 4.3e-4, 43 times the bound
    good = np.max(np.abs(ok.mujoco["s"] - ok.scenario.program().evaluate(ok.mujoco.time)[0]))
    assert good / 1e-5 <= TRACKING_BOUND
    d = short_dict()
    h = 0.01 / PROGRAM_MIN_STEPS
    d["simulation"].update(output_step=h, timestep=h)
    feeddrive_mj.run(scenario_from_dict(d), engines="mujoco")  # admitted, and within the bound


def test_non_finite_and_diverged_results_are_errors() -> None:
    res = feeddrive_mj.run(short(), engines="reference")
    ref = res.reference
    bad = dataclasses.replace(ref, signals={**ref.signals, "h1": ref["h1"].copy()})
    bad.signals["h1"][7] = np.nan
    with pytest.raises(RunCheckError) as info:
        check_result(RunResult(res.scenario, {"reference:corrected": bad}))
    one_line(info.value, "motion.duration", "h1 is not finite")
    bad.signals["h1"][7] = 2.0  # twice the base length: nothing the model describes
    with pytest.raises(RunCheckError) as info:
        check_result(RunResult(res.scenario, {"reference:corrected": bad}))
    one_line(info.value, "diverged", "h1 reached 2 L")


@pytest.mark.parametrize(
    "motion, key",
    [
        ({"duration": 1e-3, "s_end": 0.8}, "motion.duration"),
        ({"duration": None, "v_max": 1e3, "s_end": 0.8}, "motion.v_max"),
    ],
)
def test_programs_beyond_the_small_deflection_model_are_refused(motion, key) -> None:
    d = short_dict(**motion)
    d["motion"] = {k: v for k, v in d["motion"].items() if v is not None}
    d["simulation"]["t_end"] = 120.0
    with pytest.raises(ScenarioError) as info:
        scenario_from_dict(d)
    one_line(info.value, key, "beyond what the model describes")


# ----------------------------------------------------------------- 2. bounded cost
@pytest.mark.parametrize(
    "section, key, value, named",
    [
        ("simulation", "t_end", 1e7, "simulation.t_end"),
        ("machine", "I_M", 2e-12, "machine.I_M"),
        ("machine", "M", 1e-9, "machine.M"),
        ("motion", "peak_fraction", 1e-6, "motion.peak_fraction"),  # a rise over 8e-5
    ],
)
def test_runs_beyond_the_budget_are_refused_before_they_start(section, key, value, named):
    sc = preset("asymmetric-r0.25").replace(**{section: {key: value}})
    with pytest.raises(ScenarioError) as info:
        feeddrive_mj.run(sc)  # refused from the estimate: nothing is allocated or run
    one_line(info.value, named, "budget", "--budget")
    factor = float(re.search(r"--budget ([0-9.e+]+)", str(info.value)).group(1))
    budget.check(sc, ["mujoco", "reference:corrected"], factor)  # the factor named admits it


def test_the_estimates_match_the_runs() -> None:
    """MuJoCo's step count is exact; the reference's evaluations are an upper estimate within
    a factor 2 (measured 1.1 on the paper's presets)."""
    sc = preset("cycloidal-v0.04")
    res = feeddrive_mj.run(sc)
    est = budget.estimate(sc, ["mujoco", "reference:corrected"])
    assert est.rk4_steps == res.mujoco.info["steps"]
    nfev = res.reference.info["nfev"]
    assert nfev <= est.reference_fev <= 2 * nfev
    assert est.samples == sc.n_output()


def test_progress_lines_for_long_runs(capsys) -> None:
    from feeddrive_mj.engines.costs import Cost
    from feeddrive_mj.runs.progress import heartbeat
    from feeddrive_mj.runs.runner import _progress_text

    costs = {
        "mujoco": Cost("rk4_steps", 3e6, "RK4 steps"),
        "reference:corrected": Cost("reference_fev", 2e5, "right-hand-side evaluations"),
    }
    big = budget.Estimate(10, 3e6, 2e5, 1e3, costs)
    assert _progress_text(big, "mujoco") == "about 3e+06 RK4 steps"
    assert _progress_text(big, "reference:corrected") is None  # short: no lines
    with heartbeat("x | mujoco", "about 3e+06 RK4 steps", interval=0.01):
        import time

        time.sleep(0.1)
    err = capsys.readouterr().err.splitlines()
    assert err[0] == "feeddrive: x | mujoco: started (about 3e+06 RK4 steps)"
    assert len(err) >= 2 and "running" in err[1]


# ----------------------------------------------------------------- 4. errors naming the key
@pytest.mark.parametrize(
    "key, value, fragment",
    [
        ("k1", 10**400, "within the float range"),
        ("M", 1e-308, "magnitude"),
        ("k2", 1e308, "magnitude"),
        ("L", 1e300, "magnitude"),
        ("c1", 1e-300, "magnitude"),
        ("H", True, "finite number"),
    ],
)
def test_absurd_numbers_name_their_key(key, value, fragment) -> None:
    with pytest.raises(ScenarioError) as info:
        preset("cycloidal-v0.01").replace(machine={key: value})
    one_line(info.value, f"machine.{key}", fragment)


def test_tiny_peak_fraction_names_the_key_and_the_reference_reports_failure() -> None:
    with pytest.raises(ScenarioError) as info:
        short(profile="asymmetric-cycloidal", peak_fraction=1e-300)
    one_line(info.value, "motion.peak_fraction", "magnitude")
    import feeddrive_reference

    # past the checks, as a caller of the reference alone could: the solver fails before its
    # first step, and its error message must still be built (it used to fail on a list)
    sc = preset("asymmetric-r0.25")
    absurd = dataclasses.replace(
        sc,
        motion=dataclasses.replace(
            sc.motion, options=(("duration", 80.0), ("peak_fraction", 1e-300))
        ),
        simulation=dataclasses.replace(sc.simulation, output_step=0.005, timestep=0.005 / 3),
    )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # numpy overflows on this input
        with pytest.raises(feeddrive_reference.ReferenceDivergenceError) as info:
            feeddrive_reference.simulate(absurd)
    one_line(info.value, "diverged after t = 0")


def test_numpy_scalars_are_numbers() -> None:
    sc = preset("cycloidal-v0.01")
    assert sc.replace(machine={"M": np.float32(0.125)}).machine.M == 0.125
    assert sc.replace(simulation={"t_end": np.int64(100)}).simulation.t_end == 100.0
    p = feeddrive_mj.motion.program(
        "cycloidal", np.float64(0.4), np.float32(0.5), duration=np.int16(8)
    )
    assert p.duration == 8.0 and p.s_end == np.float32(0.5)
    with pytest.raises(ScenarioError, match="machine.M"):
        sc.replace(machine={"M": np.bool_(True)})


def test_engines_must_be_given_once_and_registered() -> None:
    with pytest.raises(ScenarioError, match="engines: give at least one"):
        feeddrive_mj.run("cycloidal-v0.01", engines=[])
    with pytest.raises(ScenarioError, match="named twice"):
        feeddrive_mj.run("cycloidal-v0.01", engines="reference,reference:corrected")
    with pytest.raises(ScenarioError, match="engines: 'bogus' is not one of mujoco"):
        feeddrive_mj.run("cycloidal-v0.01", engines="mujoco,bogus")


def test_rtol_range_is_what_scipy_honours() -> None:
    lo, hi = RTOL_RANGE
    d = short_dict()
    d["simulation"]["rtol"] = lo / 2
    with pytest.raises(ScenarioError, match="simulation.rtol"):
        scenario_from_dict(d)
    d["simulation"]["rtol"] = lo
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # SciPy warns when it clamps rtol
        out = feeddrive_mj.run(scenario_from_dict(d), engines="reference").reference
    assert out.info["rtol"] == lo


@pytest.mark.parametrize(
    "content, fragment",
    [
        (b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR", "not UTF-8 text"),
        ("[machine]\nm = 1.0\n".encode("utf-16"), "UTF-16"),
        (b"[machine]\x00\n", "NUL"),
        (b"x" * (2 << 20), "too large"),
    ],
)
def test_files_that_are_not_scenarios_name_the_file(tmp_path, content, fragment) -> None:
    path = tmp_path / "bad.toml"
    path.write_bytes(content)
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    one_line(info.value, str(path), fragment)


def test_a_utf8_bom_is_read(tmp_path) -> None:
    path = tmp_path / "bom.toml"
    path.write_bytes(b"\xef\xbb\xbf" + PRESETS["cycloidal-v0.01"].toml().encode())
    assert load_scenario(path) == preset("cycloidal-v0.01")  # the file names itself


def test_a_fifo_is_refused_without_opening_it(tmp_path) -> None:
    fifo = tmp_path / "pipe.toml"
    os.mkfifo(fifo)  # opening it for reading would block until a writer came
    with pytest.raises(ScenarioError) as info:
        load_scenario(fifo)
    one_line(info.value, str(fifo), "not a regular file")
    with pytest.raises(ScenarioError, match="is a folder"):
        load_scenario(tmp_path)


def test_docs_scenario_table_matches_the_code() -> None:
    """Each machine row of docs/scenario.md states its keys' rule as the code checks it."""
    text = (ROOT / "docs" / "scenario.md").read_text(encoding="utf-8")
    wording = {"pos": "> 0", "nonneg": ">= 0"}
    rows = [r for r in text.splitlines() if r.startswith("|") and "`" in r]
    seen = set()
    for row in rows:
        cells = [c.strip() for c in row.strip("|").split("|")]
        keys = re.findall(r"`([A-Za-z_0-9]+)`", cells[1])
        for key in keys:
            if cells[0] in ("`machine`", "") and key in MACHINE_FIELDS and key not in seen:
                rule = MACHINE_FIELDS[key][2]
                allowed = cells[3].replace(f"0 <= {key}", ">= 0")
                if rule in wording:
                    assert wording[rule] in allowed, f"{key}: {cells[3]!r} vs rule {rule}"
                    assert wording["nonneg" if rule == "pos" else "pos"] not in allowed, key
                seen.add(key)
    assert seen == set(MACHINE_FIELDS)
    lo, hi = RTOL_RANGE
    assert f"{lo:.6g}" in text and f"{hi:g}" in text
    assert f"{MAGNITUDE_RANGE[0]:g}" in text and f"{MAGNITUDE_RANGE[1]:g}" in text


# ----------------------------------------------------------------- 5. folders never mix
def test_output_folder_is_complete_or_absent(tmp_path, monkeypatch) -> None:
    res = feeddrive_mj.run(short())
    out = tmp_path / "run"
    res.write(out, plot=False)
    first = sorted(p.name for p in out.iterdir())
    assert first == ["mujoco.csv", "reference.csv", "scenario.toml", "summary.json"]
    with pytest.raises(ScenarioError, match="not empty"):
        res.write(out, plot=False)
    ref_only = RunResult(res.scenario, {"reference:corrected": res.reference})
    ref_only.write(out, plot=False, replace=True)  # replaced whole: no stale mujoco.csv
    assert sorted(p.name for p in out.iterdir()) == ["reference.csv", "scenario.toml",
                                                      "summary.json"]  # fmt: skip
    assert list(json.loads((out / "summary.json").read_text())["engines"]) == [
        "reference:corrected"
    ]
    (out / "notes.txt").write_text("mine")
    with pytest.raises(ScenarioError, match="notes.txt"):
        ref_only.write(out, plot=False, replace=True)

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr("feeddrive_mj.viz.plots.save_response_figure", interrupted)
    with pytest.raises(KeyboardInterrupt):
        res.write(tmp_path / "never", plot=True)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]  # no temporary folder left


def test_a_folder_filled_meanwhile_is_not_mixed(tmp_path) -> None:
    target = tmp_path / "run"
    with pytest.raises(output.OutputError, match="filled by another run"):
        with output.staged_folder(target) as (tmp, _):
            (tmp / "summary.json").write_text("{}")
            target.mkdir()
            (target / "mujoco.csv").write_text("the other run's")
    assert [p.name for p in target.iterdir()] == ["mujoco.csv"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]


@pytest.mark.parametrize(
    "make, fragment",
    [
        (lambda p: "", "empty path"),
        (lambda p: str(p / "file" / "run"), "is a file"),
        (lambda p: str(p / "file"), "is a file, not a folder"),
        (lambda p: ".", "current folder"),
    ],
)
def test_bad_out_is_refused_before_the_run(tmp_path, make, fragment) -> None:
    (tmp_path / "file").write_text("x")
    with pytest.raises(ScenarioError) as info:
        output.check_target(make(tmp_path))
    one_line(info.value, "--out", fragment)
    assert "Errno" not in str(info.value)


def test_summary_is_byte_identical_between_identical_runs(tmp_path) -> None:
    a = feeddrive_mj.run(short())
    b = feeddrive_mj.run(short())
    a.write(tmp_path / "a", plot=False)
    b.write(tmp_path / "b", plot=False)
    for name in ("summary.json", "scenario.toml", "mujoco.csv", "reference.csv"):
        assert (tmp_path / "a" / name).read_bytes() == (tmp_path / "b" / name).read_bytes(), name
    assert "wall_time" not in (tmp_path / "a" / "summary.json").read_text()


# ----------------------------------------------------------------- interrupts
# SIGTERM, not SIGINT: a test suite started in the background (``pytest &`` in a script) has
# SIGINT ignored, and an ignored signal stays ignored (interrupts.handling).
needs_sigterm = pytest.mark.skipif(
    signal.getsignal(signal.SIGTERM) == signal.SIG_IGN, reason="SIGTERM is ignored here"
)


@needs_sigterm
def test_a_swallowed_interrupt_is_raised_again() -> None:
    with interrupts.handling():
        try:  # what MuJoCo's import does to a KeyboardInterrupt (docs/reliability.md)
            os.kill(os.getpid(), signal.SIGTERM)
            for _ in range(1000):
                pass
        except KeyboardInterrupt:
            pass
        assert interrupts.pending() == signal.SIGTERM
        with pytest.raises(KeyboardInterrupt):
            interrupts.raise_if_pending()


@needs_sigterm
def test_deferred_interrupts_arrive_after_the_block() -> None:
    with interrupts.handling():
        reached = False
        with pytest.raises(KeyboardInterrupt):
            with interrupts.deferred():
                os.kill(os.getpid(), signal.SIGTERM)
                for _ in range(1000):
                    pass
                reached = True
        assert reached


def test_the_reference_refuses_a_tolerance_scipy_would_clamp() -> None:
    import feeddrive_reference

    with pytest.raises(ValueError, match="rtol: must be at least"):
        feeddrive_reference.simulate(short(), rtol=1e-15)
