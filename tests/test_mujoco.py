"""The MuJoCo engine (dm_control suite_test.py style): equilibrium, closed-form limits, modes,
energy balance, convergence order, tracking, determinism, pickling, warnings, global state.

Runs use short programs (T of a few time units) on the paper's machine, so the file stays well
under a minute; the full presets are exercised by the convergence study
(docs/convergence-mujoco.md) and the main job.
"""

from __future__ import annotations

import json
import math
import pickle
import threading
from collections.abc import Iterator

import mujoco
import numpy as np
import pytest
from scipy.integrate import simpson

from feeddrive_mj.contract import EQUILIBRIUM_KEYS, SIGNALS
from feeddrive_mj.engines.mujoco import callback, statics, stepping
from feeddrive_mj.engines.mujoco.convergence import convergence_study
from feeddrive_mj.engines.mujoco.engine import ScenarioEngine
from feeddrive_mj.engines.mujoco.physics import FeedDrive
from feeddrive_mj.inputs.presets import preset
from feeddrive_mj.inputs.scenario import Scenario

# The tracking threshold (docs/metrics.md): |s - s_program| <= 1e-10 L over the run. RK4 integrates
# s'' = a(t) (imposed exactly at every stage) with a quadrature error ~ h^5 a'''' per step, and
# rounding adds ~1e-16 s per step: measured ~1e-14 L on every preset.
TRACK_TOL = 1e-10
# qacc_s is set to a by solving one affine equation in f_P; the result carries the rounding of
# the solve, ~1e-16 of the largest term in qacc_s (|a| <= 0.2 here): 1e-13 absolute is 500x that.
ACC_TOL = 1e-13
# Newton on qacc = 0 stops at machine precision: residual ~ eps * (k x / m) ~ 1e-16 * 1e-6.
# 1e-17 is far below any physical acceleration of the problem (g = 1e-6, a ~ 1e-4).
EQUILIBRIUM_RESIDUAL_TOL = 1e-17
# Identities of the equilibrium that hold exactly in the model's coordinates (the h3 and h5
# equations are the total vertical and horizontal force balance): rounding only.
IDENTITY_TOL = 1e-12
# Cross-checks of the callback's shortcuts against mj_applyFT: same numbers up to rounding.
ROUNDING_TOL = 1e-12
# Observed RK4 order from halving steps (docs/convergence-mujoco.md measures 3.99-4.01 on the
# presets): +-0.3 allows the pre-asymptotic drift of the coarsest pair.
ORDER_TOL = 0.3
# Energy balance: beyond Simpson's bound, the rounding of energies and powers (~1e-16 of the
# energy scale per value) summed over the ~1000 points of a run: 1e-14 of that scale.
BALANCE_ROUNDING = 1e-14


def short(profile: str = "cycloidal", duration: float = 4.0, **extra) -> Scenario:
    """The paper's machine with a fast program (T = duration) and 2 time units after it."""
    motion = {"profile": profile, "duration": duration, **extra.pop("motion", {})}
    if profile == "asymmetric-cycloidal":
        motion.setdefault("peak_fraction", 0.3)
    sim_keys = {"t_end": duration + 2.0, **extra.pop("simulation", {})}
    return preset("cycloidal-v0.01").replace(motion=motion, simulation=sim_keys, **extra)


PAPER = preset("cycloidal-v0.01")


@pytest.fixture(scope="module")
def short_run() -> dict:
    return stepping.simulate(short())


# --------------------------------------------------------------------------------------------
# Every test of this file fails on any MuJoCo warning
# --------------------------------------------------------------------------------------------


def _warning_counts(engine: ScenarioEngine) -> dict[str, int]:
    """MuJoCo's warning counters of the engine's data that are not zero, by warning name."""
    return {
        mujoco.mjtWarning(i).name: int(n) for i, n in enumerate(engine.data.warning.number) if n
    }


@pytest.fixture(scope="module", autouse=True)
def _engines_made() -> Iterator[list[ScenarioEngine]]:
    """Every ScenarioEngine made in this module (the public functions make their own).

    Module-scoped and autouse, so it is set up before ``short_run``.
    """
    made: list[ScenarioEngine] = []
    init = ScenarioEngine.__init__

    def tracking_init(self: ScenarioEngine, *args, **kwargs) -> None:
        init(self, *args, **kwargs)
        made.append(self)

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(ScenarioEngine, "__init__", tracking_init)
        yield made


@pytest.fixture
def allow_mujoco_warnings() -> None:
    """Requested by the tests that provoke MuJoCo warnings on purpose."""


@pytest.fixture(autouse=True)
def no_mujoco_warnings(request, _engines_made: list[ScenarioEngine]) -> Iterator[None]:
    """After each test: every engine it used has all MuJoCo warning counters at zero.

    The run itself raises on a warning at the grid points; this also covers the equilibrium,
    the linearization and the callback checks, which do not step.
    """
    yield
    engines = list(_engines_made)
    _engines_made.clear()
    if "allow_mujoco_warnings" not in request.fixturenames:
        _assert_no_warnings(engines)


def _assert_no_warnings(engines: list[ScenarioEngine]) -> None:
    for engine in engines:
        counts = _warning_counts(engine)
        assert not counts, f"MuJoCo warnings in scenario {engine.scenario.name!r}: {counts}"


def test_warning_check_sees_a_warning(allow_mujoco_warnings) -> None:
    # the check above must be able to fail: from a NaN state the callback's thrust is NaN,
    # which MuJoCo reports as mjWARN_BADCTRL
    eng = ScenarioEngine(short())
    eng.data.qpos[eng.q["h1"]] = math.nan
    with callback.control_callback(eng.callback):
        mujoco.mj_forward(eng.model, eng.data)
    assert "mjWARN_BADCTRL" in _warning_counts(eng)
    with pytest.raises(AssertionError, match="MuJoCo warnings"):
        _assert_no_warnings([eng])


# --------------------------------------------------------------------------------------------
# Static equilibrium
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("s", [0.0, 0.4, 0.8])
@pytest.mark.parametrize("cutting", [(0.0, 0.0), (3e-7, -2e-7)])
def test_static_equilibrium_balances(s: float, cutting: tuple[float, float]) -> None:
    sc = PAPER.replace(cutting={"f_cx": cutting[0], "f_cy": cutting[1]})
    mc = sc.machine
    eq = statics.static_equilibrium(sc, s)
    assert set(EQUILIBRIUM_KEYS) <= set(eq)
    assert eq["residual"] < EQUILIBRIUM_RESIDUAL_TOL, f"qacc residual {eq['residual']:.2e}"
    # supports: f5 + f7 = k2 h3 + k2 (h3 + L theta_B) carry the whole weight plus f_cy
    support = mc.k2 * eq["h3"] + mc.k2 * (eq["h3"] + mc.L * eq["theta_B"])
    load = (mc.m + mc.M) * mc.g + cutting[1]
    assert abs(support - load) < IDENTITY_TOL * abs(load), f"support {support} != load {load}"
    # horizontal: k3 h5 = f_P - f_cx (the thrust's reaction goes to the ground)
    horizontal = mc.k3 * eq["h5"]
    assert abs(horizontal - (eq["f_P"] - cutting[0])) < IDENTITY_TOL * max(abs(load), 1e-30)


def test_equilibrium_closed_form_centred_table() -> None:
    # table centred (P above Q, a = b): N = M g, h1 = M g / (2 k1), h3 = (m + M) g / (2 k2);
    # the couplings left out are O(theta) ~ 1e-22 here, so 1e-9 relative is generous.
    mc = PAPER.machine
    eq = statics.static_equilibrium(PAPER, 0.4)
    for key, want in (
        ("N", mc.M * mc.g),
        ("h1", mc.M * mc.g / (2 * mc.k1)),
        ("h3", (mc.m + mc.M) * mc.g / (2 * mc.k2)),
    ):
        assert abs(eq[key] - want) < 1e-9 * want, f"{key} = {eq[key]!r}, closed form {want!r}"


def test_run_starts_in_equilibrium(short_run: dict) -> None:
    sg, eq = short_run["signals"], short_run["equilibrium_start"]
    for key in ("h1", "h3", "h5", "theta_M", "theta_B", "N"):
        assert sg[key][0] == eq[key], f"{key}(0) = {sg[key][0]} != equilibrium {eq[key]}"
    assert short_run["info"]["equilibrium_residual_start"] < EQUILIBRIUM_RESIDUAL_TOL


def test_held_table_stays_put() -> None:
    fv = stepping.free_vibration(PAPER, 0.8, {}, t_end=5.0)
    # started at a residual of ~1e-21 [1/time^2], the drift over 5 time units is ~1e-20 L;
    # 1e-9 of the deflection itself (~1e-7) leaves a wide margin above rounding.
    for key in ("h1", "h3", "h5", "theta_M", "theta_B"):
        x, x0 = fv["signals"][key], fv["equilibrium"][key]
        scale = max(abs(fv["equilibrium"][k]) for k in ("h1", "h3"))
        drift = float(np.max(np.abs(x - x0)))
        assert drift < 1e-9 * scale, f"{key} drifts by {drift:.2e} while held"


# --------------------------------------------------------------------------------------------
# Closed-form decoupled limits
# --------------------------------------------------------------------------------------------

# A table of negligible mass (M = 1e-8 m, I_M = M l^2 / 12, interfaces scaled to keep its modes
# near 9 rad/time) on the paper's base with I_B = 0.2 (separating pitch from sway). The table
# changes the base's frequencies by ~M/m = 1e-8.
LIGHT_TABLE = PAPER.replace(
    machine={"M": 1e-8, "I_M": 1e-8 * 0.2**2 / 12, "k1": 1e-7, "c1": 4e-10, "I_B": 0.2}
)
LIGHT_TOL = 1e-7  # ~10 x the table's 1e-8 coupling

# A very heavy, stiff base under the paper's table: base motion under the table's forces is
# ~ k1 / (m omega^2) ~ 1e-8 of the table's, so the table's modes shift by ~1e-8.
HEAVY_BASE = PAPER.replace(machine={"m": 1e6, "I_B": 1e5, "k2": 1e6, "k3": 5e6, "g": 1e-6})
HEAVY_TOL = 1e-6  # 100 x that coupling; gravity's geometric stiffness is ~1e-9 relative


def _match(modes: list[dict], omega: float) -> dict:
    return min(modes, key=lambda md: abs(md["frequency"] - omega))


def test_base_modes_with_negligible_table() -> None:
    mc = LIGHT_TABLE.machine
    modes = statics.linear_modes(LIGHT_TABLE, 0.4)  # P above Q: heave and pitch decouple
    expected = {
        "heave": (math.sqrt(2 * mc.k2 / mc.m), mc.c2 / math.sqrt(2 * mc.k2 * mc.m)),
        "sway": (math.sqrt(mc.k3 / mc.m), mc.c3 / (2 * math.sqrt(mc.k3 * mc.m))),
        "pitch": (
            math.sqrt(mc.k2 * mc.L**2 / 2 / mc.I_B),
            mc.c2 * mc.L**2 / 2 / (2 * math.sqrt(mc.k2 * mc.L**2 / 2 * mc.I_B)),
        ),
    }
    for name, (omega, zeta) in expected.items():
        md = _match(modes, omega)
        assert abs(md["frequency"] / omega - 1) < LIGHT_TOL, f"{name}: {md['frequency']} vs {omega}"
        assert abs(md["damping_ratio"] / zeta - 1) < LIGHT_TOL, (
            f"{name}: zeta {md['damping_ratio']}"
        )


def _table_closed_form(mc) -> list[tuple[float, float]]:
    """Table heave/pitch on a rigid base, s held by the nut force (docs/mujoco-model.md).

    Coordinates (h1, phi): K = k1 [[2, l], [l, l^2]], C = (c1/k1) K, and the mass matrix of P
    with s held by a horizontal force at the nut, H_P below P:
    [[M, M a], [M a, M a^2 + I_M + M H H_P]].
    """
    K = mc.k1 * np.array([[2.0, mc.l], [mc.l, mc.l**2]])
    Mm = np.array(
        [[mc.M, mc.M * mc.a], [mc.M * mc.a, mc.M * mc.a**2 + mc.I_M + mc.M * mc.H * mc.H_P]]
    )
    w2 = np.sort(np.linalg.eigvals(np.linalg.solve(Mm, K)).real)
    return [(math.sqrt(x), mc.c1 / mc.k1 * math.sqrt(x) / 2.0) for x in w2]


def test_table_modes_on_heavy_stiff_base() -> None:
    modes = statics.linear_modes(HEAVY_BASE, 0.4)
    for omega, zeta in _table_closed_form(HEAVY_BASE.machine):
        md = _match(modes, omega)
        assert abs(md["frequency"] / omega - 1) < HEAVY_TOL, f"{md['frequency']} vs {omega}"
        assert abs(md["damping_ratio"] / zeta - 1) < HEAVY_TOL, (
            f"zeta {md['damping_ratio']} vs {zeta}"
        )


def test_free_base_heave_matches_closed_form() -> None:
    mc = LIGHT_TABLE.machine
    x0 = 1e-6
    fv = stepping.free_vibration(LIGHT_TABLE, 0.4, {"h3": x0}, t_end=10.0)
    t = fv["t"]
    w = math.sqrt(2 * mc.k2 / mc.m)
    z = mc.c2 / math.sqrt(2 * mc.k2 * mc.m)
    wd = w * math.sqrt(1 - z * z)
    want = x0 * np.exp(-z * w * t) * (np.cos(wd * t) + z / math.sqrt(1 - z * z) * np.sin(wd * t))
    got = fv["signals"]["h3"] - fv["equilibrium"]["h3"]
    err = float(np.max(np.abs(got - want))) / x0
    # frequency error ~1e-8 over w t ~ 14 rad, RK4 phase error (w h)^4 w t / 120 ~ 1e-12: 1e-6
    assert err < 1e-6, f"heave deviates from the closed form by {err:.2e} of the amplitude"


def test_coupled_modes_below_the_bound() -> None:
    bound = PAPER.machine.natural_frequency_bound()
    for s in (0.4, 0.8):
        modes = statics.linear_modes(PAPER, s)
        assert len(modes) == 5, "five underdamped modes expected (small damping ratios)"
        assert [m["frequency"] for m in modes] == sorted(m["frequency"] for m in modes)
        assert modes[-1]["frequency"] <= bound, f"{modes[-1]['frequency']} > bound {bound}"
        for md in modes:
            # zeta = (c/k) omega / 2 for one spring-damper pair (c/k = 0.02 or 0.004): 0.004 ..
            # 0.044 for these modes, as measured; 0.1 is over twice the largest: damped, not near
            # critical
            assert 0.0 < md["damping_ratio"] < 0.1
            assert md["damped_frequency"] <= md["frequency"]


# --------------------------------------------------------------------------------------------
# Energy balance
# --------------------------------------------------------------------------------------------


def _balance(out: dict, omega: float) -> tuple[float, float, float]:
    """(balance error, Simpson error bound, energy scale) of a diagnostics run."""
    dg, t = out["diagnostics"], out["t"]
    n = len(t) - (1 - len(t) % 2)  # odd number of points for Simpson's rule
    t, h = t[:n], float(t[1] - t[0])
    energy = dg["kinetic"][:n] + dg["potential"][:n]
    keys = ("power_damping", "power_friction", "power_thrust", "power_cutting")
    works = {k: simpson(dg[k][:n], x=t) for k in keys}
    error = abs(energy[-1] - energy[0] - sum(works.values()))
    # composite Simpson: |err| <= t_end h^4 max|P''''| / 180, the power oscillating at most at
    # twice the fastest frequency: P'''' <= (2 omega)^4 max|P|.
    p_max = max(float(np.max(np.abs(dg[k][:n]))) for k in keys)
    bound = t[-1] * h**4 * (2 * omega) ** 4 * p_max / 180.0
    scale = max([abs(w) for w in works.values()] + [float(np.ptp(energy))])
    return error, bound, scale


def test_energy_balance_free_vibration() -> None:
    offsets = {"h1": 1e-6, "h3": 1e-6, "theta_B": 1e-6, "h5": 1e-6}
    fv = stepping.free_vibration(
        PAPER, 0.4, offsets, t_end=4.0, output_step=PAPER.timestep(), diagnostics=True
    )
    error, bound, scale = _balance(fv, PAPER.machine.natural_frequency_bound())
    assert error < bound + BALANCE_ROUNDING * scale, (
        f"balance off by {error:.2e} (bound {bound:.2e})"
    )


def test_energy_balance_moving_with_friction_and_cutting() -> None:
    h = PAPER.timestep()
    sc = short(simulation={"output_step": h, "timestep": h}, cutting={"f_cx": 1e-4, "f_cy": 2e-4})
    out = stepping.simulate(sc, diagnostics=True)
    error, bound, scale = _balance(out, PAPER.machine.natural_frequency_bound())
    assert error < bound + BALANCE_ROUNDING * scale, (
        f"balance off by {error:.2e} (bound {bound:.2e})"
    )


# --------------------------------------------------------------------------------------------
# Callback: thrust, friction, cutting, piece timing
# --------------------------------------------------------------------------------------------


def _closed_form(sc: Scenario, t: float) -> tuple[float, float]:
    """(a, sgn V) of the scenario's program at an interior time t, from the profiles' formulas.

    Written from docs/conventions.md ("Motion programs"), not from motion.Piece: cycloidal
    V = sig (v/2)(1 - cos(2 pi t / T)); constant acceleration +-2 v / T switching at T/2;
    asymmetric: a half-cosine rise to v over r T, a half-cosine fall over (1 - r) T.
    """
    mo = sc.motion
    T, r = sc.program().duration, sc.program().peak_fraction
    sig = 1.0 if mo.s_end > mo.s_start else -1.0
    v = 2.0 * abs(mo.s_end - mo.s_start) / T
    if t >= T:
        return 0.0, 0.0
    if mo.profile == "cycloidal":
        w = 2.0 * math.pi / T
        return sig * 0.5 * v * w * math.sin(w * t), sig
    if mo.profile == "constant-acceleration":
        return (sig if t < T / 2 else -sig) * 2.0 * v / T, sig
    t_r = r * T
    if t < t_r:
        return sig * 0.5 * v * math.pi / t_r * math.sin(math.pi * t / t_r), sig
    w = math.pi / (T - t_r)
    return -sig * 0.5 * v * w * math.sin(w * (t - t_r)), sig


@pytest.mark.parametrize(
    "sc",
    [
        short("cycloidal", duration=7.0),
        short("constant-acceleration", duration=3.0, motion={"s_start": 0.7, "s_end": 0.1}),
        short("asymmetric-cycloidal", duration=5.0, motion={"s_start": 0.1, "s_end": 0.5}),
        short(
            "asymmetric-cycloidal",
            duration=5.0,
            motion={"s_start": 0.5, "s_end": 0.2, "peak_fraction": 0.8},
        ),
    ],
    ids=["cycloidal", "const-acc-reverse", "asym-0.3", "asym-0.8-reverse"],
)
def test_each_piece_drives_its_closed_form(sc: Scenario) -> None:
    # set_piece(i) + the callback: s'' is the profile's closed-form a(t) and the friction
    # F = -mu N sgn(V) on s, at interior times of every piece (the hold included)
    eng = ScenarioEngine(sc)
    m, d = eng.model, eng.data
    rng = np.random.default_rng(4)
    d.qpos[:] = rng.normal(scale=1e-3, size=m.nq)
    d.qvel[:] = rng.normal(scale=1e-2, size=m.nv)
    with callback.control_callback(eng.callback):
        for i, piece in enumerate(eng.pieces):
            t1 = piece.t1 if math.isfinite(piece.t1) else piece.t0 + 3.0
            for t in np.linspace(piece.t0, t1, 9)[1:-1]:
                eng.set_piece(i)
                d.time = float(t)
                mujoco.mj_forward(m, d)
                a, sgn = _closed_form(sc, float(t))
                # rounding of the thrust solve and of the two formulas: ACC_TOL (see above)
                assert abs(d.qacc[eng.v["s"]] - a) < ACC_TOL, f"piece {i} at t = {t}"
                N = -d.qfrc_passive[eng.v["h1"]]
                friction = d.qfrc_applied[eng.v["s"]]
                assert abs(friction + eng.mu * N * sgn) <= ROUNDING_TOL * eng.mu * abs(N), i


def _engine_at_random_state(seed: int, cutting: tuple[float, float]) -> ScenarioEngine:
    sc = short("constant-acceleration").replace(cutting={"f_cx": cutting[0], "f_cy": cutting[1]})
    eng = ScenarioEngine(sc)
    rng = np.random.default_rng(seed)
    d = eng.data
    d.qpos[:] = rng.normal(scale=1e-3, size=eng.model.nq)
    d.qpos[eng.q["s"]] = 0.5
    d.qvel[:] = rng.normal(scale=1e-2, size=eng.model.nv)
    d.time = 0.3
    eng.set_piece(0)
    return eng


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_friction_and_cutting_equal_applyFT(seed: int) -> None:
    f_cx, f_cy = 2e-4, -3e-4
    eng = _engine_at_random_state(seed, (f_cx, f_cy))
    m, d = eng.model, eng.data
    with callback.control_callback(eng.callback):
        mujoco.mj_forward(m, d)
    fd = FeedDrive(m, d)
    N = fd.normal_load()
    assert abs(N + d.qfrc_passive[eng.v["h1"]]) <= ROUNDING_TOL * abs(N), "N != -qfrc_passive[h1]"
    # friction: -mu N sgn t_B on the table at D + s t_B, the opposite on the base
    t_b = d.xmat[eng.i_base].reshape(3, 3)[:, 0]
    point = d.xpos[eng.i_base] + fd.table_travel() * t_b
    force = -eng.mu * N * eng.program.direction * t_b
    want = np.zeros(m.nv)
    mujoco.mj_applyFT(m, d, force, np.zeros(3), point, eng.i_table, want)
    mujoco.mj_applyFT(m, d, -force, np.zeros(3), point, eng.i_base, want)
    scale = eng.mu * abs(N)
    assert np.max(np.abs(d.qfrc_applied - want)) <= ROUNDING_TOL * scale
    # cutting: constant world force at the cutting point == xfrc_applied of the table
    cut = np.array([-f_cx, 0.0, -f_cy])
    want = np.zeros(m.nv)
    mujoco.mj_applyFT(m, d, cut, np.zeros(3), d.site_xpos[eng.i_cut], eng.i_table, want)
    got = np.zeros(m.nv)
    mujoco.mj_applyFT(
        m,
        d,
        d.xfrc_applied[eng.i_table, :3],
        d.xfrc_applied[eng.i_table, 3:],
        d.xipos[eng.i_table],
        eng.i_table,
        got,
    )
    assert np.max(np.abs(got - want)) <= ROUNDING_TOL * max(abs(f_cx), abs(f_cy))


@pytest.mark.parametrize("seed", [0, 1])
def test_thrust_imposes_program_acceleration(seed: int) -> None:
    eng = _engine_at_random_state(seed, (1e-4, 1e-4))
    m, d = eng.model, eng.data
    with callback.control_callback(eng.callback):
        mujoco.mj_forward(m, d)
    a = eng.program.evaluate(d.time, piece=0)[2]
    assert abs(d.qacc[eng.v["s"]] - a) < ACC_TOL
    # the same f_P from the direct mj_solveM formula (docs/mujoco-model.md): M x = rhs,
    # M y = moment, f_P = (a - x_s) / y_s,
    # rhs = qfrc_passive - qfrc_bias + qfrc_applied (+ the table's xfrc_applied: cutting)
    rhs = (d.qfrc_passive - d.qfrc_bias + d.qfrc_applied).reshape(1, m.nv)
    xfrc = d.xfrc_applied[eng.i_table]
    mujoco.mj_applyFT(m, d, xfrc[:3], xfrc[3:], d.xipos[eng.i_table], eng.i_table, rhs[0])
    moment = np.zeros((1, m.nv))
    mujoco.mju_sparse2dense(
        moment, d.actuator_moment, d.moment_rownnz, d.moment_rowadr, d.moment_colind
    )
    x, y = np.zeros((1, m.nv)), np.zeros((1, m.nv))
    mujoco.mj_solveM(m, d, x, rhs)
    mujoco.mj_solveM(m, d, y, moment)
    f_p = (a - x[0, eng.v["s"]]) / y[0, eng.v["s"]]
    assert abs(d.actuator_force[eng.i_thrust] - f_p) <= ROUNDING_TOL * abs(f_p)


def test_tracking_and_acceleration(short_run: dict) -> None:
    info = short_run["info"]
    err = info["tracking_error"]
    assert err < TRACK_TOL, f"tracking error {err:.2e} L exceeds {TRACK_TOL:.0e} L"
    assert info["acceleration_error"] < ACC_TOL, f"a error {info['acceleration_error']:.2e}"


@pytest.mark.parametrize(
    ("sc", "splits"),
    [
        (short("constant-acceleration", duration=4.0013), 2),  # T/2 and T inside steps
        (short("asymmetric-cycloidal", duration=3.3331), 2),
        (short(motion={"s_start": 0.7, "s_end": 0.1}, duration=3.0), 0),  # reverse, on grid
    ],
    ids=["const-acc-split", "asym-split", "reverse"],
)
def test_tracking_with_breakpoints_and_reverse(sc: Scenario, splits: int) -> None:
    out = stepping.simulate(sc)
    info = out["info"]
    assert info["tracking_error"] < TRACK_TOL, f"tracking error {info['tracking_error']:.2e} L"
    assert info["acceleration_error"] < ACC_TOL, f"a error {info['acceleration_error']:.2e}"
    assert info["split_steps"] == splits, "each breakpoint inside a step splits that step"


def test_two_breakpoints_inside_one_step() -> None:
    # T = 0.003 < h = 0.005: both acceleration jumps (T/2, T) fall inside the first step
    sc = short(
        "constant-acceleration",
        duration=0.003,
        motion={"s_end": 0.4001},
        simulation={"t_end": 1.0, "output_step": 0.005, "timestep": 0.005},
    )
    info = stepping.simulate(sc)["info"]
    assert info["split_steps"] == 2 and info["steps"] == sc.n_output() - 1 + 2
    assert info["tracking_error"] < TRACK_TOL, f"tracking error {info['tracking_error']:.2e} L"


def test_breakpoint_on_grid_is_right_continuous() -> None:
    out = stepping.simulate(short("constant-acceleration", duration=4.0))
    t, a = out["t"], out["signals"]["a"]
    k = int(np.argmin(np.abs(t - 2.0)))  # T/2 on the grid: the deceleration starts there
    acc = 2 * (2 * 0.4 / 4.0) / 4.0  # 2 v_max / T with v_max = 2 D / T, D = 0.4, T = 4
    # the recorded a is the imposed one to ACC_TOL = 1e-13 absolute, 1e-12 of acc = 0.1
    assert a[k] == pytest.approx(-acc, rel=1e-12) and a[k - 1] == pytest.approx(acc, rel=1e-12)
    assert out["info"]["split_steps"] == 0


@pytest.mark.parametrize("duration", [4.0013, 4.0], ids=["split-steps", "on-grid"])
def test_convergence_order_four_across_breakpoints(duration: float) -> None:
    # acceleration jumps at T/2 and T: fourth order only if every step sees one smooth piece
    # (steps split at the jumps, or ending on them with the step's own piece at the last stage)
    sc = short("constant-acceleration", duration=duration, simulation={"t_end": 5.0})
    study = convergence_study(sc, substeps=(1, 2, 4, 8), signals=("h1", "theta_M", "f_P"))
    for n, orders in study["order"].items():
        for key, p in orders.items():
            assert abs(p - 4.0) < ORDER_TOL, f"observed order {p:.2f} for {key} at {n} substeps"


# --------------------------------------------------------------------------------------------
# Contract, determinism, pickling, warnings, global state
# --------------------------------------------------------------------------------------------


def test_contract(short_run: dict) -> None:
    sc = short()
    assert np.array_equal(short_run["t"], sc.times())
    assert set(short_run["signals"]) == set(SIGNALS)
    for key, x in short_run["signals"].items():
        assert x.shape == short_run["t"].shape and np.all(np.isfinite(x)), key
    for key in ("equilibrium_start", "equilibrium_end"):
        assert set(short_run[key]) == set(EQUILIBRIUM_KEYS)
    info = short_run["info"]
    for key in ("timestep", "substeps", "steps", "integrator", "mujoco_version"):
        assert key in info
    assert info["mujoco_version"] == mujoco.__version__
    json.dumps(info)


def test_deterministic_and_picklable(short_run: dict) -> None:
    again = stepping.simulate(short())
    for key in SIGNALS:
        assert np.array_equal(again["signals"][key], short_run["signals"][key]), key
    assert again["info"] == short_run["info"]
    copy = pickle.loads(pickle.dumps(short_run))
    for key in SIGNALS:
        assert np.array_equal(copy["signals"][key], short_run["signals"][key]), key
    assert pickle.loads(pickle.dumps(statics.linear_modes(PAPER, 0.4))) == statics.linear_modes(
        PAPER, 0.4
    )


def test_divergence_raises_one_line_error(allow_mujoco_warnings) -> None:
    # RK4 is unstable for omega h > 2.8: h = 0.2 with omega ~ 22 diverges within a few steps
    sc = short(simulation={"output_step": 0.2, "timestep": 0.2, "t_end": 200.0})
    with pytest.raises(stepping.SimulationError) as exc:
        stepping.simulate(sc)
    msg = str(exc.value)
    assert "\n" not in msg and "diverged at t =" in msg and sc.name in msg


def test_run_from_equilibrium_steps_and_records() -> None:
    # run() alone, 3 substeps: the recorded s is the program's at every grid point and the
    # step count is the grid's (no breakpoint inside the 1 time unit run: T = 4)
    eng = ScenarioEngine(short())
    times = np.arange(200) * 0.005
    with callback.control_callback(eng.callback):
        statics.equilibrium(eng, 0.4)
        eng.set_piece(0)
        events = stepping.program_events(eng.program, times, 3)
        rec, _, n_steps, n_split = stepping.run(eng, times, 3, events)
    assert events == [] and (n_steps, n_split) == (3 * (len(times) - 1), 0)
    s_prog = eng.program.evaluate(times)[0]
    err = float(np.max(np.abs(rec[:, eng.q["s"]] - s_prog)))
    assert err < TRACK_TOL * eng.machine.L, f"tracking error {err:.2e}"


def test_callback_is_scoped_and_restored() -> None:
    calls = []

    def sentinel(m, d):
        calls.append(1)

    previous = mujoco.get_mjcb_control()
    mujoco.set_mjcb_control(sentinel)
    try:
        statics.static_equilibrium(PAPER, 0.4)
        assert mujoco.get_mjcb_control() is sentinel, "previous callback not restored"
        assert not calls, "the previous callback ran during the computation"
    finally:
        mujoco.set_mjcb_control(previous)
    got = []

    def try_lock() -> None:  # from another thread: the lock must be free (and is released)
        ok = callback.CALLBACK_LOCK.acquire(timeout=5.0)
        got.append(ok)
        if ok:
            callback.CALLBACK_LOCK.release()

    worker = threading.Thread(target=try_lock)
    worker.start()
    worker.join()
    assert got == [True], "the run lock was left held"
