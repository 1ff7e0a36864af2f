"""Hostile input on sweep, design, modes, program and video (docs/reliability.md): each defect
found by trying the commands as a hostile user would has a test here, and hypothesis generates
sweep files, design options and mode position lists, valid and invalid.

Every outcome is a result that uses every input, or one line naming the key, file or option
(exit 2), never a traceback, a hang or exit 0 with an input ignored. The command-line tests
call ``main`` in this process; subprocesses only where the signals are the point.
"""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from feeddrive_mj.checks import ScenarioError
from feeddrive_mj.cli import main
from feeddrive_mj.inputs.presets import preset
from feeddrive_mj.inputs.scenario import scenario_from_dict
from feeddrive_mj.inputs.sweep import EXCLUSIVE, load_sweep, scenario_id, sweep_from_dict
from feeddrive_mj.motion.shaper import MIN_IMPULSE_WEIGHT, ShaperSpec, combined, max_damping
from feeddrive_mj.provenance import json_ready
from feeddrive_mj.runs import budget as budget_mod
from feeddrive_mj.runs.executor import worker_count
from feeddrive_mj.runs.modes import MAP_BUDGET, check_map_cost, map_positions
from feeddrive_mj.runs.scenarios import MODES
from feeddrive_mj.runs.sweep import PointTask, cause, causes, plan_sweep, run_point, run_sweep

HERE = Path(__file__).parent
REF = ("reference:corrected",)
SETTINGS = settings(
    max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)


def one_error_line(capsys) -> str:
    """The one line a refused command printed (and nothing else on stderr but estimates)."""
    err = [ln for ln in capsys.readouterr().err.splitlines() if ln.startswith("feeddrive:")]
    assert len(err) == 1, err
    return err[0]


def sweep_dict(axes: dict[str, Any], base: dict[str, Any] | None = None) -> dict[str, Any]:
    return {"base": base or {"preset": "cycloidal-v0.04"}, "sweep": axes}


# ---------------------------------------------------------------------------------------------
# Wrong results with exit 0
# ---------------------------------------------------------------------------------------------


@pytest.mark.slow
def test_a_sweep_point_that_run_would_fail_is_an_error_row() -> None:
    # rtol = 1e-3 makes the reference differ from MuJoCo by far more than AGREEMENT_BOUND
    # (1e-4): `run` exits 1 on it, so the sweep's rows are errors carrying run's message
    sc = preset("cycloidal-v0.04").replace(simulation={"rtol": 1e-3, "t_end": 30.0})
    out = run_point(PointTask("x", sc, ("reference:corrected", "mujoco")))
    assert [r["status"] for r in out.rows] == ["error", "error"]
    assert all("disagree: deflection NRMSE" in r["message"] for r in out.rows)
    assert all(r["message"].startswith("RunCheckError: ") for r in out.rows)


def test_the_run_id_covers_the_samples_of_a_move_file(tmp_path: Path) -> None:
    move = tmp_path / "move.csv"
    data = preset("cycloidal-v0.01").to_dict()
    data["motion"] = {"profile": "tabulated", "file": str(move)}
    move.write_text("t,s\n0,0.4\n40,0.6\n80,0.8\n")
    first = scenario_id(scenario_from_dict(data))
    move.write_text("t,s\n0,0.4\n40,0.61\n80,0.8\n")  # same path, other samples
    second = scenario_id(scenario_from_dict(data))
    assert first != second
    move.write_text("t,s\n0,0.4\n40,0.6\n80,0.8\n")
    assert scenario_id(scenario_from_dict(data)) == first  # the samples decide, not the date


@pytest.mark.parametrize("kind", ["ZV", "ZVD", "ZVDD"])
def test_shapers_whose_impulses_degenerate_are_refused(kind: str) -> None:
    data = preset("cycloidal-v0.01").to_dict()
    data["motion"]["shaper"] = {"type": kind, "frequency": 1.0, "damping_ratio": 0.999999}
    with pytest.raises(ScenarioError, match=r"^motion\.shaper\.damping_ratio: at 0\.999999"):
        scenario_from_dict(data)
    # just inside the limit the weakest impulse keeps its least weight, and the move is valid
    data["motion"]["shaper"]["damping_ratio"] = max_damping(kind)
    A, _ = combined(scenario_from_dict(data).motion.shapers)
    assert A.min() >= MIN_IMPULSE_WEIGHT * (1 - 1e-9)  # rounding of the limit itself


def test_an_impulse_of_no_weight_never_sets_the_stop() -> None:
    spec = ShaperSpec("ZV", frequency=1.0, damping_ratio=0.0)
    A, t = combined((spec,))
    assert A.size == 2 and t[-1] > 0
    # a zero weight (which the checks refuse to make) would be dropped, not kept at its time
    from feeddrive_mj.motion import shaper as shaper_mod

    orig = shaper_mod.impulses
    try:
        shaper_mod.impulses = lambda s: (np.array([1.0, 0.0]), np.array([0.0, 5.0]))
        A0, t0 = shaper_mod.combined((spec,))
    finally:
        shaper_mod.impulses = orig
    assert list(t0) == [0.0] and list(A0) == [1.0]


@pytest.mark.parametrize("where", ["base", "sweep"])
def test_a_quoted_and_a_dotted_key_for_one_key_are_refused(where: str) -> None:
    base = {"preset": "cycloidal-v0.04"}
    axes: dict[str, Any] = {"machine.mu": [0.1, 0.2]}
    table = base if where == "base" else axes
    table["machine.M"] = 0.05 if where == "base" else [0.05]
    table["machine"] = {"M": 0.06 if where == "base" else [0.06]}
    with pytest.raises(ScenarioError, match=rf"^\[{where}\] machine\.M: given twice"):
        sweep_from_dict(sweep_dict(axes, base), HERE)


def test_video_compare_refuses_mode_and_at(tmp_path: Path, capsys) -> None:
    out = str(tmp_path / "v.mp4")
    args = ["video", "--compare", "cycloidal-v0.01", "cycloidal-v0.02", "--out", out]
    assert main([*args, "--mode", "9", "--at", "0.4"]) == 2
    assert one_error_line(capsys).startswith("feeddrive: error: --mode: not with --compare")
    assert main([*args, "--at", "0.4"]) == 2
    assert one_error_line(capsys).startswith("feeddrive: error: --at: not with --compare")
    assert not Path(out).exists()


# ---------------------------------------------------------------------------------------------
# design: options, folders and cost before the first run
# ---------------------------------------------------------------------------------------------


@pytest.fixture
def fake_design(monkeypatch, tmp_path: Path):
    """``feeddrive design`` with the study replaced by a recorder: what reaches it."""
    from feeddrive_mj.design import report

    calls: list[dict[str, Any]] = []

    def design(scenario, out, engines, settings, optimize, **kw):
        calls.append({"settings": settings, "optimize": optimize, "engines": engines, **kw})
        path = tmp_path / "design.json"
        path.write_text(json.dumps({"ranking": {}}))
        return {"design.json": path}

    monkeypatch.setattr(report, "design", design)
    return calls


@SETTINGS
@given(
    optimize=st.booleans(),
    band=st.none() | st.sampled_from(["0", "0.1", "0.49", "0.5", "-0.1", "1", "nan", "x", "inf"]),
    workers=st.none() | st.sampled_from(["1", "2", "0", "-1", "x"]),
    engines=st.none() | st.sampled_from(["reference,mujoco", "reference", "mujoco", "neither"]),
    budget=st.none() | st.sampled_from(["2", "0", "-1", "nan", "1e3"]),
)
def test_design_options_are_used_or_refused(
    fake_design, tmp_path: Path, capsys, optimize, band, workers, engines, budget
) -> None:
    argv = ["design", "--preset", "cycloidal-v0.01", "--out", str(tmp_path / "d")]
    argv += ["--optimize"] if optimize else []
    options = (("--optimize-band", band), ("--workers", workers), ("--budget", budget))
    for option, value in (*options, ("--engines", engines)):
        if value is not None:
            argv += [option, value]
    fake_design.clear()
    capsys.readouterr()
    try:
        status = main(argv)
    except SystemExit as exc:  # argparse's usage errors: exit 2, one line
        status = exc.code
    err = capsys.readouterr().err.strip().splitlines()
    ok_band = band is None or (band in ("0", "0.1", "0.49") and optimize)
    ok = (
        ok_band
        and workers in (None, "1", "2")
        and engines != "neither"
        and budget in (None, "2", "1e3")
    )
    if ok:
        assert status == 0 and len(fake_design) == 1, err
        call = fake_design[0]
        named = {"reference": ["reference:corrected"]}.get(engines, engines)
        expected = None if engines is None else named
        if engines == "reference,mujoco":
            expected = ["reference:corrected", "mujoco"]
        elif engines == "mujoco":
            expected = ["mujoco"]
        assert call["optimize"] == optimize and call["engines"] == expected
        assert call["settings"].optimize_band == (float(band) if band else 0.0)
        assert call["workers"] == (int(workers) if workers else None)
        assert call["budget"] == (float(budget) if budget else 1.0)
    else:
        assert status == 2 and not fake_design
        assert len(err) == 1 and err[0].startswith("feeddrive"), err
        assert "Traceback" not in err[0]


def test_the_design_refuses_a_band_without_the_optimizer_in_python_too() -> None:
    from feeddrive_mj.design.job import run_design
    from feeddrive_mj.design.settings import Settings

    with pytest.raises(ScenarioError, match=r"^optimize_band: only with optimize=True"):
        run_design("cycloidal-v0.01", settings=Settings(optimize_band=0.1), optimize=False)


def test_design_checks_out_before_any_run(tmp_path: Path, capsys) -> None:
    afile = tmp_path / "afile"
    afile.write_text("x")
    t0 = time.perf_counter()
    assert main(["design", "--preset", "cycloidal-v0.01", "--out", str(afile)]) == 2
    assert one_error_line(capsys) == f"feeddrive: error: --out: {afile} is a file, not a folder"
    busy = tmp_path / "busy"
    busy.mkdir()
    (busy / "mine.txt").write_text("keep")
    assert main(["design", "--preset", "cycloidal-v0.01", "--out", str(busy)]) == 2
    assert "is not empty" in one_error_line(capsys)
    assert (busy / "mine.txt").read_text() == "keep"
    del t0


@pytest.mark.slow
def test_a_design_beyond_the_budget_is_refused_before_the_first_run(tmp_path: Path, capsys):
    data = preset("cycloidal-v0.01").to_dict()
    data["motion"]["duration"] = 2e4
    data["simulation"]["t_end"] = 3e4
    path = tmp_path / "long.toml"
    path.write_text(scenario_from_dict(data).to_toml())
    assert main(["design", str(path), "--out", str(tmp_path / "d"), "--no-robustness"]) == 2
    line = one_error_line(capsys)
    assert line.startswith("feeddrive: error: motion.duration: the design's runs of a move")
    assert "raise the budget (--budget" in line
    assert not (tmp_path / "d").exists()


def test_the_design_budget_counts_its_runs() -> None:
    from feeddrive_mj.design.job import design_cost
    from feeddrive_mj.design.plan import given_tasks
    from feeddrive_mj.design.settings import Settings, numerics

    sc = preset("cycloidal-v0.01")
    num = numerics(sc.machine, 1.0, Settings())
    engines = ("reference:corrected", "mujoco")
    tasks = given_tasks(sc, engines, num)
    total = design_cost(tasks, engines, Settings(), False, 1.0)
    # the benchmark's design of this preset makes 360 engine runs (docs/benchmarks.md)
    assert 300 <= total.runs <= 450
    with pytest.raises(ScenarioError, match=r"^design: about .* more than the budget"):
        budget_mod.check_total(total, "design", total.ratio() / 2)


# ---------------------------------------------------------------------------------------------
# Cost: sweeps and maps estimated and refused before they start
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("axes", "fragment"),
    [
        ({"machine.mu": {"start": 0.1, "stop": 0.2, "num": 10**9}}, "machine.mu.num: 1000000000"),
        (
            {
                "machine.mu": {"start": 0.1, "stop": 0.2, "num": 100_000},
                "machine.M": {"start": 0.03, "stop": 0.1, "num": 100_000},
            },
            "the grid has 1e+10 points",
        ),
        ({"mode": "sample", "n": 10**12, "seed": 1, "machine.mu": {"low": 0, "high": 1}}, "n: "),
    ],
)
def test_huge_sweeps_are_refused_before_anything_is_made(axes, fragment) -> None:
    t0 = time.process_time()
    with pytest.raises(ScenarioError, match="more than the budget of 100000 points") as info:
        sweep_from_dict(sweep_dict(axes), HERE)
    assert fragment in str(info.value)
    assert "--budget" in str(info.value)
    assert time.process_time() - t0 < 60  # not a timing assertion: a bound against a hang


def test_a_sweep_beyond_the_study_budget_is_refused_with_its_estimate(monkeypatch) -> None:
    sweep = sweep_from_dict(
        sweep_dict({"machine.mu": {"start": 0.02, "stop": 0.3, "num": 60}}), HERE
    )
    engines = ("reference:corrected", "mujoco")
    total = plan_sweep(sweep, range(len(sweep.points)), engines)
    assert total.runs == 60 and total.rk4_steps > 0 and total.reference_fev > 0
    one = budget_mod.estimate(sweep.points[0].scenario, engines)
    assert total.rk4_steps == pytest.approx(60 * one.rk4_steps, rel=0.05)
    for key in budget_mod.STUDY_BUDGET:  # a study budget that admits half of the sweep
        monkeypatch.setitem(budget_mod.STUDY_BUDGET, key, getattr(total, key) / 2)
    with pytest.raises(ScenarioError, match=r"^sweep: its first \d+ of 60 runs alone need") as e:
        plan_sweep(sweep, range(60), engines)
    suggested = float(str(e.value).rsplit("--budget ", 1)[1].rstrip(")"))
    assert 2 <= suggested <= 5  # the next 1-2-5 step above the need, about 2
    assert plan_sweep(sweep, range(60), engines, suggested).runs == 60  # and it admits it


def test_a_sweep_point_beyond_a_runs_budget_is_refused_like_run(tmp_path: Path, capsys) -> None:
    path = tmp_path / "s.toml"
    path.write_text(
        '[base]\npreset = "cycloidal-v0.04"\n[sweep]\n"simulation.t_end" = [40.0, 1e6]\n'
    )
    assert main(["sweep", str(path), "--out", str(tmp_path / "o"), "--no-progress"]) == 2
    line = one_error_line(capsys)
    assert "point 1 (simulation.t_end = 1000000.0): simulation.t_end: the run would need" in line
    assert not (tmp_path / "o").exists()


def test_modes_refuses_a_map_beyond_its_budget(tmp_path: Path, capsys) -> None:
    argv = ["modes", "--preset", "cycloidal-v0.01", "--out", str(tmp_path / "m")]
    assert main([*argv, "--positions", "100000"]) == 2
    line = one_error_line(capsys)
    assert line.startswith("feeddrive: error: --positions: 100000 positions on 2 engines")
    assert "--budget 20" in line
    assert not (tmp_path / "m").exists()


@SETTINGS
@given(
    at=st.none()
    | st.lists(
        st.floats(allow_nan=True, allow_infinity=True, width=64) | st.floats(0.0, 0.8),
        min_size=0,
        max_size=12,
    ),
    count=st.none() | st.integers(-3, 3 * MAP_BUDGET),
    engines=st.sampled_from([("reference:corrected",), ("reference:corrected", "mujoco")]),
)
def test_mode_position_lists_are_used_or_refused(at, count, engines) -> None:
    sc = preset("cycloidal-v0.01")  # L - l = 0.8
    try:
        check_map_cost(count, at, engines)
        positions = map_positions(sc, at=at, count=count)
    except ScenarioError as exc:
        msg = str(exc)
        assert "\n" not in msg and msg.split(":")[0] in ("at", "positions", "--at", "--positions")
        return
    if at is not None:
        assert count is None and positions == tuple(at)  # every position used, as given
        assert all(0.0 <= s <= 0.8 for s in positions)
    else:
        n = 41 if count is None else count
        assert len(positions) == n and positions[0] == 0.0 and positions[-1] == 0.8
    assert len(positions) * len(engines) <= MAP_BUDGET


def test_modes_json_is_strict_json() -> None:
    assert json_ready({"a": math.inf, "b": [np.float64(-math.inf), math.nan, 1.5]}) == {
        "a": None,
        "b": [None, None, 1.5],
    }
    text = json.dumps(json_ready({"x": np.float64(math.inf)}), allow_nan=False)
    assert json.loads(text, parse_constant=lambda c: pytest.fail(c)) == {"x": None}


# ---------------------------------------------------------------------------------------------
# Sweep files (hypothesis) and the exclusive pairs
# ---------------------------------------------------------------------------------------------

#: Keys an axis may give (valid values drawn per key) and keys that are not the scenario's.
AXIS_KEYS = {
    "machine.mu": st.floats(0.0, 0.3),
    "machine.M": st.floats(0.03, 0.12),
    "motion.v_max": st.floats(0.02, 0.06),
    "motion.duration": st.floats(15.0, 30.0),
    "simulation.t_end": st.floats(40.0, 60.0),
}
BAD_KEYS = ["machine.nope", "motion", "sim.t_end", "machine.mu.x", "units.length.x"]


@st.composite
def sweep_files(draw: st.DrawFn) -> dict[str, Any]:
    keys = draw(st.lists(st.sampled_from(list(AXIS_KEYS) + BAD_KEYS), min_size=0, max_size=3))
    mode = draw(st.sampled_from(["grid", "zip", "sample", "bogus", None]))
    axes: dict[str, Any] = {} if mode is None else {"mode": mode}
    for key in dict.fromkeys(keys):
        values = AXIS_KEYS.get(key, st.floats(0.0, 1.0))
        axes[key] = draw(
            st.lists(values, min_size=0, max_size=3, unique=True)
            | st.fixed_dictionaries(
                {"start": values, "stop": values, "num": st.integers(-1, 4) | st.just(10**9)}
            )
            | st.fixed_dictionaries({"low": values, "high": values})
            | st.sampled_from(["x", 1, None, True])
        )
    if mode == "sample":
        axes["n"] = draw(st.integers(-1, 4))
        axes["seed"] = draw(st.integers(0, 3) | st.just("x"))
    dotted = [k for k in keys if k in AXIS_KEYS]
    if dotted and draw(st.booleans()):  # the same key quoted and dotted: refused
        section, name = dotted[0].split(".")
        axes[section] = {name: [0.1]}
    base: dict[str, Any] = {"preset": "cycloidal-v0.04"}
    if draw(st.booleans()):
        base["unset"] = draw(st.sampled_from([[], ["motion.duration"], ["machine.nope"], "x"]))
    if draw(st.booleans()):
        base[draw(st.sampled_from(list(AXIS_KEYS)))] = draw(st.floats(0.02, 0.05))
    return sweep_dict(axes, base)


@SETTINGS
@given(data=sweep_files())
def test_sweep_files_give_points_that_use_every_value_or_one_line(data) -> None:
    try:
        sweep = sweep_from_dict(data, HERE, budget=0.001)  # at most 100 points
    except ScenarioError as exc:
        msg = str(exc)
        assert "\n" not in msg and msg
        head = msg.split(":")[0]
        assert head.startswith(("[", "point ", "sweep file", "budget")) or "." in head, msg
        return
    assert 1 <= len(sweep.points) <= 100
    overrides = {k: v for k, v in data["base"].items() if k not in ("preset", "unset")}
    for i in range(len(sweep.points)):
        point = sweep.points[i]
        d = point.scenario.to_dict()
        given_here = {**overrides, **dict(point.values)}
        for key, value in given_here.items():  # nothing given is ignored
            section, name = key.split(".")
            assert d[section][name] == pytest.approx(value, rel=1e-14), key
            for pair in EXCLUSIVE:  # the other key of a pair is gone unless given too
                if key in pair:
                    other = next(k for k in pair if k != key)
                    if other not in given_here:
                        assert other.split(".")[1] not in d[other.split(".")[0]]


#: A sweep over v_max of a preset timed by its duration, with no ``unset``.
V_MAX_SWEEP = (
    '[base]\npreset = "cycloidal-v0.01"\n"simulation.t_end" = 60.0\n'
    '[sweep]\n"motion.v_max" = [0.02, 0.04]\n'
)


def test_a_sweep_over_v_max_of_a_preset_timed_by_duration_runs_with_no_unset(
    tmp_path: Path,
) -> None:
    path = tmp_path / "v.toml"
    path.write_text(V_MAX_SWEEP)
    sweep = load_sweep(path)
    assert sweep.replaced == (("motion.v_max", "motion.duration"),)
    for p, v in zip(sweep.points, (0.02, 0.04), strict=True):
        assert p.scenario.motion.v_max == v and p.scenario.motion.duration is None
        assert p.scenario.motion.T == pytest.approx(2 * 0.4 / v)  # the cycloid: T = 2 D / v_max


@pytest.mark.slow
def test_the_v_max_sweep_of_a_duration_preset_runs_and_records_the_replaced_key(
    tmp_path: Path,
) -> None:
    path = tmp_path / "v.toml"
    path.write_text(V_MAX_SWEEP)
    sweep = load_sweep(path)
    report = run_sweep(sweep, tmp_path / "o", REF, workers=1, progress=False, figures=False)
    assert report.errors == 0 and report.ran == 2
    meta = json.loads((tmp_path / "o" / "sweep.json").read_text())
    assert meta["replaced"] == [{"key": "motion.v_max", "replaces": "motion.duration"}]
    assert meta["base"]["motion"]["duration"] == 80.0  # the base as given, recorded


# ---------------------------------------------------------------------------------------------
# Shaped presets, error rows and their causes
# ---------------------------------------------------------------------------------------------


@pytest.mark.slow
def test_a_sweep_of_a_shaped_preset_resolves_each_point_as_run_does() -> None:
    sweep = sweep_from_dict(  # loaded as `feeddrive sweep` loads it: with the modal provider
        sweep_dict({"machine.mu": [0.05, 0.1]}, {"preset": "constant-acceleration-v0.01-zv"}),
        HERE,
        modes=MODES,
    )
    plan_sweep(sweep, range(2), REF)  # the budget sees the shaped (longer) move
    out = run_point(PointTask(sweep.points[0].run_id, sweep.points[0].scenario, REF))
    assert [r["status"] for r in out.rows] == ["ok"], out.rows


def test_error_rows_are_counted_by_cause() -> None:
    import pyarrow as pa

    msgs = [
        "RunCheckError: motion.duration: disagree: NRMSE 6.1e-3 > 1e-4 (time step 0.01)",
        "RunCheckError: motion.duration: disagree: NRMSE 2.5e-3 > 1e-4 (time step 0.02)",
        "ScenarioError: motion.shaper.mode: the machine has 5 modes, got mode = 9",
        "",
    ]
    table = pa.table({"status": ["error", "error", "error", "ok"], "message": msgs})
    found = causes(table)
    assert list(found.values()) == [2, 1]
    assert next(iter(found)) == cause(msgs[0]) == cause(msgs[1])


# ---------------------------------------------------------------------------------------------
# Unbounded reads and the smaller defects
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("kind", ["fifo", "device", "large"])
def test_sweep_and_move_files_must_be_small_regular_files(tmp_path: Path, kind, capsys) -> None:
    def make(name: str) -> Path:
        path = tmp_path / name
        if kind == "fifo":
            os.mkfifo(path)
        elif kind == "device":
            return Path("/dev/zero")
        else:
            with open(path, "wb") as fh:  # sparse: nothing is written
                fh.truncate(64 << 20)
        return path

    sweep = make("s.toml")
    assert main(["sweep", str(sweep), "--out", str(tmp_path / "o")]) == 2
    assert one_error_line(capsys).startswith(f"feeddrive: error: {sweep}: ")
    data = preset("cycloidal-v0.01").to_dict()
    data["motion"] = {"profile": "tabulated", "file": str(make("m.csv"))}
    with pytest.raises(ScenarioError, match=r"^motion\.file: .*(not a regular|too large)"):
        scenario_from_dict(data)


def test_move_file_numbers_are_plain_decimals(tmp_path: Path) -> None:
    data = preset("cycloidal-v0.01").to_dict()
    move = tmp_path / "m.csv"
    data["motion"] = {"profile": "tabulated", "file": str(move)}
    for bad in ("8_0", "0x10", "1e", "--1", "١"):
        move.write_text(f"t,s\n0,0.4\n{bad},0.8\n")
        with pytest.raises(ScenarioError, match=r"line 3: t = .* is not a number"):
            scenario_from_dict(data)
    move.write_text("t,s\n0,0.4\n8.0e1,0.8\n")
    assert scenario_from_dict(data).motion.T == 80.0


def test_a_tabulated_move_that_touches_the_end_of_the_base_is_on_it(tmp_path: Path) -> None:
    # out to s = L - l = 0.8 and back, symmetric: V = 0 at the middle sample, where the spline
    # evaluates to 0.8 plus a rounding error (refused by 1 ulp before the tolerance)
    data = preset("cycloidal-v0.01").to_dict()
    move = tmp_path / "m.csv"
    data["motion"] = {"profile": "tabulated", "file": str(move)}
    rows = ((0, 0.4), (20, 0.6), (40, 0.8), (60, 0.6), (80, 0.4))
    move.write_text("t,s\n" + "".join(f"{t},{s!r}\n" for t, s in rows))
    assert scenario_from_dict(data).motion.T == 80
    move.write_text("t,s\n" + "".join(f"{t},{s + 1e-6 * (t == 40)!r}\n" for t, s in rows))
    with pytest.raises(ScenarioError, match="leaves the base"):  # a micro-step past: refused
        scenario_from_dict(data)


def test_local_workers_never_outnumber_the_points() -> None:
    assert worker_count(16, 3) == 3


@pytest.mark.slow
def test_a_dask_local_cluster_starts_no_more_workers_than_points() -> None:
    from feeddrive_mj.runs.executor import open_executor

    with open_executor(16, "local", n_items=3) as ex:
        workers = ex._client.scheduler_info()["workers"]
    assert len(workers) == 3


ORPHAN = textwrap.dedent(
    """
    import os, sys, time
    from feeddrive_mj.runs.executor import _pool
    pool = _pool(2)
    futures = [pool.submit(time.sleep, 600) for _ in range(2)]
    time.sleep(0.5)
    print(" ".join(str(p) for p in pool._processes), flush=True)
    time.sleep(600)
    """
)


def test_workers_end_when_their_parent_is_killed() -> None:
    proc = subprocess.Popen([sys.executable, "-c", ORPHAN], stdout=subprocess.PIPE, text=True)
    try:
        pids = [int(p) for p in proc.stdout.readline().split()]
        assert len(pids) == 2
        for pid in pids:
            os.kill(pid, 0)  # alive
        proc.send_signal(signal.SIGKILL)
        proc.wait(10)
        deadline = time.monotonic() + 10  # a bound, not a timing: PDEATHSIG acts at once
        alive = set(pids)
        while alive and time.monotonic() < deadline:
            for pid in list(alive):
                try:
                    os.kill(pid, 0)
                    os.waitpid(pid, os.WNOHANG)  # not our child: ChildProcessError
                except ProcessLookupError:
                    alive.discard(pid)
                except ChildProcessError:
                    pass
            time.sleep(0.05)
        assert not alive, f"workers {sorted(alive)} outlived their parent"
    finally:
        proc.kill()
        proc.wait(10)
        proc.stdout.close()


# ---------------------------------------------------------------------------------------------
# Mixed folders: one writer for every command
# ---------------------------------------------------------------------------------------------


GRID = '[base]\npreset = "cycloidal-v0.04"\n"simulation.t_end" = 30.0\n[sweep]\n'


@pytest.mark.slow
def test_a_sweep_resumes_only_into_the_same_sweep(tmp_path: Path, capsys) -> None:
    first = tmp_path / "a.toml"
    first.write_text(GRID + '"machine.mu" = [0.05]\n')
    other = tmp_path / "b.toml"
    other.write_text(GRID.replace("30.0", "31.0") + '"machine.mu" = [0.05]\n')
    out = tmp_path / "o"
    argv = ["--out", str(out), "--engines", "reference", "--no-progress", "--no-figures"]
    assert main(["sweep", str(first), *argv]) == 0
    assert main(["sweep", str(first), *argv]) == 0  # the same sweep: resumed, nothing run
    assert "ran 0, skipped 1" in capsys.readouterr().out
    assert main(["sweep", str(other), *argv]) == 2  # another base: refused
    assert "holds another sweep" in one_error_line(capsys)
    assert main(["sweep", str(other), *argv, "--replace"]) == 0  # replaced whole
    meta = json.loads((out / "sweep.json").read_text())
    assert meta["base"]["simulation"]["t_end"] == 31.0
    assert len(list((out / "parts").iterdir())) == 1


@pytest.mark.parametrize("command", ["sweep", "modes", "design", "reproduce"])
def test_every_command_refuses_a_folder_that_is_not_its_own(
    tmp_path: Path, capsys, command: str
) -> None:
    out = tmp_path / "o"
    out.mkdir()
    (out / "summary.json").write_text("{}")  # a run's folder
    sweep = tmp_path / "s.toml"
    sweep.write_text(GRID + '"machine.mu" = [0.05]\n')
    argv = {
        "sweep": ["sweep", str(sweep), "--engines", "reference"],
        "modes": ["modes", "--preset", "cycloidal-v0.01"],
        "design": ["design", "--preset", "cycloidal-v0.01"],
        "reproduce": ["reproduce"],
    }[command]
    for extra in ([], ["--replace"]):
        assert main([*argv, "--out", str(out), *extra]) == 2
        line = one_error_line(capsys)
        assert line.startswith(f"feeddrive: error: --out: {out} ")
    assert sorted(p.name for p in out.iterdir()) == ["summary.json"]


@pytest.mark.slow
def test_ctrl_c_under_a_local_cluster_prints_one_line(tmp_path: Path) -> None:
    # a terminal's Ctrl-C reaches the whole process group: the sweep and its Dask workers
    path = tmp_path / "s.toml"
    path.write_text(GRID + '"machine.mu" = { start = 0.02, stop = 0.3, num = 40 }\n')
    out = tmp_path / "o"
    argv = [sys.executable, "-m", "feeddrive_mj.cli", "sweep", str(path), "--out", str(out)]
    argv += ["--scheduler", "local", "--workers", "2", "--engines", "reference", "--no-progress"]
    proc = subprocess.Popen(
        argv,
        stderr=subprocess.PIPE,
        stdout=subprocess.DEVNULL,
        text=True,
        start_new_session=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    try:
        deadline = time.monotonic() + 300  # a bound against a hang, not a timing
        while not (out / "parts").is_dir() or not any((out / "parts").iterdir()):
            assert proc.poll() is None and time.monotonic() < deadline, "no run finished"
            time.sleep(0.2)
        os.killpg(proc.pid, signal.SIGINT)
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.communicate()
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert proc.returncode == 130, err
    assert "Traceback" not in err
    assert lines[-1] == "feeddrive: interrupted" and len(lines) <= 3, lines
