"""The argument parser of ``feeddrive``: one function per command's arguments."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import NoReturn

#: Exit status (docs/reliability.md): usage or input error, a run that failed, interrupted.
EXIT_BAD_INPUT = 2
EXIT_FAILED = 1
EXIT_INTERRUPTED = 130


class _Parser(argparse.ArgumentParser):
    """``ArgumentParser`` whose usage errors are one line too (``--help`` shows the usage)."""

    def error(self, message: str) -> NoReturn:
        msg = " ".join(message.split())
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {msg} (see {self.prog} --help)\n")


def _int_at_least(text: str, low: int) -> int:
    """An integer >= ``low`` from an argument, or argparse's error."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be an integer >= {low}, got {text!r}") from None
    if value < low:
        raise argparse.ArgumentTypeError(f"must be an integer >= {low}, got {value}")
    return value


def _positive_int(text: str) -> int:
    """argparse type: an integer >= 1."""
    return _int_at_least(text, 1)


def _nonnegative_int(text: str) -> int:
    """argparse type: an integer >= 0."""
    return _int_at_least(text, 0)


def _positive_float(text: str) -> float:
    """argparse type: a finite number > 0."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a number > 0, got {text!r}") from None
    if not (value > 0 and value < float("inf")):
        raise argparse.ArgumentTypeError(f"must be a finite number > 0, got {text!r}")
    return value


def _out_path(text: str) -> Path:
    """argparse type: a path that is not empty (``--out ''`` would mean the current folder)."""
    if not text.strip():
        raise argparse.ArgumentTypeError("must name a folder or file, got an empty path")
    return Path(text)


def _add_budget_arg(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--budget",
        type=_positive_float,
        default=1.0,
        metavar="X",
        help="allow X times the default budget of steps and memory (docs/reliability.md)",
    )


def _add_replace_arg(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--replace",
        action="store_true",
        help="replace the folder of an earlier run of this command whole",
    )


def _band(text: str) -> float:
    """argparse type: a relative frequency error 0 <= B < 0.5 (the design's range)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a number in [0, 0.5), got {text!r}") from None
    if not 0.0 <= value < 0.5:
        raise argparse.ArgumentTypeError(f"must be a number in [0, 0.5), got {text!r}")
    return value


def _add_scenario_args(p: argparse.ArgumentParser) -> argparse._MutuallyExclusiveGroup:
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("scenario", nargs="?", metavar="SCENARIO.toml", help="scenario file (TOML)")
    g.add_argument("--preset", metavar="NAME", help="a built-in scenario (see `presets`)")
    return g


def _positions(text: str) -> list[float]:
    """argparse type: positions separated by commas, e.g. ``0.1,0.4,0.7``."""
    try:
        values = [float(x) for x in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"must be numbers separated by commas, e.g. 0.1,0.4, got {text!r}"
        ) from None
    return values


def _engine_list(text: str) -> list[str]:
    """argparse type: registry names separated by commas (``feeddrive_mj.engines.select``)."""
    from feeddrive_mj import engines
    from feeddrive_mj.checks import ScenarioError

    try:
        return engines.select(text)
    except ScenarioError as exc:
        raise argparse.ArgumentTypeError(str(exc).removeprefix("engines: ")) from None


def _add_engine_args(
    p: argparse.ArgumentParser, default: str | None = None, note: str = ""
) -> None:
    from feeddrive_mj import engines

    names = ", ".join([*engines.REGISTRY, *engines.ALIASES])
    default = default or ",".join(engines.DEFAULT)
    p.add_argument(
        "--engines",
        type=_engine_list,
        default=None,
        metavar="E1,E2",
        help=f"engines, separated by commas: {names} (default {default}){note}",
    )
    _add_integrator_arg(p)


def _add_integrator_arg(p: argparse.ArgumentParser) -> None:
    from feeddrive_mj import engines

    p.add_argument(
        "--reference-integrator",
        choices=engines.REFERENCE_INTEGRATORS,
        default=None,
        help="the reference's DOP853: CyRK's compiled one or SciPy's (default: the scenario's "
        f"simulation.reference_integrator, else cyrk; also ${engines.REFERENCE_INTEGRATOR_ENV})",
    )


def _add_workers_arg(
    p: argparse.ArgumentParser, what: str = "worker processes (default: cores)"
) -> None:
    p.add_argument("--workers", type=_positive_int, default=None, metavar="N", help=what)


def _run(sub) -> None:
    from feeddrive_mj import engines

    p = sub.add_parser("run", help="run one scenario on the engines and write CSV, JSON, PNG")
    _add_scenario_args(p)
    _add_engine_args(p)
    p.add_argument("--out", required=True, type=_out_path, metavar="DIR", help="output folder")
    p.add_argument(
        "--replace", action="store_true", help="replace the folder of an earlier run whole"
    )
    p.add_argument("--no-plot", action="store_true", help="skip response.png and report.html")
    p.add_argument(
        "--settle-tolerance",
        type=_positive_float,
        default=None,
        metavar="X",
        help="a servo drive's settling band, a fraction of the travel (default 1e-3)",
    )
    p.add_argument(
        "--mujoco-path",
        choices=engines.MUJOCO_PATHS,
        default=None,
        help="MuJoCo implementation: compiled (native), the Python definition, or auto (default;"
        f" also ${engines.MUJOCO_PATH_ENV})",
    )
    _add_budget_arg(p)


def _presets(sub) -> None:
    p = sub.add_parser("presets", help="list the built-in scenarios, or print one")
    p.add_argument("--show", metavar="NAME", help="print this preset as a scenario file")


def _reproduce(sub) -> None:
    p = sub.add_parser("reproduce", help="the main job: every paper preset, figures and report")
    p.add_argument("--out", type=_out_path, default=Path("out/reproduce"), metavar="DIR")
    _add_replace_arg(p)
    p.add_argument("--video", action="store_true", help="also write a video for each preset")
    _add_workers_arg(p)
    p.add_argument(
        "--no-sensitivity",
        action="store_true",
        help="skip the M / mu sensitivity runs of the claims (faster)",
    )
    _add_engine_args(
        p,
        "mujoco,reference:corrected,reference:as-printed",
        "; with reference:corrected and mujoco, on which the claims are judged",
    )


def _video(sub) -> None:
    p = sub.add_parser("video", help="render the MuJoCo run (or a mode) offscreen to MP4 or GIF")
    _add_scenario_args(p).add_argument(
        "--compare",
        nargs=2,
        metavar=("A.toml", "B.toml"),
        help="two programs side by side on the same machine (scenario files or presets)",
    )
    p.add_argument(
        "--out", required=True, type=_out_path, metavar="FILE", help="FILE.mp4 or FILE.gif"
    )
    p.add_argument("--magnify", type=float, default=None, metavar="X", help="deflection factor")
    p.add_argument("--fps", type=int, default=30, metavar="N")
    p.add_argument("--size", default="1280x720", metavar="WxH")
    p.add_argument("--speed", type=float, default=None, metavar="R", help="sim time per second")
    p.add_argument("--camera", default=None, metavar="NAME")
    p.add_argument(
        "--mode",
        type=_positive_int,
        default=None,
        metavar="N",
        help="animate linear mode N (1 = slowest) instead of the run; needs --at",
    )
    p.add_argument(
        "--at", type=float, default=None, metavar="S", help="with --mode: the held table position"
    )
    _add_engine_args(
        p, note="; the first simulator poses the machine, a second one (else a reference) is the "
        "ghost; not with --mode or --compare",
    )  # fmt: skip
    _add_budget_arg(p)


def _modes(sub) -> None:
    p = sub.add_parser(
        "modes", help="natural frequencies along the travel (servo: closed-loop poles), shapes, FRF"
    )
    _add_scenario_args(p)
    g = p.add_mutually_exclusive_group()
    g.add_argument(
        "--at", type=_positions, default=None, metavar="S1,S2,...", help="held table positions"
    )
    g.add_argument(
        "--positions",
        type=_positive_int,
        default=None,
        metavar="N",
        help="N positions evenly over 0 .. L - l (default 41)",
    )
    _add_engine_args(p)
    _add_workers_arg(p, "processes, one engine each (default: 1)")
    p.add_argument("--out", required=True, type=_out_path, metavar="DIR", help="output folder")
    _add_replace_arg(p)
    _add_budget_arg(p)


def _program(sub) -> None:
    p = sub.add_parser("program", help="draw the motion program: s, V, a, jerk and breakpoints")
    _add_scenario_args(p)
    p.add_argument(
        "--out", required=True, type=_out_path, metavar="FILE", help="FILE.png or FILE.svg"
    )


def _sweep(sub) -> None:
    """The ``sweep`` command's options (docs/sweep.md)."""
    p = sub.add_parser("sweep", help="run a parameter sweep: local processes or a Dask cluster")
    p.add_argument("sweep_file", type=Path, metavar="SWEEP.toml", help="sweep file (docs/sweep.md)")
    p.add_argument("--out", required=True, type=_out_path, metavar="DIR", help="output folder")
    _add_engine_args(p)
    _add_workers_arg(p)
    p.add_argument(
        "--scheduler", default=None, metavar="ADDRESS", help="Dask: 'local' or tcp://HOST:PORT"
    )
    p.add_argument("--keep-histories", action="store_true", help="also write runs/<run_id>/")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--no-figures", action="store_true", help="skip the sweep's figures")
    _add_replace_arg(p)
    _add_budget_arg(p)


def _design(sub) -> None:
    p = sub.add_parser(
        "design", help="rank programs of the scenario's move time by residual vibration"
    )
    _add_scenario_args(p)
    p.add_argument("--out", required=True, type=_out_path, metavar="DIR", help="output folder")
    from feeddrive_mj import engines

    names = ", ".join([*engines.REGISTRY, *engines.ALIASES])
    p.add_argument(
        "--engines",
        type=_engine_list,
        default=None,
        metavar="E1,E2",
        help=f"the engines that rank, separated by commas: {names} (default: the corrected "
        "reference ranks and MuJoCo confirms its top --confirm, the given program and the "
        "paper's best; reference,mujoco ranks every candidate on both)",
    )
    p.add_argument(
        "--confirm",
        type=_nonnegative_int,
        default=None,
        metavar="N",
        help="without --engines: how many of the reference's best MuJoCo reruns (default 5; "
        "0: none)",
    )
    _add_integrator_arg(p)
    p.add_argument("--optimize", action="store_true", help="also tune the best program (SciPy)")
    p.add_argument(
        "--optimize-band",
        type=_band,
        default=None,
        metavar="B",
        help="with --optimize: tune for the worst of frequency errors -B, 0, +B (0 <= B < 0.5, "
        "e.g. 0.1; default 0)",
    )
    p.add_argument("--no-robustness", action="store_true", help="skip the robustness study")
    p.add_argument(
        "--settle-tolerance",
        type=_positive_float,
        default=None,
        metavar="X",
        help="a servo drive: the settling band the candidates are ranked by, a fraction of the "
        "travel (default 1e-3)",
    )
    _add_workers_arg(p)
    _add_replace_arg(p)
    _add_budget_arg(p)


def _view(sub) -> None:
    p = sub.add_parser("view", help="replay a run in 3D in the browser (MuJoCo Studio, local)")
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument(
        "target", nargs="?", metavar="RUN_DIR|SCENARIO.toml", help="a run folder or a scenario"
    )
    g.add_argument("--preset", metavar="NAME", help="a built-in scenario, run first")
    p.add_argument("--host", default="127.0.0.1", help="only 127.0.0.1 (or localhost) is allowed")
    p.add_argument("--port", type=int, default=0, help="TCP port (default: first free from 8080)")
    p.add_argument("--open", action="store_true", help="open the address in the browser")
    p.add_argument("--magnify", type=_positive_float, default=None, metavar="X")
    p.add_argument("--speed", type=_positive_float, default=None, metavar="R")
    _add_budget_arg(p)


#: Each command's arguments, in the order ``feeddrive --help`` lists them.
SUBPARSERS = (_run, _presets, _reproduce, _video, _modes, _program, _sweep, _design, _view)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser."""
    parser = _Parser(
        prog="feeddrive",
        description="Cheng & Shiu's feed-drive model: reference ODE and MuJoCo, side by side.",
    )
    parser.add_argument("--debug", action="store_true", help="show tracebacks on errors")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for add in SUBPARSERS:
        add(sub)
    return parser
