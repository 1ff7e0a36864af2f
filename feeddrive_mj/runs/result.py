"""A scenario run on several engines: :class:`RunResult`, what ``feeddrive_mj.run`` returns.

It holds the labelled :class:`~feeddrive_mj.results.Response` of each engine and offers the
summary (:mod:`feeddrive_mj.analysis.summary`), the figure (:mod:`feeddrive_mj.viz.plots`) and
the output folder (:meth:`RunResult.write`).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from feeddrive_mj import engines as engine_registry
from feeddrive_mj.analysis.summary import Agreement, agreement_of, summarize
from feeddrive_mj.checks import ScenarioError
from feeddrive_mj.inputs.scenario import Scenario, scenario_from_dict
from feeddrive_mj.provenance import atomic_write_text
from feeddrive_mj.results import Response
from feeddrive_mj.runs.output import staged_folder
from feeddrive_mj.viz.style import PLOT_SIGNALS

if TYPE_CHECKING:
    from matplotlib.figure import Figure


@dataclass
class RunResult:
    """A scenario run on one or more engines.

    Attributes
    ----------
    scenario : Scenario
        The validated input.
    responses : dict of Response
        By engine name ("mujoco", "reference:corrected", "reference:as-printed").
    timings : dict of float
        Wall time per engine [s]. Not part of any written file (outputs are deterministic).
    """

    scenario: Scenario
    responses: dict[str, Response]
    timings: dict[str, float] = field(default_factory=dict)
    #: A servo drive's settling tolerance, a fraction of the travel (``--settle-tolerance``);
    #: None: :data:`feeddrive_mj.analysis.servo.SETTLE_TOLERANCE`.
    settle_tolerance: float | None = None

    @classmethod
    def read(cls, folder: str | Path) -> RunResult:
        """The run that :meth:`write` wrote into ``folder``, read back: the scenario (from
        summary.json's parameters), each engine's CSV (bit for bit the run's signals), its
        equilibria and solver info (from summary.json). Timings are not written, so none.

        Raises
        ------
        ScenarioError
            ``folder`` is not a finished run's folder (one line naming the missing file).
        """
        folder = Path(folder)
        path = folder / "summary.json"
        if not path.is_file():
            raise ScenarioError(f"{folder}: not a run's folder (no summary.json)")
        summary = json.loads(path.read_text(encoding="utf-8"))
        sc = scenario_from_dict(summary["parameters"])
        engines = summary["engines"]
        responses = {}
        for name, file in engine_registry.csv_names(engines).items():
            if not (folder / file).is_file():
                raise ScenarioError(f"{folder}: {file} of engine {name} is missing")
            r = Response.from_csv(folder / file, name, sc.units)
            r.equilibrium_start = dict(engines[name]["equilibrium_start"])
            r.equilibrium_end = dict(engines[name]["equilibrium_end"])
            r.info = dict(engines[name]["info"])
            responses[name] = r
        return cls(sc, responses)

    @property
    def mujoco(self) -> Response:
        """The MuJoCo response."""
        return self.responses["mujoco"]

    @property
    def reference(self) -> Response:
        """The reference response (the corrected reference if it was run)."""
        name = engine_registry.primary_reference(self.responses)
        if name is None:
            raise KeyError("no reference response in this result")
        return self.responses[name]

    def _compared(self) -> tuple[list[tuple[str, str]], str | None]:
        """The registry's comparison pairs among the engines run, and the tracked simulator."""
        sims = engine_registry.simulators(self.responses)
        return engine_registry.comparison_pairs(self.responses), (sims[0] if sims else None)

    def summary(self) -> dict[str, Any]:
        """summary.json content: peaks per engine and signal, agreement, parameters, versions."""
        return summarize(
            self.scenario, self.responses, *self._compared(), settle_tolerance=self.settle_tolerance
        )

    def agreement(self) -> Agreement:
        """The engines' agreement: each simulator against each reference, each other simulator
        against the first, each other reference against the corrected one (NRMSE, peak
        errors), and the tracking error."""
        return agreement_of(self.scenario, self.responses, *self._compared())

    def write(
        self,
        out_dir: str | Path,
        plot: bool = True,
        replace: bool = False,
        page: bool | None = None,
    ) -> dict[str, Path]:
        """Write the CSV files, summary.json, scenario.toml, response.png and report.html.

        The folder is built under a temporary sibling name and renamed into place when it is
        complete (:func:`feeddrive_mj.runs.output.staged_folder`), so it holds one run's files
        or is absent. A folder that is not empty is refused, or with ``replace=True`` replaced
        whole if it is an earlier run's. ``plot=False`` leaves out response.png and, unless
        ``page=True``, report.html (``page=False`` leaves out the page alone).

        Returns
        -------
        dict
            File name -> its path in ``out_dir``.
        """
        names = engine_registry.csv_names(self.responses)
        with staged_folder(out_dir, replace) as (tmp, target):
            for name, resp in self.responses.items():
                resp.to_csv(tmp / names[name])
            atomic_write_text(tmp / "scenario.toml", self.scenario.to_toml())
            summary = self.summary()
            atomic_write_text(tmp / "summary.json", json.dumps(summary, indent=2) + "\n")
            if plot:
                from feeddrive_mj.viz.plots import save_response_figure

                save_response_figure(self.responses, self.scenario, tmp / "response.png")
            if plot if page is None else page:
                from feeddrive_mj.viz.html.run import write_run_page

                figure = "response.png" if plot else None
                write_run_page(tmp, self.scenario, self.responses, summary, figure)
            written = sorted(p.name for p in tmp.iterdir())
        return {name: target / name for name in written}

    def plot(self, names: tuple[str, ...] = PLOT_SIGNALS) -> Figure:
        """Overlay the engines; returns the matplotlib figure."""
        from feeddrive_mj.viz.plots import plot_responses

        return plot_responses(self.responses, names=names, scenario=self.scenario)
