"""The native MuJoCo path against its Python definition: bit for bit, and the path selection.

The native path (``feeddrive_mj/engines/mujoco/_native.c``) is a transcription of the Python
callback and stepping loop with the same operations in the same order, compiled without
floating-point contraction: every comparison here is exact (``np.array_equal``, ``==`` on
floats), no tolerance. The tests fail, rather than skip, when the extension is not built, so a
broken build cannot pass unnoticed; set ``FEEDDRIVE_MUJOCO_PATH=python`` to run the suite on
the Python path alone (then they skip).
"""

from __future__ import annotations

import math
import os
import signal
import subprocess
import sys
import time
from dataclasses import dataclass

import mujoco
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from feeddrive_mj import engines
from feeddrive_mj.contract import SIGNALS
from feeddrive_mj.engines.mujoco import callback, native, statics, stepping
from feeddrive_mj.engines.mujoco.engine import ScenarioEngine
from feeddrive_mj.inputs.presets import PRESETS, SERVO_PRESETS
from feeddrive_mj.inputs.scenario import Scenario
from feeddrive_mj.motion import AccelerationSeries, MotionProgram
from feeddrive_mj.runs.scenarios import preset

if os.environ.get(native.ENV) == "python":
    pytest.skip(f"{native.ENV}=python: the native path is not under test", allow_module_level=True)

PAPER = preset("cycloidal-v0.01")


def short(profile: str = "cycloidal", duration: float = 4.0, **extra) -> Scenario:
    """The paper's machine with a fast program (T = duration) and 2 time units after it."""
    motion = {"profile": profile, "duration": duration, **extra.pop("motion", {})}
    if profile == "asymmetric-cycloidal":
        motion.setdefault("peak_fraction", 0.3)
    sim_keys = {"t_end": duration + 2.0, **extra.pop("simulation", {})}
    return PAPER.replace(motion=motion, simulation=sim_keys, **extra)


def test_native_path_is_built_and_loads() -> None:
    assert native.available(), f"native MuJoCo path: {native.unavailable_reason()}"
    assert native.resolve("auto") == "native"
    assert ScenarioEngine(short()).path == "native"  # the default of this test environment


def _assert_identical(a: dict, b: dict) -> None:
    assert np.array_equal(a["t"], b["t"])
    for key in SIGNALS:
        assert np.array_equal(a["signals"][key], b["signals"][key], equal_nan=False), key
    for key in ("equilibrium_start", "equilibrium_end"):
        assert a[key] == b[key], key
    info_a = {k: v for k, v in a["info"].items() if k != "mujoco_path"}
    info_b = {k: v for k, v in b["info"].items() if k != "mujoco_path"}
    assert info_a == info_b


@pytest.mark.slow
@pytest.mark.parametrize("name", [n for n in PRESETS if n not in SERVO_PRESETS])
def test_every_preset_bit_identical(name: str) -> None:
    # the whole move and 5 time units after it (the hold and the free vibration run on both
    # paths; the rest of the preset's window adds nothing to check); a shaper given by mode is
    # resolved when it loads: both paths run one program
    sc = preset(name)
    sc = sc.replace(simulation={"t_end": min(sc.simulation.t_end, sc.program().duration + 5.0)})
    py = stepping.simulate(sc, path="python")
    nat = stepping.simulate(sc, path="native")
    assert (py["info"]["mujoco_path"], nat["info"]["mujoco_path"]) == ("python", "native")
    _assert_identical(py, nat)


@pytest.mark.parametrize(
    ("sc", "splits"),
    [
        (short(cutting={"f_cx": 1e-4, "f_cy": 2e-4}), 0),
        (short("constant-acceleration", duration=4.0013), 2),  # T/2 and T inside steps
        (short("asymmetric-cycloidal", duration=3.3331), 2),
        (
            short(
                "constant-acceleration",
                duration=0.003,
                motion={"s_end": 0.4001},
                simulation={"t_end": 1.0, "output_step": 0.005, "timestep": 0.005},
            ),
            2,  # both breakpoints inside the first step
        ),
        (short(motion={"s_start": 0.7, "s_end": 0.1}, duration=3.0), 0),  # reverse travel
        (
            short(
                "asymmetric-cycloidal",
                duration=5.0013,
                motion={"s_start": 0.5, "s_end": 0.2, "peak_fraction": 0.8},
                cutting={"f_cx": -3e-4, "f_cy": 1e-4},
            ),
            2,  # reverse, split, cutting
        ),
    ],
    ids=["cutting", "const-acc-split", "asym-split", "two-splits-one-step", "reverse", "mixed"],
)
def test_cases_bit_identical(sc: Scenario, splits: int) -> None:
    py = stepping.simulate(sc, path="python")
    nat = stepping.simulate(sc, path="native")
    assert nat["info"]["split_steps"] == splits  # the case exercises what it says
    _assert_identical(py, nat)


def test_diagnostics_and_free_vibration_bit_identical(monkeypatch) -> None:
    # diagnostics step in Python with the compiled callback: same numbers as all-Python
    sc = short(simulation={"output_step": PAPER.timestep(), "timestep": PAPER.timestep()})
    out = {p: stepping.simulate(sc, diagnostics=True, path=p) for p in ("python", "native")}
    _assert_identical(out["python"], out["native"])
    for key, x in out["python"]["diagnostics"].items():
        assert np.array_equal(x, out["native"]["diagnostics"][key]), key
    free = {}
    for p in ("python", "native"):
        monkeypatch.setenv(native.ENV, p)
        free[p] = stepping.free_vibration(PAPER, 0.4, {"h1": 1e-6, "theta_B": 1e-6}, t_end=3.0)
    for key in SIGNALS:
        assert np.array_equal(free["python"]["signals"][key], free["native"]["signals"][key])


def test_statics_bit_identical() -> None:
    sc = short(cutting={"f_cx": 1e-4, "f_cy": 2e-4})
    eq = {}
    for p in ("python", "native"):
        eng = ScenarioEngine(sc, path=p)
        with callback.control_callback(eng.callback):
            statics.equilibrium(eng, 0.55)
            eq[p] = eng.data.qpos.copy()
    # (the linearization, engines/mujoco/linear.py, never runs the control callback)
    assert np.array_equal(eq["python"], eq["native"])


# --------------------------------------------------------------------------------------------
# Acceleration series: the compiled evaluation is AccelerationSeries.at
# --------------------------------------------------------------------------------------------

_finite = st.floats(min_value=-1e3, max_value=1e3, allow_nan=False, allow_subnormal=True)


@settings(max_examples=300, deadline=None)
@given(
    t0=st.floats(min_value=-10.0, max_value=100.0),
    t=st.floats(min_value=-10.0, max_value=200.0),
    poly=st.lists(_finite, max_size=6).map(tuple),
    waves=st.lists(st.tuples(_finite, _finite, _finite), max_size=5).map(tuple),
)
def test_series_evaluation_bit_identical(t0, t, poly, waves) -> None:
    series = AccelerationSeries(t0, poly, waves)
    want, got = series.at(t), native.series_at(series, t)
    assert want.hex() == got.hex(), (want, got)


@dataclass(frozen=True)
class _SeriesPiece:
    """A program piece given only by its acceleration series (a richer family's piece)."""

    t0: float
    t1: float
    series: AccelerationSeries

    def acceleration_series(self) -> AccelerationSeries:
        return self.series

    def at(self, t: float) -> tuple[float, float, float]:
        return 0.0, 0.0, self.series.at(t)

    def evaluate(self, t: np.ndarray) -> tuple:
        a = np.array([self.series.at(float(x)) for x in np.atleast_1d(t)])
        return np.zeros_like(a), np.zeros_like(a), a


def test_multi_wave_polynomial_pieces_drive_identically(monkeypatch) -> None:
    # pieces with several waves and polynomial terms, breakpoints inside steps: the whole
    # stepping loop (events, splits, callback, record) on both paths, compared exactly
    pieces = (
        _SeriesPiece(
            0.0, 0.7013, AccelerationSeries(0.0, (1e-3, 2e-4, -3e-5), ((1e-3, 3.0, 0.1),))
        ),
        _SeriesPiece(
            0.7013,
            1.5007,
            AccelerationSeries(
                0.7013, (-2e-4, 0.0, 1e-5, -1e-6), ((5e-4, 7.0, -0.3), (-2e-4, 19.0, 1.2))
            ),
        ),
        _SeriesPiece(1.5007, math.inf, AccelerationSeries(1.5007, (0.0,))),
    )
    program = MotionProgram("synthetic", 0.4, 0.5, pieces, (1.0, -1.0, 0.0), 0.01)
    monkeypatch.setattr(Scenario, "program", lambda self: program)
    sc = short(duration=1.5, simulation={"t_end": 2.5})
    times, substeps = sc.times(), sc.substeps()
    recs = {}
    for p in ("python", "native"):
        eng = ScenarioEngine(sc, path=p)
        with callback.control_callback(eng.callback):
            statics.equilibrium(eng, 0.4)
            eng.set_piece(0)
            events = stepping.program_events(program, times, substeps)
            recs[p], _, n_steps, n_split = stepping.run(eng, times, substeps, events)
        assert n_split == 2, "both breakpoints split a step"
    assert np.array_equal(recs["python"], recs["native"])


# --------------------------------------------------------------------------------------------
# The scoped callback on the native path
# --------------------------------------------------------------------------------------------


def test_native_callback_scoped_restored_and_required() -> None:
    calls = []

    def sentinel(m, d) -> None:
        calls.append(1)

    eng = ScenarioEngine(short(), path="native")
    times = eng.scenario.times()[:50]
    rec = np.empty((len(times), eng.model.nq + eng.model.nv + 3))
    with pytest.raises(RuntimeError, match="not installed"):  # never steps without its callback
        eng.native.run(times, 3, [], rec)
    previous = mujoco.get_mjcb_control()
    mujoco.set_mjcb_control(sentinel)
    try:
        with callback.control_callback(eng.callback):
            assert mujoco.get_mjcb_control() is eng.native.function
            statics.equilibrium(eng, 0.4)
            # MuJoCo work on other data while installed: the callback returns at once
            other = mujoco.MjData(eng.model)
            other.ctrl[:] = 7.0
            mujoco.mj_forward(eng.model, other)
            assert other.ctrl[0] == 7.0 and not calls
            inner = ScenarioEngine(short(), path="native")
            with callback.control_callback(inner.callback):  # nested: the inner one serves
                statics.equilibrium(inner, 0.5)
                assert inner.data.ctrl[0] != 0.0  # its thrust holds the table against gravity
            eng.native.run(times, 3, [], rec)  # the outer one serves again
        assert mujoco.get_mjcb_control() is sentinel and not calls
    finally:
        mujoco.set_mjcb_control(previous)
    with pytest.raises(RuntimeError, match="not installed"):
        eng.native.run(times, 3, [], rec)


def test_native_divergence_is_the_same_one_line_error() -> None:
    # RK4 is unstable for omega h > 2.8: h = 0.2 with omega ~ 22 diverges within a few steps
    sc = short(simulation={"output_step": 0.2, "timestep": 0.2, "t_end": 200.0})
    msgs = []
    for p in ("python", "native"):
        with pytest.raises(stepping.SimulationError) as exc:
            stepping.simulate(sc, path=p)
        msgs.append(str(exc.value))
    assert msgs[0] == msgs[1] and "\n" not in msgs[1] and "diverged at t =" in msgs[1]


# --------------------------------------------------------------------------------------------
# Choosing the path; the fallback says so once
# --------------------------------------------------------------------------------------------


def test_path_choice_and_bad_values(monkeypatch) -> None:

    assert (engines.MUJOCO_PATH_ENV, engines.MUJOCO_PATHS) == (native.ENV, native.CHOICES)
    monkeypatch.setenv(native.ENV, "python")
    assert ScenarioEngine(short()).path == "python"
    assert ScenarioEngine(short()).native is None
    monkeypatch.setenv(native.ENV, "fast")
    with pytest.raises(native.MujocoPathError, match=f"^{native.ENV}: must be one of"):
        native.resolve()
    with pytest.raises(native.MujocoPathError, match="^mujoco path: must be one of"):
        native.resolve("fast")


def test_binding_refuses_a_library_not_loaded(monkeypatch, tmp_path, caplog) -> None:
    from feeddrive_mj.engines.mujoco import _native

    assert mujoco.mj_version() == _native.HEADER_VERSION  # built against this very version
    bogus = tmp_path / "libmujoco.so.0"
    bogus.write_bytes(b"")
    with pytest.raises(RuntimeError, match="is not the libmujoco loaded"):
        _native.bind(str(bogus))
    monkeypatch.setattr(native, "library_path", lambda: bogus)
    monkeypatch.delenv("FEEDDRIVE_MUJOCO_PATH_NOTED", raising=False)
    native._load.cache_clear()
    try:
        assert not native.available() and "is not the libmujoco" in native.unavailable_reason()
        with caplog.at_level("WARNING", logger=native.__name__):
            assert native.resolve("auto") == "python" and native.resolve("auto") == "python"
        notes = [r for r in caplog.records if "native MuJoCo path not available" in r.message]
        assert len(notes) == 1, caplog.records
        with pytest.raises(native.NativeUnavailableError):
            native.resolve("native")
    finally:
        monkeypatch.undo()
        os.environ.pop("FEEDDRIVE_MUJOCO_PATH_NOTED", None)  # set by the note, not monkeypatch
        native._load.cache_clear()
    assert native.available()


def test_controller_checks_the_layout_against_the_bindings() -> None:
    from feeddrive_mj.engines.mujoco import _native

    eng = ScenarioEngine(short(), path="native")
    m, d = eng.model, eng.data
    views = [d.qpos.ctypes.data, d.qacc_smooth.ctypes.data, d.ctrl.ctypes.data]
    views += [m.nq, m.nv, m.nu, m.nbody, m.nsite]
    indices = (eng.v["s"], eng.v["phi"], eng.v["h1"], eng.q["h1"], 0, eng.i_cut, eng.i_table)
    args = (m, d, indices, 0.0, 0.0, False, [(0.0, (0.0,), ())], [0.0])
    _native.Controller(*args, views)  # what the bindings see is what the headers say
    for k in range(len(views)):  # any field elsewhere than the headers say: refused
        wrong = list(views)
        wrong[k] += 8
        with pytest.raises(RuntimeError, match="layout of the headers differs"):
            _native.Controller(*args, wrong)
    with pytest.raises(ValueError, match="site index"):
        _native.Controller(m, d, (*indices[:5], m.nsite, indices[6]), *args[3:], views)


_WITHOUT_EXTENSION = """
import sys
sys.modules["feeddrive_mj.engines.mujoco._native"] = None  # as if it were not built
from feeddrive_mj import preset, run_many
from feeddrive_mj.engines.mujoco import stepping
sc = preset("cycloidal-v0.01").replace(
    motion={"profile": "cycloidal", "duration": 1.0}, simulation={"t_end": 2.0}
)
# two forked worker processes and this one: the note is printed once in all
results = run_many([sc, sc, sc], ["mujoco"], workers=2)
paths = [r.responses["mujoco"].info["mujoco_path"] for r in results]
paths.append(stepping.simulate(sc)["info"]["mujoco_path"])
print(",".join(paths))
try:
    stepping.simulate(sc, path="native")
except Exception as exc:
    print(type(exc).__name__, exc)
"""


def test_without_the_extension_runs_python_and_says_so_once() -> None:
    env = {k: v for k, v in os.environ.items() if not k.startswith("FEEDDRIVE_MUJOCO_PATH")}
    proc = subprocess.run(
        [sys.executable, "-c", _WITHOUT_EXTENSION],
        capture_output=True,
        text=True,
        timeout=120,
        env=env,
    )
    assert proc.returncode == 0, proc.stderr
    out = proc.stdout.splitlines()
    assert out[0] == "python,python,python,python"
    assert out[1].startswith("NativeUnavailableError mujoco path native: not available")
    notes = [line for line in proc.stderr.splitlines() if line.strip()]
    assert len(notes) == 1 and "native MuJoCo path not available" in notes[0], proc.stderr


def test_cli_mujoco_path_is_recorded(tmp_path) -> None:
    import json

    from feeddrive_mj.cli import main

    # the move and 5 time units after it: the path taken is the point, not the run's length
    path = tmp_path / "short.toml"
    path.write_text(preset("cycloidal-v0.04").replace(simulation={"t_end": 25.0}).to_toml())
    for p in ("python", "native"):
        old = os.environ.get(native.ENV)
        try:
            rc = main(
                [
                    "run",
                    str(path),
                    "--engines",
                    "mujoco",
                    "--mujoco-path",
                    p,
                    "--no-plot",
                    "--out",
                    str(tmp_path / p),
                ]
            )
        finally:
            if old is None:
                os.environ.pop(native.ENV, None)
            else:
                os.environ[native.ENV] = old
        assert rc == 0
        summary = json.loads((tmp_path / p / "summary.json").read_text())
        assert summary["engines"]["mujoco"]["info"]["mujoco_path"] == p
    assert (tmp_path / "python" / "mujoco.csv").read_bytes() == (
        tmp_path / "native" / "mujoco.csv"
    ).read_bytes()


_LONG_RUN = """
import sys
from feeddrive_mj.engines.mujoco import stepping
from feeddrive_mj.inputs.presets import preset
# 6e7 RK4 steps: minutes of native stepping, unless Ctrl-C stops it
sc = preset("cycloidal-v0.01").replace(simulation={"t_end": 1e5, "output_step": 1.0})
print("stepping", flush=True)
try:
    stepping.simulate(sc, path="native")
except KeyboardInterrupt:
    print("KeyboardInterrupt", flush=True)
"""


@pytest.mark.slow
def test_native_loop_stops_on_ctrl_c() -> None:
    # the compiled loop runs without the GIL and looks at pending signals every few thousand
    # steps: SIGINT raises KeyboardInterrupt in the run, not minutes later at its end
    proc = subprocess.Popen(
        [sys.executable, "-c", _LONG_RUN], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    try:
        assert proc.stdout.readline().strip() == "stepping"
        time.sleep(1.0)  # into the loop (the equilibria take milliseconds)
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=60)
    finally:
        proc.kill()
    assert out.strip() == "KeyboardInterrupt", err
