"""Convergence of the MuJoCo run: fixed-step RK4 at halving steps (docs/convergence-mujoco.md)."""

from __future__ import annotations

import math
from typing import Any

from feeddrive_mj.analysis.metrics import nrmse
from feeddrive_mj.contract import EQUILIBRIUM_KEYS
from feeddrive_mj.engines.mujoco.stepping import simulate
from feeddrive_mj.inputs.scenario import Scenario


def convergence_study(
    scenario: Scenario,
    substeps: tuple[int, ...] = (1, 2, 4, 8, 16, 32),
    signals: tuple[str, ...] = EQUILIBRIUM_KEYS,
) -> dict[str, Any]:
    """Fixed-step RK4 at halving steps; errors against the finest run (Richardson).

    The output grid is the scenario's; run ``n`` takes ``n`` RK4 steps per output step.

    Parameters
    ----------
    scenario : Scenario
        The scenario (its own ``timestep`` is ignored).
    substeps : tuple of int
        RK4 steps per output step, increasing; consecutive ratios of 2 give observed orders.
    signals : tuple of str
        Signals to compare.

    Returns
    -------
    dict
        ``timestep`` and ``steps_per_period`` per run (``fastest_period / h``); ``nrmse``
        {n: {signal: NRMSE against the finest run}} (:func:`feeddrive_mj.analysis.metrics.nrmse`);
        ``order`` {n: {signal: log2(e_n / e_2n)}} for consecutive halvings; ``finest_error``
        {signal: Richardson estimate of the finest run's own NRMSE, ||x_f - x_f/2|| / (2^4 - 1)}.
    """
    dt_out = scenario.output_step()
    runs = {}
    for n in substeps:
        sc = scenario.replace(simulation={"output_step": dt_out, "timestep": dt_out / n})
        runs[n] = simulate(sc)["signals"]
    finest = max(substeps)
    ref = runs[finest]
    err = {n: {k: nrmse(runs[n][k], ref[k]) for k in signals} for n in substeps if n != finest}
    order = {}
    for n in err:
        if 2 * n in err:
            order[n] = {
                k: math.log2(err[n][k] / err[2 * n][k]) if err[2 * n][k] else None for k in signals
            }
    finest_error = {}
    if finest // 2 in runs:
        finest_error = {k: nrmse(runs[finest // 2][k], ref[k]) / 15.0 for k in signals}
    return {
        "scenario": scenario.name,
        "output_step": dt_out,
        "substeps": list(substeps),
        "timestep": {n: dt_out / n for n in substeps},
        "steps_per_period": {n: scenario.fastest_period / (dt_out / n) for n in substeps},
        "nrmse": err,
        "order": order,
        "finest_error": finest_error,
    }
