"""The figures draw the data they are given, in the styles of feeddrive_mj.viz.style.

``response.png`` (feeddrive_mj.viz.plots) and the paper's figures (feeddrive_mj.paper.figures)
are drawn from synthetic responses with distinct, known signals, and every drawn line is
compared with the signal it must show: the same samples (or their min/max decimation / peak
envelope, for the paper's dense lines), in the engine's and the program's style.
"""

from __future__ import annotations

from types import SimpleNamespace

import matplotlib.colors as mcolors
import matplotlib.pyplot as plt
import numpy as np
import pytest

from feeddrive_mj import engines
from feeddrive_mj.contract import EQUILIBRIUM_KEYS, SIGNALS
from feeddrive_mj.inputs.presets import preset
from feeddrive_mj.paper import figures
from feeddrive_mj.results import Response
from feeddrive_mj.viz import style
from feeddrive_mj.viz.plots import plot_responses

SC = preset("cycloidal-v0.04")


def _response(engine: str, t: np.ndarray, seed: float, units=SC.units) -> Response:
    """Every signal distinct per engine and per signal (seed, index), h1 around its equilibrium."""
    sig = {
        k: (i + 1) * 1e-6 * np.sin((0.3 + 0.1 * i) * t + seed) + seed * 1e-7
        for i, k in enumerate(SIGNALS)
    }
    eq = dict.fromkeys(EQUILIBRIUM_KEYS, 0.0)
    eq.update(h1=seed * 1e-7, h3=seed * 1e-7, h5=seed * 1e-7)
    return Response(engine, t, sig, units, equilibrium_start=eq, equilibrium_end=eq)


def _same_color(a, b) -> bool:
    return np.allclose(mcolors.to_rgba(a), mcolors.to_rgba(b))


# ------------------------------------------------------------------------------ response.png
def test_response_plot_draws_each_engines_signal_in_the_engine_style():
    t = np.linspace(0.0, 60.0, 1201)
    responses = {
        "mujoco": _response("mujoco", t, 1.0),
        "custom": _response("custom", t, 4.0),  # not registered: drawn last, by its name
        "reference:as-printed": _response("reference:as-printed", t, 3.0),
        "reference:corrected": _response("reference:corrected", t, 2.0),
    }
    names = ("h1", "theta_B", "f_P")
    fig = plot_responses(responses, names=names, scenario=SC)
    try:
        axes = [ax for ax in fig.axes if ax.get_visible()]
        assert len(axes) == len(names)
        order = ["reference:corrected", "reference:as-printed", "mujoco", "custom"]
        for ax, name in zip(axes, names, strict=True):
            lines = [ln for ln in ax.get_lines() if ln.get_label() != "_child"]
            data = [ln for ln in lines if len(ln.get_xdata()) == len(t)]
            assert len(data) == len(order), [ln.get_label() for ln in data]
            for line, eng in zip(data, order, strict=True):
                want = np.column_stack([t, responses[eng].signals[name]])
                np.testing.assert_array_equal(line.get_xydata(), want, err_msg=f"{eng} {name}")
                label, props = style.engine_look(eng, style.ENGINE_STYLE)
                assert label == (engines.spec(eng).label if eng in engines.REGISTRY else eng)
                assert line.get_label() == label
                if "color" in props:
                    assert _same_color(line.get_color(), props["color"]), eng
                if "lw" in props:
                    assert line.get_linewidth() == props["lw"], eng
            stops = [ln for ln in ax.get_lines() if len(ln.get_xdata()) == 2]
            assert [ln.get_xdata()[0] for ln in stops] == [SC.motion.T], "no stop line at T"
    finally:
        plt.close(fig)


# ------------------------------------------------------------------------------ paper figures
@pytest.fixture(scope="module")
def fake_results() -> dict[str, SimpleNamespace]:
    """A finished run per preset of the figures: both engines, 20 001 samples (decimated)."""
    names = {p.preset for spec in figures.FIGURES for p in spec.programs}
    out = {}
    for k, name in enumerate(sorted(names)):
        sc = preset(name)
        t = np.linspace(0.0, sc.motion.T + 60.0, 20001)
        responses = {
            "reference:corrected": _response("reference:corrected", t, 2.0 + k, sc.units),
            "mujoco": _response("mujoco", t, 2.5 + k, sc.units),
        }
        out[name] = SimpleNamespace(scenario=sc, responses=responses)
    return out


def _expected(resp: Response, T: float, signal: str, window: str):
    """What a panel must draw for one engine (FigureSpec's window definitions)."""
    t, x = resp.time, resp.signals[signal]
    if window == "all":
        return figures.decimate(t, x)
    if window == "motion":
        m = t <= T
        return figures.decimate(t[m], x[m])
    m = (t >= T) & (t <= T + figures.AFTER_STOP_SPAN)
    if window == "after":
        return figures.decimate(t[m] - T, x[m])
    return figures.peak_envelope(t[m] - T, np.abs(x[m] - resp.equilibrium_end[signal]))


@pytest.mark.parametrize("spec", figures.FIGURES, ids=lambda s: s.name)
def test_paper_figure_draws_each_program_and_engine_in_its_style(spec, fake_results):
    fig = figures.draw(spec, fake_results)
    try:
        axes = fig.axes
        assert len(axes) == len(spec.panels)
        for ax, (signal, window) in zip(axes, spec.panels, strict=True):
            data = [ln for ln in ax.get_lines() if ln.get_rasterized()]
            want = [
                (i, prog, engine, props)
                for i, prog in enumerate(spec.programs)
                for engine in style.drawn_engines(sorted(engines.REGISTRY))
                for props in [style.FIGURE_ENGINES[engines.spec(engine).style]]
            ]
            assert len(data) == len(want), (spec.name, signal, window)
            for line, (i, prog, engine, props) in zip(data, want, strict=True):
                result = fake_results[prog.preset]
                T = result.scenario.motion.T
                td, xd = _expected(result.responses[engine], T, signal, window)
                where = f"{spec.name} {signal}/{window} {prog.preset} {engine}"
                np.testing.assert_array_equal(line.get_xdata(), td, err_msg=where)
                np.testing.assert_array_equal(line.get_ydata(), xd, err_msg=where)
                assert _same_color(line.get_color(), style.FIGURE_COLORS[i]), where
                assert line.get_linewidth() == props["lw"], where
                assert line.get_alpha() == props["alpha"], where
                # matplotlib has no public getter for a custom dash pattern
                offset, seq = line._unscaled_dash_pattern
                dashes = style.FIGURE_DASHES[prog.style]
                want_offset, want_seq = (0, None) if dashes == "-" else dashes
                assert (offset, seq) == (want_offset, want_seq), where
            assert ax.get_yscale() == ("log" if window == "after-envelope" else "linear")
            stops = sorted(ln.get_xdata()[0] for ln in ax.get_lines() if not ln.get_rasterized())
            if window == "all" and signal != "v":
                expect = sorted(fake_results[p.preset].scenario.motion.T for p in spec.programs)
                assert stops == expect, "a stop line at each program's T"
            else:
                assert stops == []
    finally:
        plt.close(fig)


def test_decimated_lines_are_shorter_than_the_data(fake_results):
    # The fake runs are long enough that decimation is exercised, not bypassed.
    resp = next(iter(fake_results.values())).responses["mujoco"]
    td, _ = figures.decimate(resp.time, resp.signals["h1"])
    assert len(td) == 2 * figures.BUCKETS < len(resp.time)


def test_a_laid_out_figure_is_drawn_once_per_file_and_the_same(fake_results, tmp_path):
    # tight_layout leaves a placeholder layout engine, and any engine makes savefig draw the
    # whole figure twice; save_figure drops it. The file must be the same, pixel for pixel
    # (tolerance 0: the same drawing at the same size, only the extra pass is gone).
    import matplotlib.image as mimg

    from feeddrive_mj.viz import plots

    spec = next(s for s in figures.FIGURES if s.name == figures.KEY_FIGURE)
    kept = figures.draw(spec, fake_results)
    kept.savefig(tmp_path / "kept.png", format="png", dpi=110)  # placeholder engine kept
    fig = figures.draw(spec, fake_results)
    draws = []
    fig.draw = lambda renderer, _draw=fig.draw: draws.append(1) or _draw(renderer)
    plots.save_figure(fig, tmp_path / "once.png", close=False)
    assert fig.get_layout_engine() is None
    assert len(draws) == 1, "one draw for one file"
    a, b = mimg.imread(tmp_path / "kept.png"), mimg.imread(tmp_path / "once.png")
    assert a.shape == b.shape
    assert np.abs(a - b).max() == 0
