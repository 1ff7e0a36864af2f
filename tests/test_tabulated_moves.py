"""Tabulated moves as a user writes them: sampled setpoints with a reversal, from a few hundred
rows to a 1 kHz stream of 80 000. The time step follows what the program does, never the
length of its pieces; the cost grows with the rows and no faster; both engines agree."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from feeddrive_mj import run
from feeddrive_mj.inputs.presets import preset
from feeddrive_mj.inputs.scenario import Scenario, scenario_from_dict
from feeddrive_mj.motion import program
from feeddrive_mj.motion.tabulated import write_samples
from feeddrive_mj.runs import budget
from feeddrive_mj.runs.acceptance import deflection_nrmse

#: Where the reversal lands past a sample: the distance of the defect's zero of V from a knot.
OFF_KNOT = 0.002
#: Agreement of MuJoCo with the corrected reference on a tabulated move: the bound the issue's
#: acceptance sets (the engines' own agreement on the paper's presets is 5e-9 to 3e-8).
AGREEMENT = 1e-6


def reversing_move(path: Path, rows: int, dt: float) -> tuple[Path, float]:
    """A setpoint file of ``rows`` samples every ``dt``: from s = 0.4 out to about 0.68 and back
    to 0.55, at rest at both ends (V, a and jerk zero there), ``s = 0.4 + 0.15 S(u) + A b(u)``
    with ``u = t / T``, the smootherstep ``S = 35 u^4 - 84 u^5 + 70 u^6 - 20 u^7`` and the bump
    ``b = 256 u^4 (1 - u)^4``. V is ``u^3 (1 - u)^3 (21 + 1024 A (1 - 2 u))``: one reversal, at
    ``u* = (1 + 21 / (1024 A)) / 2``, and ``A`` (about 0.17) puts it ``OFF_KNOT`` past a sample.
    Returns the file and the move time T."""
    t = np.arange(rows) * dt
    T = float(t[-1])
    t_rev = math.floor(0.56 * T / dt) * dt + OFF_KNOT
    A = 21.0 / (1024.0 * (2.0 * t_rev / T - 1.0))
    u = t / T
    smooth = u**4 * (35.0 - 84.0 * u + 70.0 * u * u - 20.0 * u**3)
    s = 0.4 + 0.15 * smooth + A * 256.0 * u**4 * (1.0 - u) ** 4
    return write_samples(path, t, s), T


def tabulated(file: Path, T: float, after: float) -> Scenario:
    """The paper machine following the move file, observed ``after`` time units past the stop."""
    data = preset("cycloidal-v0.01").to_dict()
    data["motion"] = {"profile": "tabulated", "file": str(file)}
    data["simulation"] = {"t_end": T + after}
    return scenario_from_dict(data, name=file.stem)


def cycloid(T: float, after: float) -> Scenario:
    """The paper's cycloid over the same move time and window."""
    return preset("cycloidal-v0.01").replace(
        motion={"s_end": 0.55, "duration": T}, simulation={"t_end": T + after}
    )


def test_a_short_piece_is_not_a_fast_time_scale(tmp_path: Path) -> None:
    # the defect: 200 rows every 0.25 with a reversal OFF_KNOT past a sample was refused
    # ("3.2e+09 bytes of memory, samples every 5e-05"): its shortest piece set the step
    file, T = reversing_move(tmp_path / "move.csv", 200, 0.25)
    sc = tabulated(file, T, 40.0)
    pieces = sc.program().pieces[:-1]
    assert min(p.t1 - p.t0 for p in pieces) < 2.0 * OFF_KNOT  # the short piece is there
    nu = sc.numerics
    # the step and the grid are those of the cycloid of the same length: the machine's
    same = cycloid(T, 40.0).numerics
    assert (nu.output_step, nu.substeps) == (same.output_step, same.substeps)
    assert nu.time_scale_key.startswith("machine.")
    assert nu.program.tau > 1.0  # what the move does: tens of time units, not 0.002
    # admitted by the default budget, at most 3 times the cycloid's estimate on every count
    engines = ["mujoco", "reference:corrected"]
    mine, theirs = budget.check(sc, engines), budget.check(cycloid(T, 40.0), engines)
    for count in ("rk4_steps", "reference_fev", "memory"):
        assert getattr(mine, count) <= 3.0 * getattr(theirs, count), count


def test_cost_estimate_grows_with_the_rows_and_no_faster(tmp_path: Path) -> None:
    # the same move over the same time, sampled 10 and 100 times more densely: RK4 steps grow
    # by one split per breakpoint at most, the reference's segments one per row
    counts = []
    for rows in (101, 1001, 10001):
        file, T = reversing_move(tmp_path / f"m{rows}.csv", rows, 50.0 / (rows - 1))
        nu = tabulated(file, T, 40.0).numerics
        counts.append((rows, nu.rk4_steps, nu.segments, nu.n_output))
    base_steps = counts[0][1] - counts[0][0]
    for rows, steps, segments, samples in counts:
        assert rows - 1 <= segments <= rows + 2  # the pieces, the zeros of V, the hold
        assert steps <= base_steps + rows  # the grid's steps plus at most one per breakpoint
        assert samples == counts[0][3]  # the output grid does not follow the pieces


def test_grouped_evaluation_is_the_pieces_own(tmp_path: Path) -> None:
    # MotionProgram.evaluate visits each piece once for all its times: the same numbers as
    # evaluating every time with its own piece (bit for bit), in any order of the times
    file, _ = reversing_move(tmp_path / "move.csv", 300, 0.1)
    p = program("tabulated", file=str(file))
    t = np.random.default_rng(1).uniform(-1.0, p.duration + 1.0, 4000)
    t[:50] = [q.t0 for q in p.pieces[:50]]  # breakpoints: right-continuous
    got = p.evaluate(t)
    for k, tk in enumerate(t[:400]):
        want = p.evaluate(float(tk))
        assert all(float(g[k]) == w for g, w in zip(got, want, strict=True)), tk
    grid = p.evaluate(t.reshape(40, 100))
    assert all(np.array_equal(g.ravel(), h) for g, h in zip(grid, got, strict=True))


def test_reversing_move_of_a_few_hundred_rows_agrees_with_the_reference(tmp_path: Path) -> None:
    # 300 rows every 0.02 (6 time units, its reversal OFF_KNOT past a sample): a short move on
    # the same machine, run on both engines with the default budget
    file, T = reversing_move(tmp_path / "move.csv", 300, 0.02)
    sc = tabulated(file, T, 2.0)
    assert set(sc.program().signs[:-1]) == {-1.0, 1.0}  # it reverses
    res = run(sc)
    nrmse = deflection_nrmse(res.mujoco, res.responses["reference:corrected"], sc.machine.L)
    assert nrmse is not None and nrmse <= AGREEMENT, nrmse
    assert res.mujoco.info["split_steps"] == sc.numerics.split_steps


@pytest.mark.slow
def test_two_hundred_rows_agree_with_the_reference(tmp_path: Path) -> None:
    # the defect's move (200 rows every 0.25, one reversal OFF_KNOT past a sample), 40 time
    # units past the stop: default budget, agreement on the deflections and on every signal
    file, T = reversing_move(tmp_path / "move.csv", 200, 0.25)
    res = run(tabulated(file, T, 40.0))
    L = res.scenario.machine.L
    nrmse = deflection_nrmse(res.mujoco, res.responses["reference:corrected"], L)
    assert nrmse is not None and nrmse <= AGREEMENT, nrmse
    agreement = res.summary()["agreement"]["mujoco vs reference:corrected"]
    worst = max(v["nrmse"] for v in agreement.values() if v["nrmse"] is not None)
    assert worst <= AGREEMENT, worst


@pytest.mark.slow
def test_a_1khz_stream_of_80000_rows_runs_with_the_default_budget(tmp_path: Path) -> None:
    # a CNC setpoint stream: 80 000 rows sampled at 1 kHz (80 time units), one reversal, 40
    # time units past the stop. Both engines run it with the default budget (about 11 s of CPU
    # time together, measured by benchmarks/bench_tabulated.py) and agree to AGREEMENT on every
    # signal (measured: the deflections to 2e-10, N to 2.9e-7, as on the few-hundred-row move)
    file, T = reversing_move(tmp_path / "stream.csv", 80_000, 0.001)
    sc = tabulated(file, T, 40.0)
    est = budget.check(sc, ["mujoco", "reference:corrected"])  # refused before: the step
    assert est.memory < budget.BUDGET["memory"]
    assert sc.numerics.output_step == cycloid(T, 40.0).numerics.output_step
    res = run(sc)  # the checks after the run hold: tracking within 1e-5 of travel
    assert res.mujoco.info["steps"] == sc.numerics.rk4_steps == est.rk4_steps  # exact
    assert res.mujoco.info["split_steps"] == sc.numerics.split_steps > 60_000
    ref = res.responses["reference:corrected"]
    assert ref.info["segments"] == sc.numerics.segments  # one per sample interval, and a hold
    assert ref.info["nfev"] <= est.reference_fev
    nrmse = deflection_nrmse(res.mujoco, ref, sc.machine.L)
    assert nrmse is not None and nrmse <= AGREEMENT, nrmse
    agreement = res.summary()["agreement"]["mujoco vs reference:corrected"]
    worst = max(v["nrmse"] for v in agreement.values() if v["nrmse"] is not None)
    assert worst <= AGREEMENT, worst
