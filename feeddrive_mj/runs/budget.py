"""The cost of a run, estimated before it starts, and the budget it must fit (docs/reliability.md).

:func:`estimate` adds up what a scenario asks of each engine, each by its registry entry's cost
hook (:mod:`feeddrive_mj.engines.costs`: the MuJoCo RK4 steps, exact; the reference's
right-hand-side evaluations per radian of the fastest motion, measured on the paper's presets),
and the memory of the output (:data:`BYTES_PER_SAMPLE` and :data:`BYTES_PER_SAMPLE_ENGINE`,
measured as the peak resident size of a run and its files). :func:`check` refuses a run whose
estimate exceeds :data:`BUDGET` times ``factor`` with one line that names the key driving the
estimate and the factor that would admit it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

from feeddrive_mj import engines as engine_registry
from feeddrive_mj.checks import ScenarioError
from feeddrive_mj.engines.costs import Cost
from feeddrive_mj.inputs.scenario import Scenario
from feeddrive_mj.runs import interrupts

#: The default budget of one scenario's run: MuJoCo RK4 steps, reference right-hand-side
#: evaluations (each about ten minutes of one engine on one core), Pinocchio right-hand-side
#: evaluations (the same ten minutes: 70 to 130 us each with the output, measured on the 2-core
#: machine with other jobs running, docs/pinocchio.md) and memory [bytes].
BUDGET = {"rk4_steps": 1e7, "reference_fev": 1e7, "pinocchio_fev": 5e6, "memory": 2.0 * 2**30}
#: Peak memory per output sample [bytes]: shared by the run (summary, CSV text, figure) and per
#: engine (signals and the engine's own record). Measured: 1.2 kB per sample for one engine,
#: 1.6 kB for two (400 001 samples).
BYTES_PER_SAMPLE = 1000.0
BYTES_PER_SAMPLE_ENGINE = 500.0
#: Runs estimated above this many steps or evaluations print progress lines.
PROGRESS_THRESHOLD = 1e6
#: The default budget of a study of many runs (a sweep, a design): 100 times a run's budget of
#: RK4 steps and of reference evaluations, all runs together (the memory budget is a single
#: run's: runs in flight at once are as many as the workers).
STUDY_BUDGET = {"rk4_steps": 1e9, "reference_fev": 1e9}


@dataclass(frozen=True)
class Estimate:
    """What one scenario's run asks for.

    Attributes
    ----------
    samples : int
        Output samples per engine.
    rk4_steps : float
        MuJoCo RK4 steps, all engines counted in them together (0 when none runs).
    reference_fev : float
        Reference right-hand-side evaluations, all engines together (0 without the reference).
    memory : float
        Peak memory of the output [bytes].
    costs : dict of Cost
        Each engine's own cost (its registry hook).
    pinocchio_fev : float
        Pinocchio right-hand-side evaluations (0 when it does not run).
    """

    samples: int
    rk4_steps: float
    reference_fev: float
    memory: float
    costs: dict[str, Cost] = field(default_factory=dict)
    pinocchio_fev: float = 0.0


def estimate(scenario: Scenario, engines: Sequence[str]) -> Estimate:
    """The cost of running ``scenario`` on the registry names ``engines``: each engine's cost
    hook, reading the scenario's resolved numerics (``scenario.numerics``)."""
    sc = scenario
    n = sc.numerics.n_output
    with interrupts.deferred():  # a hook may load SciPy (see .interrupts)
        costs = {e: engine_registry.spec(e).cost(sc) for e in engines}
    total = {unit: 0.0 for unit in BUDGET}
    for c in costs.values():
        total[c.unit] += c.amount
    memory = n * (BYTES_PER_SAMPLE + BYTES_PER_SAMPLE_ENGINE * len(engines))
    return Estimate(
        n, total["rk4_steps"], total["reference_fev"], float(memory), costs, total["pinocchio_fev"]
    )


def check(scenario: Scenario, engines: Sequence[str], factor: float = 1.0) -> Estimate:
    """Refuse a run whose estimate exceeds ``factor`` times :data:`BUDGET`.

    Raises
    ------
    ScenarioError
        One line: the key that drives the estimate, the estimate, the budget and the factor
        (``--budget`` on the command line, ``budget=`` in Python) that would admit the run.
    """
    if not (math.isfinite(factor) and factor > 0):
        raise ScenarioError(f"budget: must be a finite number > 0, got {factor!r}")
    est = estimate(scenario, engines)
    nu = scenario.numerics
    t_end = nu.t_end
    steps = [
        ("rk4_steps", est.rk4_steps, "MuJoCo RK4 steps", nu.step_key, nu.timestep),
        ("reference_fev", est.reference_fev, "reference evaluations", nu.span_key, None),
        ("pinocchio_fev", est.pinocchio_fev, "Pinocchio evaluations", nu.span_key, None),
        ("memory", est.memory, "bytes of memory", nu.sample_key, nu.output_step),
    ]
    over = [(item[1] / (BUDGET[item[0]] * factor), *item) for item in steps]
    worst = max(over)
    if worst[0] > 1.0:
        _, name, value, what, key, step = worst
        limit = BUDGET[name] * factor
        need = max(factor * r for r, *_ in over)
        if step is None:
            basis = f"t_end = {t_end:g}"
        else:
            how = "steps of" if name == "rk4_steps" else "samples every"
            basis = f"{how} {step:.3g} over t_end = {t_end:g}"
        raise ScenarioError(
            f"{key}: the run would need about {value:.2g} {what} ({basis}, {est.samples:.3g} "
            f"output samples), more than the budget of {limit:.2g}; change {key} or raise "
            f"the budget (--budget {_nice_ceil(need)})"
        )
    return est


def _nice_ceil(x: float) -> str:
    """A round number >= x (1, 2 or 5 times a power of ten), as text."""
    if not math.isfinite(x) or x > 1e300:
        return f"{x:.2g}"
    e = math.floor(math.log10(x))
    for mant in (1.0, 2.0, 5.0, 10.0):
        if mant * 10.0**e >= x:
            return f"{mant * 10.0**e:g}"
    return f"{10.0 ** (e + 1):g}"  # pragma: no cover - 10 * 10^e >= x always


@dataclass
class Total:
    """The summed estimate of the runs of a study (:data:`STUDY_BUDGET`)."""

    runs: int = 0
    rk4_steps: float = 0.0
    reference_fev: float = 0.0
    memory: float = 0.0  # the largest single run's

    def add(self, est: Estimate, count: int = 1) -> None:
        """Count ``count`` runs of the estimate ``est``."""
        self.runs += count
        self.rk4_steps += count * est.rk4_steps
        self.reference_fev += count * est.reference_fev
        self.memory = max(self.memory, est.memory)

    def ratio(self, factor: float = 1.0) -> float:
        """The largest of the totals over their budgets (above 1: beyond the budget)."""
        return max(getattr(self, k) / (v * factor) for k, v in STUDY_BUDGET.items())

    def text(self) -> str:
        """``about 7.2e+07 MuJoCo RK4 steps and 6.4e+07 reference evaluations in 1000 runs``."""
        parts = []
        if self.rk4_steps:
            parts.append(f"{self.rk4_steps:.2g} MuJoCo RK4 steps")
        if self.reference_fev:
            parts.append(f"{self.reference_fev:.2g} reference evaluations")
        what = " and ".join(parts) or "nothing"
        return f"about {what} in {self.runs} runs (largest run {self.memory / 2**20:.3g} MiB)"


def check_total(total: Total, what: str, factor: float = 1.0, of: int | None = None) -> None:
    """Refuse a study whose summed estimate exceeds ``factor`` times :data:`STUDY_BUDGET`.

    ``of``: the study's number of runs when ``total`` counts only its first ones (the check
    stopped early): the message then extrapolates.

    Raises
    ------
    ScenarioError
        One line naming ``what`` (``sweep``, ``design``), the estimate, the budget and the
        factor (``--budget``) that would admit it.
    """
    ratio = total.ratio(factor)
    if ratio <= 1.0:
        return
    share = 1.0 if of is None or not total.runs else of / total.runs
    limits = " and ".join(f"{v * factor:.2g}" for v in STUDY_BUDGET.values())
    first = "" if of is None else f"its first {total.runs} of {of} runs alone need "
    raise ScenarioError(
        f"{what}: {first}{total.text()}, more than the budget of {limits} (RK4 steps and "
        f"reference evaluations); make it smaller or raise the budget "
        f"(--budget {_nice_ceil(factor * ratio * share)})"
    )
