"""One generic test per registered engine (as menagerie's model_test.py): the contract, the
statics, the modes, and bit-identical reruns. A new engine gets these checks by registering;
an engine of an optional extra (Pinocchio) when the extra is installed (``engines.installed``,
which CI makes every engine)."""

from __future__ import annotations

import feeddrive_reference
import numpy as np
import pytest

from feeddrive_mj import engines
from feeddrive_mj.contract import EQUILIBRIUM_KEYS, SIGNALS
from feeddrive_mj.inputs import preset

#: A short run of the fastest paper program: 20 time units of motion, 10 after the stop.
SHORT = preset("cycloidal-v0.04").replace(simulation={"t_end": 30.0})


@pytest.fixture(scope="module", params=engines.installed())
def engine_run(request):
    engine = engines.get(request.param)
    return engine, engine.simulate(SHORT)


def test_registry_names_match_the_reference_variants() -> None:
    assert engines.REFERENCE_VARIANTS == tuple(feeddrive_reference.VARIANTS)
    assert set(engines.REGISTRY) == {"mujoco", "pinocchio"} | {
        f"reference:{v}" for v in feeddrive_reference.VARIANTS
    }


def test_output_follows_the_contract(engine_run) -> None:
    engine, out = engine_run
    assert set(out) == {"t", "signals", "equilibrium_start", "equilibrium_end", "info"}
    np.testing.assert_array_equal(out["t"], SHORT.times())
    assert set(out["signals"]) == set(SIGNALS)
    for name, x in out["signals"].items():
        assert x.shape == out["t"].shape and np.all(np.isfinite(x)), name
    for key in ("equilibrium_start", "equilibrium_end"):
        assert set(out[key]) == set(EQUILIBRIUM_KEYS), key
    # the run starts in the engine's own static equilibrium at s_start (the state is continuous)
    for name in ("h1", "h3", "h5", "theta_M", "theta_B"):
        assert out["signals"][name][0] == pytest.approx(out["equilibrium_start"][name], abs=0)


def test_statics_and_modes(engine_run) -> None:
    engine, out = engine_run
    eq = engine.static_equilibrium(SHORT, SHORT.motion.s_end)
    for k in EQUILIBRIUM_KEYS:
        assert eq[k] == out["equilibrium_end"][k], k
    modes = engine.linear_modes(SHORT, SHORT.motion.s_end)
    freqs = [m["frequency"] for m in modes]
    # five underdamped modes (h5, h3, theta_B, h1, theta_M) on the paper machine, sorted
    assert len(modes) == 5 and freqs == sorted(freqs)
    assert all(0.0 < m["damping_ratio"] < 1.0 for m in modes)


def test_linear_systems(engine_run) -> None:
    """The engine's own linear system at a position: shapes, its equilibrium, its modes."""
    from feeddrive_mj.analysis.modes import position_map, static_compliance
    from feeddrive_mj.linearization import modes_from_state_matrix

    engine, out = engine_run
    (system,) = engine.linear_systems(SHORT, [SHORT.motion.s_end])
    n = len(system["coordinates"])
    assert system["s"] == SHORT.motion.s_end and n == 5
    assert position_map(system["coordinates"]).shape == (5, 5)  # forms every mode coordinate
    assert system["A"].shape == (2 * n, 2 * n) and system["B"].shape == (2 * n, 1)
    assert system["C"].shape == (1, 2 * n)
    for k in EQUILIBRIUM_KEYS:  # the same static equilibrium as the run's end, to rounding
        scale = max(abs(out["equilibrium_end"][j]) for j in ("h1", "h3", "f_P", "N"))
        assert abs(system["equilibrium"][k] - out["equilibrium_end"][k]) <= 1e-12 * scale, k
    got = [m["frequency"] for m in modes_from_state_matrix(system["A"])]
    want = [m["frequency"] for m in engine.linear_modes(SHORT, SHORT.motion.s_end)]
    np.testing.assert_allclose(got, want, rtol=1e-12)
    assert static_compliance(system) > 0.0  # a downward push moves the cutting point down


def test_reruns_are_bit_identical(engine_run) -> None:
    engine, out = engine_run
    again = engine.simulate(SHORT)
    for name in SIGNALS:
        np.testing.assert_array_equal(again["signals"][name], out["signals"][name], err_msg=name)


def test_unknown_engine_is_a_one_line_error() -> None:
    with pytest.raises(ValueError, match="engines: 'bullet' is not one of mujoco"):
        engines.get("bullet")
