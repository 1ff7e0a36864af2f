"""Running the command line from tests: in-process by default, a subprocess where the process is
the point (signals, the interpreter's own exit status, a fresh environment).

``feeddrive(*args)`` calls :func:`feeddrive_mj.cli.main` in this process with stdout and stderr
captured, and returns the same three fields a :class:`subprocess.CompletedProcess` has
(``returncode``, ``stdout``, ``stderr``), so a check reads the same either way. argparse's usage
errors end in ``SystemExit``; its code is the return code, as the interpreter would make it.
In-process runs keep the suite's ``filterwarnings = error``: a warning the command emits fails
the test instead of scrolling past on a subprocess's stderr.
"""

from __future__ import annotations

import contextlib
import io
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

from feeddrive_mj.inputs.presets import PRESETS


@dataclass(frozen=True)
class Completed:
    """What a finished command left: its exit status and its two streams."""

    args: tuple[str, ...]
    returncode: int
    stdout: str
    stderr: str


def _exit_code(exc: SystemExit) -> int:
    """The status the interpreter makes of ``SystemExit(code)``."""
    if exc.code is None:
        return 0
    return exc.code if isinstance(exc.code, int) else 1


def feeddrive(*args: str, cwd: Path | None = None, timeout: float | None = None) -> Completed:
    """Run ``feeddrive ARGS`` in-process (``timeout`` is the suite's: pytest-timeout)."""
    from feeddrive_mj.cli import main

    del timeout  # the per-test timeout of pyproject.toml bounds an in-process command
    out, err = io.StringIO(), io.StringIO()
    where = contextlib.chdir(cwd) if cwd is not None else contextlib.nullcontext()
    with where, contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = main(list(args))
        except SystemExit as exc:
            code = _exit_code(exc)
    return Completed(tuple(args), code, out.getvalue(), err.getvalue())


def feeddrive_process(
    *args: str, timeout: float = 240, cwd: Path | None = None
) -> subprocess.CompletedProcess:
    """Run ``python -m feeddrive_mj.cli ARGS`` as a subprocess (for what only a process shows)."""
    return subprocess.run(
        [sys.executable, "-m", "feeddrive_mj.cli", *args],
        capture_output=True,
        text=True,
        timeout=timeout,
        cwd=cwd,
    )


def assert_one_line_error(proc: Completed | subprocess.CompletedProcess, *fragments: str) -> None:
    """A refused command: nonzero status, one line on stderr holding every fragment, no
    traceback."""
    assert proc.returncode != 0, f"exit 0 on bad input: {proc.stdout}"
    err = proc.stderr.strip()
    assert "Traceback" not in err, f"traceback shown:\n{err}"
    assert len(err.splitlines()) == 1, f"error is not one line:\n{err}"
    for frag in fragments:
        assert frag in err, f"{frag!r} not in {err!r}"


def write_scenario(tmp_path: Path, old: str, new: str, name: str = "cycloidal-v0.04") -> Path:
    """The preset's TOML with ``old`` replaced by ``new`` (``old`` must be there: a preset that
    changes fails here instead of leaving the file as it was), written to ``tmp_path``."""
    text = PRESETS[name].toml()
    assert text.count(old) == 1, f"{old!r} is not once in the TOML of {name}"
    path = tmp_path / "bad.toml"
    path.write_text(text.replace(old, new))
    return path
