"""What computing loads: no matplotlib until a figure is drawn, no backend chosen by an import,
and the reference on its own (each in a fresh interpreter, where sys.modules tells the truth).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

#: The rooms the reference must not load (it imports only the contract, the motion protocol
#: and the shared central differences; tests/test_reference.py checks the import lines).
NOT_IN_THE_REFERENCE = (
    "matplotlib",
    "mujoco",
    "feeddrive_mj.inputs",
    "feeddrive_mj.analysis",
    "feeddrive_mj.engines",
    "feeddrive_mj.runs",
    "feeddrive_mj.viz",
)


def _python(code: str, env: dict[str, str] | None = None) -> dict:
    """Run ``code`` in a fresh interpreter; it prints one JSON line, returned parsed."""
    proc = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        timeout=600,
        env={**os.environ, **(env or {})},
    )
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout.strip().splitlines()[-1])


def test_computing_rooms_load_no_matplotlib_and_drawing_keeps_the_users_backend() -> None:
    code = """
import json, sys
import feeddrive_mj
from feeddrive_mj.design import job, ranking
from feeddrive_mj.runs import modes, runner, sweep
from feeddrive_mj.inputs.presets import preset
jerk = ranking.peak_jerk(preset("cycloidal-v0.04").program())  # the design's program facts
before = sorted(m for m in sys.modules if m.split(".")[0] == "matplotlib")
import matplotlib
matplotlib.use("svg")
import feeddrive_mj.viz.plots, feeddrive_mj.viz.sweep, feeddrive_mj.viz.modes
import feeddrive_mj.viz.program, feeddrive_mj.viz.design_figures, feeddrive_mj.paper.figures
print(json.dumps({"before": before, "backend": matplotlib.get_backend(), "jerk": jerk}))
"""
    out = _python(code)
    assert out["before"] == [], f"computing loaded {out['before']}"
    assert out["backend"] == "svg", "importing the figure modules changed the backend"
    assert out["jerk"] > 0.0


@pytest.mark.slow
def test_run_leaves_matplotlib_out_and_write_draws_with_the_users_backend(tmp_path: Path) -> None:
    code = f"""
import json, sys
import feeddrive_mj
result = feeddrive_mj.run("cycloidal-v0.04")
after_run = "matplotlib" in sys.modules
written = result.write({str(tmp_path / "run")!r})
import matplotlib
print(json.dumps({{"after_run": after_run, "backend": matplotlib.get_backend(),
                  "files": sorted(written)}}))
"""
    out = _python(code, {"MPLBACKEND": "svg"})
    assert out["after_run"] is False, "feeddrive_mj.run loaded matplotlib"
    assert out["backend"] == "svg", "drawing response.png replaced the user's MPLBACKEND"
    assert "response.png" in out["files"]
    png = (tmp_path / "run" / "response.png").read_bytes()
    assert png.startswith(b"\x89PNG"), "response.png is not a PNG"


def test_the_reference_loads_only_the_contract_and_the_motion_protocol() -> None:
    code = f"""
import json, sys
import feeddrive_reference
from feeddrive_reference import compiled, equations, errata, integration, linear, segments
bad = sorted(m for m in sys.modules if m.startswith({NOT_IN_THE_REFERENCE!r}))
ours = sorted({{m.split(".")[1] for m in sys.modules if m.startswith("feeddrive_mj.")}})
print(json.dumps({{"bad": bad, "ours": ours}}))
"""
    out = _python(code)
    assert out["bad"] == [], f"importing the reference loads {out['bad']}"
    assert set(out["ours"]) <= {"contract", "motion", "linearization", "checks"}, out["ours"]
