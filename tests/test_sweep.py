"""Sweeps run: Dask against local processes, the paper's claim 1 as one exponent, resume,
interruption, failed runs, histories, the executor's early stop and the figures.

Short runs on the reference engine keep this file quick (cycloidal-v0.04: T = 20).
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pyarrow.csv as pa_csv
import pyarrow.parquet as pq
import pytest

from feeddrive_mj.cli import main
from feeddrive_mj.inputs.sweep import load_sweep
from feeddrive_mj.runs import executor as executor_module
from feeddrive_mj.runs import sweep as sweep_module
from feeddrive_mj.runs.executor import map_unordered
from feeddrive_mj.runs.result import RunResult
from feeddrive_mj.runs.sweep import PointOutcome, PointTask, run_point, run_sweep
from feeddrive_mj.viz.sweep import plot_sweep_1d, plot_sweep_2d

REF = ("reference:corrected",)

#: A 2 x 2 grid on short runs: T = 20 at v_max = 0.04, 12 time units after the stop.
GRID = """\
[base]
preset = "cycloidal-v0.04"
"simulation.t_end" = 32.0
[sweep]
mode = "grid"
"machine.mu" = [0.05, 0.2]
"machine.M" = { start = 0.03, stop = 0.12, num = 2, spacing = "log" }
"""

#: Both engines on two short runs (T = 4, 4 time units after the stop).
MUJOCO = """\
[base]
preset = "cycloidal-v0.04"
"motion.duration" = 4.0
"simulation.t_end" = 8.0
[sweep]
"machine.mu" = [0.05, 0.2]
"""


def write(tmp_path: Path, text: str, name: str = "sweep.toml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def table(out: Path, drop_wall: bool = True):
    t = pq.read_table(out / "results.parquet")
    return t.drop(["wall_time_s"]) if drop_wall else t


@pytest.mark.slow
def test_dask_cluster_rows_equal_local_processes_bit_for_bit(tmp_path: Path) -> None:
    from distributed import LocalCluster

    path = write(tmp_path, GRID)
    common = ["sweep", str(path), "--engines", "reference", "--no-progress"]
    assert main([*common, "--out", str(tmp_path / "local"), "--workers", "2"]) == 0
    common.append("--no-figures")
    # MuJoCo too (its control callback is process-global): both engines on two short runs
    both = ["sweep", str(write(tmp_path, MUJOCO, "mj.toml")), "--no-progress", "--no-figures"]
    assert main([*both, "--out", str(tmp_path / "mj-local"), "--workers", "2"]) == 0
    with LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0"
    ) as cluster:
        assert all(w.nthreads == 1 for w in cluster.workers.values())
        address = ["--scheduler", cluster.scheduler_address]
        code = main([*common, "--out", str(tmp_path / "dask"), *address])
        assert main([*both, "--out", str(tmp_path / "mj-dask"), *address]) == 0
    assert code == 0
    mj_local, mj_dask = table(tmp_path / "mj-local"), table(tmp_path / "mj-dask")
    assert mj_local.column("engine").to_pylist() == ["reference:corrected", "mujoco"] * 2
    assert set(mj_local.column("status").to_pylist()) == {"ok"}
    assert mj_dask.equals(mj_local)
    local, dask = table(tmp_path / "local"), table(tmp_path / "dask")
    assert local.num_rows == 4 and set(local.column("status").to_pylist()) == {"ok"}
    # the same code on the same inputs: every value equal, bit for bit (wall time aside)
    assert dask.equals(local)
    # the CSV holds the same numbers (shortest round-trip text)
    types = pa_csv.ConvertOptions(column_types={f.name: f.type for f in dask.schema})
    csv = pa_csv.read_csv(tmp_path / "dask" / "results.csv", convert_options=types)
    assert csv.drop(["wall_time_s"]).to_pylist() == dask.to_pylist()
    # the swept values are columns under their dotted keys, in grid order
    assert local.column("machine.mu").to_pylist() == [0.05, 0.05, 0.2, 0.2]
    assert local.column("machine.M").to_pylist() == [0.03, 0.12, 0.03, 0.12]
    # 2 axes: a heat map per metric whose cells are the table's values
    data = pq.read_table(tmp_path / "local" / "results.parquet").to_pydict()
    fig = plot_sweep_2d(data, ("machine.mu", "machine.M"), REF[0])
    mesh = fig.axes[0].collections[0]
    cells = np.asarray(mesh.get_array()).reshape(2, 2)  # rows: M, columns: mu
    assert cells[0, 1] == data["h1_motion"][2] and cells[1, 0] == data["h1_motion"][1]
    assert (tmp_path / "local" / "sweep_reference-corrected.png").stat().st_size > 0


@pytest.mark.slow
def test_speed_sweep_gives_the_cube_law_of_claim_1(tmp_path: Path) -> None:
    # The paper's claim 1 in one number. The cycloid's jerk jumps by 2 pi a_max / T at the
    # stop; a lightly damped mode left ringing by a jerk step has an amplitude proportional to
    # the step, and a_max = 2 pi D / T^2 for the travel D, so the residual h1 goes as
    # T^-3 = (v_max / 2D)^3: exponent 3. The paper's "more than four times per doubling" is
    # exponent > 2. Tolerance 0.1: the peak in (T, T+10] samples the ringing at a phase that
    # moves with T, which moves the local slopes between points by up to +-0.1 (2.92 .. 3.09
    # on this grid); the fit over a factor 4 in speed averages them.
    path = write(
        tmp_path,
        '[base]\npreset = "cycloidal-v0.01"\nunset = ["motion.duration"]\n'
        '"simulation.t_end" = 90.0\n[sweep]\n'
        '"motion.v_max" = { start = 0.01, stop = 0.04, num = 5, spacing = "log" }\n',
    )
    out = tmp_path / "out"
    report = run_sweep(load_sweep(path), out, REF, workers=2, progress=False, figures=False)
    fit = report.fits[REF[0]]["h1_after_stop_10"]
    assert abs(fit["exponent"] - 3.0) < 0.1, fit
    assert fit["r2"] > 0.999 and fit["n"] == 5
    # the same fit is on disk and is the fit of the table's own numbers
    on_disk = json.loads((out / "fits.json").read_text())
    assert on_disk["axis"] == "motion.v_max"
    assert on_disk["fits"][REF[0]]["h1_after_stop_10"] == fit
    t = pq.read_table(out / "results.parquet").to_pydict()
    v, h1 = np.array(t["motion.v_max"]), np.array(t["h1_after_stop_10"])
    assert np.polyfit(np.log(v), np.log(h1), 1)[0] == pytest.approx(fit["exponent"], rel=1e-9)
    # the move time is T = 2 D / v_max exactly (a power law of exponent -1)
    assert report.fits[REF[0]]["move_time"]["exponent"] == pytest.approx(-1.0, abs=1e-12)
    # the figure prints the exponent in the h1-after-stop panel's legend
    fig = plot_sweep_1d(t, "motion.v_max", REF)
    panel = next(ax for ax in fig.axes if ax.get_title() == "h1_after_stop_10")
    assert f"p = {fit['exponent']:.3g}" in panel.get_legend().get_texts()[0].get_text()


@pytest.mark.slow
def test_rerun_skips_finished_runs_and_adds_new_points(tmp_path: Path) -> None:
    small = write(tmp_path, GRID.replace('"machine.mu" = [0.05, 0.2]', '"machine.mu" = [0.05]'))
    out = tmp_path / "out"
    quiet = dict(progress=False, figures=False)
    first = run_sweep(load_sweep(small), out, REF, workers=1, keep_histories=True, **quiet)
    assert (first.ran, first.skipped) == (2, 0)
    parts = {p.name: p.stat().st_mtime_ns for p in (out / "parts").iterdir()}
    again = run_sweep(load_sweep(small), out, REF, workers=1, keep_histories=True, **quiet)
    assert (again.ran, again.skipped) == (0, 2)
    # the rest on a Dask LocalCluster started for the sweep: a folder resumes on any executor
    grown = run_sweep(load_sweep(write(tmp_path, GRID)), out, REF, scheduler="local", **quiet)
    assert (grown.ran, grown.skipped) == (2, 2)
    # the finished runs were not run again: their part files are untouched
    assert {n: (out / "parts" / n).stat().st_mtime_ns for n in parts} == parts
    fresh = tmp_path / "fresh"
    run_sweep(load_sweep(write(tmp_path, GRID)), fresh, REF, workers=2, **quiet)
    assert table(out).equals(table(fresh))
    # the kept histories are the runs' own: the row's peak is the CSV's
    row = table(out).to_pylist()[0]
    run_dir = out / "runs" / row["run_id"]
    resp = RunResult.read(run_dir).responses[REF[0]]
    eq = resp.equilibrium_end["h1"]
    T = row["move_time"]
    window = (resp.time > T) & (resp.time <= T + 10.0)
    assert float(np.max(np.abs(resp["h1"][window] - eq))) == row["h1_after_stop_10"]


@pytest.mark.slow
def test_interrupted_sweep_keeps_finished_rows_and_resumes(tmp_path: Path) -> None:
    text = GRID.replace('"machine.mu" = [0.05, 0.2]', '"machine.mu" = [0.02, 0.04, 0.06, 0.08]')
    text = text.replace("num = 2", "num = 4").replace("32.0", "45.0")  # 16 runs of 45 units
    path = write(tmp_path, text)
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "feeddrive_mj.cli", "sweep", str(path), "--out", str(out)]
    cmd += ["--engines", "reference", "--workers", "2", "--no-progress", "--no-figures"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    parts = out / "parts"
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None:
        if parts.is_dir() and len(list(parts.glob("*.parquet"))) >= 2:
            break
        time.sleep(0.02)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert "interrupted" in err and "Traceback" not in err
    finished = {p.stem for p in parts.glob("*.parquet")}
    kept = table(out)
    # every finished run is in the table, nothing else, and the sweep was cut short
    assert set(kept.column("run_id").to_pylist()) == finished
    assert 2 <= len(finished) < 16 and kept.num_rows == len(finished)
    assert set(kept.column("status").to_pylist()) == {"ok"}
    resumed = run_sweep(load_sweep(path), out, REF, workers=2, progress=False, figures=False)
    assert (resumed.ran, resumed.skipped) == (16 - len(finished), len(finished))
    full = table(out)
    assert full.num_rows == 16 and full.column("point").to_pylist() == list(range(16))
    before = {r["run_id"]: r for r in kept.to_pylist()}
    assert all(before[r["run_id"]] == r for r in full.to_pylist() if r["run_id"] in before)


def test_failed_run_is_an_error_row_and_the_sweep_goes_on(tmp_path: Path) -> None:
    # RK4 is unstable for omega h > 2.8: a MuJoCo step of 0.2 diverges (omega ~ 22); the
    # reference ignores the MuJoCo step and runs. Point 1 runs both engines at a fine step.
    path = write(
        tmp_path,
        '[base]\npreset = "cycloidal-v0.01"\n"motion.duration" = 4.0\n"simulation.t_end" = 6.0\n'
        '[sweep]\nmode = "zip"\n"simulation.output_step" = [0.2, 0.01]\n'
        '"simulation.timestep" = [0.2, 0.002]\n',
    )
    out = tmp_path / "out"
    code = main(
        ["sweep", str(path), "--out", str(out), "--workers", "1", "--no-progress", "--no-figures"]
    )
    assert code == 1  # a failed run is a run failure, never exit 0
    rows = {(r["point"], r["engine"]): r for r in table(out).to_pylist()}
    bad = rows[(0, "mujoco")]
    assert bad["status"] == "error" and "diverged at t =" in bad["message"]
    assert bad["h1_motion"] is None and bad["nrmse_h1_vs_reference:corrected"] is None
    assert rows[(0, "reference:corrected")]["status"] == "ok"
    good = rows[(1, "mujoco")]
    assert good["status"] == "ok" and rows[(1, "reference:corrected")]["status"] == "ok"
    # the engines agree on the good point within the project's 1e-4 NRMSE acceptance threshold
    assert 0.0 < good["nrmse_h1_vs_reference:corrected"] < 1e-4
    # the reference's own row carries no NRMSE against itself
    assert rows[(1, "reference:corrected")]["nrmse_h1_vs_reference:corrected"] is None


def crash_at_high_friction(task: PointTask) -> PointOutcome:
    """A task whose worker process dies on the points with mu = 0.2 (a lost worker)."""
    if task.scenario.machine.mu == 0.2:
        os._exit(1)
    return run_point(task)


@pytest.mark.slow
def test_lost_worker_gives_error_rows_that_a_rerun_retries(tmp_path: Path, monkeypatch) -> None:
    path = write(tmp_path, GRID)
    out = tmp_path / "out"
    quiet = dict(progress=False, figures=False)
    with monkeypatch.context() as m:  # the forked workers inherit the crashing task
        m.setattr(sweep_module, "run_point", crash_at_high_friction)
        first = run_sweep(load_sweep(path), out, REF, workers=2, **quiet)
    rows = table(out).to_pylist()
    assert len(rows) == 4 and first.ran == 4  # every point has a row, the sweep went on
    lost = [r for r in rows if r["status"] == "error"]
    assert {r["machine.mu"] for r in lost} >= {0.2}  # at least the crashed points
    for r in rows:  # an ok row is on record as finished, a lost one is not
        assert (out / "parts" / f"{r['run_id']}.parquet").is_file() == (r["status"] == "ok")
    assert all(r["message"].startswith("lost by the executor, rerun to retry") for r in lost)
    second = run_sweep(load_sweep(path), out, REF, workers=2, **quiet)
    assert (second.ran, second.errors) == (len(lost), 0)
    assert set(table(out).column("status").to_pylist()) == {"ok"}


def test_executor_cancels_the_calls_not_started_when_stopped_early() -> None:
    gate, calls = threading.Event(), []

    def fn(i: int) -> int:
        calls.append(i)
        if i > 0:  # every call after the first waits until the test lets it go
            gate.wait(60)
        return i

    with ThreadPoolExecutor(max_workers=1) as pool:
        gen = map_unordered(fn, list(range(8)), pool)
        assert next(gen) == (0, 0)
        gen.close()  # the consumer stops: calls 2 .. 7 must never start
        gate.set()
    assert set(calls) <= {0, 1} and calls[0] == 0


def test_executor_returns_exceptions_in_place_when_asked() -> None:
    def fn(i: int) -> float:
        return 1.0 / i

    out = dict(map_unordered(fn, [0, 2], 1, return_exceptions=True))
    assert isinstance(out[0], ZeroDivisionError) and out[1] == 0.5
    with pytest.raises(ZeroDivisionError):
        dict(map_unordered(fn, [0, 2], 1))


def test_bad_scheduler_options_are_one_line_and_write_nothing(tmp_path: Path, capsys) -> None:
    path = write(tmp_path, GRID)
    base = ["sweep", str(path), "--out", str(tmp_path / "o"), "--no-progress"]
    assert main([*base, "--scheduler", "nowhere"]) == 2
    assert main([*base, "--scheduler", "tcp://127.0.0.1:1", "--workers", "2"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [
        "feeddrive: error: --scheduler: must be 'local' or an address such as tcp://HOST:8786, "
        "got 'nowhere'",
        "feeddrive: error: --workers: not used with --scheduler ADDRESS (the cluster has its own)",
    ]
    assert not (tmp_path / "o").exists()


def test_unreachable_scheduler_is_one_line(tmp_path: Path, capsys, monkeypatch) -> None:
    # nothing listens on port 1 of the loopback; a short wait keeps the test quick
    monkeypatch.setattr(executor_module, "CONNECT_TIMEOUT_S", 1.0)
    path = write(tmp_path, GRID)
    args = ["sweep", str(path), "--out", str(tmp_path / "o"), "--scheduler", "tcp://127.0.0.1:1"]
    assert main(args) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1
    assert err[0].startswith("feeddrive: error: --scheduler: cannot connect to tcp://127.0.0.1:1")
    assert not (tmp_path / "o").exists()


def test_a_scheduler_that_accepts_and_says_nothing_is_one_line(
    tmp_path: Path, capsys, monkeypatch
) -> None:
    # a local server that accepts the connection and never answers (as an HTTP server does
    # until it gets a request): the probe's 1 s wait ends it, naming --scheduler
    import socket
    import threading

    monkeypatch.setattr(executor_module, "CONNECT_TIMEOUT_S", 1.0)
    server = socket.create_server(("127.0.0.1", 0))
    held: list[socket.socket] = []
    stop = threading.Event()

    def accept() -> None:
        server.settimeout(0.2)
        while not stop.is_set():
            try:
                held.append(server.accept()[0])
            except TimeoutError:
                continue

    thread = threading.Thread(target=accept, daemon=True)
    thread.start()
    try:
        address = f"tcp://127.0.0.1:{server.getsockname()[1]}"
        path = write(tmp_path, GRID)
        args = ["sweep", str(path), "--out", str(tmp_path / "o"), "--scheduler", address]
        assert main(args) == 2
    finally:
        stop.set()
        thread.join(5)
        server.close()
        for conn in held:
            conn.close()
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [
        f"feeddrive: error: --scheduler: no Dask scheduler answered at {address} within 1 s"
    ]
    assert held, "the server saw the connection"
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize(
    ("address", "words"),
    [
        ("tcp://host:notaport", "the port of 'tcp://host:notaport' must be an integer"),
        ("tcp://:8786", "no host name"),
        ("http://127.0.0.1:80", "must be 'local' or an address"),
        ("tcp://127.0.0.1:99999", "must be an integer 1 .. 65535"),
    ],
)
def test_malformed_scheduler_addresses_name_the_option(
    tmp_path: Path, capsys, address: str, words: str
) -> None:
    path = write(tmp_path, GRID)
    assert main(["sweep", str(path), "--out", str(tmp_path / "o"), "--scheduler", address]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert (
        len(err) == 1 and err[0].startswith("feeddrive: error: --scheduler: ") and words in err[0]
    )
