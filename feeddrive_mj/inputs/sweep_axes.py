"""The axes of a sweep file: each axis's values and the points they make, as a function of the
point's index (nothing is made until a point is asked for), counted and refused beyond the
budget of points before any axis is made (:mod:`feeddrive_mj.inputs.sweep`, docs/sweep.md)."""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

from feeddrive_mj.checks import ScenarioError, check_keys, number

SPACINGS = ("linear", "log")
_RANGE_KEYS = frozenset({"start", "stop", "num", "spacing"})
_SAMPLE_KEYS = frozenset({"low", "high", "spacing"})
#: The most points a sweep file may hold, times the budget factor (``--budget``): each point is
#: validated when the file is read and its run id kept in memory (16 bytes and about a
#: millisecond each), and the runs' cost is estimated point by point before any runs.
MAX_POINTS = 100_000


def max_points(budget: float) -> int:
    """The most points a sweep may hold under the budget factor ``budget``."""
    if not (isinstance(budget, int | float) and math.isfinite(budget) and budget > 0):
        raise ScenarioError(f"budget: must be a finite number > 0, got {budget!r}")
    return max(1, int(MAX_POINTS * budget))


def combine(
    mode: str, specs: Mapping[str, Any], limit: int
) -> tuple[Callable[[int], tuple[Any, ...]], int]:
    """The points of a grid (product; first axis slowest) or a zip (same lengths), as a
    function of the point's index and their number; refused beyond ``limit`` points before
    any axis is made."""
    lengths = {k: _axis_length(k, spec, limit) for k, spec in specs.items()}
    if mode == "zip" and len(set(lengths.values())) > 1:
        listed = ", ".join(f"{k} has {n}" for k, n in lengths.items())
        raise ScenarioError(f"[sweep] mode zip: every axis needs the same length; {listed}")
    n = math.prod(lengths.values()) if mode == "grid" else next(iter(lengths.values()))
    if n > limit:
        shape = " x ".join(f"{k} {m}" for k, m in lengths.items())
        raise ScenarioError(
            f"[sweep]: the grid has {n:.3g} points ({shape}), more than the budget of {limit} "
            f"points; make it smaller or raise the budget (--budget {_ceil_factor(n)})"
        )
    axes = [_axis_values(k, spec) for k, spec in specs.items()]
    if mode == "zip":
        return (lambda i: tuple(ax[i] for ax in axes)), n

    def row(i: int) -> tuple[Any, ...]:
        out = []
        for ax in reversed(axes):  # the last axis varies fastest
            i, k = divmod(i, len(ax))
            out.append(ax[k])
        return tuple(reversed(out))

    return row, n


def _ceil_factor(n: int) -> str:
    return f"{math.ceil(n / MAX_POINTS):g}"


def _axis_length(key: str, spec: Any, limit: int) -> int:
    """The number of values of an axis, from its specification (nothing allocated)."""
    if isinstance(spec, list):
        return len(spec)
    if isinstance(spec, dict) and "num" in spec:
        num = spec["num"]
        if isinstance(num, bool) or not isinstance(num, int) or num < 1:
            raise ScenarioError(f"[sweep] {key}.num: must be an integer >= 1, got {num!r}")
        if num > limit:
            raise ScenarioError(
                f"[sweep] {key}.num: {num} points is more than the budget of {limit} points; "
                f"give a smaller num or raise the budget (--budget {_ceil_factor(num)})"
            )
        return num
    return 1  # _axis_values refuses it with its own message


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


def sample(
    table: Mapping[str, Any], specs: Mapping[str, Any], limit: int
) -> tuple[Callable[[int], tuple[float, ...]], int]:
    """A Latin hypercube of ``n`` points over the axes' ranges (scipy.stats.qmc, ``seed``), as
    a function of the point's index and ``n``; ``n`` beyond ``limit`` is refused first."""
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
    if table["n"] > limit:
        raise ScenarioError(
            f"[sweep] n: {table['n']} points is more than the budget of {limit} points; give "
            f"a smaller n or raise the budget (--budget {_ceil_factor(table['n'])})"
        )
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

    def row(i: int) -> tuple[float, ...]:
        return tuple(
            float(math.exp(x)) if log else float(x) for x, log in zip(cube[i], logs, strict=True)
        )

    return row, int(table["n"])
