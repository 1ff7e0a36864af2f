"""Suite-wide set-up: the hypothesis profile, and runs shared by several test files.

Tiers (pyproject.toml, ``[tool.pytest.ini_options]``): ``pytest`` runs the default tier, the
tests marked ``slow`` deselected; ``pytest -m slow`` runs those. CI runs both.

Workers (pytest-xdist, ``--dist loadgroup``): each test file is one group that runs whole on
one worker, so its module fixtures run once, unless its tests name a group of their own
(``pytest.mark.xdist_group``): the files that share a session fixture below name one group,
so that the fixture runs once in the session.

Hypothesis runs derandomized (its examples follow from each test's source, no example
database), so a rerun of the suite tries the same examples and a failure reproduces.
``HYPOTHESIS_PROFILE=explore`` runs it random, with its database, to look for new failures.
"""

from __future__ import annotations

import json
import os

import pytest
from hypothesis import settings

settings.register_profile("deterministic", derandomize=True, database=None, print_blob=True)
settings.register_profile("explore", derandomize=False)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "deterministic"))


@pytest.hookimpl(tryfirst=True)
def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """Every test without an ``xdist_group`` joins its file's group (before xdist reads them)."""
    for item in items:
        if item.get_closest_marker("xdist_group") is None:
            item.add_marker(pytest.mark.xdist_group(item.nodeid.split("::")[0]))


@pytest.fixture(scope="session")
def reproduce_job(tmp_path_factory: pytest.TempPathFactory):
    """``feeddrive reproduce`` once per session (real engines, ``sensitivity=False``), into a
    temporary folder, never the source tree: its folder, the report.md path and report.json.
    tests/test_reproduce.py checks its numbers and figures, tests/test_browser.py its pages
    (both files are in the xdist group ``"reproduce-job"``)."""
    from feeddrive_mj.paper.reproduce import reproduce

    out = tmp_path_factory.mktemp("reproduce")
    md = reproduce(out, sensitivity=False)
    report = json.loads((out / "report.json").read_text())
    return out, md, report


@pytest.fixture(scope="session")
def backend() -> str:
    """The offscreen GL backend for the video tests (EGL or OSMesa); skipped without one, except
    under CI, where .ci/run installs Mesa's EGL: CI must render, never skip."""
    from feeddrive_mj.viz.video.backend import RenderBackendError, select_backend

    try:
        return select_backend()
    except RenderBackendError as exc:
        if os.environ.get("CI"):
            pytest.fail(f"CI has no GL backend: {exc}")
        pytest.skip(str(exc))
