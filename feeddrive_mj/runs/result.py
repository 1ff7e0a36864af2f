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

from feeddrive_mj.analysis.summary import summarize
from feeddrive_mj.inputs.scenario import Scenario
from feeddrive_mj.provenance import atomic_write_text
from feeddrive_mj.results import Response, csv_name
from feeddrive_mj.runs.output import staged_folder
from feeddrive_mj.viz.html.run import write_run_page
from feeddrive_mj.viz.plots import plot_responses, save_response_figure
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

    @property
    def mujoco(self) -> Response:
        """The MuJoCo response."""
        return self.responses["mujoco"]

    @property
    def reference(self) -> Response:
        """The reference response (the ``corrected`` variant if it was run)."""
        for key in ("reference:corrected", "reference:as-printed"):
            if key in self.responses:
                return self.responses[key]
        raise KeyError("no reference response in this result")

    def summary(self) -> dict[str, Any]:
        """summary.json content: peaks per engine and signal, agreement, parameters, versions."""
        return summarize(self.scenario, self.responses)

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
        n_ref = sum(1 for name in self.responses if name.startswith("reference"))
        names = {
            name: "reference.csv" if n_ref == 1 and name.startswith("reference") else csv_name(name)
            for name in self.responses
        }
        with staged_folder(out_dir, replace) as (tmp, target):
            for name, resp in self.responses.items():
                resp.to_csv(tmp / names[name])
            atomic_write_text(tmp / "scenario.toml", self.scenario.to_toml())
            summary = self.summary()
            atomic_write_text(tmp / "summary.json", json.dumps(summary, indent=2) + "\n")
            if plot:
                save_response_figure(self.responses, self.scenario, tmp / "response.png")
            if plot if page is None else page:
                figure = "response.png" if plot else None
                write_run_page(tmp, self.scenario, self.responses, summary, figure)
            written = sorted(p.name for p in tmp.iterdir())
        return {name: target / name for name in written}

    def plot(self, names: tuple[str, ...] = PLOT_SIGNALS) -> Figure:
        """Overlay the engines; returns the matplotlib figure."""
        return plot_responses(self.responses, names=names, scenario=self.scenario)
