"""Provenance (parameters, package versions, git revision) and atomic file output."""

from __future__ import annotations

import datetime as _dt
import functools
import os
import platform
import subprocess
import tempfile
from importlib import metadata
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol

if TYPE_CHECKING:
    from types import TracebackType

#: Root of the source tree (the folder holding models/, reference/ and feeddrive_mj/) when the
#: package runs from a checkout; an installed wheel has no source tree there.
REPO_ROOT = Path(__file__).resolve().parent.parent


def in_source_tree() -> bool:
    """Whether the package runs from a git checkout of the project (an editable install)."""
    return (REPO_ROOT / "pyproject.toml").is_file() and (REPO_ROOT / ".git").exists()


class _Parameters(Protocol):
    """Anything whose parameters are a plain dict (a Scenario)."""

    def to_dict(self) -> dict[str, Any]: ...


_PACKAGES = (
    "feeddrive-mj",
    "mujoco",
    "numpy",
    "scipy",
    "numba",
    "pyarrow",
    "matplotlib",
    "imageio",
    "imageio-ffmpeg",
    "pin",  # Pinocchio, the optional third engine ("not installed" without the extra)
)


def package_versions() -> dict[str, str]:
    """Installed versions of the packages that produce the results, and Python's."""
    out = {"python": platform.python_version()}
    for name in _PACKAGES:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = "not installed"
    return out


@functools.lru_cache(maxsize=1)
def git_revision() -> str:
    """The source tree's git revision (with ``-dirty`` for local changes), or ``unknown``.

    ``unknown`` too for an installed wheel: its files are not in a checkout of the project (a
    surrounding repository's revision would be wrong).
    """
    if not in_source_tree():
        return "unknown"
    try:
        rev = subprocess.run(
            ["git", "-C", str(REPO_ROOT), "describe", "--always", "--dirty", "--abbrev=12"],
            capture_output=True,
            text=True,
            timeout=10,
            check=True,
        ).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return rev or "unknown"


def provenance(scenario: _Parameters | None = None) -> dict[str, Any]:
    """What produced an output: versions, revision, date and (if given) the scenario."""
    out: dict[str, Any] = {
        "package_versions": package_versions(),
        "git_revision": git_revision(),
        "date": _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%d"),
    }
    if scenario is not None:
        out["scenario"] = scenario.to_dict()
    return out


def json_ready(obj: Any) -> Any:
    """``obj`` as strict JSON can hold it: numpy scalars to Python numbers, tuples to lists,
    a non-finite float (an undamped mode's infinite peak, an unbounded jerk) to None (null)."""
    import math

    if isinstance(obj, dict):
        return {str(k): json_ready(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [json_ready(v) for v in obj]
    if hasattr(obj, "item") and callable(obj.item) and not isinstance(obj, str | bytes):
        try:
            obj = obj.item()
        except (TypeError, ValueError):
            return obj
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def _umask_mode() -> int:
    """The mode a plain ``open()`` would give a new file (0666 less the umask)."""
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


def atomic_write_bytes(path: Path, data: bytes) -> Path:
    """Write ``data`` to a temporary file beside ``path``, then rename it into place."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".part", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
        os.chmod(tmp, _umask_mode())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def atomic_write_text(path: Path, text: str) -> Path:
    """Text version of :func:`atomic_write_bytes` (UTF-8)."""
    return atomic_write_bytes(path, text.encode("utf-8"))


class AtomicPath:
    """Context manager giving a temporary path beside ``path``; renamed into place on success.

    For writers that need a file name (matplotlib, ffmpeg). On any exception the temporary
    file is removed and ``path`` is left untouched.
    """

    def __init__(self, path: str | Path, suffix: str | None = None) -> None:
        self.path = Path(path)
        self.suffix = suffix if suffix is not None else self.path.suffix
        self.tmp: Path | None = None

    def __enter__(self) -> Path:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(
            prefix=f".{self.path.stem}.", suffix=f".part{self.suffix}", dir=self.path.parent
        )
        os.close(fd)
        self.tmp = Path(tmp)
        return self.tmp

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        assert self.tmp is not None
        if exc_type is None:
            os.chmod(self.tmp, _umask_mode())
            os.replace(self.tmp, self.path)
        else:
            self.tmp.unlink(missing_ok=True)
