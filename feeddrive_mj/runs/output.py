"""Output folders: complete and from one run of one command, or absent (docs/reliability.md).

The one writer of every command's folder (``run``, ``modes``, ``design``, ``reproduce``; a
sweep's folder, which fills as its runs finish, is checked here too). :func:`check_target`
validates ``--out`` before anything runs (an empty path, a file, a folder that is not empty, a
parent that cannot be written: one line naming ``--out``). :func:`staged_folder` builds the
folder under a hidden temporary sibling name (``.NAME.XXXXXXXX.part``) and renames it into
place when it is complete: rename(2) creates the folder, or replaces an empty one, in one step.
A folder that is not empty is replaced only when asked (``replace=True``) and only if it holds
nothing but what the same command writes (its ``files`` patterns: :data:`RUN_FILES` for a run,
:data:`MODES_FILES`, :data:`DESIGN_FILES`, :data:`REPRODUCE_FILES`, :data:`SWEEP_FILES`): the
old folder is moved aside, the new one moved in, the old one deleted. On any failure or
interrupt the temporary folder is removed and the target is left as it was.
"""

from __future__ import annotations

import contextlib
import errno
import fnmatch
import os
import shutil
import tempfile
from collections.abc import Iterator
from pathlib import Path

from feeddrive_mj.checks import ScenarioError, os_error_words
from feeddrive_mj.runs import interrupts

#: What a run's folder holds (:meth:`feeddrive_mj.runs.RunResult.write`), and the hidden
#: temporary names of its writers: all that ``replace`` may delete.
RUN_FILES = (
    "mujoco.csv",
    "reference.csv",
    "reference-*.csv",
    "summary.json",
    "scenario.toml",
    "response.png",
    "report.html",
    ".*.part*",
)
#: What the other commands' folders hold (and the temporary names of their writers).
MODES_FILES = ("modes.csv", "modes.json", "frf.csv", "*.png", "*.svg", "report.html", ".*.part*")
DESIGN_FILES = (
    "*.toml",
    "design.json",
    "design.md",
    "report.html",
    "timing.json",
    "figures",
    ".*.part*",
)
REPRODUCE_FILES = (
    "report.md",
    "report.html",
    "report.json",
    "timing.json",
    "figures",
    "runs",
    "videos",
    ".*.part*",
)
SWEEP_FILES = (
    "sweep.json",
    "results.parquet",
    "results.csv",
    "fits.json",
    "parts",
    "runs",
    "sweep*.png",
    "report.html",
    ".*.part*",
)
#: Room left in a file name for the temporary prefix and suffix (NAME_MAX is 255 bytes).
_NAME_MAX = 255 - 24


class OutputError(RuntimeError):
    """The output folder could not be put in place after the run (one line naming it)."""


def is_run_file(name: str, files: tuple[str, ...] = RUN_FILES) -> bool:
    """Whether a folder entry is one a command writes (its ``files``: :data:`RUN_FILES`)."""
    return any(fnmatch.fnmatchcase(name, pattern) for pattern in files)


def check_target(
    out: str | os.PathLike[str], replace: bool = False, files: tuple[str, ...] = RUN_FILES
) -> Path:
    """The absolute output folder, validated before a run; nothing is created or changed.

    Raises
    ------
    ScenarioError
        One line naming ``--out``: empty, not a folder, the current folder, not empty
        (without ``replace``), holding files a run does not write, or not writable.
    """
    raw = os.fspath(out)
    if not raw.strip():
        raise ScenarioError("--out: must name a folder, got an empty path")
    if "\x00" in raw:
        raise ScenarioError("--out: must not contain a NUL character")
    target = Path(os.path.abspath(raw))
    cwd = Path.cwd()
    if target == cwd or target in cwd.parents:
        raise ScenarioError(f"--out: {raw} is the current folder or holds it; give a new folder")
    if len(os.fsencode(target.name)) > _NAME_MAX:
        raise ScenarioError(f"--out: the folder name is too long (at most {_NAME_MAX} bytes)")
    if target.is_symlink():
        raise ScenarioError(f"--out: {raw} is a symbolic link; give the folder itself")
    if target.exists():
        _check_existing(target, raw, replace, files)
    _check_parent(target, raw)
    return target


def _check_existing(target: Path, raw: str, replace: bool, files: tuple[str, ...]) -> None:
    if not target.is_dir():
        raise ScenarioError(f"--out: {raw} is a file, not a folder")
    try:
        entries = sorted(p.name for p in target.iterdir())
    except OSError as exc:
        raise ScenarioError(f"--out: cannot list {raw} ({os_error_words(exc)})") from None
    if not entries:
        return
    if not replace:
        raise ScenarioError(
            f"--out: {raw} is not empty ({len(entries)} entries, e.g. {entries[0]}); give "
            "--replace (replace=True in Python) to replace it whole, or a new folder"
        )
    foreign = [e for e in entries if not is_run_file(e, files)]
    if foreign:
        raise ScenarioError(
            f"--out: {raw} holds {foreign[0]}, which this command does not write; --replace "
            "replaces only the folder of an earlier run of the same command"
        )


def _check_parent(target: Path, raw: str) -> None:
    """The nearest existing ancestor is a folder in which this process can create one."""
    anc = target.parent
    while not anc.exists() and anc != anc.parent:
        anc = anc.parent
    if not anc.is_dir():
        raise ScenarioError(f"--out: {anc} is a file, so {raw} cannot be made a folder")
    try:  # the real test: create (and remove) an empty folder where the run's will go
        probe = tempfile.mkdtemp(prefix=".feeddrive-probe.", dir=anc)
        os.rmdir(probe)
    except OSError as exc:
        raise ScenarioError(
            f"--out: cannot create {raw}: {anc} is not writable ({os_error_words(exc)})"
        ) from None


def _dir_mode() -> int:
    """The mode a plain ``mkdir`` would give a new folder (0777 less the umask)."""
    mask = os.umask(0)
    os.umask(mask)
    return 0o777 & ~mask


@contextlib.contextmanager
def staged_folder(
    out: str | os.PathLike[str], replace: bool = False, files: tuple[str, ...] = RUN_FILES
) -> Iterator[tuple[Path, Path]]:
    """Yield ``(temporary, target)``: write into ``temporary``; on success it becomes ``target``.

    Raises
    ------
    ScenarioError
        From :func:`check_target`.
    OutputError
        The target was filled by another run meanwhile (and ``replace`` was not given).
    """
    target = check_target(out, replace, files)
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=f".{target.name}.", suffix=".part", dir=target.parent))
    except OSError as exc:
        raise OutputError(f"--out: cannot create {target} ({os_error_words(exc)})") from None
    try:
        yield tmp, target
        interrupts.raise_if_pending()
        os.chmod(tmp, _dir_mode())
        _commit(tmp, target, replace, files)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


def _commit(tmp: Path, target: Path, replace: bool, files: tuple[str, ...]) -> None:
    """Rename ``tmp`` to ``target``: in one step onto nothing or an empty folder, else (with
    ``replace``) by moving the earlier run's folder aside first."""
    try:
        os.rename(tmp, target)
        return
    except OSError as exc:
        if exc.errno not in (errno.EEXIST, errno.ENOTEMPTY) or not replace:
            raise OutputError(
                f"--out: {target} was filled by another run meanwhile; nothing written"
                if exc.errno in (errno.EEXIST, errno.ENOTEMPTY)
                else f"--out: cannot move the run into {target} ({os_error_words(exc)})"
            ) from None
    foreign = [p.name for p in target.iterdir() if not is_run_file(p.name, files)]
    if foreign:
        raise OutputError(f"--out: {target} now holds {foreign[0]}; not replaced")
    aside = Path(tempfile.mkdtemp(prefix=f".{target.name}.", suffix=".old", dir=target.parent))
    try:
        os.rename(target, aside / "old")
        try:
            os.rename(tmp, target)
        except BaseException:
            os.rename(aside / "old", target)
            raise
    finally:
        shutil.rmtree(aside, ignore_errors=True)


def check_writable_parent(path: str | os.PathLike[str], option: str = "--out") -> Path:
    """A file's folder exists or can be made, and this process can create files in it."""
    raw = os.fspath(path)
    if not raw.strip():
        raise ScenarioError(f"{option}: must name a file, got an empty path")
    target = Path(os.path.abspath(raw))
    _check_parent(target, raw)
    return target
