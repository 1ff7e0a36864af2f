"""What a sweep's figures draw from its results table (no matplotlib): shared by sweep.png
(:mod:`feeddrive_mj.viz.sweep`) and the sweep's report.html (:mod:`feeddrive_mj.viz.html.sweep`).

The table is given as columns (``pyarrow.Table.to_pydict()``).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from feeddrive_mj.analysis.rows import peak_columns

Columns = Mapping[str, Sequence[Any]]


def figure_metrics() -> list[str]:
    """The metrics drawn: every peak column and ``f_P_max``."""
    return [*peak_columns(), "f_P_max"]


def ok_rows(data: Columns, engine: str) -> list[int]:
    """The rows of ``engine`` whose status is ``ok``."""
    return [
        i
        for i, (e, s) in enumerate(zip(data["engine"], data["status"], strict=True))
        if e == engine and s == "ok"
    ]
