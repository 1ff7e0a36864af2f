"""Result objects and metrics: CSV round trip, summary contents, atomic output, pickling.

Uses synthetic engine outputs with known peaks, so the metrics are checked against closed-form
values independently of the engines.
"""

from __future__ import annotations

import json
import math
import pickle

import numpy as np
import pytest

from feeddrive_mj.analysis.metrics import agreement, nrmse, peaks
from feeddrive_mj.contract import EQUILIBRIUM_KEYS, SIGNALS
from feeddrive_mj.inputs.presets import preset
from feeddrive_mj.provenance import AtomicPath, atomic_write_text
from feeddrive_mj.results import Response
from feeddrive_mj.runs import RunResult

SC = preset("cycloidal-v0.04")  # T = 20, t_end = 60


def synthetic(scale: float = 1.0, offset: float = 0.0) -> dict:
    """An engine output: h1 = eq + A sin(t) with A = 1e-6 * scale, other signals simple."""
    t = SC.times()
    s, v, a = SC.program().evaluate(t)
    sig = {k: np.zeros_like(t) for k in SIGNALS}
    sig.update(s=s, v=v, a=a)
    sig["h1"] = 2e-8 + scale * 1e-6 * np.sin(t) + offset
    sig["h3"] = 5e-7 + 1e-7 * np.cos(0.5 * t)
    eq = dict.fromkeys(EQUILIBRIUM_KEYS, 0.0)
    eq.update(h1=2e-8, h3=5e-7)
    return {"t": t, "signals": sig, "equilibrium_start": eq, "equilibrium_end": eq, "info": {}}


def test_csv_round_trip_is_exact(tmp_path) -> None:
    resp = Response.from_engine("mujoco", synthetic(), SC.units)
    path = resp.to_csv(tmp_path / "x.csv")
    back = Response.from_csv(path, "mujoco")
    assert np.array_equal(back.time, resp.time)
    for k in SIGNALS:
        assert np.array_equal(back.signals[k], resp.signals[k]), f"{k} does not round-trip"
    header = path.read_text().splitlines()[0].split(",")
    assert header == ["t", *SIGNALS]


def test_csv_values_read_back_bit_for_bit(tmp_path) -> None:
    """The shortest round-trip decimals read back as the very float64: random bit patterns
    over the whole range (every exponent, subnormals) and the edge values, signed zero too."""
    rng = np.random.default_rng(11)
    n = SC.times().size
    raw = rng.integers(0, 2**63, size=(len(SIGNALS) + 1, n), dtype=np.uint64)
    raw[: (len(SIGNALS) + 1) // 2] |= np.uint64(1) << np.uint64(63)  # negative half the columns
    vals = raw.view(np.float64)
    vals[~np.isfinite(vals)] = 1.0
    edge = [0.0, -0.0, 5e-324, -5e-324, 2.2250738585072014e-308, 1.7976931348623157e308, 0.1]
    vals[:, : len(edge)] = edge
    out = synthetic()
    out["t"] = vals[0]
    out["signals"] = {k: vals[i + 1] for i, k in enumerate(SIGNALS)}
    resp = Response.from_engine("mujoco", out, SC.units)
    back = Response.from_csv(resp.to_csv(tmp_path / "bits.csv"), "mujoco")
    assert np.array_equal(back.time.view(np.int64), vals[0].view(np.int64))
    for i, k in enumerate(SIGNALS):
        assert np.array_equal(back.signals[k].view(np.int64), vals[i + 1].view(np.int64)), k
    # the shortest form: 0.1 is written 0.1 (not 0.10000000000000001), -0.0 keeps its sign
    lines = (tmp_path / "bits.csv").read_text().splitlines()
    assert lines[1 + edge.index(0.1)].split(",") == ["0.1"] * (len(SIGNALS) + 1)
    assert lines[2].split(",") == ["-0"] * (len(SIGNALS) + 1)


def test_peaks_are_measured_from_the_equilibrium() -> None:
    resp = Response.from_engine("mujoco", synthetic(), SC.units)
    p = peaks(resp, SC)
    # |h1 - h1_eq| = 1e-6 |sin t|: the grid (step 0.005) hits the maximum within
    # 1 - cos(0.0025) ~ 3e-6 relative
    for w in ("motion", "after_stop_10", "after_stop"):
        assert p["h1"][w]["peak"] == pytest.approx(1e-6, rel=4e-6)
    assert p["s"]["motion"]["peak"] == pytest.approx(0.4, rel=1e-12)
    assert p["v"]["motion"]["peak"] == pytest.approx(0.04, rel=1e-6)
    assert p["h1"]["after_stop_10"]["t"] > SC.motion.T


def test_nrmse_and_peak_error_closed_form() -> None:
    ref = Response.from_engine("reference:corrected", synthetic(), SC.units)
    x = Response.from_engine("mujoco", synthetic(scale=1.001), SC.units)
    agree = agreement(x, ref, SC)
    # h1 differs by 1e-9 sin t; the reference deviates from h1(0) by 1e-6 sin t:
    # NRMSE = 1e-3 exactly (same shape), and every peak differs by 0.1 %
    assert agree["h1"]["nrmse"] == pytest.approx(1e-3, rel=1e-9)
    for w, err in agree["h1"]["peak_error"].items():
        assert err == pytest.approx(1e-3, rel=1e-6), w
    assert agree["h5"]["nrmse"] is None  # the reference does not move
    assert nrmse(np.ones(3), np.ones(3)) is None
    # difference [0, 1] and reference deviation [0, 1] have the same RMS
    assert math.isclose(nrmse(np.array([0.0, 2.0]), np.array([0.0, 1.0])), 1.0)


def test_summary_contents_and_json(tmp_path) -> None:
    res = RunResult(
        SC,
        {
            "reference:corrected": Response.from_engine(
                "reference:corrected", synthetic(), SC.units
            ),
            "mujoco": Response.from_engine("mujoco", synthetic(), SC.units),
        },
    )
    summary = res.summary()
    assert summary["parameters"] == SC.to_dict()
    # the numerics the engines ran with, as resolved once for the scenario
    num = summary["numerics"]
    assert (num["output_step"], num["substeps"]) == (SC.output_step(), SC.substeps())
    assert num["output_samples"] == SC.times().size == res.mujoco.time.size
    assert "mujoco" in summary["provenance"]["package_versions"]
    assert summary["agreement"]["mujoco vs reference:corrected"]["h1"]["nrmse"] == 0.0
    assert summary["tracking_error"]["max_abs"] == 0.0
    written = res.write(tmp_path, plot=False)
    assert set(written) == {"reference.csv", "mujoco.csv", "summary.json", "scenario.toml"}
    assert json.loads((tmp_path / "summary.json").read_text())["scenario"] == SC.name
    assert pickle.loads(pickle.dumps(res)).scenario == SC
    # the folder reads back: the same scenario, signals bit for bit, equilibria, summary
    back = RunResult.read(tmp_path)
    assert back.scenario == SC and list(back.responses) == list(res.responses)
    for name, r in res.responses.items():
        b = back.responses[name]
        assert np.array_equal(b.time, r.time)
        assert all(np.array_equal(b.signals[k], r.signals[k]) for k in r.signals), name
        assert b.equilibrium_start == r.equilibrium_start and b.info == r.info
    assert back.summary()["agreement"] == summary["agreement"]
    agree = back.agreement()
    pair = agree.pair("mujoco", "reference:corrected")
    assert pair.nrmse["h1"] == 0.0 and pair.worst_nrmse(["h1", "h3"]) == 0.0
    assert agree.tracked == "mujoco" and agree.tracking_error["max_abs"] == 0.0
    with pytest.raises(KeyError, match="was not compared"):
        agree.pair("reference:corrected", "mujoco")


def test_reading_a_folder_that_is_not_a_run_is_one_line(tmp_path) -> None:
    from feeddrive_mj.checks import ScenarioError

    with pytest.raises(ScenarioError, match="not a run's folder"):
        RunResult.read(tmp_path)


def test_atomic_write_leaves_nothing_on_failure(tmp_path) -> None:
    target = tmp_path / "f.png"
    with pytest.raises(RuntimeError):
        with AtomicPath(target) as tmp:
            tmp.write_bytes(b"partial")
            raise RuntimeError("interrupted")
    assert list(tmp_path.iterdir()) == []
    atomic_write_text(tmp_path / "ok.txt", "done")
    assert [p.name for p in tmp_path.iterdir()] == ["ok.txt"]
    assert (tmp_path / "ok.txt").stat().st_mode & 0o044, "written file is not world-readable"


def test_plots_carry_symbols_and_units() -> None:
    from feeddrive_mj.viz.plots import plot_responses

    resp = Response.from_engine("mujoco", synthetic(), SC.units)
    fig = plot_responses({"mujoco": resp}, names=("h1", "f_P"))
    labels = [ax.get_ylabel() for ax in fig.axes if ax.get_visible()]
    assert labels == ["$h_1$ [L]", "$f_P$ [k2 L]"]
    assert fig.axes[-1].get_xlabel() == "$t$ [sqrt(m/k2)]"
    import matplotlib.pyplot as plt

    plt.close(fig)


def test_failed_figure_save_clears_the_figure(tmp_path) -> None:
    """save_figure clears the figure even when saving fails, and leaves no file behind; the
    figures of viz never enter pyplot's list (nothing there to leak)."""
    import matplotlib.pyplot as plt

    from feeddrive_mj.viz.plots import save_figure, subplots

    before = plt.get_fignums()
    fig, ax = subplots()
    ax.plot([0, 1], [0, 1])
    with pytest.raises(ValueError):
        save_figure(fig, tmp_path / "f.nosuchformat")
    assert fig.axes == [], "the figure was not cleared"
    assert plt.get_fignums() == before
    assert list(tmp_path.iterdir()) == []
