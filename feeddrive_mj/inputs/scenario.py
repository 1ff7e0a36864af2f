"""Scenario: the machine, the motion program, the cutting force and the run window.

Engine-neutral input shared by both engines. It imports the standard library and numpy only, so
that the reference can use it without touching MuJoCo.

A scenario file is TOML keyed by the paper's symbols (see ``docs/scenario.md``)::

    name = "my-run"            # optional
    [machine]                  # every key required
    m = 1.0 ...
    [motion]
    profile = "cycloidal"
    s_start = 0.4
    s_end = 0.8
    duration = 80.0            # or v_max: exactly one of the two
    [cutting]                  # optional; constant forces
    f_cx = 0.0
    f_cy = 0.0
    [simulation]
    t_end = 120.0
    # output_step, timestep, rtol: optional numerical settings (defaults from docs/convergence.md)
    [units]                    # optional labels for plots and CSV headers
    length = "L"
    time = "sqrt(m/k2)"
    force = "k2 L"

Any consistent unit system is allowed; the paper's results use its dimensionless set (eq 22).
Errors are :class:`ScenarioError` with a one-line message that names the key and what is allowed.

Rooms of :mod:`feeddrive_mj.inputs`: :mod:`.machine` (the machine's keys), :mod:`.sections`
(motion, cutting, simulation, units), :mod:`.validate` (one check per section), :mod:`.toml_text`
(writing), this module (the :class:`Scenario`, reading) and :mod:`.presets`.
"""

from __future__ import annotations

import codecs
import dataclasses
import functools
import math
import stat
import tomllib
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from feeddrive_mj.checks import ScenarioError, os_error_words
from feeddrive_mj.inputs import toml_text, validate
from feeddrive_mj.inputs.drive import DRIVE_FIELDS, Drive, parse_drive
from feeddrive_mj.inputs.machine import MACHINE_FIELDS, Machine
from feeddrive_mj.inputs.numerics import RunNumerics, grid_size, nice_floor
from feeddrive_mj.inputs.numerics import resolve as resolve_numerics
from feeddrive_mj.inputs.sections import (
    OUTPUT_POINTS_PER_PERIOD,
    RK4_STEPS_PER_PERIOD,
    Cutting,
    Motion,
    Simulation,
    Units,
)
from feeddrive_mj.inputs.timescales import ProgramScales
from feeddrive_mj.motion import MotionProgram
from feeddrive_mj.motion.shaper import with_modes

__all__ = [
    "MACHINE_FIELDS",
    "ModalProvider",
    "OUTPUT_POINTS_PER_PERIOD",
    "RK4_STEPS_PER_PERIOD",
    "Cutting",
    "Machine",
    "Motion",
    "Scenario",
    "ScenarioError",
    "Simulation",
    "Units",
    "RunNumerics",
    "grid_size",
    "load_scenario",
    "loads_scenario",
    "nice_floor",
    "scenario_from_dict",
    "uniform_grid",
]


@dataclass(frozen=True)
class Scenario:
    """One run: machine, motion program, cutting force, window and unit labels."""

    machine: Machine
    motion: Motion
    simulation: Simulation
    cutting: Cutting = field(default_factory=Cutting)
    units: Units = field(default_factory=Units)
    name: str = "scenario"
    #: ``[drive]``: a servo drive (docs/drive.md); None: the paper's ideal drive.
    drive: Drive | None = None

    def __post_init__(self) -> None:
        if not self.motion.resolved:  # no half-valid scenario: its program would not exist
            raise ScenarioError(
                "motion.shaper.mode: a Scenario needs every shaper's frequency; build it with "
                "scenario_from_dict or load_scenario and a modal provider (modes=)"
            )

    # ---------------------------------------------------------------- derived
    def program(self) -> MotionProgram:
        """The motion program (built once per motion, :meth:`Motion.program`)."""
        return self.motion.program()

    @functools.cached_property
    def numerics(self) -> RunNumerics:
        """The run's numerics, resolved once (:func:`.numerics.resolve`): time scale, output
        grid, RK4 step, breakpoints on the step grid, cost. What the budget, the engines and
        the outputs read."""
        return resolve_numerics(
            self.machine, self.motion, self.simulation, self.program(), None, _drive_scale(self)
        )

    @property
    def fastest_period(self) -> float:
        """``2 pi / Machine.natural_frequency_bound()`` [time]."""
        return self.numerics.fastest_period

    def program_scales(self) -> ProgramScales:
        """The program's shortest time scale and peaks (:func:`.timescales.program_scales`)."""
        return self.numerics.program

    def time_scale(self) -> tuple[float, str]:
        """The shortest time scale a run resolves [time] and the key that sets it: the
        machine's fastest period or the program's time scale, whichever is shorter."""
        return self.numerics.time_scale, self.numerics.time_scale_key

    def output_step(self) -> float:
        """Output grid spacing [time] (:attr:`numerics`)."""
        return self.numerics.output_step

    def substeps(self) -> int:
        """MuJoCo RK4 steps per output step (:attr:`numerics`)."""
        return self.numerics.substeps

    def timestep(self) -> float:
        """MuJoCo RK4 step [time], an exact divisor of the output step (:attr:`numerics`)."""
        return self.numerics.timestep

    def n_output(self) -> int:
        """Number of output samples, t = 0 .. t_end inclusive (:attr:`numerics`)."""
        return self.numerics.n_output

    def times(self) -> np.ndarray:
        """The uniform output grid ``k * output_step``, built by multiplication [time]."""
        return self.numerics.times()

    def replace(self, modes: ModalProvider | None = None, **sections: Any) -> Scenario:
        """A copy with sections replaced; keyword ``machine={'M': 0.1}`` updates single keys.

        The result is validated like a file (``modes``: the modal provider a new shaper's
        ``mode = N`` needs, :func:`scenario_from_dict`; the shapers of this scenario keep their
        resolved frequencies).
        """
        data = self.to_dict()
        for section, value in sections.items():
            if isinstance(value, dict) and isinstance(data.get(section), dict):
                data[section] = {**data[section], **value}
            else:
                data[section] = value
        return scenario_from_dict(data, modes=modes)

    # ---------------------------------------------------------------- serialisation
    def to_dict(self) -> dict[str, Any]:
        """Plain dict in the scenario-file layout (None values dropped)."""

        def clean(obj) -> dict[str, Any]:
            return {k: v for k, v in dataclasses.asdict(obj).items() if v is not None}

        out = {
            "name": self.name,
            "machine": clean(self.machine),
            "motion": self.motion.to_dict(),
            "cutting": clean(self.cutting),
            "simulation": clean(self.simulation),
            "units": clean(self.units),
        }
        if self.drive is not None:
            out["drive"] = self.drive.to_dict()
        return out

    def to_toml(self) -> str:
        """The scenario as a TOML scenario file (round-trips through :func:`load_scenario`)."""
        d = self.to_dict()
        comments: dict[str, Any] = {
            "machine": {k: f"{v[0]} [{v[1]}]" for k, v in MACHINE_FIELDS.items()}
        }
        if any(s.mode is not None for s in self.motion.shapers):
            comments["motion.shaper"] = [
                {"frequency": f"linear mode {s.mode} at s_end (resolved)"} if s.mode else {}
                for s in self.motion.shapers
            ]
        names = ("machine", "motion", "cutting", "simulation", "units", "drive")
        tables = {s: d[s] for s in names if s in d}
        if self.drive is not None:
            comments["drive"] = {k: f"{v[0]} [{v[1]}]" for k, v in DRIVE_FIELDS.items()}
        return toml_text.document({"name": d["name"]}, tables, comments)


def drive_time_scale(scenario: Scenario) -> tuple[float, str]:
    """The servo drive's shortest time scale [time] and the key that sets it (docs/drive.md).

    The axial mode's period ``2 pi / sqrt(k_a (1/m_d + 1/M))``; and, as ``2 pi tau`` (so that
    a real pole of time constant tau gets the steps a period gets), the velocity loop's
    ``m_d / K_v``, the position loop's ``1 / K_p``, the force lag ``tau_c`` and the friction's
    ``M v_s / (mu N)`` (its slope at rest acts as a damper mu N / v_s on the table).
    """
    dr, mc = scenario.drive, scenario.machine
    assert dr is not None
    scales = [
        (2.0 * math.pi / dr.axial_frequency(mc.M), "drive.k_a"),
        (2.0 * math.pi * dr.m_d / dr.K_v, "drive.K_v"),
        (2.0 * math.pi / dr.K_p, "drive.K_p"),
    ]
    if dr.lag:
        scales.append((2.0 * math.pi * dr.tau_c, "drive.tau_c"))
    load = mc.mu * (mc.M * mc.g + abs(scenario.cutting.f_cy))
    if load > 0.0:
        scales.append(
            (2.0 * math.pi * mc.M * dr.friction_velocity / load, "drive.friction_velocity")
        )
    return min(scales, key=lambda pair: pair[0])


def uniform_grid(t_end: float, step: float) -> np.ndarray:
    """The grid ``k * step``, k = 0 .. grid_size - 1, built by multiplication [time].

    Parameters
    ----------
    t_end : float
        Last time of the grid [time].
    step : float
        Grid spacing [time].
    """
    return np.arange(grid_size(t_end, step), dtype=float) * step


#: A modal provider: ``modes(scenario, s)``, the machine's oscillatory linear modes about the
#: static equilibrium with the table held at ``s``, sorted by frequency, each a mapping with
#: ``frequency`` [rad/time] and ``damping_ratio`` [-] (the scenario given has no shapers). The
#: layers above inject it (``feeddrive_mj.engines.reference_modes``: the corrected reference's);
#: this layer computes no modes of its own.
ModalProvider = Callable[["Scenario", float], Sequence[Mapping[str, float]]]


def scenario_from_dict(
    data: dict[str, Any],
    name: str = "scenario",
    base_dir: str | Path | None = None,
    modes: ModalProvider | None = None,
) -> Scenario:
    """Validate a scenario given as a dict in the file layout (:mod:`.validate`, in file order).

    ``base_dir``: the folder that relative file paths (``motion.file``) are read from, the
    scenario file's; None accepts absolute paths only. ``modes``: the modal provider that a
    shaper's ``mode = N`` is resolved with (its frequency and, unless given, its damping ratio
    at s_end); a scenario with such a shaper and no provider is refused with one line. The
    result is complete: its program, window and numerics are known and checked once.
    """
    data = validate.sections(data)
    machine = validate.machine(data["machine"])
    folder = None if base_dir is None else Path(base_dir)
    motion = validate.motion(data["motion"], machine, folder)
    cutting = validate.cutting(data.get("cutting", {}))
    simulation = validate.simulation(data["simulation"])
    units = validate.units(data.get("units", {}))
    label = validate.name(data.get("name", name))
    drive = parse_drive(data["drive"]) if "drive" in data else None
    if not motion.resolved:
        unshaped = dataclasses.replace(motion, shapers=())
        motion = _with_modes(
            Scenario(machine, unshaped, simulation, cutting, units, label, drive), motion, modes
        )
    scales = validate.loads(machine, motion, cutting)
    validate.window(simulation, motion, scales)
    sc = Scenario(machine, motion, simulation, cutting, units, label, drive)
    # the numerics from the scales validation found (computed once)
    sc.__dict__["numerics"] = resolve_numerics(
        machine, motion, simulation, motion.program(), scales, _drive_scale(sc)
    )
    return sc


def _drive_scale(scenario: Scenario) -> tuple[float, str] | None:
    return drive_time_scale(scenario) if scenario.drive is not None else None


def _with_modes(unshaped: Scenario, motion: Motion, modes: ModalProvider | None) -> Motion:
    """``motion`` with every shaper's ``mode = N`` filled in from the provider's modes at
    s_end (computed on the machine without the shapers: a held table's modes do not depend
    on the program); the mode number stays as a record."""
    if modes is None:
        raise ScenarioError(
            "motion.shaper.mode: resolving a mode needs the machine's linear modes; load the "
            "scenario with feeddrive_mj.load_scenario (or pass a modal provider, modes=)"
        )
    return dataclasses.replace(
        motion, shapers=with_modes(motion.shapers, modes(unshaped, motion.s_end))
    )


def load_scenario(path: str | Path, modes: ModalProvider | None = None) -> Scenario:
    """Read and validate a TOML scenario file (``modes``: see :func:`scenario_from_dict`).

    The file must be a regular file (a FIFO or device is refused before it is opened, so
    nothing waits on it) of at most :data:`MAX_FILE_BYTES`, in UTF-8 (a leading UTF-8 byte
    order mark is skipped; UTF-16 and binary files are refused by name).

    Raises
    ------
    ScenarioError
        One line naming the file or the key and what is allowed.
    """
    path = Path(path)
    return loads_scenario(
        read_text_file(path),
        name=path.stem,
        source=str(path),
        base_dir=path.parent.resolve(),
        modes=modes,
    )


#: The largest scenario file read [bytes] (a scenario is a few kilobytes).
MAX_FILE_BYTES = 1 << 20

_BOMS = {
    codecs.BOM_UTF32_LE: "UTF-32",
    codecs.BOM_UTF32_BE: "UTF-32",
    codecs.BOM_UTF16_LE: "UTF-16",
    codecs.BOM_UTF16_BE: "UTF-16",
}


def read_text_file(path: Path, what: str = "scenario file", suffix: str = ".toml") -> str:
    """The text of a small regular UTF-8 file (a ``what``), or a one-line ScenarioError naming
    it."""
    try:
        info = path.stat()
    except OSError as exc:
        raise ScenarioError(f"{path}: cannot read {what} ({os_error_words(exc)})") from None
    if stat.S_ISDIR(info.st_mode):
        raise ScenarioError(f"{path}: is a folder, not a {what}")
    if not stat.S_ISREG(info.st_mode):
        raise ScenarioError(f"{path}: not a regular file (a pipe or device); give a {suffix} file")
    if info.st_size > MAX_FILE_BYTES:
        raise ScenarioError(
            f"{path}: {info.st_size} bytes is too large for a {what} (at most {MAX_FILE_BYTES})"
        )
    try:
        with open(path, "rb") as fh:
            data = fh.read(MAX_FILE_BYTES + 1)
    except OSError as exc:
        raise ScenarioError(f"{path}: cannot read {what} ({os_error_words(exc)})") from None
    for bom, encoding in _BOMS.items():
        if data.startswith(bom):
            raise ScenarioError(f"{path}: is {encoding} text; save the {what} as UTF-8")
    data = data.removeprefix(codecs.BOM_UTF8)
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ScenarioError(
            f"{path}: not UTF-8 text (byte 0x{data[exc.start]:02x} at offset {exc.start}); "
            f"a {what} is a text file"
        ) from None
    if "\x00" in text:
        raise ScenarioError(f"{path}: not a text file (it holds NUL bytes)")
    return text


def loads_scenario(
    text: str,
    name: str = "scenario",
    source: str = "<string>",
    base_dir: str | Path | None = None,
    modes: ModalProvider | None = None,
) -> Scenario:
    """Parse and validate a scenario from TOML text (``base_dir``, ``modes``: see
    :func:`scenario_from_dict`)."""
    if not isinstance(text, str):
        raise ScenarioError(f"{source}: a scenario is TOML text, got {type(text).__name__}")
    try:
        data = tomllib.loads(text.removeprefix("\ufeff"))
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{source}: not valid TOML ({' '.join(str(exc).split())})") from None
    return scenario_from_dict(data, name=name, base_dir=base_dir, modes=modes)
