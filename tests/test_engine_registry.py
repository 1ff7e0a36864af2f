"""The engine registry is the one place that knows the engines: a new engine is one entry.

A fake engine (a thin wrapper of the corrected reference under a new name, registered here
and nowhere else) runs through run, run_many, the modes map, a sweep and the summary; every
module asks the registry what it is (kind, label, style, cost, CSV file), never its name.
"""

from __future__ import annotations

import json
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

import feeddrive_mj
from feeddrive_mj import engines
from feeddrive_mj.checks import ScenarioError
from feeddrive_mj.inputs.scenario import Scenario, scenario_from_dict
from feeddrive_mj.inputs.sweep import load_sweep
from feeddrive_mj.runs import budget
from feeddrive_mj.runs.modes import modes_map
from feeddrive_mj.runs.result import RunResult
from feeddrive_mj.runs.sweep import run_sweep

FAKE = "fake:reference"


class FakeEngine:
    """The corrected reference under another name (the engine contract, by delegation)."""

    name = FAKE

    def __init__(self) -> None:
        self.inner = engines.get("reference:corrected")

    def simulate(self, scenario):
        return self.inner.simulate(scenario)

    def static_equilibrium(self, scenario, s):
        return self.inner.static_equilibrium(scenario, s)

    def linear_modes(self, scenario, s):
        return self.inner.linear_modes(scenario, s)

    def linear_systems(self, scenario, positions):
        return self.inner.linear_systems(scenario, positions)


@pytest.fixture
def fake() -> Iterator[engines.Spec]:
    spec = engines.register(
        engines.Spec(
            FAKE, "reference", "fake reference", "variant", FakeEngine, engines.costs.reference
        )
    )
    try:
        yield spec
    finally:
        engines.unregister(FAKE)
    assert FAKE not in engines.REGISTRY


def short() -> Scenario:
    """The paper's machine, a cycloid of T = 2 over a short travel, 3 time units in all."""
    d = feeddrive_mj.preset("cycloidal-v0.04").to_dict()
    d["name"] = "short"
    d["motion"] = {"profile": "cycloidal", "s_start": 0.4, "s_end": 0.401, "duration": 2.0}
    d["simulation"] = {"t_end": 3.0}
    return scenario_from_dict(d)


def test_the_fake_engine_runs_everywhere_as_a_reference(fake, tmp_path: Path) -> None:
    sc = short()
    res = feeddrive_mj.run(sc, engines=f"{FAKE},reference")
    assert list(res.responses) == [FAKE, "reference:corrected"]
    fake_r, ref_r = res.responses[FAKE], res.responses["reference:corrected"]
    for k in fake_r.signals:  # a wrapper of the same engine: the same numbers, bit for bit
        assert np.array_equal(fake_r.signals[k], ref_r.signals[k]), k
    summary = res.summary()
    # a reference that is not the judge is compared against the judge
    assert list(summary["agreement"]) == [f"{FAKE} vs reference:corrected"]
    assert summary["agreement"][f"{FAKE} vs reference:corrected"]["h1"]["nrmse"] == 0.0
    assert "tracking_error" not in summary  # no simulator ran
    agree = res.agreement()
    assert [(p.engine, p.against) for p in agree.pairs] == [(FAKE, "reference:corrected")]
    # its cost is its hook's: the reference's evaluations, counted once per reference engine
    est = budget.estimate(sc, [FAKE, "reference:corrected"])
    assert est.costs[FAKE] == engines.costs.reference(sc)
    assert est.reference_fev == 2 * est.costs[FAKE].amount and est.rk4_steps == 0.0
    # the folder: its own CSV name, read back bit for bit
    written = res.write(tmp_path / "run", plot=False)
    assert "fake-reference.csv" in written and "reference.csv" in written
    back = RunResult.read(tmp_path / "run")
    assert list(back.responses) == list(res.responses)
    for e, r in res.responses.items():
        for k in r.signals:
            assert np.array_equal(back.responses[e].signals[k], r.signals[k]), (e, k)
        assert back.responses[e].equilibrium_end == r.equilibrium_end
    assert back.summary()["agreement"] == json.loads(json.dumps(summary["agreement"]))

    (alone,) = feeddrive_mj.run_many([sc], [FAKE], workers=1)
    assert np.array_equal(alone.responses[FAKE].signals["h1"], fake_r.signals["h1"])
    assert list(alone.summary()["agreement"]) == []


def test_the_fake_engine_in_the_modes_map_and_a_sweep(fake, tmp_path: Path) -> None:
    sc = short()
    m = modes_map(sc, positions=[0.2, 0.5], engines=[FAKE, "reference:corrected"])
    assert m.engines == [FAKE, "reference:corrected"]
    assert list(m.agreement()) == [f"{FAKE} vs reference:corrected"]
    assert m.agreement()[f"{FAKE} vs reference:corrected"]["frequency"] == 0.0
    assert m.modes_csv().count(f"{FAKE},") == m.modes_csv().count("reference:corrected,")
    # one engine per worker process (forked: the registered fake goes with them), same numbers
    spread = modes_map(sc, positions=[0.2, 0.5], engines=[FAKE, "reference:corrected"], workers=2)
    assert spread.modes_csv() == m.modes_csv() and spread.frf_csv() == m.frf_csv()

    path = tmp_path / "sweep.toml"
    path.write_text(
        '[base]\npreset = "cycloidal-v0.04"\n"motion.duration" = 2.0\n"motion.s_end" = 0.401\n'
        '"simulation.t_end" = 3.0\n[sweep]\n"machine.mu" = [0.05, 0.2]\n'
    )
    report = run_sweep(
        load_sweep(path), tmp_path / "sweep", [FAKE], workers=1, progress=False, figures=False
    )
    assert (report.ran, report.errors) == (2, 0)
    assert set(report.fits) == {FAKE}


def test_selection_has_one_spelling() -> None:
    assert engines.select(None) == list(engines.DEFAULT)
    assert engines.select("mujoco,reference") == ["mujoco", "reference:corrected"]
    assert engines.select(["reference:as-printed"]) == ["reference:as-printed"]
    for bad, msg in [("", "is not one of"), ("mujoco,mujoco", "named twice"), ([], "at least")]:
        with pytest.raises(ScenarioError, match=msg):
            engines.select(bad)
    with pytest.raises(ValueError, match="already registered"):
        engines.register(engines.REGISTRY["mujoco"])


def test_every_entry_is_described() -> None:
    """Kinds, labels, styles known to the figures, one judge, distinct CSV files."""
    from feeddrive_mj.viz import style

    specs = list(engines.REGISTRY.values())
    assert [s.name for s in specs if s.judge] == ["reference:corrected"]
    assert {s.kind for s in specs} <= set(engines.KINDS)
    assert len({s.csv for s in specs}) == len(specs)
    assert len({s.label for s in specs}) == len(specs)
    for s in specs:
        assert s.style in style.ENGINE_STYLE and s.style in style.SWEEP_ENGINE_STYLE, s.name
        assert s.is_reference == s.name.startswith("reference:")  # the registry's own names
    assert engines.comparison_pairs(["reference:corrected", "reference:as-printed", "mujoco"]) == [
        ("mujoco", "reference:corrected"),
        ("mujoco", "reference:as-printed"),
        ("reference:as-printed", "reference:corrected"),
    ]
