"""Input shapers: the designs, the shaped program (the convolution), mode resolution, and what
shaping does to a machine's residual vibration (a single-mode machine, both engines)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from feeddrive_reference import linear_modes, simulate

from feeddrive_mj.analysis.residual import modal_amplitudes
from feeddrive_mj.checks import ScenarioError
from feeddrive_mj.inputs.presets import preset as inputs_preset
from feeddrive_mj.motion import program
from feeddrive_mj.motion.shaper import (
    ShaperSpec,
    combined,
    ei_design,
    ei_fit,
    impulses,
    residual_vibration,
)
from feeddrive_mj.runs.runner import run_many
from feeddrive_mj.runs.scenarios import load_scenario, loads_scenario, preset

# ---------------------------------------------------------------------------------- designs


@pytest.mark.parametrize("zeta", [0.0, 0.05, 0.3, 0.7])
@pytest.mark.parametrize("kind, zeros", [("ZV", 1), ("ZVD", 2), ("ZVDD", 3)])
def test_zv_family_cancels_its_mode_with_flat_derivatives(kind: str, zeros: int, zeta: float):
    w = 2.0
    A, t = impulses(ShaperSpec(kind, w, zeta))
    q = math.sqrt(1 - zeta * zeta)
    T_d = 2 * math.pi / (w * q)
    assert math.isclose(math.fsum(A), 1.0, rel_tol=1e-15) and np.all(A > 0)
    assert np.allclose(t, np.arange(zeros + 1) * T_d / 2, rtol=1e-15, atol=0)
    # V vanishes at the design frequency to rounding, and as (frequency error)^zeros near it
    assert residual_vibration(A, t, w, zeta) < 1e-14
    e = 1e-3
    v = [residual_vibration(A, t, w * (1 + s * e), zeta) for s in (-1, 1)]
    v2 = [residual_vibration(A, t, w * (1 + s * 2 * e), zeta) for s in (-1, 1)]
    for a, b in zip(v, v2, strict=True):
        assert b / a == pytest.approx(2.0**zeros, rel=0.02)  # the order of the zero


def test_ei_undamped_is_the_closed_form_with_its_two_zeros() -> None:
    V = 0.05
    A, t = impulses(ShaperSpec("EI", 1.0, 0.0, V))
    assert list(A) == pytest.approx([(1 + V) / 4, (1 - V) / 2, (1 + V) / 4], rel=1e-15)
    assert residual_vibration(A, t, 1.0, 0.0) == pytest.approx(V, rel=1e-14)
    # zeros where cos(pi w) = -(1 - V)/(1 + V), on either side of the design frequency
    w0 = math.acos(-(1 - V) / (1 + V)) / math.pi
    for w in (w0, 2 - w0):
        assert residual_vibration(A, t, w, 0.0) < 1e-14


@pytest.mark.parametrize("zeta", [0.01, 0.1, 0.3])
@pytest.mark.parametrize("V", [0.02, 0.05, 0.15])
def test_damped_ei_meets_its_definition_and_the_published_fit(zeta: float, V: float) -> None:
    A, x = ei_design(zeta, V)
    q = math.sqrt(1 - zeta * zeta)
    t = np.array(x) * 2 * math.pi / q
    assert x[2] == 1.0 and math.isclose(sum(A), 1.0, rel_tol=1e-12)
    # V at the design frequency (the solve's tolerance is 1e-10) ...
    assert residual_vibration(A, t, 1.0, zeta) == pytest.approx(V, abs=1e-10)
    # ... and two zeros, one below and one above it
    ws = np.linspace(0.6, 1.5, 4001)
    res = np.array([residual_vibration(A, t, w, zeta) for w in ws])
    lows = [ws[i] for i in range(1, ws.size - 1) if res[i] < res[i - 1] and res[i] < res[i + 1]]
    assert len(lows) == 2 and lows[0] < 1.0 < lows[1]
    assert max(res[np.searchsorted(ws, lo)] for lo in lows) < 2e-3  # zeros on a 2e-4 grid
    # the published curve fit approximates this design: within its accuracy. Measured on this
    # grid: at most 1e-3 for V = 0.05, zeta <= 0.1 (the fit's centre), 9.6e-3 at the corner
    # V = 0.15, zeta = 0.3 (amplitudes; t_2 / T_d within 6.5e-3)
    fA, fx = ei_fit(zeta, V)
    bound = 1e-3 if (V == 0.05 and zeta <= 0.1) else 1.2e-2
    assert np.max(np.abs(np.array(A) - fA)) < bound and abs(x[1] - fx[1]) < bound


def test_damped_ei_tends_to_the_undamped_one() -> None:
    A0, x0 = ei_design(0.0, 0.05)
    A1, x1 = ei_design(1e-7, 0.05)
    assert np.max(np.abs(np.subtract(A1, A0))) < 1e-6 and abs(x1[1] - x0[1]) < 1e-6


def test_combined_shapers_are_the_convolution_of_the_impulse_trains() -> None:
    s1, s2 = ShaperSpec("ZV", 2.0, 0.1), ShaperSpec("ZVD", 13.0, 0.02)
    A, t = combined([s1, s2])
    a1, t1 = impulses(s1)
    a2, t2 = impulses(s2)
    assert A.size == 6 and math.isclose(A.sum(), 1.0, rel_tol=1e-15)
    want = sorted(
        (x + y, p * q) for x, p in zip(t1, a1, strict=True) for y, q in zip(t2, a2, strict=True)
    )
    assert np.allclose(t, [w[0] for w in want], rtol=1e-15) and np.allclose(A, [w[1] for w in want])
    # the same frequency twice: coinciding impulses merge (ZV * ZV = ZVD)
    A, t = combined([ShaperSpec("ZV", 2.0), ShaperSpec("ZV", 2.0)])
    B, u = impulses(ShaperSpec("ZVD", 2.0))
    assert np.allclose(A, B, rtol=1e-15) and np.allclose(t, u, rtol=1e-15)


# ---------------------------------------------------------------------- the shaped program

#: s(t) = s_start + sum A_i (s_base(t - t_i) - s_start) evaluated directly: the shaped
#: program's own closed forms (re-expanded polynomials, phase-shifted waves) agree to rounding
#: of the re-expansion, a few ulps of the terms (|c_k| d^k ~ |s|): 1e-12 relative.
SHAPED_TOL = 1e-12


@pytest.mark.parametrize(
    "profile, keys",
    [
        ("cycloidal", {"duration": 20.0}),
        ("constant-acceleration", {"duration": 20.0}),
        ("s-curve", {"v_max": 0.05, "a_max": 0.01, "j_max": 0.01}),
        ("asymmetric-cycloidal", {"duration": 20.0, "peak_fraction": 0.3}),
    ],
)
@pytest.mark.parametrize(
    "shaper",
    [
        {"type": "ZVD", "frequency": 1.37, "damping_ratio": 0.014},
        [
            {"type": "ZV", "frequency": 2.14},
            {"type": "EI", "frequency": 21.7, "damping_ratio": 0.04},
        ],
    ],
)
def test_shaped_program_is_the_convolution(profile: str, keys: dict, shaper) -> None:
    base = program(profile, 0.7, 0.2, **keys)
    shaped = program(profile, 0.7, 0.2, shaper=shaper, **keys)
    specs = [shaper] if isinstance(shaper, dict) else shaper
    A, ti = combined([ShaperSpec(**{"damping_ratio": 0.0, **s}) for s in specs])
    t = np.linspace(0.0, shaped.duration + 1.0, 6001)
    want = [np.zeros_like(t) + (base.s_start if k == 0 else 0.0) for k in range(3)]
    for a, d in zip(A, ti, strict=True):
        tb = t - d
        got = base.evaluate(np.maximum(tb, 0.0))
        for k in range(3):
            shifted = np.where(tb < 0.0, base.s_start if k == 0 else 0.0, got[k])
            want[k] += a * (shifted - (base.s_start if k == 0 else 0.0))
    have = shaped.evaluate(t)
    scales = (base.travel, base.v_max, np.max(np.abs(base.evaluate(t)[2])))
    for k in range(3):
        assert np.max(np.abs(have[k] - want[k])) <= SHAPED_TOL * scales[k], ("s", "V", "a")[k]
    assert shaped.duration == base.duration + ti[-1]
    assert set(shaped.breakpoints) >= {b + d for b in (0.0, *base.breakpoints) for d in ti} - {0.0}


def test_shaping_a_reversing_move_splits_at_its_new_velocity_zeros(tmp_path) -> None:
    path = tmp_path / "rev.csv"
    path.write_text("t,s\n0,0.3\n5,0.35\n10,0.5\n15,0.42\n20,0.38\n25,0.55\n30,0.6\n")
    p = program("tabulated", file=str(path), shaper={"type": "ZV", "frequency": 1.0})
    assert set(p.signs) == {-1.0, 0.0, 1.0}
    for i, piece in enumerate(p.pieces[:-1]):
        tt = np.linspace(piece.t0, piece.t1, 40)[1:-1]
        assert np.all(np.sign(p.evaluate(tt, piece=i)[1]) == p.signs[i]), i


# -------------------------------------------------------------------------- mode = N


def test_mode_is_resolved_from_the_reference_modes_at_s_end() -> None:
    # complete when loaded: the provider's mode, no half-valid scenario in between
    sc = preset("constant-acceleration-v0.01-zv")
    (spec,) = sc.motion.shapers
    unshaped = dataclasses.replace(sc, motion=dataclasses.replace(sc.motion, shapers=()))
    mode5 = linear_modes(unshaped, 0.8, variant="corrected")[4]  # table pitch
    assert spec.mode == 5
    assert (spec.frequency, spec.damping_ratio) == (mode5["frequency"], mode5["damping_ratio"])
    assert spec.frequency == pytest.approx(21.74, rel=1e-3)
    assert sc.motion.T == 80.0 + math.pi / (spec.frequency * math.sqrt(1 - spec.damping_ratio**2))
    assert sc.numerics.n_output == sc.times().size  # program, window and numerics all known
    # without a provider, inputs/ refuses the mode in one line (it computes no modes)
    with pytest.raises(ScenarioError, match=r"^motion\.shaper\.mode: resolving a mode") as err:
        inputs_preset("constant-acceleration-v0.01-zv")
    assert "\n" not in str(err.value)
    unset = dataclasses.replace(spec, frequency=None)
    unresolved = dataclasses.replace(sc.motion, shapers=(unset,))
    with pytest.raises(ScenarioError, match=r"^motion\.shaper\.mode: a Scenario needs"):
        dataclasses.replace(sc, motion=unresolved)
    # the provider is asked once per load, with the machine unshaped, at s_end
    calls = []

    def modes(scenario, s):
        calls.append((scenario.motion.shapers, s))
        return linear_modes(scenario, s, variant="corrected")

    again = inputs_preset("constant-acceleration-v0.01-zv", modes=modes)
    assert calls == [((), 0.8)] and again == sc


def test_mode_errors_are_one_line(tmp_path) -> None:
    text = preset("cycloidal-v0.04").to_toml()
    bad = text.replace("[cutting]", '[[motion.shaper]]\ntype = "ZV"\nmode = 6\n\n[cutting]')
    with pytest.raises(ScenarioError, match=r"motion\.shaper\.mode: the machine has 5 "):
        loads_scenario(bad)
    # T grows with the shaper: t_end is checked once, against the shaped move
    slow = text.replace("[cutting]", '[[motion.shaper]]\ntype = "ZVDD"\nmode = 1\n\n[cutting]')
    slow = slow.replace("t_end = 60.0", "t_end = 21.0")  # T_base = 20 < 21 < the shaped T
    with pytest.raises(ScenarioError, match=r"simulation\.t_end: must exceed the travel time"):
        loads_scenario(slow)
    # a given damping ratio wins over the mode's
    given = text.replace(
        "[cutting]", '[motion.shaper]\ntype = "ZV"\nmode = 2\ndamping_ratio = 0.0\n\n[cutting]'
    )
    assert loads_scenario(given).motion.shapers[0].damping_ratio == 0.0


@pytest.mark.slow
def test_the_loaded_scenario_runs_and_its_written_file_reruns_the_same_program(tmp_path) -> None:
    (res,) = run_many([preset("cycloidal-v0.04-zvd-ei")], ["reference:corrected"], workers=1)
    assert res.scenario.motion.resolved and [s.mode for s in res.scenario.motion.shapers] == [2, 5]
    res.write(tmp_path, plot=False)
    text = (tmp_path / "scenario.toml").read_text()
    assert text.count("[[motion.shaper]]") == 2 and "linear mode 5 at s_end" in text
    again = load_scenario(tmp_path / "scenario.toml")
    assert again.motion.resolved  # frequencies written: no modal analysis on a rerun
    p, q = again.program(), res.scenario.program()
    assert p.breakpoints == q.breakpoints
    t = np.linspace(0, 30, 3001)
    assert all(np.array_equal(a, b) for a, b in zip(p.evaluate(t), q.evaluate(t), strict=True))


# ------------------------------------------------------------ a single-mode machine


def _single_mode(shaper: str = "", s_end: float = 0.404) -> str:
    """The decoupled limit: H = 0 and a = b (the table's heave and pitch uncouple), the nut
    H_P below P (the thrust pitches the table: moment f_P H_P), no friction or gravity, and a
    base 1000 times stiffer than the paper's. h1 = -(l/2) phi then holds one mode, the table's
    pitch, omega^2 = k1 l^2 / (2 I_M) (closed form 22.36; here 22.358 with the base's
    compliance), and the other modes carry 2e-3 of its amplitude or less."""
    return f"""
name = "single-mode"
[machine]
m = 1.0
M = 0.06
L = 1.0
a = 0.1
b = 0.1
c = 0.1
H = 0.0
H_P = 0.02
H_W = 0.0
I_B = 0.1
I_M = 0.0002
k1 = 5.0
k2 = 1000.0
k3 = 1000.0
c1 = 0.02
c2 = 0.02
c3 = 0.02
mu = 0.0
g = 0.0
[motion]
profile = "cycloidal"
s_start = 0.4
s_end = {s_end}
duration = 10.0
{shaper}
[simulation]
t_end = 30.0
"""


def _pitch_amplitude(resp_t, h1, eq_h1, T, modes) -> tuple[float, float]:
    after = resp_t > T
    amps, residual = modal_amplitudes(resp_t[after] - T, h1[after] - eq_h1, modes)
    return float(amps[1]), residual


@pytest.fixture(scope="module")
def single_mode():
    """The unshaped move and its pitch mode (mode 2 by frequency) on the single-mode machine."""
    sc = loads_scenario(_single_mode())
    modes = linear_modes(sc, sc.motion.s_end)
    out = simulate(sc)
    a0, _ = _pitch_amplitude(out["t"], out["signals"]["h1"], out["equilibrium_end"]["h1"],
                             sc.motion.T, modes)  # fmt: skip
    return sc, modes, a0


@pytest.mark.slow
def test_single_mode_machine_has_one_mode_in_h1(single_mode) -> None:
    sc, modes, a0 = single_mode
    w = math.sqrt(sc.machine.k1 * sc.machine.l**2 / (2 * sc.machine.I_M))  # rigid-base pitch
    assert modes[1]["frequency"] == pytest.approx(w, rel=2e-4)
    out = simulate(sc)
    after = out["t"] > sc.motion.T
    amps, residual = modal_amplitudes(
        out["t"][after] - sc.motion.T, out["signals"]["h1"][after] - out["equilibrium_end"]["h1"],
        modes,
    )  # fmt: skip
    assert np.all(np.delete(amps, 1) < 3e-3 * amps[1]), amps
    assert residual < 1e-7  # the five modes describe the free vibration (linear: small motion)


@pytest.mark.slow
def test_zv_on_its_mode_leaves_vibration_at_the_engines_error_level(single_mode) -> None:
    """Both engines: the ZV-shaped move leaves 1e-7 of the unshaped move's pitch vibration.

    The limit is the model's nonlinearity, second order in the deflection: measured 4.6e-6 for
    a travel of 0.4, 4.6e-7 for 0.04 and 4.6e-8 for 0.004 (the travel here), the engines
    agreeing to 1e-8 of the signal; the shaper itself cancels the linear mode to rounding
    (test_zv_family_cancels_its_mode_with_flat_derivatives).
    """
    _, modes, a0 = single_mode
    sc = loads_scenario(_single_mode('[motion.shaper]\ntype = "ZV"\nmode = 2\n'))
    (res,) = run_many([sc], ["mujoco", "reference:corrected"], workers=1)
    T = res.scenario.motion.T
    for name, resp in res.responses.items():
        a, _ = _pitch_amplitude(resp.time, resp.signals["h1"], resp.equilibrium_end["h1"], T, modes)
        assert a < 2e-7 * a0, f"{name}: residual pitch {a / a0:.2e} of the unshaped"


@pytest.mark.parametrize("kind", ["ZV", "ZVD", "EI"])
@pytest.mark.slow
def test_measured_robustness_follows_the_textbook_curve(single_mode, kind: str) -> None:
    """Residual ratio against frequency error: designed at (1 + err) times the true frequency,
    the measured pitch amplitude over the unshaped one equals V(omega, zeta) of the impulse
    sequence (Singer and Seering) to 1e-6: the nonlinear part is 5e-8 here (see above) and the
    fit's residual below 1e-7."""
    _, modes, a0 = single_mode
    w, zeta = modes[1]["frequency"], modes[1]["damping_ratio"]
    for err in (-0.2, 0.1):
        shaper = f'[motion.shaper]\ntype = "{kind}"\nfrequency = {w * (1 + err)!r}\n'
        shaper += f"damping_ratio = {zeta!r}\n"
        sc = loads_scenario(_single_mode(shaper))
        out = simulate(sc)
        a, _ = _pitch_amplitude(out["t"], out["signals"]["h1"], out["equilibrium_end"]["h1"],
                                sc.motion.T, modes)  # fmt: skip
        A, t = combined(sc.motion.shapers)
        textbook = residual_vibration(A, t, w, zeta)
        assert abs(a / a0 - textbook) < 1e-6, f"{kind} at {err:+}: {a / a0:.6f} vs {textbook:.6f}"
        assert textbook > 0.01  # a frequency error that matters
