"""The compiled right-hand side (reference/compiled.py) against the pure-Python definition.

Equality is exact (bit for bit, signed zeros included): numba compiles the very functions of
reference/equations.py and motion/base.py without fast-math, so every operation, its order and
the libm sin/cos are the Python path's. No tolerance is involved; any difference is a defect.
"""

from __future__ import annotations

import hashlib
import math
import os
import subprocess
import sys
import zlib
from pathlib import Path

import feeddrive_reference as reference
import numpy as np
import pytest
from feeddrive_reference import compiled
from feeddrive_reference.integration import ReferenceModel, hold_segments, program_segments

from feeddrive_mj.contract import EQUILIBRIUM_KEYS, SIGNALS
from feeddrive_mj.inputs.presets import PRESETS, SERVO_PRESETS
from feeddrive_mj.motion.base import Piece
from feeddrive_mj.runs.executor import map_ordered
from feeddrive_mj.runs.scenarios import preset

#: The fix sets of scripts/errata_attribution.py: none, each alone, all but each, all.
FIX_SETS = (
    [frozenset()]
    + [frozenset({f}) for f in reference.ERRATA_FIXES]
    + [reference.ALL_FIXES - {f} for f in reference.ERRATA_FIXES]
    + [reference.ALL_FIXES]
)
#: Model configurations: (variant, fixes).
CONFIGS = [("corrected", frozenset())] + [("as-printed", fx) for fx in FIX_SETS]


def bits(x) -> np.ndarray:
    """The float64 bit patterns (so that -0.0 != 0.0 and every last bit counts)."""
    return np.ascontiguousarray(x, dtype=np.float64).view(np.int64)


def same_bits(a, b) -> bool:
    return np.array_equal(bits(a), bits(b))


def test_kernels_are_available_and_used() -> None:
    assert compiled.kernels() is not None, "numba is a dependency: the kernels must build"
    model = ReferenceModel(preset("cycloidal-v0.04"), integrator="scipy")
    assert model.compiled and model.rhs_path == "numba"
    fun, args = model.segment_rhs(program_segments(model.scenario.program())[0])
    assert fun.func is compiled.kernels().function("corrected", compiled.KIND_PIECE)
    assert args == ()
    # on the CyRK path the statics call the same kernel as CyRK: its C callback
    fun, _ = ReferenceModel(model.scenario).segment_rhs(program_segments(model.program)[0])
    assert isinstance(fun, compiled.CallbackRHS)
    assert ReferenceModel(model.scenario, compiled=False).rhs_path == "python"


def test_cache_key_covers_the_compiled_sources() -> None:
    """numba checks the freshness of _kernels.py only; the hash of the other sources compiled
    into the kernels (the equations, the motion pieces, the errata's fix ids, the servo
    equations) is in each kernel's closure, which numba's cache key includes."""
    from feeddrive_reference import equations, errata, servo_equations

    from feeddrive_mj.motion import base, poly, shaped

    sources = (equations, base, poly, shaped, errata, servo_equations)
    want = hashlib.sha256(b"".join(Path(m.__file__).read_bytes() for m in sources))
    assert compiled.SOURCE_KEY == want.hexdigest()
    k = compiled.kernels()
    kernels = [k.function(v, compiled.KIND_PIECE) for v in reference.VARIANTS]
    for kern in (*kernels, compiled.servo_kernel()):
        cells = [c.cell_contents for c in kern.py_func.__closure__]
        assert compiled.SOURCE_KEY in cells
        # the closure holds no dispatcher (it would pickle differently in every process and
        # miss the cache): only the key, numbers and module-level functions
        assert all(not hasattr(c, "overloads") for c in cells)
    from feeddrive_reference import _kernels

    assert "source_key" in _kernels.build_callback.__code__.co_cellvars


@pytest.mark.parametrize(("variant", "fixes"), CONFIGS, ids=lambda c: str(sorted(c) or c))
def test_random_states_on_every_piece(variant: str, fixes: frozenset) -> None:
    """Random states over seven decades around the machine's scales, random times inside
    every piece of programs with all piece kinds (and the held table), random sigma."""
    rng = np.random.default_rng(zlib.crc32(f"{variant} {sorted(fixes)}".encode()))
    names = (
        "cycloidal-v0.01",
        "constant-acceleration-v0.01",
        "asymmetric-r0.25",
        "polynomial7-v0.01",
        "tabulated-reversal",
        "constant-acceleration-v0.01-zv",  # shaped polynomial pieces
        "cycloidal-v0.04-zvd-ei",  # shaped cycloids: ShapedPiece
    )
    for name in names:
        sc = preset(name)
        py = ReferenceModel(sc, variant, fixes, compiled=False)
        nb = ReferenceModel(sc, variant, fixes, compiled=True)
        scale = py.scales()
        segs = program_segments(sc.program()) + hold_segments(0.55)
        for seg in segs:
            fun, args = nb.segment_rhs(seg)
            assert fun is not py.rhs, "a program piece must use the kernel"
            t0 = seg.t0 if math.isfinite(seg.t0) else -5.0
            t1 = seg.t1 if math.isfinite(seg.t1) else t0 + 50.0
            for _ in range(40):
                t = float(rng.uniform(t0, t1))
                y = rng.normal(size=10) * scale * 10.0 ** rng.integers(-3, 4)
                want = py.rhs(t, y, seg)
                got = fun(t, y, *args)
                assert same_bits(got, want), f"{name} {variant} {sorted(fixes)} t={t}: {got - want}"
        # the per-instant outputs and the statics use the same kernels
        assert same_bits(nb.static_state(0.3), py.static_state(0.3))
        assert same_bits(nb.state_matrix(0.6), py.state_matrix(0.6))


#: Time observed after the move in the every-preset runs: the hold piece and the free vibration
#: are integrated on both paths, the long decay of the presets' windows adds nothing to check.
AFTER_MOVE = 5.0


def _move_and_after(name: str):
    """The preset (a shaper given by its mode resolved when it loads: one program for both
    paths), observed for its whole move and AFTER_MOVE time units after it."""
    sc = preset(name)
    t_end = min(sc.simulation.t_end, sc.program().duration + AFTER_MOVE)
    return sc.replace(simulation={"t_end": t_end})


def _run_both(item: tuple[str, str]) -> tuple[str, str, bool, list[str]]:
    """One preset and variant on both paths: whether everything matches bit for bit."""
    name, variant = item
    sc = _move_and_after(name)
    a = reference.simulate(sc, variant, compiled=True, integrator="scipy")
    b = reference.simulate(sc, variant, compiled=False)
    bad = [k for k in SIGNALS if not same_bits(a["signals"][k], b["signals"][k])]
    for key in ("equilibrium_start", "equilibrium_end"):
        bad += [f"{key}.{k}" for k in EQUILIBRIUM_KEYS if not same_bits(a[key][k], b[key][k])]
    # every program piece runs on the kernels (polynomial and shaped ones included)
    paths = a["info"]["rhs"] == "numba" and b["info"]["rhs"] == "python"
    return name, variant, paths and a["info"]["nfev"] == b["info"]["nfev"], bad


#: One preset per kind of piece the kernels evaluate (the shortest that has it): the Piece
#: formulas (cycloid, constant acceleration, the asymmetric rise and fall, the hold that ends
#: every program), the polynomial pieces (a spline of 40 with a reversal: the friction sign
#: flips between segments), the shaped cycloids and the servo drive's kernel. A whole run adds
#: to test_random_states_on_every_piece the integration around the kernels (segments, the
#: statics, the per-instant f_P and N, the step control that nfev counts); more presets of a
#: kind run the same kernel on other numbers.
PIECE_KIND_PRESETS = {
    "cycloid": "cycloidal-v0.04",
    "const-acc": "constant-acceleration-v0.01",
    "cyc-rise, cyc-fall": "asymmetric-r0.25",
    "PolyPiece": "tabulated-reversal",
    "ShapedPiece": "cycloidal-v0.04-zvd-ei",
    "servo drive": "si-servo-axis",
}


def test_the_piece_kind_presets_cover_every_kind() -> None:
    """The presets of test_every_piece_kind_run_is_bit_identical hold every kind of piece that
    any preset has (a new kind fails here until it has its preset), and a servo drive."""

    def kinds(name: str) -> set[tuple[str, str]]:
        pieces = preset(name).program().pieces
        return {(type(p).__name__, p.kind if type(p) is Piece else "") for p in pieces}

    covered = set().union(*(kinds(n) for n in PIECE_KIND_PRESETS.values()))
    for name in PRESETS:
        assert kinds(name) <= covered, f"{name}: {kinds(name) - covered} not covered"
    assert set(PIECE_KIND_PRESETS.values()) & set(SERVO_PRESETS)


@pytest.mark.slow
@pytest.mark.timeout(900)  # the pure-Python right-hand side: a minute on 2 busy cores
def test_every_piece_kind_run_is_bit_identical() -> None:
    # both variants of each piece kind; a servo drive runs on the corrected equations only
    items = [(name, v) for name in PIECE_KIND_PRESETS.values() for v in reference.VARIANTS
             if name not in SERVO_PRESETS or v == "corrected"]  # fmt: skip
    for name, variant, ok, bad in map_ordered(_run_both, items, 2):
        assert ok, f"{name} {variant}: info rhs/nfev differ between the paths"
        assert not bad, f"{name} {variant}: signals differ between the paths: {bad}"


@pytest.mark.parametrize("fixes", FIX_SETS, ids=lambda fx: "+".join(sorted(fx)) or "none")
@pytest.mark.slow
def test_errata_fix_runs_are_bit_identical(fixes: frozenset) -> None:
    """Every fix set of the attribution study, on a short cycloidal run (T = 20, 5 after)."""
    sc = preset("cycloidal-v0.04").replace(simulation={"t_end": 25.0})
    a = reference.simulate(sc, "as-printed", fixes=fixes, compiled=True, integrator="scipy")
    b = reference.simulate(sc, "as-printed", fixes=fixes, compiled=False)
    for k in SIGNALS:
        assert same_bits(a["signals"][k], b["signals"][k]), f"{sorted(fixes)}: {k} differs"


def test_compiled_fsum_is_pythons() -> None:
    """The kernels' ``math.fsum`` (ShapedPiece.at sums its copies with it) is CPython's exactly
    rounded sum, bit for bit, on sums with heavy cancellation and on the ordinary ones."""
    from feeddrive_reference import _kernels  # noqa: F401  (registers the overload)
    from numba import njit, types
    from numba.typed import List

    @njit
    def fsum(values):
        return math.fsum(values)

    rng = np.random.default_rng(7)
    for n in range(0, 12):
        for _ in range(300):
            x = rng.normal(size=n) * 10.0 ** rng.integers(-20, 20, size=n)
            if n > 1 and rng.random() < 0.5:
                x[-1] = -math.fsum(x[:-1]) * (1.0 + rng.normal() * 1e-15)  # cancellation
            values = [float(v) for v in x]
            typed = List.empty_list(types.float64)
            for v in values:
                typed.append(v)
            assert same_bits(fsum(typed), math.fsum(values)), values


@pytest.mark.slow
def test_without_numba_the_python_path_runs_and_says_so_once() -> None:
    """numba made unimportable: one line on stderr for several models, the same results."""
    code = (
        "import sys; sys.modules['numba'] = None\n"
        "import hashlib, feeddrive_reference as r\n"
        "from feeddrive_mj.inputs.presets import preset\n"
        "sc = preset('cycloidal-v0.04').replace(simulation={'t_end': 25.0})\n"
        "outs = [r.simulate(sc, v) for v in ('corrected', 'as-printed', 'corrected')]\n"
        "print([o['info']['rhs'] for o in outs])\n"
        "print(hashlib.sha256(outs[0]['signals']['N'].tobytes()).hexdigest())\n"
        "try:\n"
        "    r.ReferenceModel(sc, compiled=True)\n"
        "except ValueError as e:\n"
        "    print(e)\n"
    )
    env = {k: v for k, v in os.environ.items() if k != "PYTHONWARNINGS"}
    proc = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=300, env=env
    )
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.splitlines()
    assert lines[0] == "['python', 'python', 'python']"
    sc = preset("cycloidal-v0.04").replace(simulation={"t_end": 25.0})
    want = reference.simulate(sc, "corrected", integrator="scipy")["signals"]["N"]
    assert lines[1] == hashlib.sha256(want.tobytes()).hexdigest(), "results differ without numba"
    assert "needs numba" in lines[2]
    notes = [ln for ln in proc.stderr.splitlines() if "numba is not installed" in ln]
    assert len(notes) == 1, proc.stderr


def test_each_kernel_has_a_name_of_its_own() -> None:
    """numba names a kernel's symbols, environment and cache index after its qualified name;
    kernels of one name compiled in two processes collide when one process loads both
    ("'descr' is NULL": _kernels._own_name). Every kernel's name is its own."""
    k = compiled.kernels()
    names = [k.function(v, kind).py_func.__qualname__ for v in reference.VARIANTS
             for kind in compiled.KINDS]  # fmt: skip
    names += [
        k.callback(v, kind).__qualname__ for v in reference.VARIANTS for kind in compiled.KINDS
    ]
    assert len(set(names)) == len(names), names
