"""`feeddrive reproduce`: report numbers, claim verdicts, figures, README block.

The job runs once per test session (tests/conftest.py, ``reproduce_job``: real engines,
``sensitivity=False``; it never writes into the source tree); every other check reads its
outputs, or the runs read back from its CSV files (:func:`runs`), and recomputes what the
report or a figure should hold.
"""

from __future__ import annotations

import copy
import importlib.util
import math
import xml.etree.ElementTree as ET
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pytest

from feeddrive_mj import engines
from feeddrive_mj.analysis.metrics import agreement, peaks, tracking_error
from feeddrive_mj.inputs.presets import PAPER_PRESETS, paper_machine, preset
from feeddrive_mj.paper import beating, claims, experiments
from feeddrive_mj.paper import figures as paper_figures
from feeddrive_mj.paper.experiments import ENGINES, REFERENCES
from feeddrive_mj.paper.figures import FIGURES, decimate
from feeddrive_mj.paper.report import REPORT_SIGNALS, REPORT_WINDOWS
from feeddrive_mj.paper.reproduce import linear_modes, sensitivity_study
from feeddrive_mj.runs.result import RunResult
from feeddrive_mj.viz.style import FIGURE_COLORS, FIGURE_ENGINES, drawn_engines


def _script(name: str):
    """A module of the repository's scripts/ folder (maintainers' scripts, not in the wheel)."""
    path = Path(__file__).resolve().parents[1] / "scripts" / f"{name}.py"
    spec = importlib.util.spec_from_file_location(f"scripts_{name}", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


publish = _script("publish")
README_BEGIN, README_END, update_readme = (
    publish.README_BEGIN,
    publish.README_END,
    publish.update_readme,
)

#: report.json numbers vs the same numbers recomputed from the CSV files. The CSVs hold every
#: float as its shortest round-trip decimal (exact) and JSON stores repr(float) (exact), so
#: the only differences could come from summation order in NRMSE: allow 1e-12 relative.
REL_TOL = 1e-12
#: A figure is not blank if its grey levels vary (std above 2 % of full scale) and at least
#: 1 % of its pixels are not white: a figure with axes, text and curves has ~10 % and more.
MIN_PIXEL_STD = 0.02
MIN_NON_WHITE = 0.01


#: The session's reproduce job (tests/conftest.py) is shared with tests/test_browser.py.
pytestmark = pytest.mark.xdist_group("reproduce-job")


@pytest.fixture(scope="module")
def job(reproduce_job):
    """The session's reproduce job: its folder, report.md and report.json."""
    return reproduce_job


@pytest.fixture(scope="module")
def runs(job):
    """The job's runs read back from its files: RunResult by preset (CSV data is exact)."""
    out, _, _ = job
    results = {name: RunResult.read(out / "runs" / name) for name in PAPER_PRESETS}
    for r in results.values():
        assert list(r.responses) == list(ENGINES)
    return results


def _close(a, b):
    if a is None or b is None:
        return a is b
    return math.isclose(a, b, rel_tol=REL_TOL, abs_tol=0.0)


# ------------------------------------------------------------------------------ experiments


def test_engine_lists_are_registry_names():
    # every engine of the base install; an optional extra's (Pinocchio) by --engines
    base = {n for n in engines.REGISTRY if not engines.spec(n).needs}
    assert set(ENGINES) == base, "reproduce must run every registered engine of the base install"
    assert REFERENCES == ("reference:corrected", "reference:as-printed")
    assert set(experiments.JUDGED) <= set(ENGINES)
    assert experiments.SENSITIVITY_ENGINE in experiments.JUDGED
    with pytest.raises(RuntimeError, match="not in feeddrive_mj.engines.REGISTRY"):
        experiments._registered(("mujoco", "no-such-engine"))


def test_assumption_defaults_are_the_preset_machine():
    machine = paper_machine()
    for a in experiments.ASSUMPTIONS:
        assert a["default"] == getattr(machine, a["key"]), a["key"]
        assert a["default"] not in a["values"], f"{a['key']}: a tried value is the default"
        for name in PAPER_PRESETS:  # every paper preset runs with the default
            assert getattr(preset(name).machine, a["key"]) == a["default"], name
    m = next(a for a in experiments.ASSUMPTIONS if a["key"] == "M")
    assert m["values"] == (0.5 * machine.M, 2.0 * machine.M), "M: half and double"


def test_sensitivity_scenarios_vary_one_key_each():
    var = experiments.sensitivity_scenarios()
    expected = [(a["key"], v) for a in experiments.ASSUMPTIONS for v in a["values"]]
    assert len(var) == len(expected) * len(PAPER_PRESETS)
    for key, value, sc in var:
        assert (key, value) in expected
        base = preset(experiments.preset_of(sc.name))
        assert sc.name == f"{base.name} [{key}={value:g}]"
        got, ref = sc.to_dict(), base.to_dict()
        assert got["machine"][key] == value
        changed = {k for k in ref["machine"] if got["machine"][k] != ref["machine"][k]}
        assert changed == {key}, f"{sc.name}: changed {changed}"
        assert {k: got[k] for k in ("motion", "cutting")} == {
            k: ref[k] for k in ("motion", "cutting")
        }
        # the runs judge verdicts: the reference at SENSITIVITY_RTOL, the rest as the preset
        assert got["simulation"] == {**ref["simulation"], "rtol": experiments.SENSITIVITY_RTOL}


# ------------------------------------------------------------------------------ the report


@pytest.mark.slow
def test_report_files_written(job):
    out, md, report = job
    assert md == out / "report.md" and md.is_file()
    text = md.read_text()
    for c in range(1, 6):
        assert f"### Claim {c}" in text, f"claim {c} missing from report.md"
    assert set(report["scenarios"]) == set(PAPER_PRESETS)
    assert report["provenance"]["git_revision"]
    for name in PAPER_PRESETS:
        for e in ENGINES:
            csv = engines.csv_names(ENGINES)[e]
            assert (out / "runs" / name / csv).is_file(), f"{name}: {csv} missing"
        assert not (out / "runs" / name / "response.png").exists(), "per-run PNG not skipped"


@pytest.mark.slow
def test_report_numbers_equal_csv_recomputation(job, runs):
    _, _, report = job
    for name, entry in report["scenarios"].items():
        sc, resp = runs[name].scenario, runs[name].responses
        assert list(entry["peaks"]) == list(ENGINES), name
        for e in ENGINES:
            pk = peaks(resp[e], sc)
            assert list(entry["peaks"][e]) == list(REPORT_SIGNALS), f"{name} {e}"
            for sig, per in entry["peaks"][e].items():
                assert list(per) == list(REPORT_WINDOWS), f"{name} {e} {sig}"
                for w, v in per.items():
                    assert _close(v["peak"], pk[sig][w]["peak"]), (
                        f"{name} {e} {sig} {w}: report {v['peak']!r} vs CSV {pk[sig][w]['peak']!r}"
                    )
        assert list(entry["agreement"]) == [f"mujoco vs {ref}" for ref in REFERENCES], name
        for ref in REFERENCES:
            ag = agreement(resp["mujoco"], resp[ref], sc)
            for sig, a in entry["agreement"][f"mujoco vs {ref}"].items():
                assert _close(a["nrmse"], ag[sig]["nrmse"]), (
                    f"{name} {sig} NRMSE vs {ref}: report {a['nrmse']!r}, CSV {ag[sig]['nrmse']!r}"
                )
                for w, v in a["peak_error"].items():
                    assert _close(v, ag[sig]["peak_error"][w]), f"{name} {sig} {w} peak error"
        te = tracking_error(resp["mujoco"], sc)
        assert _close(entry["tracking_error"]["max_abs"], te["max_abs"]), name


@pytest.mark.slow
def test_linear_modes_are_each_engines(job):
    """The report's modes are those of the engine they are labelled with.

    Same code, same inputs, same process: the recomputation is exact. The engines' modes agree
    to about 1e-12 relative, so exact equality is also what tells a swapped engine apart; the
    check below makes sure each pair of engines does differ somewhere.
    """
    _, _, report = job
    modes = report["linear_modes"]
    assert list(modes) == list(ENGINES)
    sc = preset(PAPER_PRESETS[0])
    for e in ENGINES:
        for pos, s in (("s_start", sc.motion.s_start), ("s_end", sc.motion.s_end)):
            got = engines.get(e).linear_modes(sc, s)
            assert [m["frequency"] for m in modes[e][pos]] == [m["frequency"] for m in got]
            assert [m["damping_ratio"] for m in modes[e][pos]] == [
                m["damping_ratio"] for m in got
            ], f"{e} at {pos}"
    for i, a in enumerate(ENGINES):
        for b in ENGINES[i + 1 :]:
            assert modes[a] != modes[b], f"{a} and {b}: identical modes cannot be told apart"


@pytest.mark.slow
def test_report_has_the_frequency_map(job):
    """The report's frequency-versus-position map: the judged engines' modes over the whole
    travel, each mode's range bracketing its frequency at s_start, the engines in agreement."""
    out, md, report = job
    fmap = report["frequency_map"]
    sc = preset(PAPER_PRESETS[0])
    assert fmap["engines"] == list(experiments.JUDGED)
    assert len(fmap["positions"]) == 41 and fmap["positions"][-1] == sc.machine.L - sc.machine.l
    start = engines.get("mujoco").linear_modes(sc, sc.motion.s_start)
    assert [m["mode"] for m in fmap["modes"]] == [1, 2, 3, 4, 5]
    for m, at_start in zip(fmap["modes"], start, strict=True):
        # the map's positions include s_start = 0.4 (index 20): its value is within the range
        assert m["min"] <= at_start["frequency"] * (1 + 1e-12) and m["max"] >= m["min"]
        assert m["variation"] == pytest.approx(m["max"] / m["min"] - 1, rel=1e-12)
    # the paper machine's table-vertical and base-rotation modes move by about 4 % over the travel
    by_label = {m["label"]: m for m in fmap["modes"]}
    assert 0.03 < by_label["table vertical"]["variation"] < 0.06
    assert 0.03 < by_label["base rotation"]["variation"] < 0.06
    for d in fmap["agreement"].values():
        assert d["frequency"] <= 1e-6 and d["damping_ratio"] <= 1e-5
    img = plt.imread(out / fmap["figure"])
    assert img[..., :3].std() > MIN_PIXEL_STD
    assert (out / "figures" / "modes.svg").is_file()
    text = md.read_text()
    assert "## Natural frequencies along the travel" in text and f"]({fmap['figure']})" in text


@pytest.mark.slow
def test_claim_verdicts_follow_from_their_numbers(job):
    _, _, report = job
    for c in report["claims"]:
        assert list(c["holds"]) == list(experiments.JUDGED)
        for e, numbers in c["numbers"].items():
            n = numbers
            if c["claim"] == 1:
                v = claims.claim1({float(k): x for k, x in n["peak_h1_after_stop_10"].items()})
                for k, r in n["ratios"].items():
                    assert (r > claims.DOUBLING_RATIO) == c["parts"][e][k], f"claim 1 {e} {k}: {r}"
            elif c["claim"] == 2:
                v = claims.claim2(n["peak_h1_constant_acceleration"], n["peak_h1_cycloidal"])
            elif c["claim"] == 3:
                v = claims.claim3(n["peak_h5_after_stop"], n["peak_h1_after_stop_10"])
            elif c["claim"] == 4:
                v = claims.claim4(n["peaks"])
                for w, s in n["relative_spread"]["h3"].items():
                    assert (s < claims.SPREAD_THRESHOLD) == c["parts"][e][f"h3 {w}"], (
                        f"claim 4 {e} {w}: spread {s}"
                    )
            else:
                v = claims.claim5(n)
            assert v.holds == c["holds"][e], f"claim {c['claim']} on {e}: {v.parts} vs {c}"
            assert v.parts == c["parts"][e], f"claim {c['claim']} on {e}"
        assert c["engines_agree"] == (len(set(c["holds"].values())) == 1)


@pytest.mark.slow
def test_claims_1_to_4_use_the_report_peaks(job):
    """The claims' inputs are the scenario tables' peaks of the same engine and the presets of
    their roles (one set of numbers, not two)."""
    _, _, report = job
    sc = report["scenarios"]

    def p(name, e, sig, w):
        return sc[name]["peaks"][e][sig][w]["peak"]

    by_claim = {c["claim"]: c["numbers"] for c in report["claims"]}
    for e in experiments.JUDGED:
        n1, n2, n3, n4 = (by_claim[k][e] for k in (1, 2, 3, 4))
        for v, name in experiments.SPEEDS.items():
            assert n1["peak_h1_after_stop_10"][f"{v:g}"] == p(name, e, "h1", "after_stop_10")
        for w in ("motion", "after_stop_10"):
            ca, cyc = experiments.CONSTANT_ACCELERATION, experiments.CYCLOIDAL
            assert n2["peak_h1_constant_acceleration"][w] == p(ca, e, "h1", w)
            assert n2["peak_h1_cycloidal"][w] == p(cyc, e, "h1", w)
        for k, name in experiments.TYPES.items():
            assert n3["peak_h5_after_stop"][k] == p(name, e, "h5", "after_stop")
            assert n3["peak_h1_after_stop_10"][k] == p(name, e, "h1", "after_stop_10")
            for sig, ws in n4["peaks"].items():
                for w, per in ws.items():
                    assert per[k] == p(name, e, sig, w), f"claim 4 {e} {sig} {w} {k}"


@pytest.mark.slow
def test_claim5_numbers_are_the_cycloidal_runs(job, runs):
    """Claim 5 is judged on h1 of the cycloidal v_max = 0.01 run of its own engine, with that
    engine's linear modes (recomputed from the CSV: exact data, so REL_TOL as above)."""
    _, _, report = job
    c5 = next(c for c in report["claims"] if c["claim"] == 5)
    r = runs[experiments.CYCLOIDAL]
    for e in experiments.JUDGED:
        rr = r.responses[e]
        n = beating.beating_numbers(
            rr.time,
            rr.signals["h1"],
            rr.signals["a"],
            r.scenario.motion.T,
            rr.equilibrium_start["h1"],
            report["linear_modes"][e],
        )
        got = c5["numbers"][e]
        assert len(got["peaks"]) == len(n["peaks"]), e
        for a, b in zip(got["peaks"], n["peaks"], strict=True):
            assert _close(a["omega"], b["omega"]) and _close(a["amplitude"], b["amplitude"]), e
        for key in ("oscillation_rms_fraction", "modulation_depth", "observed_period"):
            assert _close(got[key], n[key]), f"{e} {key}: {got[key]!r} vs {n[key]!r}"
        assert set(got["other_programs"]) == {
            experiments.CONSTANT_ACCELERATION,
            experiments.TYPES["type 2"],
            experiments.TYPES["type 3"],
        }


@pytest.mark.slow
def test_sensitivity_study_at_the_defaults_gives_the_default_verdicts(job, runs):
    """The study run on the default runs (as if a variation were M = its default) must give the
    report's verdicts on its engine, and report a move where the default verdict differs (here
    claim 1's default is flipped on purpose)."""
    _, _, report = job
    engine = experiments.SENSITIVITY_ENGINE
    default = experiments.ASSUMPTIONS[0]
    fake = [(default["key"], default["default"], r) for r in runs.values()]
    flipped = copy.deepcopy(report["claims"])
    flipped[0]["holds"][engine] = not flipped[0]["holds"][engine]
    study = sensitivity_study(fake, flipped)
    assert study["engine"] == engine and len(study["variations"]) == 1
    var = study["variations"][0]
    for c in report["claims"]:
        k = str(c["claim"])
        assert var["holds"][k] == c["holds"][engine], f"claim {k}"
        assert var["summary"][k] == c["summary"][engine], f"claim {k}"
    label = f"{default['key']} = {default['default']:g}"
    assert study["per_claim"]["1"]["moves_with"] == [label]
    assert all(study["per_claim"][k]["moves_with"] == [] for k in "2345")


def test_linear_modes_uses_the_registry():
    sc = preset(PAPER_PRESETS[0])
    got = linear_modes(sc, engines=("reference:as-printed",))
    assert list(got) == ["reference:as-printed"]
    ref = engines.get("reference:as-printed").linear_modes(sc, sc.motion.s_end)
    assert [m["frequency"] for m in got["reference:as-printed"]["s_end"]] == [
        m["frequency"] for m in ref
    ]


# ------------------------------------------------------------------------------ figures


@pytest.mark.slow
def test_every_figure_exists_and_is_not_blank(job):
    import matplotlib.image as mpimg

    out, _, report = job
    assert [f["name"] for f in report["figures"]] == [s.name for s in FIGURES]
    for spec in FIGURES:
        png = out / "figures" / f"{spec.name}.png"
        img = mpimg.imread(png)
        grey = img[..., :3].mean(axis=2)
        std = float(grey.std())
        non_white = float((grey < 0.95).mean())
        assert std > MIN_PIXEL_STD, f"{png.name}: pixel std {std:.4f} <= {MIN_PIXEL_STD}"
        assert non_white > MIN_NON_WHITE, f"{png.name}: non-white {non_white:.4f}"
        svg = out / "figures" / f"{spec.name}.svg"
        root = ET.parse(svg).getroot()
        paths = root.findall(".//{http://www.w3.org/2000/svg}path")
        assert len(paths) > 10, f"{svg.name}: only {len(paths)} path elements"


#: The drawn part of a decimated line must reach both ends of its window: min/max decimation
#: keeps two samples of each of BUCKETS buckets, so the first and last drawn samples lie in the
#: first and last bucket (1/1500 of the window); allow 1 % of the window.
SPAN_FRACTION = 0.01


def _window(resp, T, window):
    t = resp.time
    if window == "motion":
        return t <= T
    if window.startswith("after"):
        return (t >= T) & (t <= T + paper_figures.AFTER_STOP_SPAN)
    return np.ones_like(t, dtype=bool)


def _check_line(line, resp, T, signal, window, what):
    xs, ys = line.get_xdata(), line.get_ydata()
    mask = _window(resp, T, window)
    t = resp.time[mask] - (T if window.startswith("after") else 0.0)
    x = resp.signals[signal][mask]
    if window == "after-envelope":
        # One point per full time bucket, each the largest |x - x_eq(s_end)| of the samples.
        dev = np.abs(x - resp.equilibrium_end[signal])
        bucket = paper_figures.ENVELOPE_BUCKET
        n = int(round(paper_figures.AFTER_STOP_SPAN / bucket))
        assert len(ys) == n, f"{what}: {len(ys)} envelope points, expected {n}"
        assert np.allclose(np.diff(xs), bucket, rtol=0.0, atol=1e-9), what
        assert np.isin(ys, dev).all(), f"{what}: envelope values that are not |x - x_eq(s_end)|"
        k = np.floor((t - t[0]) / bucket)  # bucket k: t - t[0] in [k, k + 1) buckets
        for i, y in enumerate(ys):
            assert y == dev[k == i].max(), f"{what}: bucket {i}"
        return
    idx = np.searchsorted(t, xs)
    assert np.all(idx < len(t)) and np.array_equal(t[idx], xs), f"{what}: times off the grid"
    assert np.array_equal(x[idx], ys), f"{what}: drawn values are not this signal"
    assert ys.max() == x.max() and ys.min() == x.min(), f"{what}: extremes not drawn"
    span = t[-1] - t[0]
    assert xs[0] - t[0] <= SPAN_FRACTION * span and t[-1] - xs[-1] <= SPAN_FRACTION * span


@pytest.mark.slow
def test_figures_draw_the_right_signal_of_each_engine_and_preset(runs):
    """Each drawn line is identified by its colour (the program, i.e. preset) and width (the
    engine); its data must be that engine's signal of that preset in the panel's window."""
    drawn_names = drawn_engines(ENGINES)
    engine_of_lw = {FIGURE_ENGINES[engines.spec(e).style]["lw"]: e for e in drawn_names}
    for spec in FIGURES:
        preset_of_color = {c: p.preset for c, p in zip(FIGURE_COLORS, spec.programs, strict=False)}
        fig = paper_figures.draw(spec, runs)
        try:
            axes = fig.axes
            assert len(axes) == len(spec.panels), spec.name
            for ax, (signal, window) in zip(axes, spec.panels, strict=True):
                lines = [ln for ln in ax.get_lines() if ln.get_linestyle() != ":"]  # not T marks
                drawn = [
                    (preset_of_color[ln.get_color()], engine_of_lw[ln.get_linewidth()])
                    for ln in lines
                ]
                expected = [(p.preset, e) for p in spec.programs for e in drawn_names]
                assert sorted(drawn) == sorted(expected), f"{spec.name} {signal} {window}"
                for ln, (name, e) in zip(lines, drawn, strict=True):
                    r = runs[name]
                    what = f"{spec.name} {signal} {window} {name} {e}"
                    _check_line(ln, r.responses[e], r.scenario.motion.T, signal, window, what)
        finally:
            plt.close(fig)


def test_decimate_keeps_every_extreme():
    t = np.linspace(0.0, 10.0, 100_001)
    x = np.sin(37.0 * t) * np.exp(-0.1 * t)
    td, xd = decimate(t, x, buckets=500)
    assert len(xd) == 1000
    assert xd.max() == x.max() and xd.min() == x.min()
    assert np.all(np.diff(td) >= 0), "decimated samples out of time order"
    short = np.arange(10.0)
    assert decimate(short, short, buckets=500)[1] is short


# ------------------------------------------------------------------------------ verdict logic


def test_claim1_verdicts():
    assert claims.claim1({0.01: 1.0, 0.02: 4.5, 0.04: 20.0}).holds
    v = claims.claim1({0.01: 1.0, 0.02: 4.5, 0.04: 17.0})  # second ratio 3.78
    assert not v.holds and v.parts == {"0.01->0.02": True, "0.02->0.04": False}
    assert not claims.claim1({0.01: 1.0, 0.02: 4.0, 0.04: 16.0}).holds, "exactly 4 is not > 4"


def test_claim2_verdicts():
    cyc = {"motion": 1.0, "after_stop_10": 1.0}
    assert claims.claim2({"motion": 2.0, "after_stop_10": 3.0}, cyc).holds
    v = claims.claim2({"motion": 0.5, "after_stop_10": 3.0}, cyc)
    assert not v.holds and v.parts == {"motion": False, "after_stop_10": True}


def test_claim3_verdicts():
    h5 = {"type 1": 1.0, "type 2": 2.0, "type 3": 3.0}
    h1 = {"type 1": 1.0, "type 2": 2.0, "type 3": 3.0}
    assert claims.claim3(h5, h1).holds
    assert not claims.claim3({**h5, "type 2": 0.5}, h1).holds, "type 2 below symmetric"
    v = claims.claim3(h5, {**h1, "type 2": 4.0})
    assert not v.holds and v.numbers["largest_h1_after_stop_10"] == "type 2"


def test_claim4_verdicts():
    def peaks_(h3_motion, h3_after):
        return {
            "h3": {"motion": h3_motion, "after_stop": h3_after},
            "h5": {"motion": {"a": 1.0, "b": 2.0}, "after_stop": {"a": 1.0, "b": 2.0}},
        }

    small = {"type 1": 1.0, "type 2": 1.05, "type 3": 1.1}  # spread 0.095
    large = {"type 1": 1.0, "type 2": 1.5, "type 3": 2.0}  # spread 0.67
    assert claims.claim4(peaks_(small, small)).holds
    v = claims.claim4(peaks_(small, large))
    assert not v.holds and v.parts == {"h3 motion": True, "h3 after_stop": False}
    assert math.isclose(claims.relative_spread([1.0, 1.5, 2.0]), 1.0 / 1.5)


MODES = {
    "s_start": [{"frequency": 2.0}, {"frequency": 2.3}, {"frequency": 13.0}],
    "s_end": [{"frequency": 2.02}, {"frequency": 2.3}, {"frequency": 14.0}],
}


def _beat_signal(a2: float, w2: float = 2.3, T: float = 80.0):
    t = np.arange(0.0, T + 1e-9, 0.005)
    acc = np.sin(2 * np.pi * t / T)
    h1 = 1e-6 * acc + 1e-8 * (np.sin(2.0 * t) + a2 * np.sin(w2 * t))
    return t, h1, acc, T


def test_claim5_holds_for_a_beat_of_two_modes():
    """Two sinusoids at linear modes 2.0 and 2.3 (beat period 20.9) on a quasi-static part."""
    v = claims.claim5(beating.beating_numbers(*_beat_signal(0.8), h1_eq=0.0, modes=MODES))
    n = v.numbers
    assert v.holds, f"{v.parts}, {n['peaks']}, observed {n['observed_period']}"
    # The peaks are read on the spectrum's 8x zero-padded grid (spacing 2 pi / (8 T) = 0.0098)
    # and pulled by the Hann window's leakage between two close peaks: each frequency is off by
    # about 0.005, so |w1 - w2| = 0.3 by up to ~0.01, i.e. ~3 % of the beat period; 5 % bounds it.
    assert math.isclose(n["beat_period"], 2 * np.pi / 0.3, rel_tol=0.05), n["beat_period"]


def test_claim5_does_not_hold_without_a_second_frequency_or_off_mode():
    v = claims.claim5(beating.beating_numbers(*_beat_signal(0.05), h1_eq=0.0, modes=MODES))
    assert not v.holds and not v.parts["second peak >= 0.2 x first"], v.parts
    v = claims.claim5(beating.beating_numbers(*_beat_signal(0.8, w2=3.0), h1_eq=0.0, modes=MODES))
    assert not v.holds and not v.parts["both peaks at linear modes"], v.parts


# ------------------------------------------------------------------------------ README block


@pytest.mark.slow
def test_update_readme_rewrites_only_the_block(job, tmp_path):
    _, _, report = job
    readme = tmp_path / "README.md"
    head, tail = "# Title\n\nintro\n\n", "\n\n## More\ntext\n"
    readme.write_text(f"{head}{README_BEGIN}\nSTALE-BLOCK\n{README_END}{tail}")
    assert update_readme(report, readme)
    text = readme.read_text()
    assert text.startswith(head + README_BEGIN) and text.endswith(README_END + tail)
    assert "STALE-BLOCK" not in text
    for c in report["claims"]:  # one row per claim, with the reference's summary numbers
        assert f"| {c['claim']} | {c['statement']} |" in text
        assert c["summary"]["reference:corrected"] in text
    assert update_readme(report, readme) and readme.read_text() == text, "not idempotent"


@pytest.mark.slow
def test_update_readme_without_markers_does_nothing(job, tmp_path):
    _, _, report = job
    readme = tmp_path / "README.md"
    readme.write_text("# Title\nno markers\n")
    assert not update_readme(report, readme)
    assert readme.read_text() == "# Title\nno markers\n"
    assert not update_readme(report, tmp_path / "missing.md")
