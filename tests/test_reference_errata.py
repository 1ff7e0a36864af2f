"""Per-erratum fixes of the reference's as-printed variant (docs/errata.md).

Each fix (``feeddrive_reference.errata.ERRATA_FIXES``) swaps one printed term for the corrected
one; with all of them, as-printed equals corrected up to small-angle forms.
scripts/errata_attribution.py measures what each does to the agreement with MuJoCo.
"""

from __future__ import annotations

import dataclasses
import math
import re
from pathlib import Path

import feeddrive_reference as reference
import numpy as np
import pytest
from feeddrive_reference.integration import ReferenceModel

from feeddrive_mj.analysis.metrics import nrmse
from feeddrive_mj.contract import SIGNALS
from feeddrive_mj.inputs.presets import preset


def paper():
    return preset("cycloidal-v0.01")


# ---------------------------------------------------------------------------------------------
# Per-erratum fixes of the as-printed variant (docs/errata.md; scripts/errata_attribution.py)
# ---------------------------------------------------------------------------------------------
#: With every fix, as-printed differs from corrected only where it keeps a small-angle form
#: (sin x -> x, cos x -> 1, and the truncated products of eqs 11-13): a relative difference of
#: order theta^2 in the per-instant solve. Measured 1.6-2.1 theta^2 at theta = 1.5e-3 .. 0.15;
#: 5 theta^2 leaves a factor 2.5.
REMAINDER_COEF = 5.0
#: Along a preset run theta <= 1e-4 (cycloidal-v0.04; 8e-6 on the v0.01 presets), so the
#: model remainder is <= 5e-8 relative at worst and measured 3e-13 NRMSE at rtol 1e-12 on
#: cycloidal-v0.01: what is left at the default rtol is the solver error of the two runs
#: (each <= 2e-8, docs/convergence-reference.md; measured 1.5e-8 on h5). 1e-7 = 2.5 x (2 x 2e-8).
ALL_FIXES_TOL = 1e-7
#: Leaving one first-order fix out must show above that floor (the smallest, E8 on
#: constant-acceleration-v0.01, measures 3.4e-7 against the all-fixes run, 3.6e-7 against
#: MuJoCo): 1e-7, the same floor.
LEAVE_ONE_OUT_MIN = 1e-7
#: The as-printed solve at a fixed state, computed before the fixes existed (pins the default
#: path bit for bit on this platform; 1e-14 allows a different libm's last-ulp trig).
GOLDEN_STATE = [2e-6, -1e-6, 3e-7, 4e-6, -2e-6, 1e-5, -3e-5, 2e-5, 5e-5, -4e-5]
GOLDEN_PRINTED = (
    0.0002678159350824557,
    3.5099851463604807e-06,
    7.767930199756483e-07,
    -0.00698159456264823,
    6.0500018999972006e-05,
    4.675918316897578e-05,
    2.676e-05,
)


def cutting_scenario(f_cx: float = 2e-6, f_cy: float = 3e-6):
    """Paper preset with constant cutting forces (E11 acts only through f_cy) [force]."""
    sc = paper()
    return dataclasses.replace(sc, cutting=dataclasses.replace(sc.cutting, f_cx=f_cx, f_cy=f_cy))


def _errata_table() -> list[list[str]]:
    """The rows of docs/errata.md's main table, as cells (# | eq | ... | fix id | ...)."""
    text = (Path(__file__).resolve().parents[1] / "docs" / "errata.md").read_text()
    rows = [ln for ln in text.splitlines() if re.match(r"\| \d+ \|", ln)]
    return [[c.strip() for c in ln.strip().strip("|").split("|")] for ln in rows]


def test_fix_ids_match_the_errata_table():
    # Every fix id is a row of docs/errata.md with that number, every id in the table's "fix
    # id" column is a fix, and FIRST_ORDER_FIXES is exactly the rows marked "yes" under
    # "first order?".
    table = _errata_table()
    assert [int(r[0]) for r in table] == list(range(1, 17)), "errata rows 1-16"
    ids_in_table: dict[str, set[str]] = {}
    for row in table:
        m = re.match(r"`(E\d+-[\w-]+)`", row[6])
        if m:
            ids_in_table.setdefault(m.group(1), set()).add(row[5].split()[0])
    assert set(ids_in_table) == set(reference.ERRATA_FIXES)
    for fid, text in reference.ERRATA_FIXES.items():
        row = fid.split("-", 1)[0][1:]
        assert f"row {row}," in text or f"rows {row}-" in text, f"{fid}: text names its row"
        assert table[int(row) - 1][6].startswith(f"`{fid}`"), f"{fid} is not errata row {row}"
    first = {fid for fid, marks in ids_in_table.items() if marks == {"yes"}}
    assert all(len(m) == 1 for m in ids_in_table.values()), f"mixed orders: {ids_in_table}"
    assert first == reference.FIRST_ORDER_FIXES
    assert reference.SECOND_ORDER_FIXES == set(ids_in_table) - first


def test_fixes_are_validated():
    sc = paper()
    with pytest.raises(ValueError, match="unknown"):
        ReferenceModel(sc, "as-printed", fixes={"E99-nothing"})
    with pytest.raises(ValueError, match="as-printed"):
        ReferenceModel(sc, "corrected", fixes={"E4-H-thetaM"})
    with pytest.raises(ValueError, match="collection"):
        ReferenceModel(sc, "as-printed", fixes="E4-H-thetaM")
    assert ReferenceModel(sc, "corrected", fixes=()).fixes == frozenset()


@pytest.mark.slow
def test_default_printed_is_unchanged():
    sc = cutting_scenario()
    for fixes in (None, frozenset()):
        out = ReferenceModel(sc, "as-printed", fixes).solve(GOLDEN_STATE, 0.55, 0.012, 7e-4, 1.0)
        np.testing.assert_allclose(out, GOLDEN_PRINTED, rtol=1e-14, atol=0.0)
    default = reference.simulate(paper(), "as-printed")
    empty = reference.simulate(paper(), "as-printed", fixes=frozenset())
    for k in SIGNALS:
        assert np.array_equal(empty["signals"][k], default["signals"][k]), k
    assert "fixes" not in default["info"] and "fixes" not in empty["info"]


@pytest.mark.parametrize("fix", list(reference.ERRATA_FIXES))
def test_each_fix_changes_the_solve(fix):
    # a generic state (angles ~0.02, rates, sliding, cutting on): every printed term is live.
    # Rounding is ~1e-16 relative; the smallest fix here (E11) moves the solve by 1e-6.
    sc = cutting_scenario(2e-5, 3e-5)
    rng = np.random.default_rng(3)
    y = (rng.uniform(-1.0, 1.0, 10) * 4e3 * ReferenceModel(sc).scales()).tolist()
    args = (y, 0.55, 0.02, 3e-3, 1.0)
    base = np.array(ReferenceModel(sc, "as-printed").solve(*args))
    fixed = np.array(ReferenceModel(sc, "as-printed", {fix}).solve(*args))
    rel = np.max(np.abs(fixed - base) / np.abs(base))
    assert rel > 1e-7, f"{fix}: changes the solve by only {rel:.1e}"


def test_all_fixes_leave_only_small_angle_forms():
    sc = cutting_scenario()
    corr = ReferenceModel(sc, "corrected")
    printed = ReferenceModel(sc, "as-printed")
    fixed = ReferenceModel(sc, "as-printed", reference.ALL_FIXES)
    u = np.random.default_rng(7).uniform(-1.0, 1.0, 10) * corr.scales()
    rem = []
    for eps in (1e3, 1e4):
        y = (u * eps).tolist()
        theta = max(abs(y[3]), abs(y[4]))
        args = (y, 0.5, 0.02, 3e-3, 1.0)
        c = np.array(corr.solve(*args))
        r = np.max(np.abs(np.array(fixed.solve(*args)) - c) / np.abs(c))
        r0 = np.max(np.abs(np.array(printed.solve(*args)) - c) / np.abs(c))
        assert r <= REMAINDER_COEF * theta**2, f"theta {theta:.1e}: remainder {r:.2e}"
        assert r0 > 1e-2, f"theta {theta:.1e}: as printed differs by only {r0:.2e}"
        rem.append(r)
    order = math.log10(rem[1] / rem[0])
    assert 1.7 < order < 2.3, f"remainder order {order:.2f} in theta (expected 2)"


@pytest.mark.slow
@pytest.mark.parametrize("name", ["cycloidal-v0.01", "constant-acceleration-v0.01"])
def test_all_fixes_bring_printed_to_corrected(name):
    sc = preset(name)
    c = reference.simulate(sc, "corrected")["signals"]
    p = reference.simulate(sc, "as-printed", fixes=reference.ALL_FIXES)
    assert p["info"]["fixes"] == sorted(reference.ALL_FIXES)
    for k in ("h1", "h3", "h5", "theta_M", "theta_B", "f_P"):
        err = nrmse(p["signals"][k], c[k])
        assert err < ALL_FIXES_TOL, f"{name} {k}: all fixes leave {err:.2e} against corrected"


@pytest.mark.slow
def test_each_first_order_fix_matters_in_a_run():
    sc = preset("constant-acceleration-v0.01")
    every = reference.ALL_FIXES
    full = reference.simulate(sc, "as-printed", fixes=every)["signals"]
    for fix in sorted(reference.FIRST_ORDER_FIXES):
        out = reference.simulate(sc, "as-printed", fixes=every - {fix})["signals"]
        err = nrmse(out["h1"], full["h1"])
        assert err > LEAVE_ONE_OUT_MIN, f"leaving {fix} out changes h1 by only {err:.2e}"
