"""The commands of ``feeddrive``: each resolves its inputs and calls one room's function."""

from __future__ import annotations

import argparse
import contextlib
import os
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING

from feeddrive_mj.cli.parser import EXIT_FAILED

if TYPE_CHECKING:
    from feeddrive_mj.inputs.scenario import Scenario
    from feeddrive_mj.viz.video.options import VideoOptions


@contextlib.contextmanager
def environment(args: argparse.Namespace) -> Iterator[None]:
    """The command's choices that worker processes inherit through the environment (the
    reference's integrator, ``--reference-integrator``), set for the command and restored
    after it."""
    from feeddrive_mj import engines

    choice = getattr(args, "reference_integrator", None)
    if choice is None:
        yield
        return
    before = os.environ.get(engines.REFERENCE_INTEGRATOR_ENV)
    os.environ[engines.REFERENCE_INTEGRATOR_ENV] = choice
    try:
        yield
    finally:
        if before is None:
            os.environ.pop(engines.REFERENCE_INTEGRATOR_ENV, None)
        else:
            os.environ[engines.REFERENCE_INTEGRATOR_ENV] = before


def _scenario(args: argparse.Namespace) -> Scenario:
    from feeddrive_mj.runs.runner import resolve_scenario

    return resolve_scenario(args.preset if args.preset else Path(args.scenario))


def cmd_run(args: argparse.Namespace) -> int:
    """``feeddrive run``; returns the exit status."""
    from feeddrive_mj import engines
    from feeddrive_mj.runs.output import check_target
    from feeddrive_mj.runs.runner import run

    scenario = _scenario(args)
    check_target(args.out, replace=args.replace)  # an unusable --out fails before the run
    if args.mujoco_path is not None:  # the environment: worker processes inherit the choice
        os.environ[engines.MUJOCO_PATH_ENV] = args.mujoco_path
    result = run(
        scenario,
        engines=args.engines,
        budget=args.budget,
        progress=True,
    )
    result.settle_tolerance = args.settle_tolerance
    written = result.write(args.out, plot=not args.no_plot, replace=args.replace)
    for name, dt in result.timings.items():
        print(f"{result.scenario.name}: {name} {dt:.2f} s")
    print(f"wrote {', '.join(sorted(written))} to {args.out}")
    return 0


def cmd_presets(args: argparse.Namespace) -> int:
    """``feeddrive presets``; returns the exit status."""
    from feeddrive_mj.inputs.presets import PRESETS
    from feeddrive_mj.runs.scenarios import preset

    if args.show:
        preset(args.show)  # validates the name with a one-line error
        sys.stdout.write(PRESETS[args.show].toml())
        return 0
    width = max(len(n) for n in PRESETS)
    for name, p in PRESETS.items():
        print(f"{name:<{width}}  {p.figures}")
    return 0


def cmd_reproduce(args: argparse.Namespace) -> int:
    """``feeddrive reproduce``; returns the exit status."""
    from feeddrive_mj.paper.reproduce import reproduce

    report = reproduce(
        args.out,
        replace=args.replace,
        video=args.video,
        workers=args.workers,
        sensitivity=not args.no_sensitivity,
        engines=args.engines,
    )
    print(f"report: {report}")
    return 0


def cmd_video(args: argparse.Namespace) -> int:
    """``feeddrive video``; returns the exit status."""
    from feeddrive_mj.runs.output import check_writable_parent
    from feeddrive_mj.runs.runner import run
    from feeddrive_mj.viz.video.options import VideoOptions, check_options
    from feeddrive_mj.viz.video.render import render_video

    options = VideoOptions(
        magnify=args.magnify, fps=args.fps, size=args.size, speed=args.speed, camera=args.camera
    )
    if args.engines is not None and (args.compare or args.mode is not None or args.at is not None):
        from feeddrive_mj.checks import ScenarioError

        raise ScenarioError("engines: for the run video only (not with --compare or --mode)")
    if args.compare:
        if args.mode is not None or args.at is not None:
            from feeddrive_mj.checks import ScenarioError

            option = "--mode" if args.mode is not None else "--at"
            raise ScenarioError(f"{option}: not with --compare (a mode's video is of one scenario)")
        check_options(args.out, options)
        check_writable_parent(args.out)
        return _compare_video(args, options)
    scenario = _scenario(args)
    check_options(args.out, options)  # bad options and a missing GL backend fail before the run
    check_writable_parent(args.out)
    if args.mode is not None or args.at is not None:
        return _mode_video(args, scenario, options)
    result = run(scenario, engines=args.engines, budget=args.budget, progress=True)
    facts = render_video(result, args.out, options)
    print(
        f"wrote {facts['path']} ({facts['frames']} frames, "
        f"magnification {facts['magnification']:.3g})"
    )
    return 0


def _mode_video(args: argparse.Namespace, scenario: Scenario, options: VideoOptions) -> int:
    """``feeddrive video --mode N --at S``: one linear mode, animated."""
    from feeddrive_mj.checks import ScenarioError
    from feeddrive_mj.runs.modes import modes_at
    from feeddrive_mj.viz.video.mode import check_mode, render_mode_video

    if args.mode is None or args.at is None:
        raise ScenarioError("mode: --mode N and --at S go together (mode N at table position S)")
    modes = modes_at(scenario, args.at)
    check_mode(modes, args.mode, args.at)
    facts = render_mode_video(scenario, args.at, args.mode, modes, args.out, options)
    print(
        f"wrote {facts['path']} ({facts['frames']} frames, mode {facts['mode']['number']}: "
        f"{facts['mode']['label']}, magnification {facts['magnification']:.3g})"
    )
    return 0


def cmd_modes(args: argparse.Namespace) -> int:
    """``feeddrive modes``; returns the exit status."""
    from feeddrive_mj import engines as engine_registry
    from feeddrive_mj.runs.modes import (
        check_map_cost,
        map_positions,
        modes_map,
        summary_lines,
    )
    from feeddrive_mj.runs.output import MODES_FILES, check_target

    scenario = _scenario(args)
    check_target(args.out, args.replace, MODES_FILES)  # an unusable --out fails before the map
    engines = engine_registry.select(args.engines)
    engine_registry.refuse_servo(engines, scenario)  # an engine without the servo drive
    cost = check_map_cost(args.positions, args.at, engines, args.budget)  # before any position
    positions = map_positions(scenario, at=args.at, count=args.positions)
    print(
        f"modes: {cost} linearizations ({len(positions)} positions x {len(engines)} engines)",
        file=sys.stderr,
    )
    result = modes_map(scenario, positions, engines, workers=args.workers or 1)
    written = result.write(args.out, replace=args.replace)
    print("\n".join(summary_lines(result)))
    print(f"wrote {', '.join(sorted(written))} to {args.out}")
    return 0


def cmd_program(args: argparse.Namespace) -> int:
    """``feeddrive program``; returns the exit status."""
    from feeddrive_mj.viz.program import save_program_figure

    f = save_program_figure(_scenario(args), args.out)
    print(
        f"{f['profile']}: move time {f['move_time']:.6g}, peak speed {f['peak_speed']:.6g}, "
        f"peak acceleration {f['peak_acceleration']:.6g}, peak jerk {f['peak_jerk']:.6g}, "
        f"{f['breakpoints']} breakpoints"
    )
    print(f"wrote {f['path']}")
    return 0


def cmd_sweep(args: argparse.Namespace) -> int:
    """``feeddrive sweep``; returns the exit status."""
    from feeddrive_mj.inputs.sweep import load_sweep
    from feeddrive_mj.runs.executor import check_address, probe
    from feeddrive_mj.runs.scenarios import MODES
    from feeddrive_mj.runs.sweep import run_sweep

    if args.scheduler not in (None, "local"):
        check_address(args.scheduler)
        if args.workers is not None:
            raise ValueError(
                "--workers: not used with --scheduler ADDRESS (the cluster has its own)"
            )
        probe(args.scheduler)  # an address that does not answer fails before anything else
    # every point validated now, before anything runs
    sweep = load_sweep(args.sweep_file, budget=args.budget, modes=MODES)
    report = run_sweep(
        sweep,
        args.out,
        args.engines,
        workers=args.workers,
        scheduler=args.scheduler,
        keep_histories=args.keep_histories,
        progress=not args.no_progress,
        figures=not args.no_figures,
        budget=args.budget,
        replace=args.replace,
        announce=lambda line: print(line, file=sys.stderr),
    )
    print(
        f"sweep: {report.n_points} points x {report.n_engines} engines: ran {report.ran}, "
        f"skipped {report.skipped} finished before, {report.errors} error rows"
    )
    for text, count in report.causes.items():
        print(f"sweep: {count} error rows: {text}", file=sys.stderr)
    for engine, fits in report.fits.items():
        fit = fits.get("h1_after_stop_10")
        if fit is not None:
            print(
                f"{engine}: h1_after_stop_10 ~ {sweep.axes[0]}^p, p = {fit['exponent']:.4g} "
                f"+- {fit['exponent_stderr']:.2g} (r2 {fit['r2']:.4f}, {fit['n']} points)"
            )
    if report.written:
        print(f"wrote {', '.join(sorted({p.name for p in report.written}))} to {args.out}")
    if report.interrupted:
        raise KeyboardInterrupt
    return EXIT_FAILED if report.errors else 0


def _compare_video(args: argparse.Namespace, options: VideoOptions) -> int:
    """``feeddrive video --compare A B``: two programs side by side."""
    from feeddrive_mj.runs.runner import resolve_scenario, run_many
    from feeddrive_mj.viz.video.compare import check_comparable, check_size, render_comparison

    check_size(args.size)
    scenarios = [resolve_scenario(s) for s in args.compare]
    check_comparable(*scenarios)  # different machines fail before the runs
    a, b = run_many(scenarios, "mujoco", workers=2, budget=args.budget)
    facts = render_comparison(a, b, args.out, options)
    print(
        f"wrote {facts['path']} ({facts['frames']} frames from t = {facts['t_start']:g}, "
        f"magnification {facts['magnification']:.3g})"
    )
    return 0


def cmd_design(args: argparse.Namespace) -> int:
    """``feeddrive design``; returns the exit status."""
    from feeddrive_mj.checks import ScenarioError
    from feeddrive_mj.design.report import design, summary_lines
    from feeddrive_mj.design.settings import Settings

    if args.optimize_band is not None and not args.optimize:
        raise ScenarioError("--optimize-band: only with --optimize (it sets the optimizer's band)")
    confirm = {} if args.confirm is None else {"confirm": args.confirm}
    settings = Settings(
        optimize_band=args.optimize_band or 0.0,
        robustness=not args.no_robustness,
        settle_tolerance=args.settle_tolerance,
        **confirm,
    )
    scenario = _scenario(args)
    written = design(
        scenario,
        args.out,
        args.engines,
        settings,
        args.optimize,
        workers=args.workers,
        replace=args.replace,
        budget=args.budget,
    )
    for line in summary_lines(written["design.json"]):
        print(line)
    print(f"wrote {', '.join(sorted(written))} to {args.out}")
    return 0


#: Command name -> function (the parser's subcommands, :data:`.parser.SUBPARSERS`).
def cmd_view(args: argparse.Namespace) -> int:
    """``feeddrive view``; returns the exit status (Ctrl-C: 130, by the caller)."""
    from feeddrive_mj.runs.view import replay_target
    from feeddrive_mj.viz.view.studio import check_host, check_port, serve

    check_host(args.host)  # a refused host or port fails before any run
    check_port(args.port)
    result = replay_target(args.target, args.preset, budget=args.budget)
    serve(
        result,
        host=args.host,
        port=args.port,
        open_browser=args.open,
        magnify=args.magnify,
        speed=args.speed,
    )
    return 0


COMMANDS = {
    "run": cmd_run,
    "presets": cmd_presets,
    "reproduce": cmd_reproduce,
    "video": cmd_video,
    "modes": cmd_modes,
    "program": cmd_program,
    "sweep": cmd_sweep,
    "design": cmd_design,
    "view": cmd_view,
}
