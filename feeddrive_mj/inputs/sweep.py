"""A sweep file: a base scenario and the axes of a parameter sweep, expanded into validated points.

A sweep file is TOML (docs/sweep.md)::

    [base]
    preset = "cycloidal-v0.01"     # or scenario = "base.toml" (relative to the sweep file)
    unset = ["motion.duration"]    # optional: keys of the base to drop
    "simulation.t_end" = 90.0      # optional overrides, by the scenario's dotted keys

    [sweep]
    mode = "grid"                  # "grid" (product, the default), "zip" or "sample"
    "motion.v_max" = [0.01, 0.02, 0.04]
    "machine.mu" = { start = 0.02, stop = 0.3, num = 5, spacing = "log" }
    # mode = "sample": n = 200, seed = 1, axes as { low = .., high = .., spacing = .. }
    # (a Latin hypercube, scipy.stats.qmc)

Every point's scenario is validated when the file is read, before anything runs; a bad point
is a one-line :class:`ScenarioError` naming the point, its values and the key. Each point
carries a run id: a hash of its scenario (everything but the name), so that a rerun of the
same scenario is recognised whatever the file around it.
"""

from __future__ import annotations

import dataclasses
import hashlib
import itertools
import json
import math
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from feeddrive_mj.checks import ScenarioError, check_keys, number
from feeddrive_mj.inputs.presets import preset
from feeddrive_mj.inputs.scenario import (
    ModalProvider,
    Scenario,
    load_scenario,
    scenario_from_dict,
)

#: Sections whose keys an axis or an override may name (``section.key``).
SECTIONS = ("machine", "motion", "cutting", "simulation", "units")
MODES = ("grid", "zip", "sample")
SPACINGS = ("linear", "log")
_BASE_KEYS = frozenset({"preset", "scenario", "unset"})
_MODE_KEYS = {"grid": frozenset({"mode"}), "zip": frozenset({"mode"})}
_MODE_KEYS["sample"] = frozenset({"mode", "n", "seed"})
_RANGE_KEYS = frozenset({"start", "stop", "num", "spacing"})
_SAMPLE_KEYS = frozenset({"low", "high", "spacing"})


@dataclass(frozen=True)
class SweepPoint:
    """One point of a sweep.

    Attributes
    ----------
    index : int
        Its place in the sweep (grid: the first axis varies slowest).
    values : tuple of (str, value)
        The swept keys and their values at this point, in axis order.
    scenario : Scenario
        The validated scenario (named ``<base name>-<run id>``).
    run_id : str
        :func:`scenario_id` of the scenario.
    """

    index: int
    values: tuple[tuple[str, Any], ...]
    scenario: Scenario
    run_id: str


@dataclass(frozen=True)
class Sweep:
    """A sweep file, read and expanded.

    Attributes
    ----------
    source : str
        Where it was read from (for messages).
    text : str
        The file's text (recorded with the results).
    base : dict
        The base scenario in the file layout, keys unset and overrides applied (validated
        with each point's values: a base may lack a key that an axis gives, such as
        ``motion.v_max`` after ``unset = ["motion.duration"]``).
    name : str
        The base scenario's name (each point is named ``<name>-<run id>``).
    mode : str
        One of :data:`MODES`.
    axes : tuple of str
        The swept dotted keys, in file order.
    points : tuple of SweepPoint
    """

    source: str
    text: str
    base: dict[str, Any]
    name: str
    mode: str
    axes: tuple[str, ...]
    points: tuple[SweepPoint, ...]


def scenario_id(scenario: Scenario) -> str:
    """A hash of the scenario's content (every section; the name excluded): 16 hex digits.

    Numbers enter by their shortest round-trip text (``repr``), so equal scenarios give equal
    ids in any process and on any machine.
    """
    data = {k: v for k, v in scenario.to_dict().items() if k != "name"}
    text = json.dumps(data, sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()[:16]


def load_sweep(path: str | Path, modes: ModalProvider | None = None) -> Sweep:
    """Read, expand and validate a sweep file (a ``scenario =`` path is relative to it;
    ``modes``: the modal provider of a shaper given by ``mode = N``, resolved once, when the
    base loads: the points keep its frequency).

    Raises
    ------
    ScenarioError
        One line naming the file, the key (and the point) and what is allowed.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ScenarioError(f"{path}: cannot read sweep file ({exc.strerror})") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{path}: not valid TOML ({exc})") from None
    try:
        return sweep_from_dict(
            data, base_dir=path.resolve().parent, source=str(path), text=text, modes=modes
        )
    except ScenarioError as exc:
        raise ScenarioError(f"{path}: {exc}") from None


def sweep_from_dict(
    data: Mapping[str, Any],
    base_dir: Path,
    source: str = "<sweep>",
    text: str = "",
    modes: ModalProvider | None = None,
) -> Sweep:
    """Expand and validate a sweep given as a dict in the file's layout (``modes``: see
    :func:`load_sweep`)."""
    if not isinstance(data, Mapping):
        raise ScenarioError("sweep file: must be a table with [base] and [sweep]")
    tables = check_keys("sweep file", dict(data), {"base", "sweep"})
    for name in ("base", "sweep"):
        if name not in tables:
            raise ScenarioError(f"[{name}]: missing table (required)")
    base, name = _base(tables["base"], base_dir, modes)
    mode, axes = _axes(tables["sweep"])
    rows = _sample(tables["sweep"], axes) if mode == "sample" else _combine(mode, axes)
    keys = tuple(axes)
    points, seen = [], {}
    for i, row in enumerate(rows):
        values = tuple(zip(keys, row, strict=True))
        where = f"point {i} ({', '.join(f'{k} = {v!r}' for k, v in values)})"
        try:
            sc = scenario_from_dict(apply(base, dict(values)), name=name, modes=modes)
        except ScenarioError as exc:
            raise ScenarioError(f"{where}: {exc}") from None
        rid = scenario_id(sc)
        if rid in seen:
            raise ScenarioError(f"{where}: the same scenario as point {seen[rid]} (run id {rid})")
        seen[rid] = i
        sc = dataclasses.replace(sc, name=f"{name}-{rid}")
        points.append(SweepPoint(i, values, sc, rid))
    return Sweep(source, text, base, name, mode, keys, tuple(points))


def apply(data: Mapping[str, Any], overrides: Mapping[str, Any]) -> dict[str, Any]:
    """A copy of a scenario dict (file layout) with ``section.key`` values set."""
    out = {k: dict(v) if isinstance(v, dict) else v for k, v in data.items()}
    for key, value in overrides.items():
        section, name = split_key(key)
        out.setdefault(section, {})[name] = value
    return out


def split_key(key: str) -> tuple[str, str]:
    """``"machine.mu"`` -> ``("machine", "mu")``, or a ScenarioError naming the key."""
    section, dot, name = key.partition(".")
    if not dot or section not in SECTIONS or not name or "." in name:
        raise ScenarioError(
            f"{key}: not a dotted scenario key; use section.key with a section of "
            f"{', '.join(SECTIONS)} (e.g. machine.mu, motion.v_max)"
        )
    return section, name


def _flatten(where: str, table: Mapping[str, Any], fixed: frozenset[str]) -> dict[str, Any]:
    """Dotted keys of a table: ``"machine.mu" = v`` and ``machine.mu = v`` (a nested table)."""
    out: dict[str, Any] = {}
    for key, value in table.items():
        if key in fixed:
            out[key] = value
        elif key in SECTIONS and isinstance(value, dict):
            out.update({f"{key}.{k}": v for k, v in value.items()})
        else:
            out[key] = value
    for key in out:
        if key not in fixed:
            try:
                split_key(key)
            except ScenarioError as exc:
                raise ScenarioError(f"[{where}] {exc}") from None
    return out


def _base(
    table: Any, base_dir: Path, modes: ModalProvider | None = None
) -> tuple[dict[str, Any], str]:
    """``[base]``: a preset or a scenario file, keys to drop, then overrides; and its name."""
    if not isinstance(table, dict):
        raise ScenarioError(f"[base]: must be a table, got {table!r}")
    flat = _flatten("base", table, _BASE_KEYS)
    if ("preset" in flat) == ("scenario" in flat):
        raise ScenarioError("[base]: give exactly one of preset = NAME and scenario = FILE")
    if "preset" in flat:
        if not isinstance(flat["preset"], str):
            raise ScenarioError(f"[base] preset: must be a preset name, got {flat['preset']!r}")
        sc = preset(flat["preset"], modes)
    else:
        if not isinstance(flat["scenario"], str):
            raise ScenarioError(f"[base] scenario: must be a file name, got {flat['scenario']!r}")
        sc = load_scenario(base_dir / flat["scenario"], modes)
    data = sc.to_dict()
    unset = flat.get("unset", [])
    if not isinstance(unset, list) or not all(isinstance(k, str) for k in unset):
        raise ScenarioError(f"[base] unset: must be a list of dotted keys, got {unset!r}")
    for key in unset:
        section, name = split_key(key)
        if name not in data.get(section, {}):
            raise ScenarioError(f"[base] unset: {key} is not a key of the base scenario")
        del data[section][name]
    overrides = {k: v for k, v in flat.items() if k not in _BASE_KEYS}
    return apply(data, overrides), sc.name


def _axes(table: Any) -> tuple[str, dict[str, Any]]:
    """``[sweep]``: the mode and the axes' raw specifications."""
    if not isinstance(table, dict):
        raise ScenarioError(f"[sweep]: must be a table, got {table!r}")
    mode = table.get("mode", "grid")
    if mode not in MODES:
        raise ScenarioError(f"[sweep] mode: must be one of {', '.join(MODES)}, got {mode!r}")
    every = _MODE_KEYS["sample"]
    flat = _flatten("sweep", table, every)
    for key in sorted((set(flat) & every) - _MODE_KEYS[mode]):
        raise ScenarioError(f"[sweep] {key}: only for mode = sample")
    axes = {k: v for k, v in flat.items() if k not in every}
    if not axes:
        raise ScenarioError('[sweep]: no axis; add one such as "motion.v_max" = [0.01, 0.02]')
    return mode, axes


def _combine(mode: str, specs: Mapping[str, Any]) -> list[tuple[Any, ...]]:
    """The points of a grid (product; first axis slowest) or a zip (same lengths)."""
    axes = {k: _axis_values(k, spec) for k, spec in specs.items()}
    if mode == "grid":
        return list(itertools.product(*axes.values()))
    lengths = {k: len(v) for k, v in axes.items()}
    if len(set(lengths.values())) > 1:
        listed = ", ".join(f"{k} has {n}" for k, n in lengths.items())
        raise ScenarioError(f"[sweep] mode zip: every axis needs the same length; {listed}")
    return list(zip(*axes.values(), strict=True))


def _axis_values(key: str, spec: Any) -> list[Any]:
    """An axis of a grid or zip: a list of numbers or strings, or a range table."""
    where = f"[sweep] {key}"
    if isinstance(spec, list):
        if not spec:
            raise ScenarioError(f"{where}: an empty list")
        if all(isinstance(v, str) for v in spec):
            return list(spec)
        return [number(where, v, "real") for v in spec]
    if not isinstance(spec, dict):
        raise ScenarioError(
            f"{where}: must be a list of values or {{ start, stop, num, spacing }}, got {spec!r}"
        )
    r = check_keys(where, spec, _RANGE_KEYS)
    for k in ("start", "stop", "num"):
        if k not in r:
            raise ScenarioError(f"{where}.{k}: missing key of the range {{ start, stop, num }}")
    start, stop = (
        number(f"{where}.start", r["start"], "real"),
        number(f"{where}.stop", r["stop"], "real"),
    )
    num = r["num"]
    if isinstance(num, bool) or not isinstance(num, int) or num < 1:
        raise ScenarioError(f"{where}.num: must be an integer >= 1, got {num!r}")
    if _spacing(where, r) == "log":
        if start <= 0 or stop <= 0:
            raise ScenarioError(f"{where}: spacing log needs start and stop > 0")
        values = np.geomspace(start, stop, num)
    else:
        values = np.linspace(start, stop, num)
    # 15 significant digits: a range's 0.02 reads 0.02, not 0.020000000000000004
    return [float(f"{v:.15g}") for v in values]


def _spacing(where: str, table: Mapping[str, Any]) -> str:
    spacing = table.get("spacing", "linear")
    if spacing not in SPACINGS:
        raise ScenarioError(f"{where}.spacing: must be linear or log, got {spacing!r}")
    return spacing


def _sample(table: Mapping[str, Any], specs: Mapping[str, Any]) -> list[tuple[float, ...]]:
    """A Latin hypercube of ``n`` points over the axes' ranges (scipy.stats.qmc, ``seed``)."""
    from scipy.stats import qmc

    for key in ("n", "seed"):
        value = table.get(key)
        if (
            isinstance(value, bool)
            or not isinstance(value, int)
            or value < (1 if key == "n" else 0)
        ):
            allowed = "an integer >= 1" if key == "n" else "an integer >= 0 (makes it repeatable)"
            raise ScenarioError(f"[sweep] {key}: mode sample needs {allowed}, got {value!r}")
    lows, highs, logs = [], [], []
    for key, spec in specs.items():
        where = f"[sweep] {key}"
        if not isinstance(spec, dict):
            raise ScenarioError(f"{where}: mode sample takes a range {{ low, high }}, got {spec!r}")
        r = check_keys(where, spec, _SAMPLE_KEYS)
        for k in ("low", "high"):
            if k not in r:
                raise ScenarioError(f"{where}.{k}: missing key of the range {{ low, high }}")
        lo, hi = (
            number(f"{where}.low", r["low"], "real"),
            number(f"{where}.high", r["high"], "real"),
        )
        if not lo < hi:
            raise ScenarioError(f"{where}: needs low < high, got {lo:g} and {hi:g}")
        log = _spacing(where, r) == "log"
        if log and lo <= 0:
            raise ScenarioError(f"{where}: spacing log needs low > 0")
        lows.append(math.log(lo) if log else lo)
        highs.append(math.log(hi) if log else hi)
        logs.append(log)
    unit = qmc.LatinHypercube(d=len(specs), rng=np.random.default_rng(table["seed"]))
    cube = qmc.scale(unit.random(table["n"]), lows, highs)
    return [
        tuple(float(math.exp(x)) if log else float(x) for x, log in zip(row, logs, strict=True))
        for row in cube
    ]
