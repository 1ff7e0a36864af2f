"""Tests of the reference ODE (reference/): contract, layers, statics, modes, limits, convergence.

The mechanics cross-checks (virtual work, energy) are tests/test_reference_mechanics.py; the
per-erratum fixes of the as-printed variant are tests/test_reference_errata.py.
"""

from __future__ import annotations

import ast
import math
import pickle
import subprocess
import sys
from pathlib import Path

import feeddrive_reference as reference
import numpy as np
import pytest
from feeddrive_reference.integration import ReferenceModel, hold_segments, program_segments

from feeddrive_mj.analysis.metrics import nrmse
from feeddrive_mj.contract import EQUILIBRIUM_KEYS, SIGNALS
from feeddrive_mj.inputs.presets import preset

REFERENCE_DIR = Path(reference.__file__).resolve().parent


def _rk4_integrate(*args, **kw):
    """The study's fixed-step RK4 (scripts/reference_convergence.py, not in the wheel)."""
    import importlib.util

    path = Path(__file__).resolve().parents[1] / "scripts" / "reference_convergence.py"
    spec = importlib.util.spec_from_file_location("scripts_reference_convergence", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.rk4_integrate(*args, **kw)


# ---------------------------------------------------------------------------------------------
# Tolerances (each with its reason)
# ---------------------------------------------------------------------------------------------
#: Closed-form limits: the neglected coupling is the mass ratio (1e-8 in these machines) and
#: the integration error is ~1e-8 (docs/convergence-reference.md); 1e-6 leaves two decades.
LIMIT_TOL = 1e-6
#: Modes by central differences of the RHS: truncation ~1e-10, rounding ~1e-12, coupling
#: 1e-8 (mass ratio): 1e-6 relative (measured <= 3e-10).
FREQ_TOL = 1e-6
#: Damping ratios come from Re(lambda) = -zeta |lambda|, 20-200x smaller than |lambda|
#: (zeta = 0.005-0.05 here), so the same absolute error of lambda is that much larger relative
#: in zeta; the coupling and the finite differences act on the damping terms as on the
#: stiffness ones (measured <= 3.3e-10 relative): 10 x FREQ_TOL.
ZETA_TOL = 10 * FREQ_TOL
#: Hand statics are small-angle; the exact model differs by O(theta) ~ 1e-5 relative.
STATIC_TOL = 1e-4
#: Whole-system force balance at equilibrium is exact in the model: rounding only.
BALANCE_TOL = 1e-12
#: RK4's observed order between halvings in its asymptotic range (study: 3.96-4.03).
ORDER_LO, ORDER_HI = 3.8, 4.2
#: The reference's own error at the default tolerance, against a run 10x tighter (3e-14, near
#: SciPy's floor 100 eps), on every contract signal: it must stay well below the 1e-6 agreement
#: target so that the cross-check with MuJoCo measures MuJoCo (docs/metrics.md). Measured: N
#: 1.5e-7 on cycloidal-v0.01 (the worst preset and signal), rates <= 7e-9, positions <= 1e-10;
#: 3e-7 leaves a factor 2 and stays 3x below the target (rtol 1e-12 would give 5e-7 and fail).
DEFAULT_ERR_TOL = 3e-7
#: The tight run of that check (SciPy raises rtol below 100 eps = 2.2e-14, with a warning).
TIGHT_RTOL = 3e-14
#: Held table from equilibrium: the residual acceleration is rounding (Newton to 1e-14); the
#: drift is the solver's local error, <= atol = rtol * scale per step, over ~1e3 steps in 20
#: time units: 1e3 * 1e-10 = 1e-7 of the scale.
HOLD_TOL = 1e-7
#: Residual acceleration at equilibrium: Newton stops at 1e-14 of the scale; times omega^2.
ACC_TOL = 1e-10
#: The outputs' f_P is the per-instant solve on the whole grid with numpy's trigonometry, the
#: integrator's with math's: the two differ by rounding (~1e-16 relative of terms of the order
#: of M g); 1e-9 of the friction force mu N (~0.1 M g) is far above that and far below the
#: friction force itself, which is what a wrong sign would add or drop.
SIGN_TOL = 1e-9
#: The program's closed forms in math (the integrator's Piece.at) and in numpy (the outputs'
#: evaluate): rounding of s ~ 1, V ~ 1e-2, a ~ 1e-3 [scenario units].
PIECE_RTOL, PIECE_ATOL = 1e-13, 1e-15


def paper():
    return preset("cycloidal-v0.01")


def light_table_machine():
    """Paper machine with the table 1e-8 times lighter (same table frequencies)."""
    r = 1e-8
    mc = paper().machine
    return {"M": mc.M * r, "I_M": mc.I_M * r, "k1": mc.k1 * r, "c1": mc.c1 * r}


def heavy_base_machine():
    """Paper machine with the base 1e8 times heavier and stiffer; H = 0 (P on the guideway)."""
    r = 1e8
    mc = paper().machine
    return {
        "m": mc.m * r,
        "I_B": mc.I_B * r,
        "k2": mc.k2 * r,
        "k3": mc.k3 * r,
        "c2": mc.c2 * r,
        "c3": mc.c3 * r,
        "H": 0.0,
    }


def damped(t, omega, zeta, x0):
    """Free damped oscillator from x0 at rest [same unit as x0]."""
    wd = omega * math.sqrt(1.0 - zeta**2)
    return x0 * np.exp(-zeta * omega * t) * (np.cos(wd * t) + zeta * omega / wd * np.sin(wd * t))


# ---------------------------------------------------------------------------------------------
# Contract
# ---------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def runs():
    sc = paper()
    return {v: reference.simulate(sc, v) for v in reference.VARIANTS}


def test_contract(runs):
    sc = paper()
    for v, r in runs.items():
        assert set(r) == {"t", "signals", "equilibrium_start", "equilibrium_end", "info"}
        assert np.array_equal(r["t"], sc.times()), f"{v}: t must equal scenario.times()"
        assert list(r["signals"]) == list(SIGNALS), f"{v}: signals not in the CSV order"
        for k, x in r["signals"].items():
            assert x.shape == r["t"].shape and np.isfinite(x).all(), f"{v}: bad signal {k}"
        for key in ("equilibrium_start", "equilibrium_end"):
            assert set(r[key]) == set(EQUILIBRIUM_KEYS), f"{v}: {key}"
        assert r["info"]["variant"] == v
        back = pickle.loads(pickle.dumps(r))
        assert all(np.array_equal(back["signals"][k], r["signals"][k]) for k in SIGNALS)


def test_run_starts_and_ends_at_the_static_equilibria(runs):
    # The run starts from equilibrium_start and, 40 time units after the stop, is near
    # equilibrium_end. Measured residual at t_end: 0.047 (h3), 0.082 (theta_M, theta_B) of the
    # change of the statics over the travel (the slowest modes, zeta omega ~ 0.02-0.03 per
    # time unit, still ring); 0.2 leaves a factor 2.4, and an end equilibrium at the wrong s
    # (e.g. s_start) would be off by 1.0. h1, h5 hardly change with s: not scored at the end.
    for v, r in runs.items():
        sig, eq0, eq1 = r["signals"], r["equilibrium_start"], r["equilibrium_end"]
        for k in ("h1", "h3", "h5", "theta_M", "theta_B"):
            assert sig[k][0] == eq0[k], f"{v}: {k}(0) is not the start equilibrium"
        for k in ("h3", "theta_M", "theta_B"):
            change = abs(eq1[k] - eq0[k])
            assert abs(sig[k][-1] - eq1[k]) < 0.2 * change, f"{v}: {k} does not settle at s_end"


def test_output_friction_sign_is_right_continuous():
    # Reverse travel (sgn V = -1), so a sign taken from the wrong side, or as sgn(s_end -
    # s_start) of the wrong direction, shows. At t = 0 the output carries the right limit
    # (the moving piece's -1, as the integration), at t = T the hold's 0.
    sc = paper().replace(
        motion={"s_start": 0.8, "s_end": 0.4, "duration": 4.0}, simulation={"t_end": 6.0}
    )
    r = reference.simulate(sc, "corrected")
    t, sig = r["t"], r["signals"]
    signs = sc.program().sliding_signs(np.array([0.0, 2.0, 4.0, 5.0]))
    np.testing.assert_array_equal(signs, [-1.0, -1.0, 0.0, 0.0])
    model = ReferenceModel(sc, "corrected")
    y = np.array([sig[k] for k in ("h1", "h3", "h5", "theta_M", "theta_B")])
    y = np.vstack([y, [sig[k + "_dot"] for k in ("h1", "h3", "h5", "theta_M", "theta_B")]])
    friction = sc.machine.mu * abs(sig["N"][0])
    for k, want in ((0, -1.0), (int(np.flatnonzero(t == 4.0)[0]), 0.0)):
        args = (y[:, k].tolist(), sig["s"][k], sig["v"][k], sig["a"][k])
        for sigma in (-1.0, 0.0, 1.0):
            f_p = model.solve(*args, sigma)[5]
            hit = abs(sig["f_P"][k] - f_p) < SIGN_TOL * friction
            assert hit == (sigma == want), f"t = {t[k]}: f_P vs sigma = {sigma}"


def test_determinism_and_pickle(runs):
    sc = paper()
    again = reference.simulate(sc, "corrected")
    for k in SIGNALS:
        assert np.array_equal(again["signals"][k], runs["corrected"]["signals"][k]), k
    # a pickled model (what a process pool receives) solves exactly as the original
    model = ReferenceModel(sc, "as-printed", fixes={"E4-H-thetaM"})
    back = pickle.loads(pickle.dumps(model))
    assert (back.variant, back.fixes) == ("as-printed", frozenset({"E4-H-thetaM"}))
    y = (np.random.default_rng(5).uniform(-1.0, 1.0, 10) * 1e3 * model.scales()).tolist()
    assert back.solve(y, 0.5, 0.01, 1e-3, 1.0) == model.solve(y, 0.5, 0.01, 1e-3, 1.0)


def test_variants_differ(runs):
    c, p = runs["corrected"]["signals"], runs["as-printed"]["signals"]
    # errata.md measures 1.8e-4 on h1 for this preset; far above the solver error (2e-8).
    assert nrmse(p["h1"], c["h1"]) > 1e-5, "as-printed and corrected must differ"


#: What the reference may import (docs/architecture.md, layer order): the standard library,
#: numpy, scipy, numba (the compiled right-hand side), itself and these modules of
#: feeddrive_mj: the engine contract, the motion protocol it integrates and the shared
#: central differences (the motion room itself loads feeddrive_mj.checks).
ALLOWED_FEEDDRIVE = ("contract", "motion", "linearization")
FORBIDDEN_AT_RUNTIME = (
    "mujoco",
    "matplotlib",
    "feeddrive_mj.inputs",
    "feeddrive_mj.analysis",
    "feeddrive_mj.results",
    "feeddrive_mj.engines",
    "feeddrive_mj.runs",
    "feeddrive_mj.viz",
    "feeddrive_mj.paper",
    "feeddrive_mj.design",
    "feeddrive_mj.cli",
)


def _imports(path: Path) -> list[str]:
    """Every module an ``import`` names in a file, at any depth (functions, TYPE_CHECKING)."""
    out = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            out += [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            out.append(node.module)
    return out


def test_reference_imports_stay_in_their_layer():
    files = sorted(REFERENCE_DIR.glob("*.py"))
    assert {p.stem for p in files} >= {"__init__", "equations", "errata", "integration"}
    for path in files:
        for name in _imports(path):
            top, _, rest = name.partition(".")
            room = rest.split(".", 1)[0]
            ok = (
                top in sys.stdlib_module_names
                or top in ("numpy", "scipy", "numba", "CyRK", "feeddrive_reference", "__future__")
                or (top == "feeddrive_mj" and room in ALLOWED_FEEDDRIVE)
            )
            assert ok, f"{path.name} imports {name}"
    mods = ", ".join(f"feeddrive_reference.{p.stem}" for p in files if p.stem != "__init__")
    code = (
        f"import sys, feeddrive_reference, {mods}\n"
        f"bad = [m for m in sys.modules if m.startswith({FORBIDDEN_AT_RUNTIME!r})]\n"
        "print(sorted(bad))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]", f"importing the reference loads {out.stdout.strip()}"


@pytest.mark.parametrize(
    "name", ["cycloidal-v0.01", "constant-acceleration-v0.01", "asymmetric-r0.25"]
)
def test_program_segments_tile_the_program(name):
    prog = preset(name).program()
    segs = program_segments(prog)
    assert segs[0].t0 == 0.0 and segs[-1].t1 == math.inf
    assert all(a.t1 == b.t0 for a, b in zip(segs[:-1], segs[1:], strict=True)), "gaps"
    assert tuple(sg.t1 for sg in segs[:-1]) == prog.breakpoints
    for i, seg in enumerate(segs):
        t1 = seg.t1 if math.isfinite(seg.t1) else seg.t0 + 10.0
        t = np.linspace(seg.t0, t1, 37)[1:-1]  # the open interior: no breakpoint ambiguity
        got = np.array([seg.motion(float(x)) for x in t]).T
        want = np.array(prog.evaluate(t))  # the vectorised path, piece found by the program
        np.testing.assert_allclose(got, want, rtol=PIECE_RTOL, atol=PIECE_ATOL, err_msg=name)
        # friction sign: sgn(V) of the piece, from the velocity itself
        assert np.all(np.sign(want[1]) == seg.sigma), f"{name} piece {i}: sigma {seg.sigma}"
    hold = hold_segments(0.3)
    assert len(hold) == 1 and hold[0].sigma == 0.0 and hold[0].motion(7.0) == (0.3, 0.0, 0.0)


def test_divergence_is_reported():
    model = ReferenceModel(paper())
    y0 = np.full(10, np.nan)
    with pytest.raises(reference.ReferenceDivergenceError, match="cycloidal-v0.01"):
        model.integrate(y0, np.linspace(0.0, 1.0, 5))

    class Blows(ReferenceModel):
        def rhs(self, t, y, segment):
            return super().rhs(t, y, segment) * (np.nan if t > 0.5 else 1.0)

    # the Python path calls the overridden rhs (the divergence check after solve_ivp is the
    # same for both paths)
    blows = Blows(paper(), compiled=False)
    with pytest.raises(reference.ReferenceDivergenceError, match=r"diverged after t = 0\.25"):
        blows.integrate(model.static_state(0.4), np.linspace(0.0, 1.0, 5))


def test_unknown_variant_is_refused():
    with pytest.raises(ValueError, match="variant: 'exact' is not one of as-printed, corrected"):
        ReferenceModel(paper(), "exact")


# ---------------------------------------------------------------------------------------------
# Statics
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("variant", reference.VARIANTS)
@pytest.mark.parametrize("s", [0.4, 0.1, 0.75])
def test_static_equilibrium_hand(variant, s):
    sc = paper()
    mc = sc.machine
    eq = reference.static_equilibrium(sc, s, variant)
    g, M, m, L = mc.g, mc.M, mc.m, mc.L
    # small-angle hand statics: a = b, so each interface carries M g / 2, phi = 0
    assert abs(eq["N"] - M * g) < STATIC_TOL * M * g
    assert abs(eq["h1"] - M * g / (2 * mc.k1)) < STATIC_TOL * M * g / (2 * mc.k1)
    # base: f5 + f7 = (m + M) g, moments about D: f7 L = m g L / 2 + M g (s + a)
    f7 = (m * g * L / 2 + M * g * (s + mc.a)) / L
    f5 = (m + M) * g - f7
    h3 = f5 / mc.k2
    th_b = (f7 / mc.k2 - h3) / L
    assert abs(eq["h3"] - h3) < STATIC_TOL * h3
    assert abs(eq["theta_B"] - th_b) < STATIC_TOL * max(abs(th_b), h3 / L)
    assert abs(eq["theta_M"] - eq["theta_B"]) < STATIC_TOL * max(abs(th_b), h3 / L)


def test_static_equilibrium_exact_balance_with_cutting():
    sc = paper().replace(cutting={"f_cx": 2e-6, "f_cy": 3e-6})
    mc = sc.machine
    eq = reference.static_equilibrium(sc, 0.3, "corrected")
    # whole machine, exact: vertical f5 + f7 = (m + M) g + f_cy; horizontal k3 h5 = f_P - f_cx
    f5 = mc.k2 * eq["h3"]
    f7 = mc.k2 * (eq["h3"] + mc.L * eq["theta_B"])
    load = (mc.m + mc.M) * mc.g + 3e-6
    assert abs(f5 + f7 - load) < BALANCE_TOL * load
    assert abs(mc.k3 * eq["h5"] - (eq["f_P"] - 2e-6)) < BALANCE_TOL * 2e-6


@pytest.mark.parametrize("variant", reference.VARIANTS)
def test_held_table_stays_put(variant):
    sc = paper()
    model = ReferenceModel(sc, variant)
    y0 = model.static_state(0.55)
    dy = model.rhs(0.0, y0, hold_segments(0.55)[0])
    acc_scale = model.scales()[5:] * model.omega_bound
    assert np.all(np.abs(dy[5:]) < ACC_TOL * acc_scale), "accelerations at equilibrium"
    Y = model.integrate(y0, np.linspace(0.0, 20.0, 201), segments=hold_segments(0.55))
    dev = np.abs(Y - y0[:, None]).max(axis=1)
    assert np.all(dev < HOLD_TOL * model.scales()), f"drift {dev}"


# ---------------------------------------------------------------------------------------------
# Closed-form limits: modes and free vibration
# ---------------------------------------------------------------------------------------------


def _check_modes(modes, expected, variant):
    """Each closed-form (omega, zeta) has a mode with that frequency, damping and damped
    frequency omega sqrt(1 - zeta^2)."""
    for omega, zeta in expected:
        d = min(modes, key=lambda d: abs(d["frequency"] - omega) + abs(d["damping_ratio"] - zeta))
        w, z, wd = d["frequency"], d["damping_ratio"], d["damped_frequency"]
        assert abs(w - omega) < FREQ_TOL * omega, f"{variant}: {w} vs {omega}"
        assert abs(z - zeta) < ZETA_TOL * zeta, f"{variant}: zeta {z} vs {zeta}"
        want_wd = omega * math.sqrt(1.0 - zeta**2)
        assert abs(wd - want_wd) < FREQ_TOL * want_wd, f"{variant}: damped {wd} vs {want_wd}"


@pytest.mark.parametrize("variant", reference.VARIANTS)
def test_modes_light_table(variant):
    sc = paper().replace(machine=light_table_machine())
    mc = sc.machine
    modes = reference.linear_modes(sc, 0.4, variant)
    assert len(modes) == 5
    assert [d["frequency"] for d in modes] == sorted(d["frequency"] for d in modes)
    expected = [
        (math.sqrt(2 * mc.k2 / mc.m), mc.c2 / math.sqrt(2 * mc.k2 * mc.m)),  # base heave
        (
            math.sqrt(mc.k2 * mc.L**2 / (2 * mc.I_B)),  # base pitch about Q
            (mc.c2 * mc.L**2 / 2) / (2 * math.sqrt(mc.k2 * mc.L**2 / 2 * mc.I_B)),
        ),
        (math.sqrt(mc.k3 / mc.m), mc.c3 / (2 * math.sqrt(mc.k3 * mc.m))),  # base sway
    ]
    _check_modes(modes, expected, variant)


@pytest.mark.parametrize("variant", reference.VARIANTS)
def test_modes_heavy_base(variant):
    sc = paper().replace(machine=heavy_base_machine())
    mc = sc.machine
    modes = reference.linear_modes(sc, 0.4, variant)
    k_phi = mc.k1 * mc.l**2 / 2  # pitch stiffness about P (a = b, H = 0)
    expected = [
        (math.sqrt(2 * mc.k1 / mc.M), mc.c1 / math.sqrt(2 * mc.k1 * mc.M)),  # table heave
        (math.sqrt(k_phi / mc.I_M), (mc.c1 * mc.l**2 / 2) / (2 * math.sqrt(k_phi * mc.I_M))),
    ]
    _check_modes(modes, expected, variant)


def _free_decay_error(variant, machine, coord, delta, t, omega, zeta):
    """Largest |coordinate - closed-form damped decay| / delta after a release by ``delta``
    of state component ``coord`` from the static equilibrium, table held at s = 0.4."""
    model = ReferenceModel(paper().replace(machine=machine), variant)
    y0 = model.static_state(0.4)
    y0[coord] += delta
    Y = model.integrate(y0, t, segments=hold_segments(0.4), rtol=1e-12)
    want = damped(t, omega, zeta, delta)
    return np.abs(Y[coord] - y0[coord] + delta - want).max() / delta


@pytest.mark.parametrize("variant", reference.VARIANTS)
def test_free_base_heave_light_table(variant):
    mc = paper().replace(machine=light_table_machine()).machine
    omega = math.sqrt(2 * mc.k2 / mc.m)
    zeta = mc.c2 / math.sqrt(2 * mc.k2 * mc.m)
    t = np.linspace(0.0, 30.0, 601)
    err = _free_decay_error(variant, light_table_machine(), 1, 1e-6 * mc.L, t, omega, zeta)
    assert err < LIMIT_TOL, f"{variant}: base heave differs from closed form by {err:.2e}"


@pytest.mark.parametrize("variant", reference.VARIANTS)
def test_free_table_heave_heavy_base(variant):
    mc = paper().replace(machine=heavy_base_machine()).machine
    omega = math.sqrt(2 * mc.k1 / mc.M)
    zeta = mc.c1 / math.sqrt(2 * mc.k1 * mc.M)
    t = np.linspace(0.0, 10.0, 1001)
    err = _free_decay_error(variant, heavy_base_machine(), 0, 1e-7 * mc.L, t, omega, zeta)
    assert err < LIMIT_TOL, f"{variant}: table heave differs from closed form by {err:.2e}"


# ---------------------------------------------------------------------------------------------
# Convergence
# ---------------------------------------------------------------------------------------------


def test_rk4_observed_order():
    sc = paper()
    model = ReferenceModel(sc, "corrected")
    y0 = model.static_state(0.4)
    t_end = 20.0
    t_ref = np.arange(0, 501) * 0.04
    ref = model.integrate(y0, t_ref, rtol=1e-13)
    errs = []
    for dt in (0.02, 0.01, 0.005):
        t, Y = _rk4_integrate(model, y0, t_end, dt, every=round(0.04 / dt))
        assert np.allclose(t, t_ref, atol=1e-9)
        errs.append(nrmse(Y[0], ref[0]))
    orders = [math.log2(errs[i] / errs[i + 1]) for i in range(2)]
    for o in orders:
        assert ORDER_LO < o < ORDER_HI, f"RK4 observed order {orders}, errors {errs}"


@pytest.mark.slow
def test_default_tolerance_error():
    sc = preset("cycloidal-v0.01")
    tight = reference.simulate(sc, "corrected", rtol=TIGHT_RTOL)
    default = reference.simulate(sc, "corrected")
    assert default["info"]["rtol"] == reference.DEFAULT_RTOL > TIGHT_RTOL
    for name in SIGNALS:
        err = nrmse(default["signals"][name], tight["signals"][name])
        assert err < DEFAULT_ERR_TOL, f"{name}: default rtol error {err:.2e}"
