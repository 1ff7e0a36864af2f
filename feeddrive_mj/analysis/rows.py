"""One row of numbers per engine run: the metric columns of a sweep's results table.

The peaks are those of summary.json (:func:`feeddrive_mj.analysis.metrics.peaks`), one column
``<signal>_<window>`` per signal of :data:`PEAK_SIGNALS` and window of
:data:`feeddrive_mj.analysis.metrics.WINDOWS` (``h1_motion``, ``h1_after_stop_10``,
``h1_after_stop``, ...). Besides them:

- ``f_P_max``: the largest thrust magnitude ``max |f_P(t)|`` over the whole run [force] (what
  the drive must deliver; the ``f_P`` peaks of summary.json are deviations from equilibrium);
- ``move_time``: the program's move time T [time];
- ``nrmse_<signal>_vs_<engine>``: on the row of engine X, the NRMSE of X against that engine
  for each comparison pair (X, engine) given (the registry's
  :func:`feeddrive_mj.engines.comparison_pairs`: each simulator against each reference and
  against the first simulator, the other references against the corrected one), for the
  signals of :data:`NRMSE_SIGNALS`.

A value that does not exist (a window with no sample, an NRMSE against a reference that does
not move, a run that failed) is ``None``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from feeddrive_mj.analysis.metrics import WINDOWS, nrmse, peaks
from feeddrive_mj.contract import COORDINATES
from feeddrive_mj.inputs.scenario import Scenario
from feeddrive_mj.results import Response

#: Signals whose peaks per window are columns.
PEAK_SIGNALS = COORDINATES
#: Signals whose NRMSE between engines are columns.
NRMSE_SIGNALS = (*COORDINATES, "f_P")

Row = dict[str, float | None]


def peak_columns() -> list[str]:
    """``<signal>_<window>`` for every peak signal and window, signal-major."""
    return [f"{s}_{w}" for s in PEAK_SIGNALS for w in WINDOWS]


Pairs = Sequence[tuple[str, str]]


def nrmse_columns(pairs: Pairs) -> list[str]:
    """The NRMSE columns that the comparison ``pairs`` fill (none for a single engine)."""
    refs = list(dict.fromkeys(b for _, b in pairs))
    return [f"nrmse_{s}_vs_{b}" for b in refs for s in NRMSE_SIGNALS]


def metric_columns(pairs: Pairs) -> list[str]:
    """Every number column of a row, in table order (``pairs`` as for :func:`nrmse_rows`)."""
    return [*peak_columns(), "f_P_max", "move_time", *nrmse_columns(pairs)]


def engine_row(scenario: Scenario, response: Response) -> Row:
    """The peaks, ``f_P_max`` and ``move_time`` of one engine's response."""
    pk = peaks(response, scenario)
    row: Row = {}
    for s in PEAK_SIGNALS:
        for w in WINDOWS:
            row[f"{s}_{w}"] = pk[s][w]["peak"] if w in pk[s] else None
    row["f_P_max"] = float(np.max(np.abs(response.signals["f_P"])))
    row["move_time"] = scenario.motion.T
    return row


def nrmse_rows(responses: Mapping[str, Response], pairs: Pairs) -> dict[str, Row]:
    """The NRMSE columns per engine among ``responses`` (the engines that ran), for the
    comparison ``pairs`` (engine, against)."""
    out: dict[str, Row] = {e: {} for e in responses}
    for a, b in pairs:
        x, ref = responses[a], responses[b]
        if not np.array_equal(x.time, ref.time):
            raise ValueError(f"{a} and {b} are not on the same time grid")
        for s in NRMSE_SIGNALS:
            out[a][f"nrmse_{s}_vs_{b}"] = nrmse(x.signals[s], ref.signals[s])
    return out


def rows(scenario: Scenario, responses: Mapping[str, Response], pairs: Pairs) -> dict[str, Row]:
    """Every metric column per engine: :func:`engine_row` and :func:`nrmse_rows` together."""
    agree = nrmse_rows(responses, pairs)
    return {e: {**engine_row(scenario, r), **agree[e]} for e, r in responses.items()}
