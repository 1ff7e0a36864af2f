"""Validation of a scenario's sections, each raising one line that names the key.

Engine-neutral. :func:`feeddrive_mj.inputs.scenario.scenario_from_dict` calls these in file
order; each takes the section's table as read from TOML (or a dict in the same layout).
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

from feeddrive_mj.checks import ScenarioError, check_keys, key_name, number, text
from feeddrive_mj.inputs.machine import MACHINE_FIELDS, Machine
from feeddrive_mj.inputs.sections import Cutting, Motion, Simulation, Units
from feeddrive_mj.inputs.timescales import (
    DEFLECTION_BOUND,
    PROGRAM_MIN_STEPS,
    ProgramScales,
    load_deflection,
    program_scales,
)
from feeddrive_mj.motion import COMMON_KEYS, Family, MotionProgram, family
from feeddrive_mj.motion.shaper import parse_shapers

#: The sections of a scenario file.
SECTIONS = frozenset({"name", "machine", "motion", "cutting", "simulation", "units", "drive"})
REQUIRED_SECTIONS = ("machine", "motion", "simulation")
CUTTING_KEYS = frozenset({"f_cx", "f_cy"})
SIMULATION_KEYS = frozenset({"t_end", "output_step", "timestep", "rtol"})
UNIT_KEYS = frozenset({"length", "time", "force", "mass"})
#: The range of the reference's relative tolerance that SciPy honours as given: below
#: ``100 * eps`` ``scipy.integrate.solve_ivp`` would silently use ``100 * eps`` instead.
RTOL_RANGE = (100 * sys.float_info.epsilon, 1e-3)


def sections(data: Any) -> dict[str, Any]:
    """The top level: known sections only, the required ones present."""
    if not isinstance(data, dict):
        raise ScenarioError(f"scenario: must be a table of sections, got {type(data).__name__}")
    unknown = sorted(set(data) - SECTIONS, key=str)
    if unknown:
        raise ScenarioError(
            f"{key_name(unknown[0])}: unknown section; allowed are {', '.join(sorted(SECTIONS))}"
        )
    for required in REQUIRED_SECTIONS:
        if required not in data:
            raise ScenarioError(f"[{required}]: missing section (required)")
    return data


def machine(table: Any) -> Machine:
    """``[machine]``: every key required, each by its rule; the table fits on the base."""
    mt = check_keys("machine", table, set(MACHINE_FIELDS))
    missing = [k for k in MACHINE_FIELDS if k not in mt]
    if missing:
        raise ScenarioError(f"machine.{missing[0]}: missing key ({MACHINE_FIELDS[missing[0]][0]})")
    m = Machine(**{k: number(f"machine.{k}", mt[k], MACHINE_FIELDS[k][2]) for k in MACHINE_FIELDS})
    if m.c > m.l:
        raise ScenarioError(
            f"machine.c: the cutting point must lie on the table, 0 <= c <= l = a + b = "
            f"{m.l:g}, got {m.c:g}"
        )
    if m.l >= m.L:
        raise ScenarioError(
            f"machine.a: the table length l = a + b = {m.l:g} must be less than "
            f"the base length L = {m.L:g}"
        )
    return m


def motion(table: Any, m: Machine, base_dir: Path | None = None) -> Motion:
    """``[motion]``: the profile's family validates its own keys, ``shaper`` the shapers; the
    table stays on the base. File paths are relative to ``base_dir`` (the scenario file's
    folder)."""
    if not isinstance(table, dict):
        raise ScenarioError(f"motion: must be a table of keys, got {table!r}")
    if "profile" not in table:
        raise ScenarioError("motion.profile: missing key")
    fam = family(table["profile"])
    own = {k: v for k, v in table.items() if k not in COMMON_KEYS and k != "shaper"}
    shapers = parse_shapers(table["shaper"]) if "shaper" in table else ()
    for key in fam.path_keys & set(own):
        own[key] = _path(key, own[key], base_dir)
    if fam.endpoints is not None:
        for k in ("s_start", "s_end"):
            if k in table:
                raise ScenarioError(
                    f"motion.{k}: not a key of profile {fam.profile}; the travel comes from "
                    f"its samples ({', '.join(sorted(fam.path_keys))})"
                )
        options = fam.parse(own)
        s_start, s_end = fam.endpoints(options)
        base = _check_extent(fam, options, m)
        motion = Motion(fam.profile, s_start, s_end, tuple(options.items()), shapers)
        return motion.with_program(base) if not shapers else motion
    for k in COMMON_KEYS:
        if k not in table:
            raise ScenarioError(f"motion.{k}: missing key")
    s_start = number("motion.s_start", table["s_start"], "real")
    s_end = number("motion.s_end", table["s_end"], "real")
    if s_start == s_end:
        raise ScenarioError("motion.s_end: must differ from motion.s_start (no travel)")
    options = fam.parse(own)
    for key, s in (("s_start", s_start), ("s_end", s_end)):
        # s is monotone between s_start and s_end, so checking both ends covers the whole travel
        # (and a shaped program: its s is a weighted mean of the base's, all weights > 0).
        if off_base(s, m):
            raise ScenarioError(
                f"motion.{key}: the table must stay on the base, 0 <= s <= L - l = "
                f"{m.L - m.l:g}, got {s:g}"
            )
    return Motion(fam.profile, s_start, s_end, tuple(options.items()), shapers)


def _path(key: str, value: Any, base_dir: Path | None) -> str:
    """A file key's value as a path, relative ones joined to the scenario file's folder."""
    if not isinstance(value, str) or not value.strip():
        raise ScenarioError(f"motion.{key}: must be a path to a file, got {value!r}")
    path = Path(value)
    if not path.is_absolute() and base_dir is not None:
        path = Path(base_dir) / path
    return str(path)


#: How far past an end of the base (in units of L) a position may lie and still count as on
#: it: a few rounding errors of the spline or of ``s + l`` (a move that touches s = L - l
#: exactly evaluates there to within an ulp or two of it).
ON_BASE_TOLERANCE = 16 * sys.float_info.epsilon


def off_base(s: float, m: Machine) -> bool:
    """Whether the table at ``s`` leaves the base, 0 <= s <= L - l (to within rounding)."""
    tol = ON_BASE_TOLERANCE * m.L
    return s < -tol or s + m.l > m.L + tol


def _check_extent(fam: Family, options: dict[str, Any], m: Machine) -> MotionProgram:
    """A program whose travel may reverse stays on the base: V keeps one sign on each piece,
    so the extremes of s lie at the ends of the move and at the pieces' ends inside it.
    Returns the (unshaped) program it built."""
    prog = fam.program(None, None, options)
    points = [(prog.s_start, 0.0), (prog.s_end, prog.duration)]
    for i, piece in enumerate(prog.pieces[1:-1], start=1):
        points.append((float(prog.evaluate(piece.t0, piece=i)[0]), piece.t0))
    for s, t in points:
        if off_base(s, m):
            key = sorted(fam.path_keys)[0] if fam.path_keys else "s_end"
            raise ScenarioError(
                f"motion.{key}: the move leaves the base, 0 <= s <= L - l = {m.L - m.l:g}; "
                f"it reaches s = {s:.6g} at t = {t:.6g}"
            )
    return prog


def cutting(table: Any) -> Cutting:
    """``[cutting]`` (optional): constant forces, any finite value."""
    ct = check_keys("cutting", table, CUTTING_KEYS)
    return Cutting(**{k: number(f"cutting.{k}", v, "real") for k, v in ct.items()})


def loads(m: Machine, mo: Motion, cu: Cutting) -> ProgramScales:
    """The program's time scales, with its loads kept within what the model describes.

    The static deflection estimate of :func:`.timescales.load_deflection` must stay below
    ``DEFLECTION_BOUND * L``; the error names the key of the largest load.
    """
    scales = program_scales(mo)
    deflection, key, load = load_deflection(m, scales, cu)
    if not deflection <= DEFLECTION_BOUND * m.L:
        cutting = load.get("cutting.f_cx", 0.0) + load.get("cutting.f_cy", 0.0)
        raise ScenarioError(
            f"{key}: the loads (the program's {load[scales.key]:.3g}, gravity "
            f"{load.get('machine.g', 0.0):.3g}, cutting {cutting:.3g}) would deflect the "
            f"machine's springs by about {deflection:.3g}, more than {DEFLECTION_BOUND:g} L = "
            f"{DEFLECTION_BOUND * m.L:.3g}: beyond what the model describes"
        )
    return scales


def simulation(table: Any) -> Simulation:
    """``[simulation]``, its own rules: the keys, numbers > 0, a tolerance SciPy keeps, an
    output step within the window (what depends on the program: :func:`window`)."""
    st = check_keys("simulation", table, SIMULATION_KEYS)
    if "t_end" not in st:
        raise ScenarioError("simulation.t_end: missing key (end of the observed window)")
    sim = Simulation(**{k: number(f"simulation.{k}", v, "pos") for k, v in st.items()})
    lo, hi = RTOL_RANGE
    if sim.rtol is not None and not lo <= sim.rtol <= hi:
        raise ScenarioError(f"simulation.rtol: must lie in [{lo:.6g}, {hi:g}], got {sim.rtol:g}")
    if sim.output_step is not None and sim.output_step > sim.t_end / 10:
        raise ScenarioError(
            f"simulation.output_step: must be at most t_end / 10 = {sim.t_end / 10:g}"
        )
    return sim


def window(sim: Simulation, mo: Motion, scales: ProgramScales) -> Simulation:
    """The window against the (resolved) program: past the stop, and a given time step that
    divides the output step and resolves the program."""
    if sim.t_end <= mo.T:
        raise ScenarioError(
            f"simulation.t_end: must exceed the travel time T = {mo.T:g}, got {sim.t_end:g}"
        )
    if sim.timestep is not None:
        _timestep(sim, scales)
    return sim


def _timestep(sim: Simulation, scales: ProgramScales) -> None:
    """The given time step divides the output step and resolves the program's time scale."""
    dt_out = sim.output_step
    if dt_out is None:
        raise ScenarioError("simulation.timestep: give simulation.output_step as well")
    ratio = dt_out / sim.timestep
    if ratio < 1 - 1e-9 or abs(ratio - round(ratio)) > 1e-6 * ratio:
        raise ScenarioError(
            f"simulation.timestep: must divide simulation.output_step = {dt_out:g} "
            f"a whole number of times, got {sim.timestep:g}"
        )
    h_max = scales.tau / PROGRAM_MIN_STEPS
    if sim.timestep > h_max:
        raise ScenarioError(
            f"simulation.timestep: must resolve the program's shortest time scale "
            f"{scales.tau:.3g} (set by {scales.key}) with {PROGRAM_MIN_STEPS} steps or more, "
            f"i.e. be <= {h_max:.3g}, got {sim.timestep:g}"
        )


def units(table: Any) -> Units:
    """``[units]`` (optional): non-empty string labels."""
    ut = check_keys("units", table, UNIT_KEYS)
    return Units(**{k: text(f"units.{k}", v) for k, v in ut.items()})


def name(value: Any) -> str:
    """``name``: a non-empty string a UTF-8 file can hold."""
    return text("name", value)
