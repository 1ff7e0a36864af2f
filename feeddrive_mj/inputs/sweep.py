"""A sweep file: a base scenario and the axes of a parameter sweep, expanded into validated points.

A sweep file is TOML (docs/sweep.md)::

    [base]
    preset = "cycloidal-v0.01"     # or scenario = "base.toml" (relative to the sweep file)
    unset = ["cutting.f_cx"]       # optional: keys of the base to drop
    "simulation.t_end" = 90.0      # optional overrides, by the scenario's dotted keys

    [sweep]
    mode = "grid"                  # "grid" (product, the default), "zip" or "sample"
    "motion.v_max" = [0.01, 0.02, 0.04]
    "machine.mu" = { start = 0.02, stop = 0.3, num = 5, spacing = "log" }
    # mode = "sample": n = 200, seed = 1, axes as { low = .., high = .., spacing = .. }
    # (a Latin hypercube, scipy.stats.qmc)

Every point's scenario is validated when the file is read, before anything runs; a bad point
is a one-line :class:`ScenarioError` naming the point, its values and the key. Each point
carries a run id: a hash of its scenario (everything but the name, and every input read from
elsewhere, such as a tabulated move's samples), so that a rerun of the same scenario is
recognised whatever the file around it. A value for one key of an exclusive pair
(:data:`EXCLUSIVE`: ``motion.duration`` / ``motion.v_max``) replaces the other key of the base.
The points are made when asked for (:class:`SweepPoints`), never held all at once, and a sweep
of more than :data:`.sweep_axes.MAX_POINTS` points (times the budget factor) is refused before
any is made.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import tomllib
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from feeddrive_mj.checks import ScenarioError, check_keys
from feeddrive_mj.inputs.presets import preset
from feeddrive_mj.inputs.scenario import (
    ModalProvider,
    Scenario,
    load_scenario,
    read_text_file,
    scenario_from_dict,
)
from feeddrive_mj.inputs.sweep_axes import combine, max_points, sample

#: Sections whose keys an axis or an override may name (``section.key``).
SECTIONS = ("machine", "motion", "cutting", "simulation", "units")
MODES = ("grid", "zip", "sample")
_BASE_KEYS = frozenset({"preset", "scenario", "unset"})
_MODE_KEYS = {"grid": frozenset({"mode"}), "zip": frozenset({"mode"})}
_MODE_KEYS["sample"] = frozenset({"mode", "n", "seed"})
#: Keys of which a scenario takes exactly one: a value given for one (an axis or an override)
#: replaces the other key of the base.
EXCLUSIVE = (("motion.duration", "motion.v_max"),)
#: Points a sweep keeps once made (a few kB each: a longer sweep makes the rest again when
#: asked; the same scenario either way).
KEPT_POINTS = 20_000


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
        with each point's values: an axis may give a key the base lacks, or replace the other
        key of an exclusive pair, as ``motion.v_max`` replaces ``motion.duration``).
    name : str
        The base scenario's name (each point is named ``<name>-<run id>``).
    mode : str
        One of :data:`MODES`.
    axes : tuple of str
        The swept dotted keys, in file order.
    points : SweepPoints
        The points, made when asked for (a sequence: ``len``, index, iteration).
    replaced : tuple of (str, str)
        ``(key, base key)``: the base keys that an axis or override replaces (:data:`EXCLUSIVE`).
    """

    source: str
    text: str
    base: dict[str, Any]
    name: str
    mode: str
    axes: tuple[str, ...]
    points: SweepPoints
    replaced: tuple[tuple[str, str], ...] = ()


class SweepPoints(Sequence[SweepPoint]):
    """The points of a sweep, each made (and validated) when asked for, the first
    :data:`KEPT_POINTS` of them kept once made (a sweep asks for each point to validate it,
    to estimate its cost and to run it).

    ``values(i)`` gives a point's swept values without building its scenario; ``run_ids()``
    the run ids of every point (computed once, when the file is read).
    """

    def __init__(
        self,
        base: Mapping[str, Any],
        name: str,
        keys: tuple[str, ...],
        row: Callable[[int], tuple[Any, ...]],
        n: int,
        modes: ModalProvider | None = None,
    ) -> None:
        self._base, self._name, self._keys, self._row, self._n = base, name, keys, row, n
        self._modes = modes
        self._ids: list[str] | None = None
        self._built: dict[int, SweepPoint] = {}

    def __len__(self) -> int:
        return self._n

    def values(self, i: int) -> tuple[tuple[str, Any], ...]:
        """The swept keys and their values at point ``i``."""
        return tuple(zip(self._keys, self._row(i), strict=True))

    def __getitem__(self, i):  # type: ignore[override]
        if isinstance(i, slice):
            return [self[k] for k in range(*i.indices(self._n))]
        if not -self._n <= i < self._n:
            raise IndexError(f"point {i}: the sweep has {self._n} points")
        i %= self._n
        if i in self._built:
            return self._built[i]
        values = self.values(i)
        try:
            sc = scenario_from_dict(
                apply(self._base, dict(values)), name=self._name, modes=self._modes
            )
        except ScenarioError as exc:
            raise ScenarioError(f"{describe(i, values)}: {exc}") from None
        rid = scenario_id(sc)
        point = SweepPoint(i, values, dataclasses.replace(sc, name=f"{self._name}-{rid}"), rid)
        if len(self._built) < KEPT_POINTS:
            self._built[i] = point
        return point

    def run_ids(self) -> list[str]:
        """Every point's run id, in order; validates every point (once) and refuses two points
        with the same scenario."""
        if self._ids is None:
            ids: list[str] = []
            seen: dict[str, int] = {}
            for i in range(self._n):
                rid = self[i].run_id
                if rid in seen:
                    raise ScenarioError(
                        f"{describe(i, self.values(i))}: the same scenario as point {seen[rid]} "
                        f"(run id {rid})"
                    )
                seen[rid] = i
                ids.append(rid)
            self._ids = ids
        return list(self._ids)


def describe(i: int, values: tuple[tuple[str, Any], ...]) -> str:
    """``point 4 (motion.v_max = 0.005)``: a point for messages."""
    return f"point {i} ({', '.join(f'{k} = {v!r}' for k, v in values)})"


def scenario_id(scenario: Scenario) -> str:
    """A hash of the scenario's content (every section; the name excluded): 16 hex digits.

    Numbers enter by their shortest round-trip text (``repr``), so equal scenarios give equal
    ids in any process and on any machine. What the scenario read from elsewhere enters too
    (the program's options that its file does not hold: a tabulated move's samples), so a
    changed move file under the same path is a new run.
    """
    data = {k: v for k, v in scenario.to_dict().items() if k != "name"}
    written = data.get("motion", {})
    read = {k: v for k, v in scenario.motion.options if k not in written}
    if read:
        data["motion_inputs"] = read
    text = json.dumps(data, sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()[:16]


def load_sweep(path: str | Path, budget: float = 1.0, modes: ModalProvider | None = None) -> Sweep:
    """Read, expand and validate a sweep file (a ``scenario =`` path is relative to it;
    ``modes``: the modal provider of a shaper given by ``mode = N``, resolved once, when the
    base loads: the points keep its frequency).

    The file must be a regular UTF-8 file of at most ``MAX_FILE_BYTES`` (as a scenario file);
    ``budget`` multiplies :data:`~feeddrive_mj.inputs.sweep_axes.MAX_POINTS`.

    Raises
    ------
    ScenarioError
        One line naming the file, the key (and the point) and what is allowed.
    """
    path = Path(path)
    text = read_text_file(path, "sweep file")
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{path}: not valid TOML ({' '.join(str(exc).split())})") from None
    try:
        return sweep_from_dict(
            data,
            base_dir=path.resolve().parent,
            source=str(path),
            text=text,
            budget=budget,
            modes=modes,
        )
    except ScenarioError as exc:
        raise ScenarioError(f"{path}: {exc}") from None


def sweep_from_dict(
    data: Mapping[str, Any],
    base_dir: Path,
    source: str = "<sweep>",
    text: str = "",
    budget: float = 1.0,
    modes: ModalProvider | None = None,
) -> Sweep:
    """Expand and validate a sweep given as a dict in the file's layout (``budget`` and
    ``modes`` as for :func:`load_sweep`)."""
    if not isinstance(data, Mapping):
        raise ScenarioError("sweep file: must be a table with [base] and [sweep]")
    tables = check_keys("sweep file", dict(data), {"base", "sweep"})
    for name in ("base", "sweep"):
        if name not in tables:
            raise ScenarioError(f"[{name}]: missing table (required)")
    base, name, replaced = _base(tables["base"], base_dir, modes)
    mode, axes = _axes(tables["sweep"])
    limit = max_points(budget)
    if mode == "sample":
        row, n = sample(tables["sweep"], axes, limit)
    else:
        row, n = combine(mode, axes, limit)
    keys = tuple(axes)
    replaced += tuple(
        (k, other) for k in keys for other in partners(k) if _has(base, other) and other not in keys
    )
    points = SweepPoints(base, name, keys, row, n, modes)
    points.run_ids()  # every point validated now, before anything runs
    return Sweep(source, text, base, name, mode, keys, points, replaced)


def partners(key: str) -> tuple[str, ...]:
    """The other keys of the exclusive pairs :data:`EXCLUSIVE` that hold ``key``."""
    return tuple(o for pair in EXCLUSIVE if key in pair for o in pair if o != key)


def _has(data: Mapping[str, Any], key: str) -> bool:
    section, _, name = key.partition(".")
    return isinstance(data.get(section), Mapping) and name in data[section]


def apply(data: Mapping[str, Any], overrides: Mapping[str, Any]) -> dict[str, Any]:
    """A copy of a scenario dict (file layout) with ``section.key`` values set; a value for
    one key of an exclusive pair (:data:`EXCLUSIVE`) drops the other key, unless the
    overrides give both."""
    out = {k: dict(v) if isinstance(v, dict) else v for k, v in data.items()}
    for key, value in overrides.items():
        section, name = split_key(key)
        for other in partners(key):
            if other not in overrides:
                s2, n2 = split_key(other)
                out.get(s2, {}).pop(n2, None)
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

    def put(key: str, value: Any) -> None:
        if key in out:
            raise ScenarioError(
                f"[{where}] {key}: given twice (a quoted and a dotted key name the same key); "
                "give it once"
            )
        out[key] = value

    for key, value in table.items():
        if key in fixed:
            put(key, value)
        elif key in SECTIONS and isinstance(value, dict):
            for k, v in value.items():
                put(f"{key}.{k}", v)
        else:
            put(key, value)
    for key in out:
        if key not in fixed:
            try:
                split_key(key)
            except ScenarioError as exc:
                raise ScenarioError(f"[{where}] {exc}") from None
    return out


def _base(
    table: Any, base_dir: Path, modes: ModalProvider | None = None
) -> tuple[dict[str, Any], str, tuple[tuple[str, str], ...]]:
    """``[base]``: a preset or a scenario file, keys to drop, then overrides; its name; and the
    base keys the overrides replace (:data:`EXCLUSIVE`)."""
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
    replaced = tuple(
        (k, other)
        for k in overrides
        for other in partners(k)
        if _has(data, other) and other not in overrides
    )
    return apply(data, overrides), sc.name, replaced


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
