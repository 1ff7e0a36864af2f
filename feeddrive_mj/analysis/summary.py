"""The content of ``summary.json``: peaks per engine and window, agreement, parameters; and
the engines' agreement as an object (:class:`Agreement`, what ``RunResult.agreement()`` returns).

The metrics are defined in :mod:`feeddrive_mj.analysis.metrics` (docs/metrics.md).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from feeddrive_mj.analysis.metrics import AFTER_STOP_SHORT, agreement, peaks, tracking_error
from feeddrive_mj.analysis.servo import servo_metrics
from feeddrive_mj.inputs.scenario import Scenario
from feeddrive_mj.provenance import provenance
from feeddrive_mj.results import Response


@dataclass(frozen=True)
class PairAgreement:
    """How closely ``engine`` follows ``against`` (docs/metrics.md).

    Attributes
    ----------
    engine, against : str
        Registry names (``mujoco`` against ``reference:corrected``).
    nrmse : dict
        Signal -> NRMSE over the whole grid (None where ``against`` does not move).
    peak_error : dict
        Signal -> window -> relative peak error (None where the peak of ``against`` is 0).
    """

    engine: str
    against: str
    nrmse: Mapping[str, float | None]
    peak_error: Mapping[str, Mapping[str, float | None]]

    @property
    def name(self) -> str:
        """``"<engine> vs <against>"``, its key in summary.json."""
        return f"{self.engine} vs {self.against}"

    def worst_nrmse(self, signals: Sequence[str]) -> float | None:
        """The largest NRMSE among ``signals`` (None if none is defined)."""
        values = [v for s in signals if (v := self.nrmse[s]) is not None]
        return max(values) if values else None

    def to_dict(self) -> dict[str, Any]:
        """summary.json's entry: signal -> ``{"nrmse", "peak_error"}``."""
        return {
            s: {"nrmse": self.nrmse[s], "peak_error": dict(self.peak_error[s])} for s in self.nrmse
        }


@dataclass(frozen=True)
class Agreement:
    """The engines' agreement in one run.

    Attributes
    ----------
    pairs : tuple of PairAgreement
        One per comparison pair, in the registry's order.
    tracked : str or None
        The simulator whose tracking error is given (None if no simulator ran).
    tracking_error : dict or None
        Its ``{"max_abs", "max_over_L"}`` (:func:`~feeddrive_mj.analysis.metrics.tracking`).
    """

    pairs: tuple[PairAgreement, ...]
    tracked: str | None = None
    tracking_error: Mapping[str, float] | None = None

    def pair(self, engine: str, against: str) -> PairAgreement:
        """The pair ``engine`` against ``against``.

        Raises
        ------
        KeyError
            Not a compared pair (the message names the pairs there are).
        """
        for p in self.pairs:
            if (p.engine, p.against) == (engine, against):
                return p
        have = ", ".join(p.name for p in self.pairs) or "none"
        raise KeyError(f"{engine} vs {against} was not compared (pairs: {have})")


def agreement_of(
    scenario: Scenario,
    responses: Mapping[str, Response],
    pairs: Sequence[tuple[str, str]],
    tracked: str | None,
) -> Agreement:
    """The :class:`Agreement` of ``responses`` for the comparison ``pairs`` (arguments as for
    :func:`summarize`)."""
    out = []
    for a, b in pairs:
        ag = agreement(responses[a], responses[b], scenario)
        nrmse = {s: v["nrmse"] for s, v in ag.items()}
        out.append(PairAgreement(a, b, nrmse, {s: v["peak_error"] for s, v in ag.items()}))
    track = None if tracked is None else tracking_error(responses[tracked], scenario)
    return Agreement(tuple(out), tracked, track)


def summarize(
    scenario: Scenario,
    responses: Mapping[str, Response],
    pairs: Sequence[tuple[str, str]],
    tracked: str | None,
    settle_tolerance: float | None = None,
) -> dict[str, Any]:
    """The content of summary.json: peaks per engine, agreement, parameters, provenance.

    ``pairs`` are the (engine, against) pairs compared (the registry's
    :func:`feeddrive_mj.engines.comparison_pairs`); ``tracked`` is the engine whose tracking
    error is reported (a simulator), or None. With a servo drive each engine also has a
    ``servo`` block (:mod:`feeddrive_mj.analysis.servo`; ``settle_tolerance`` a fraction of
    the travel), and the tracking error is the following error's (in that block).
    """
    sc = scenario
    T = sc.motion.T
    engines = {}
    for name, resp in responses.items():
        engines[name] = {
            "peaks": peaks(resp, sc),
            "equilibrium_start": resp.equilibrium_start,
            "equilibrium_end": resp.equilibrium_end,
            "info": resp.info,
        }
        if resp.servo:
            engines[name]["servo"] = servo_metrics(resp, sc, settle_tolerance)
    servo = sc.drive is not None
    agree = agreement_of(sc, responses, pairs, None if servo else tracked)
    out: dict[str, Any] = {
        "scenario": sc.name,
        "windows": {
            "motion": [0.0, T],
            "after_stop_10": [T, min(T + AFTER_STOP_SHORT, sc.simulation.t_end)],
            "after_stop": [T, sc.simulation.t_end],
        },
        "units": {"length": sc.units.length, "time": sc.units.time, "force": sc.units.force},
        "engines": engines,
        "agreement": {p.name: p.to_dict() for p in agree.pairs},
    }
    if agree.tracking_error is not None:
        out["tracking_error"] = dict(agree.tracking_error)
    out["numerics"] = sc.numerics.to_dict()  # the run's steps, grid and breakpoints
    out["parameters"] = sc.to_dict()
    out["provenance"] = provenance()
    return out
