"""Packaging as users install it: a built wheel in a fresh virtual environment, used from
another directory, with the MJCF files as package data and no generic top-level module.

The fresh environment borrows the third-party dependencies (mujoco, numpy, ...) of the test
environment through a ``.pth`` line instead of downloading them again; a directory named in a
``.pth`` file is not itself scanned for ``.pth`` files, so the test environment's editable
install of this project stays invisible there.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import sysconfig
import venv
import zipfile
from pathlib import Path

import pytest

#: Every test here builds or installs the wheel (the slow tier).
pytestmark = pytest.mark.slow

ROOT = Path(__file__).resolve().parents[1]


def _source_modules() -> set[str]:
    """Every module of the source tree, as the path it must have inside the wheel."""
    out = {
        f"feeddrive_mj/{p.relative_to(ROOT / 'feeddrive_mj')}"
        for p in ROOT.glob("feeddrive_mj/**/*.py")
    }
    out |= {
        f"feeddrive_reference/{p.relative_to(ROOT / 'reference')}"
        for p in ROOT.glob("reference/*.py")
    }
    out |= {
        f"feeddrive_mj/models/{p.name}"
        for p in (ROOT / "models").iterdir()
        if p.suffix in (".py", ".xml")
    }
    out |= {  # the move files of the tabulated presets (package data)
        f"feeddrive_mj/{p.relative_to(ROOT / 'feeddrive_mj')}"
        for p in ROOT.glob("feeddrive_mj/inputs/moves/*.csv")
    }
    return out


#: What a build needs from the checkout (pip builds in the source folder: build from a copy, so
#: that the checkout gets no build/ folder and nothing outside these can leak into the wheel).
BUILD_INPUTS = ("feeddrive_mj", "reference", "models", "pyproject.toml", "setup.py", "README.md")


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    src = tmp_path_factory.mktemp("src")
    for name in BUILD_INPUTS:
        if (ROOT / name).is_dir():
            # not the checkout's compiled extension: the build must compile its own
            ignore = shutil.ignore_patterns("__pycache__", "*.so")
            shutil.copytree(ROOT / name, src / name, ignore=ignore)
        else:
            shutil.copy(ROOT / name, src / name)
    dist = tmp_path_factory.mktemp("dist")
    proc = subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", str(src), "-w", str(dist)],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert proc.returncode == 0, proc.stderr
    (whl,) = dist.glob("feeddrive_mj-*.whl")
    return whl


@pytest.fixture(scope="module")
def installed(wheel: Path, tmp_path_factory) -> Path:
    """A fresh venv with the wheel installed; returns its python."""
    env_dir = tmp_path_factory.mktemp("venv")
    venv.create(env_dir, with_pip=True)
    py = env_dir / "bin" / "python"
    site = subprocess.run(
        [str(py), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
        capture_output=True,
        text=True,
        check=True,
    ).stdout.strip()
    Path(site, "borrowed_dependencies.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    proc = subprocess.run(
        [str(py), "-m", "pip", "install", "-q", "--no-deps", "--no-index", str(wheel)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr
    return py


def test_wheel_holds_every_module_and_the_models(wheel: Path) -> None:
    names = set(zipfile.ZipFile(wheel).namelist())
    missing = sorted(_source_modules() - names)
    assert not missing, f"not in the wheel: {missing}"
    tops = {n.split("/")[0] for n in names if not n.split("/")[0].endswith(".dist-info")}
    assert tops == {"feeddrive_mj", "feeddrive_reference"}, tops
    # the native MuJoCo path, compiled at build time against the mujoco wheel's headers
    assert any(n.startswith("feeddrive_mj/engines/mujoco/_native.") for n in names), names


def test_installed_wheel_runs_a_preset_from_another_directory(installed: Path, tmp_path) -> None:
    work = tmp_path / "elsewhere"
    work.mkdir()
    # the default path choice (auto), whatever this test session chose
    env = {
        k: v
        for k, v in os.environ.items()
        if k != "PYTHONPATH" and not k.startswith("FEEDDRIVE_MUJOCO_PATH")
    }
    feeddrive = installed.parent / "feeddrive"
    proc = subprocess.run(
        [str(feeddrive), "run", "--preset", "cycloidal-v0.04", "--out", "X", "--no-plot"],
        cwd=work,
        capture_output=True,
        text=True,
        timeout=300,
        env=env,
    )
    assert proc.returncode == 0, proc.stderr
    summary = json.loads((work / "X" / "summary.json").read_text())
    # the installed package ran, not this checkout (which has no models under feeddrive_mj/)
    where = subprocess.run(
        [
            str(installed),
            "-c",
            "import feeddrive_mj, feeddrive_mj.models as m; print(m.MODELS_DIR)",
        ],
        cwd=work,
        capture_output=True,
        text=True,
        env=env,
    ).stdout.strip()
    assert Path(where).is_relative_to(installed.parent.parent), where
    # both engines agree as in a checkout (the agreement threshold of docs/metrics.md, 1e-4)
    assert summary["agreement"]["mujoco vs reference:corrected"]["h1"]["nrmse"] < 1e-4
    # the installed wheel's compiled extension loads and ran (no fallback note)
    assert summary["engines"]["mujoco"]["info"]["mujoco_path"] == "native", proc.stderr
    assert "native MuJoCo path not available" not in proc.stderr


def test_installed_wheel_reads_a_shipped_move_file(installed: Path, tmp_path) -> None:
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    code = (
        "import feeddrive_mj; p = feeddrive_mj.preset('tabulated-reversal').program(); "
        "print(p.duration, p.s_start, p.s_end, min(p.signs))"
    )
    proc = subprocess.run(
        [str(installed), "-c", code], cwd=tmp_path, capture_output=True, text=True, env=env
    )
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.split() == ["80.0", "0.4", "0.8", "-1.0"]


def test_no_generic_top_level_module(installed: Path, tmp_path) -> None:
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    proc = subprocess.run(
        [str(installed), "-c", "import reference"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        env=env,
    )
    assert proc.returncode != 0 and "ModuleNotFoundError" in proc.stderr, proc.stderr


def test_installed_wheel_caches_the_compiled_reference(installed: Path, tmp_path) -> None:
    """numba caches the reference's kernels inside the installed package (its __pycache__),
    so a second process loads them (cache hits, no compilation)."""
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "NUMBA_CACHE_DIR")}
    code = (
        "import json\n"
        "from feeddrive_reference import compiled\n"
        "k = compiled.kernels()\n"
        "st = [k.function(v, compiled.KIND_PIECE).stats for v in ('corrected', 'as-printed')]\n"
        "print(json.dumps({'path': st[0].cache_path,"
        " 'hits': sum(sum(s.cache_hits.values()) for s in st),"
        " 'misses': sum(sum(s.cache_misses.values()) for s in st)}))\n"
    )
    outs = []
    for _ in range(2):
        proc = subprocess.run(
            [str(installed), "-c", code],
            cwd=tmp_path,
            capture_output=True,
            text=True,
            env=env,
            timeout=600,
        )
        assert proc.returncode == 0, proc.stderr
        outs.append(json.loads(proc.stdout.strip().splitlines()[-1]))
    site = Path(outs[0]["path"])
    assert site.is_relative_to(installed.parent.parent), site  # inside the venv's package
    assert site.name == "__pycache__" and site.parent.name == "feeddrive_reference", site
    assert outs[1] == {"path": outs[0]["path"], "hits": 2, "misses": 0}, outs
