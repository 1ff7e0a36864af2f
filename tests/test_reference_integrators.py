"""The reference's two integrators: CyRK's compiled DOP853 (the default) against SciPy's.

Both are the same method with the same tolerances, error norm and step control on the same
segments, and sample the output grid with the same dense output (reference/cyrk.py); only the
order of the tableau's floating-point sums differs. So the two paths take the same steps and
agree to rounding accumulated over a run, far below the reference's own error (<= 1e-9 on the
positions, docs/convergence-reference.md): the acceptance threshold is NRMSE <= 1e-10 on every
signal of every paper run, 10x above the largest measured (1.1e-11) and 10 000x below what
separates MuJoCo from the reference (1e-6).
"""

from __future__ import annotations

import os

import feeddrive_reference as reference
import numpy as np
import pytest
from feeddrive_reference import cyrk
from feeddrive_reference.integration import ReferenceModel, program_segments

from feeddrive_mj import engines
from feeddrive_mj.analysis.metrics import nrmse
from feeddrive_mj.checks import ScenarioError
from feeddrive_mj.contract import SERVO_SIGNALS, SIGNALS
from feeddrive_mj.inputs.presets import PAPER_PRESETS, SERVO_PRESETS
from feeddrive_mj.inputs.scenario import scenario_from_dict
from feeddrive_mj.inputs.sections import REFERENCE_INTEGRATOR_ENV
from feeddrive_mj.runs.executor import map_ordered
from feeddrive_mj.runs.scenarios import preset

#: Acceptance threshold between the two integrators, every signal (module docstring).
PATHS_NRMSE = 1e-10

#: Threshold for the programs beyond the paper: on some (the polynomial-7, the shaped cycloids),
#: rounding flips one accept/reject decision of an error norm within rounding of 1, the two step
#: sequences part there, and the paths differ by the difference of two runs' truncation errors,
#: bounded by the reference's own error at its tolerance (<= 2e-7 on N, <= 1e-9 on the
#: positions, docs/convergence-reference.md); measured at most 3.5e-9 (h5_dot of the ZVD+EI
#: cycloid), 1.1e-10 on N of the polynomial-7.
PROGRAMS_NRMSE = 1e-8

#: Threshold between the two integrators on the servo presets' full runs. Their step sequences
#: part (servo-v0.01: 821 827 and 821 371 calls; si-servo-axis: 249 982 and 249 988), so the
#: paths differ by the difference of two runs' truncation errors, not by rounding: against a
#: run at rtol 3e-14, each path is within 2.1e-8 (servo-v0.01, h1_dot) and 1.2e-7
#: (si-servo-axis, N), and between them 2.7e-8 and 1.2e-7 were measured. 3e-7 bounds the sum
#: of the two paths' own errors (2.4e-7) and stays below the MuJoCo threshold of 1e-6.
SERVO_NRMSE = 3e-7


def worst(a: dict, b: dict, names: tuple[str, ...] = tuple(SIGNALS)) -> tuple[float, str]:
    """The largest NRMSE of ``a`` against ``b`` over the signals that move, and its signal."""
    out = [(nrmse(a["signals"][k], b["signals"][k]), k) for k in names]
    return max((e, k) for e, k in out if e is not None)


def test_the_default_is_cyrk_and_the_record_says_which_ran() -> None:
    sc = preset("cycloidal-v0.04").replace(simulation={"t_end": 25.0})
    assert cyrk.available(), "CyRK is a dependency: it must import"
    assert reference.DEFAULT_INTEGRATOR == "cyrk"
    assert tuple(reference.INTEGRATORS) == engines.REFERENCE_INTEGRATORS
    a = reference.simulate(sc)
    b = reference.simulate(sc, integrator="scipy")
    assert (a["info"]["integrator"], a["info"]["rhs"]) == ("cyrk", "numba")
    assert (b["info"]["integrator"], b["info"]["rhs"]) == ("scipy", "numba")
    assert a["info"]["solver"].startswith("CyRK DOP853")
    assert np.array_equal(a["t"], b["t"]) and np.array_equal(a["t"], sc.times())
    # The same algorithm: the same steps, so the same number of right-hand-side calls.
    assert a["info"]["nfev"] == b["info"]["nfev"]
    assert worst(a, b)[0] <= PATHS_NRMSE
    assert a["equilibrium_start"] == b["equilibrium_start"]  # the statics are the same code


def test_the_scenario_setting_and_the_environment_choose() -> None:
    base = preset("cycloidal-v0.04").replace(simulation={"t_end": 25.0})
    sc = base.replace(simulation={"reference_integrator": "scipy"})
    assert sc.simulation.reference_integrator == "scipy"
    assert reference.simulate(sc)["info"]["integrator"] == "scipy"
    assert reference.simulate(sc, integrator="cyrk")["info"]["integrator"] == "cyrk"
    assert 'reference_integrator = "scipy"' in sc.to_toml()
    engine = engines.get("reference:corrected")
    before = os.environ.get(REFERENCE_INTEGRATOR_ENV)
    try:
        os.environ[REFERENCE_INTEGRATOR_ENV] = "cyrk"  # the CLI's --reference-integrator
        assert engine.simulate(sc)["info"]["integrator"] == "cyrk"
        os.environ.pop(REFERENCE_INTEGRATOR_ENV)
        assert engine.simulate(sc)["info"]["integrator"] == "scipy"
    finally:
        if before is not None:
            os.environ[REFERENCE_INTEGRATOR_ENV] = before


def test_bad_choices_are_one_line_errors() -> None:
    base = preset("cycloidal-v0.04")
    with pytest.raises(ScenarioError, match=r"^simulation\.reference_integrator: must be one"):
        base.replace(simulation={"reference_integrator": "rk4"})
    with pytest.raises(ValueError, match=r"^integrator: must be one of cyrk, scipy"):
        ReferenceModel(base, integrator="lsoda")
    with pytest.raises(ValueError, match=r"^integrator: cyrk calls the compiled"):
        ReferenceModel(base, compiled=False, integrator="cyrk")
    assert ReferenceModel(base, compiled=False).integrator == "scipy"


@pytest.mark.slow
@pytest.mark.parametrize(
    "name",
    [
        "cycloidal-v0.04",
        "asymmetric-r0.25",
        "constant-acceleration-v0.01",
        "polynomial7-v0.01",
        "s-curve-v0.01",
        "trapezoidal-v0.01",
        "tabulated-reversal",
        "constant-acceleration-v0.01-zv",
        "cycloidal-v0.04-zvd-ei",
    ],
)
def test_every_family_shaped_or_not_runs_compiled_on_cyrk(name: str) -> None:
    """Every program family and the shaped programs (a ShapedPiece of cycloids, a PolyPiece
    of shaped polynomials) run every segment on CyRK with the compiled right-hand side, and
    agree with SciPy's integrator on a window of 20 time units after the stop."""
    sc = preset(name)
    sc = sc.replace(simulation={"t_end": sc.motion.T + 20.0})
    model = ReferenceModel(sc)
    from feeddrive_reference import compiled

    assert all(compiled.supports(s.piece) for s in program_segments(sc.program()))
    for variant in reference.VARIANTS:
        a = reference.simulate(sc, variant)
        b = reference.simulate(sc, variant, integrator="scipy")
        assert (a["info"]["integrator"], a["info"]["rhs"]) == ("cyrk", "numba"), name
        assert b["info"]["rhs"] == "numba", f"{name}: a piece fell back to the Python path"
        err, key = worst(a, b)
        assert err <= PROGRAMS_NRMSE, f"{name} {variant}: {key} NRMSE {err:.3g}"
    assert model.integrator == "cyrk"


@pytest.mark.parametrize("name", ["polynomial7-v0.01", "cycloidal-v0.04-zvd-ei"])
def test_polynomial_and_shaped_pieces_run_compiled_on_cyrk(name: str) -> None:
    """The fast tier's share of the test above: a PolyPiece program and a ShapedPiece one,
    the move and 1 time unit after it, corrected."""
    sc = preset(name)
    sc = sc.replace(simulation={"t_end": sc.motion.T + 1.0})
    a = reference.simulate(sc)
    b = reference.simulate(sc, integrator="scipy")
    assert (a["info"]["integrator"], a["info"]["rhs"], b["info"]["rhs"]) == (
        "cyrk",
        "numba",
        "numba",
    )
    err, key = worst(a, b)
    assert err <= PROGRAMS_NRMSE, f"{name}: {key} NRMSE {err:.3g}"


def _servo_short_move():
    """servo-v0.01 on a short move (0.4 -> 0.45 in 2 time units, run to 4)."""
    d = preset("servo-v0.01").to_dict()
    d["motion"].update({"s_end": 0.45, "duration": 2.0})
    d["simulation"]["t_end"] = 4.0
    return scenario_from_dict(d)


def test_a_servo_drive_runs_compiled_on_cyrk() -> None:
    """The servo drive's 16 states on CyRK with the servo kernel's C callback (the default),
    against SciPy's path with the same kernel, every contract and servo signal; on this short
    move the paths part on one step (6100 and 6103 calls), measured NRMSE 2.5e-11."""
    sc = _servo_short_move()
    a = reference.simulate(sc)
    b = reference.simulate(sc, integrator="scipy")
    assert (a["info"]["integrator"], a["info"]["rhs"]) == ("cyrk", "numba")
    assert (b["info"]["integrator"], b["info"]["rhs"]) == ("scipy", "numba")
    assert a["info"]["nfev"] > 1000  # the C callback counts its calls in the record
    assert abs(a["info"]["nfev"] - b["info"]["nfev"]) <= 0.01 * b["info"]["nfev"]
    err, key = worst(a, b, (*SIGNALS, *SERVO_SIGNALS))
    assert err <= PROGRAMS_NRMSE, f"servo: {key} NRMSE {err:.3g}"
    assert a["equilibrium_start"] == b["equilibrium_start"]  # the same kernel, bit for bit


def _servo_both(name: str) -> tuple[str, float, str]:
    sc = preset(name)
    a = reference.simulate(sc)
    b = reference.simulate(sc, integrator="scipy")
    assert a["info"]["integrator"] == "cyrk" and b["info"]["integrator"] == "scipy"
    return (name, *worst(a, b, (*SIGNALS, *SERVO_SIGNALS)))


@pytest.mark.slow
def test_the_servo_presets_agree_between_the_integrators() -> None:
    """Every servo preset, whole length, every signal: NRMSE <= :data:`SERVO_NRMSE`."""
    for name, err, key in map_ordered(_servo_both, list(SERVO_PRESETS), 2):
        assert err <= SERVO_NRMSE, f"{name}: {key} NRMSE {err:.3g}"


def test_errata_fixes_on_cyrk() -> None:
    """Each erratum fix alone and all together, as-printed, on both integrators."""
    sc = preset("cycloidal-v0.04").replace(simulation={"t_end": 25.0})
    for fixes in [{f} for f in reference.ERRATA_FIXES] + [reference.ALL_FIXES]:
        a = reference.simulate(sc, "as-printed", fixes=fixes)
        b = reference.simulate(sc, "as-printed", fixes=fixes, integrator="scipy")
        assert a["info"]["fixes"] == sorted(fixes)
        err, key = worst(a, b)
        assert err <= PATHS_NRMSE, f"{sorted(fixes)}: {key} NRMSE {err:.3g}"
    # the fixes reach the compiled kernels: all of them move the result away from none
    none = reference.simulate(sc, "as-printed")
    every = reference.simulate(sc, "as-printed", fixes=reference.ALL_FIXES)
    assert worst(none, every)[0] > 1e-6


def _both(item: tuple[str, str]) -> tuple[str, str, float, str, int, int]:
    name, variant = item
    sc = preset(name)
    a = reference.simulate(sc, variant)
    b = reference.simulate(sc, variant, integrator="scipy")
    err, key = worst(a, b)
    return name, variant, err, key, a["info"]["nfev"], b["info"]["nfev"]


@pytest.mark.slow
def test_the_paper_runs_agree_between_the_integrators() -> None:
    """The 12 paper runs (6 presets, 2 variants), whole length: NRMSE <= 1e-10 on every signal,
    and the same steps (the same number of right-hand-side calls)."""
    items = [(n, v) for n in PAPER_PRESETS for v in reference.VARIANTS]
    for name, variant, err, key, nfev_cyrk, nfev_scipy in map_ordered(_both, items, 2):
        assert err <= PATHS_NRMSE, f"{name} {variant}: {key} NRMSE {err:.3g}"
        assert nfev_cyrk == nfev_scipy, f"{name} {variant}: {nfev_cyrk} != {nfev_scipy} calls"


@pytest.mark.slow
def test_without_cyrk_scipy_runs_and_says_so_once() -> None:
    """CyRK made unimportable: one line on stderr for several runs, SciPy's integrator."""
    import subprocess
    import sys

    code = (
        "import sys; sys.modules['CyRK'] = None\n"
        "import feeddrive_reference as r\n"
        "from feeddrive_mj.inputs.presets import preset\n"
        "sc = preset('cycloidal-v0.04').replace(simulation={'t_end': 25.0})\n"
        "outs = [r.simulate(sc, v) for v in ('corrected', 'as-printed')]\n"
        "print([o['info']['integrator'] for o in outs])\n"
    )
    env = {k: v for k, v in os.environ.items() if k != "PYTHONWARNINGS"}
    proc = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=300, env=env
    )
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.splitlines()[0] == "['scipy', 'scipy']"
    notes = [ln for ln in proc.stderr.splitlines() if "CyRK does not import" in ln]
    assert len(notes) == 1, proc.stderr


def test_the_cli_option_chooses_for_the_command_only(tmp_path) -> None:
    """``--reference-integrator scipy`` reaches the run (summary.json records it) and leaves the
    environment as it was after the command."""
    import json

    from cli_helpers import feeddrive

    before = os.environ.get(REFERENCE_INTEGRATOR_ENV)
    scenario = tmp_path / "short.toml"
    sc = preset("cycloidal-v0.04").replace(simulation={"t_end": 25.0})
    scenario.write_text(sc.to_toml(), encoding="utf-8")
    out = tmp_path / "run"
    proc = feeddrive(
        "run", str(scenario), "--engines", "reference", "--reference-integrator", "scipy",
        "--no-plot", "--out", str(out),
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    text = (out / "summary.json").read_text(encoding="utf-8")
    assert '"integrator": "scipy"' in text
    assert json.loads(text)  # the whole file reads back
    assert os.environ.get(REFERENCE_INTEGRATOR_ENV) == before
    bad = feeddrive("run", str(scenario), "--reference-integrator", "rk4", "--out", str(out))
    assert bad.returncode == 2 and "--reference-integrator" in bad.stderr
