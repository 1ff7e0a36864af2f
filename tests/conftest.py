"""Suite-wide set-up: the hypothesis profile, and runs shared by several test files.

Tiers (pyproject.toml, ``[tool.pytest.ini_options]``): ``pytest`` runs the default tier, the
tests marked ``slow`` deselected; ``pytest -m slow`` runs those. CI runs both.

Hypothesis runs derandomized (its examples follow from each test's source, no example
database), so a rerun of the suite tries the same examples and a failure reproduces.
``HYPOTHESIS_PROFILE=explore`` runs it random, with its database, to look for new failures.
"""

from __future__ import annotations

import os

from hypothesis import settings

settings.register_profile("deterministic", derandomize=True, database=None, print_blob=True)
settings.register_profile("explore", derandomize=False)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "deterministic"))
