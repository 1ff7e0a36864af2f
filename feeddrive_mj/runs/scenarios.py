"""Complete scenarios from every source: files, text, dicts and presets, with the machine's modes.

:mod:`feeddrive_mj.inputs` validates a scenario but computes no modes (it sits below the
engines). These are its loaders with the modal provider injected
(:func:`feeddrive_mj.engines.reference_modes`), so that a shaper's ``mode = N`` is resolved
when the scenario is built: what ``feeddrive_mj.load_scenario``, ``loads_scenario`` and
``preset`` return, and what the runner and the command line read.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from feeddrive_mj.engines import reference_modes
from feeddrive_mj.inputs import presets
from feeddrive_mj.inputs import scenario as inputs

#: The modal provider scenario loading uses (the corrected reference's linear modes).
MODES = reference_modes


def load_scenario(path: str | Path) -> inputs.Scenario:
    """Read and validate a TOML scenario file, modes resolved
    (:func:`feeddrive_mj.inputs.scenario.load_scenario`)."""
    return inputs.load_scenario(path, modes=MODES)


def loads_scenario(
    text: str,
    name: str = "scenario",
    source: str = "<string>",
    base_dir: str | Path | None = None,
) -> inputs.Scenario:
    """Parse and validate TOML text, modes resolved
    (:func:`feeddrive_mj.inputs.scenario.loads_scenario`)."""
    return inputs.loads_scenario(text, name=name, source=source, base_dir=base_dir, modes=MODES)


def scenario_from_dict(
    data: dict[str, Any], name: str = "scenario", base_dir: str | Path | None = None
) -> inputs.Scenario:
    """Validate a dict in the file layout, modes resolved
    (:func:`feeddrive_mj.inputs.scenario.scenario_from_dict`)."""
    return inputs.scenario_from_dict(data, name=name, base_dir=base_dir, modes=MODES)


def preset(name: str) -> inputs.Scenario:
    """The built-in scenario ``name``, modes resolved
    (:func:`feeddrive_mj.inputs.presets.preset`)."""
    return presets.preset(name, modes=MODES)
