"""Sweep files: the axes, their expansion into points, run ids and the one-line errors."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from feeddrive_mj.checks import ScenarioError
from feeddrive_mj.inputs.presets import PRESETS
from feeddrive_mj.inputs.sweep import load_sweep, scenario_id, sweep_from_dict
from feeddrive_mj.runs.scenarios import preset
from tests.cli_helpers import feeddrive

HERE = Path(__file__).resolve().parent

BASE = {"preset": "cycloidal-v0.01", "unset": ["motion.duration"], "simulation.t_end": 90.0}
#: The same base with its speed given (for sweeps that do not sweep it).
BASE_V = {**BASE, "motion.v_max": 0.01}


def expand(sweep: dict, base: dict | None = None):
    return sweep_from_dict({"base": base or BASE, "sweep": sweep}, base_dir=HERE)


def values(sw) -> list[tuple]:
    return [tuple(v for _, v in p.values) for p in sw.points]


def test_grid_is_the_product_first_axis_slowest() -> None:
    sw = expand({"motion.v_max": [0.01, 0.02], "machine.mu": [0.05, 0.1, 0.2]})
    assert sw.mode == "grid" and sw.axes == ("motion.v_max", "machine.mu")
    assert values(sw) == [(v, mu) for v in (0.01, 0.02) for mu in (0.05, 0.1, 0.2)]
    for p in sw.points:  # each point's scenario carries its values
        assert p.scenario.motion.v_max == p.values[0][1]
        assert p.scenario.machine.mu == p.values[1][1]
        assert p.scenario.simulation.t_end == 90.0 and p.scenario.motion.duration is None


def test_ranges_linear_and_log_hit_their_ends() -> None:
    sw = expand(
        {
            "motion.v_max": {"start": 0.01, "stop": 0.04, "num": 3, "spacing": "log"},
            "machine.mu": {"start": 0.05, "stop": 0.15, "num": 3},
        }
    )
    v = sorted({p.values[0][1] for p in sw.points})
    mu = sorted({p.values[1][1] for p in sw.points})
    # log spacing: equal ratios (0.02 / 0.01 = 0.04 / 0.02), ends exact; linear: equal steps
    assert v == [0.01, 0.02, 0.04]
    assert mu == [0.05, 0.1, 0.15]


def test_unquoted_dotted_keys_are_the_same_axes() -> None:
    # TOML reads machine.mu = [...] (unquoted) as a nested table; both forms mean one axis
    quoted = expand({"machine.mu": [0.05, 0.1]}, BASE_V)
    nested = expand({"machine": {"mu": [0.05, 0.1]}}, {**BASE, "motion": {"v_max": 0.01}})
    ids = [p.run_id for p in quoted.points]
    assert [p.run_id for p in nested.points] == ids and len(set(ids)) == 2
    assert nested.axes == quoted.axes == ("machine.mu",)


def test_zip_pairs_the_axes_and_needs_one_length() -> None:
    sw = expand({"mode": "zip", "motion.v_max": [0.01, 0.02], "simulation.t_end": [90.0, 50.0]})
    assert values(sw) == [(0.01, 90.0), (0.02, 50.0)]
    with pytest.raises(ScenarioError, match="motion.v_max has 2, machine.mu has 3"):
        expand({"mode": "zip", "motion.v_max": [0.01, 0.02], "machine.mu": [0.1, 0.2, 0.3]})


def test_sample_is_a_repeatable_latin_hypercube() -> None:
    spec = {
        "mode": "sample",
        "n": 8,
        "seed": 3,
        "machine.mu": {"low": 0.02, "high": 0.32, "spacing": "log"},
        "machine.M": {"low": 0.03, "high": 0.12},
    }
    sw = expand({**spec, "motion.v_max": {"low": 0.01, "high": 0.02}})
    pts = np.array(values(sw))
    assert pts.shape == (8, 3)
    # Latin hypercube: each axis's n values fall one in each of its n equal strata (in log
    # space for a log axis), so every axis is covered evenly
    lo = np.array([math.log(0.02), 0.03, 0.01])
    hi = np.array([math.log(0.32), 0.12, 0.02])
    unit = (np.column_stack([np.log(pts[:, 0]), pts[:, 1:]]) - lo) / (hi - lo)
    for k in range(3):
        assert sorted(np.floor(unit[:, k] * 8).astype(int)) == list(range(8))
    again = expand({**spec, "motion.v_max": {"low": 0.01, "high": 0.02}})
    assert values(again) == values(sw)
    other = expand({**spec, "seed": 4, "motion.v_max": {"low": 0.01, "high": 0.02}})
    assert values(other) != values(sw)


def test_run_id_is_the_scenario_content() -> None:
    sw = expand({"machine.mu": [0.05, 0.1]}, BASE_V)
    a, b = sw.points
    assert a.run_id != b.run_id and a.run_id == scenario_id(a.scenario)
    # the name is not content: the same scenario under another name has the same id
    assert scenario_id(a.scenario.replace(name="other")) == a.run_id
    assert scenario_id(preset("cycloidal-v0.01")) == scenario_id(
        preset("cycloidal-v0.01").replace(name="x")
    )
    with pytest.raises(ScenarioError, match=r"point 1 .*same scenario as point 0"):
        expand({"machine.mu": [0.05, 0.05]}, BASE_V)


def test_a_bad_point_is_one_line_naming_the_point_and_key() -> None:
    with pytest.raises(ScenarioError) as exc:
        expand({"motion.v_max": [0.01, 0.004]})
    msg = str(exc.value)
    assert "\n" not in msg
    assert msg.startswith("point 1 (motion.v_max = 0.004): simulation.t_end: must exceed")


@pytest.mark.parametrize(
    ("sweep", "base", "fragment"),
    [
        ({"mode": "cube", "machine.mu": [0.1]}, None, "[sweep] mode: must be one of grid"),
        ({"mu": [0.1]}, None, "mu: not a dotted scenario key"),
        ({"machine.mu": []}, None, "[sweep] machine.mu: an empty list"),
        ({"machine.mu": {"start": 0.1, "num": 2}}, None, "machine.mu.stop: missing key"),
        ({"machine.mu": {"start": 0, "stop": 1, "num": 2, "spacing": "log"}}, None, "log needs"),
        ({"machine.mu": [0.1], "n": 3}, None, "[sweep] n: only for mode = sample"),
        ({"mode": "sample", "n": 3, "machine.mu": [0.1]}, None, "seed: mode sample needs"),
        ({"mode": "sample", "n": 2, "seed": 1, "machine.mu": [0.1]}, None, "takes a range"),
        ({"machine.foo": [1.0]}, BASE_V, "machine.foo: unknown key"),
        ({"machine.mu": [0.1]}, {"preset": "nope"}, "preset: unknown name 'nope'"),
        ({"machine.mu": [0.1]}, {"preset": "cycloidal-v0.01", "scenario": "x.toml"}, "exactly"),
        ({"machine.mu": [0.1]}, {"preset": "cycloidal-v0.01", "unset": ["machine.zz"]}, "zz"),
        ({"machine.mu": ["low"]}, BASE_V, "(machine.mu = 'low'): machine.mu: must be a finite"),
    ],
)
def test_bad_sweep_files_are_one_line_errors(sweep: dict, base: dict | None, fragment: str) -> None:
    with pytest.raises(ScenarioError) as exc:
        expand(sweep, base)
    assert fragment in str(exc.value) and "\n" not in str(exc.value)


def test_base_scenario_file_is_relative_to_the_sweep_file(tmp_path: Path) -> None:
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "base.toml").write_text(PRESETS["cycloidal-v0.04"].toml())
    path = tmp_path / "sub" / "sweep.toml"
    path.write_text('[base]\nscenario = "base.toml"\n[sweep]\nmachine.mu = [0.05, 0.2]\n')
    sw = load_sweep(path)  # the working directory is not sub/
    assert [p.scenario.machine.mu for p in sw.points] == [0.05, 0.2]
    assert sw.points[0].scenario.motion.T == preset("cycloidal-v0.04").motion.T
    assert sw.name == "cycloidal-v0.04"  # the name inside the base file


def test_cli_refuses_a_bad_sweep_file_in_one_line(tmp_path: Path) -> None:
    path = tmp_path / "bad.toml"
    path.write_text('[base]\npreset = "cycloidal-v0.01"\n[sweep]\n"machine.k1" = [5.0, -1.0]\n')
    proc = feeddrive("sweep", str(path), "--out", str(tmp_path / "o"))
    assert proc.returncode == 2, proc.stderr
    err = proc.stderr.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err
    assert "point 1 (machine.k1 = -1.0): machine.k1: must be" in err
    assert not (tmp_path / "o").exists()  # nothing ran, nothing written
