"""The command line: outputs, one-line errors, exit codes, no traceback.

In-process through :func:`feeddrive_mj.cli.main` (tests/cli_helpers.py); a subprocess where the
process is the point: signals, and the status ``python -m feeddrive_mj.cli`` hands the shell.
"""

from __future__ import annotations

import csv
import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from feeddrive_mj.inputs.presets import PRESETS
from tests.cli_helpers import assert_one_line_error, feeddrive, feeddrive_process, write_scenario

REQUIRED_COLUMNS = ["t", "s", "v", "a", "h1", "h3", "h5", "theta_M", "theta_B", "f_P"]


def test_presets_lists_every_preset() -> None:
    proc = feeddrive("presets")
    assert proc.returncode == 0, proc.stderr
    for name in PRESETS:
        assert name in proc.stdout


def test_presets_show_is_a_valid_scenario_file(tmp_path: Path) -> None:
    proc = feeddrive("presets", "--show", "asymmetric-r0.75")
    assert proc.returncode == 0, proc.stderr
    path = tmp_path / "p.toml"
    path.write_text(proc.stdout)
    from feeddrive_mj.inputs.scenario import load_scenario

    assert load_scenario(path) == PRESETS["asymmetric-r0.75"].scenario()


@pytest.mark.parametrize(
    "old, new, fragments",
    [
        ("M = 0.06 ", "M = -0.06 ", ("machine.M", "> 0")),
        ("mu = 0.1 ", "mu = 0.1\nnu = 0.3 ", ("machine.nu", "unknown key")),
        ("a = 0.1 ", "a = 1.1 ", ("machine.a", "table length")),
        ("s_end = 0.8 ", "s_end = 0.9 ", ("motion.s_end", "stay on the base")),
        ("k1 = 5.0 ", "k1 = nan ", ("machine.k1", "finite")),
    ],
)
def test_bad_scenario_exits_nonzero_with_one_line(tmp_path, old, new, fragments) -> None:
    path = write_scenario(tmp_path, old, new)
    proc = feeddrive("run", str(path), "--out", str(tmp_path / "out"))
    assert_one_line_error(proc, *fragments)
    assert not (tmp_path / "out").exists() or not any((tmp_path / "out").iterdir())


def test_unknown_preset_and_missing_file(tmp_path: Path) -> None:
    assert_one_line_error(feeddrive("presets", "--show", "nope"), "preset", "nope")
    proc = feeddrive("run", "--preset", "nope", "--out", str(tmp_path))
    assert_one_line_error(proc, "nope")
    proc = feeddrive("run", str(tmp_path / "missing.toml"), "--out", str(tmp_path))
    assert_one_line_error(proc, "missing.toml", "cannot read")


def test_the_interpreter_hands_the_status_to_the_shell(tmp_path: Path) -> None:
    """``python -m feeddrive_mj.cli`` (what the console script runs): the statuses of main()
    reach the shell: 2 for a usage error (argparse's SystemExit) and for bad input, one line."""
    proc = feeddrive_process("run")
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert_one_line_error(proc, "--out")
    proc = feeddrive_process("run", "--preset", "nope", "--out", str(tmp_path / "out"))
    assert proc.returncode == 2
    assert_one_line_error(proc, "nope")
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize(
    "args, fragment",
    [
        (("run",), "--out"),
        (("bogus",), "invalid choice"),
        (("reproduce", "--workers", "0"), "--workers"),
        (("reproduce", "--workers", "x"), "--workers"),
    ],
)
def test_usage_errors_are_one_line(args: tuple[str, ...], fragment: str) -> None:
    """argparse's own errors follow the CLI's rule too: one line, exit 2, no usage block."""
    proc = feeddrive(*args)
    assert proc.returncode == 2
    assert_one_line_error(proc, fragment, "--help")


def test_run_writes_csv_summary_and_plot(tmp_path: Path) -> None:
    out = tmp_path / "run"
    proc = feeddrive("run", "--preset", "cycloidal-v0.04", "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    for name in ("reference.csv", "mujoco.csv", "summary.json", "response.png", "scenario.toml"):
        assert (out / name).is_file(), f"{name} missing"
    for name in ("reference.csv", "mujoco.csv"):
        with open(out / name) as fh:
            header = next(csv.reader(fh))
        assert header[: len(REQUIRED_COLUMNS)] == REQUIRED_COLUMNS
    summary = json.loads((out / "summary.json").read_text())
    assert "mujoco vs reference:corrected" in summary["agreement"]
    assert summary["provenance"]["package_versions"]["mujoco"] != "not installed"
    assert summary["parameters"]["machine"]["M"] == 0.06
    h1 = summary["engines"]["mujoco"]["peaks"]["h1"]
    assert set(h1) == {"motion", "after_stop_10", "after_stop"}
    leftovers = [p.name for p in out.iterdir() if p.name.startswith(".")]
    assert not leftovers, f"temporary files left: {leftovers}"


#: Runs the command line with SIGINT at its default: a test suite started in the background
#: (``pytest &`` in a script, some CI runners) has SIGINT ignored, its children inherit that,
#: and Python leaves an ignored SIGINT ignored, so the run would finish and exit 0.
SIGINT_DEFAULT = (
    "import runpy, signal, sys; signal.signal(signal.SIGINT, signal.default_int_handler); "
    "sys.argv[0] = 'feeddrive'; runpy.run_module('feeddrive_mj.cli', run_name='__main__')"
)


def interruptible(*args: str) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-c", SIGINT_DEFAULT, *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def assert_interrupted(proc: subprocess.Popen, out: Path) -> None:
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, (proc.returncode, err)
    assert "Traceback" not in err, err
    assert err.strip().splitlines()[-1] == "feeddrive: interrupted"
    assert not out.exists(), list(out.iterdir())  # the folder is complete or absent
    siblings = [p.name for p in out.parent.iterdir() if p.name.startswith(".")]
    assert not siblings, f"temporary files left: {siblings}"


@pytest.mark.slow
def test_interrupted_run_leaves_no_complete_looking_file(tmp_path: Path) -> None:
    out = tmp_path / "run"
    # a 2000-time-unit window: the engines need well over 10 s, so the interrupt at 2 s always
    # lands inside the run (imports, reference or MuJoCo), however fast or loaded the machine
    path = write_scenario(tmp_path, "t_end = 60.0\n", "t_end = 2000.0\n")
    proc = interruptible("run", str(path), "--out", str(out))
    time.sleep(2.0)
    proc.send_signal(signal.SIGINT)
    assert_interrupted(proc, out)


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
@pytest.mark.slow
def test_signal_inside_mujoco_leaves_nothing(tmp_path: Path, sig: int) -> None:
    """The signal arrives once MuJoCo runs (its progress line says so): exit 130, no folder.
    MuJoCo alone: it starts at once, and the 2000-time-unit window keeps it running."""
    out = tmp_path / "run"
    path = write_scenario(tmp_path, "t_end = 60.0\n", "t_end = 2000.0\n")
    proc = interruptible("run", str(path), "--engines", "mujoco", "--out", str(out))
    assert proc.stderr is not None
    for line in proc.stderr:  # ends if the process does
        if "| mujoco: started" in line:
            break
    proc.send_signal(sig)
    assert_interrupted(proc, out)


def test_reference_only_as_printed(tmp_path: Path) -> None:
    out = tmp_path / "ref"
    proc = feeddrive(
        "run",
        "--preset",
        "cycloidal-v0.04",
        "--engines",
        "reference:as-printed",
        "--out",
        str(out),
        "--no-plot",
    )
    assert proc.returncode == 0, proc.stderr
    assert (out / "reference.csv").is_file() and not (out / "mujoco.csv").exists()
    summary = json.loads((out / "summary.json").read_text())
    assert list(summary["engines"]) == ["reference:as-printed"]


def test_diverging_run_is_one_line_error(tmp_path: Path) -> None:
    """An RK4 step of 0.2 is ~5 / omega_max: beyond RK4's stability limit (2.8 / omega), so the
    MuJoCo run must diverge and stop with one line, writing nothing."""
    path = write_scenario(
        tmp_path, "t_end = 60.0\n", "t_end = 60.0\noutput_step = 0.2\ntimestep = 0.2\n"
    )
    out = tmp_path / "out"
    proc = feeddrive("run", str(path), "--engines", "mujoco", "--out", str(out))
    assert_one_line_error(proc, "diverged")
    assert not out.exists() or not any(out.iterdir())


def test_program_draws_the_program_and_prints_its_facts(tmp_path: Path) -> None:
    out = tmp_path / "sc.png"
    proc = feeddrive("program", "--preset", "s-curve-v0.01", "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    # the preset's S-curve: T = 65, the limits reached (docs/programs.md), 7 segments
    assert "move time 65, peak speed 0.01, peak acceleration 0.0005, peak jerk 0.0001" in (
        proc.stdout
    )
    assert "7 breakpoints" in proc.stdout
    from matplotlib.image import imread

    img = imread(out)
    assert img.shape[0] > 500 and img.std() > 0.05  # a drawn figure, read back
    # a shaper given by mode is resolved before drawing
    proc = feeddrive("program", "--preset", "constant-acceleration-v0.01-zv", "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    assert "move time 80.1446" in proc.stdout  # T + pi / omega_d of mode 5


def test_program_bad_output_and_scenario_are_one_line_errors(tmp_path: Path) -> None:
    proc = feeddrive("program", "--preset", "s-curve-v0.01", "--out", str(tmp_path / "x.pdf"))
    assert_one_line_error(proc, "--out", ".png or .svg")
    assert proc.returncode == 2
    path = write_scenario(tmp_path, "duration = 20.0", "duration = 20.0\nshaper = 3")
    proc = feeddrive("program", str(path), "--out", str(tmp_path / "x.png"))
    assert_one_line_error(proc, "motion.shaper")
    assert not (tmp_path / "x.png").exists()


def test_second_run_into_a_folder_is_refused_or_replaces_it_whole(tmp_path: Path) -> None:
    out = tmp_path / "run"
    # the move and 5 time units after it: the folder's handling is the point
    short = write_scenario(tmp_path, "t_end = 60.0\n", "t_end = 25.0\n")
    args = ("run", str(short), "--no-plot", "--out", str(out))
    assert feeddrive(*args).returncode == 0
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    proc = feeddrive(*args, "--engines", "reference")
    assert proc.returncode == 2
    assert_one_line_error(proc, "--out", "not empty", "--replace")
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before  # untouched
    proc = feeddrive(*args, "--engines", "reference", "--replace")
    assert proc.returncode == 0, proc.stderr
    # replaced whole: the first run's mujoco.csv is gone, the summary lists what is there
    assert sorted(p.name for p in out.iterdir()) == [
        "reference.csv",
        "scenario.toml",
        "summary.json",
    ]
    assert list(json.loads((out / "summary.json").read_text())["engines"]) == [
        "reference:corrected"
    ]


@pytest.mark.parametrize(
    "out, fragment",
    [("", "empty path"), ("{tmp}/file/run", "is a file"), ("{tmp}/file", "is a file")],
)
def test_unusable_out_is_refused_before_the_run(tmp_path: Path, out: str, fragment: str) -> None:
    """The scenario would diverge in the run (exit 1, "diverged"): the --out error (exit 2) shows
    that --out is checked first."""
    (tmp_path / "file").write_text("not a folder")
    path = write_scenario(
        tmp_path, "t_end = 60.0\n", "t_end = 60.0\noutput_step = 0.2\ntimestep = 0.2\n"
    )
    proc = feeddrive("run", str(path), "--engines", "mujoco", "--out", out.format(tmp=tmp_path))
    assert proc.returncode == 2
    assert_one_line_error(proc, "--out", fragment)
    assert "Errno" not in proc.stderr


def test_budget_refusal_and_debug_keep_the_exit_codes(tmp_path: Path) -> None:
    path = write_scenario(tmp_path, "t_end = 60.0\n", "t_end = 1e7\n")
    proc = feeddrive("run", str(path), "--out", str(tmp_path / "a"))
    assert proc.returncode == 2
    assert_one_line_error(proc, "simulation.t_end", "budget", "--budget")
    proc = feeddrive("--debug", "run", str(path), "--out", str(tmp_path / "a"))
    assert proc.returncode == 2 and "Traceback" in proc.stderr
    assert proc.stderr.strip().splitlines()[-1].startswith("feeddrive: error: simulation.t_end")
    diverging = write_scenario(
        tmp_path, "t_end = 60.0\n", "t_end = 60.0\noutput_step = 0.2\ntimestep = 0.2\n"
    )
    proc = feeddrive(
        "--debug", "run", str(diverging), "--engines", "mujoco", "--out", str(tmp_path / "b")
    )
    assert proc.returncode == 1 and "diverged" in proc.stderr.strip().splitlines()[-1]
    assert not (tmp_path / "b").exists()
