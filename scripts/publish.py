"""Repository upkeep: refresh README.md's claims table and docs/figures/ from a reproduce run.

A maintainer's script, not library code (it rewrites files of the source tree). It runs
``feeddrive reproduce`` into ``--out`` (or reads the report of an earlier run there with
``--existing``), copies the key figure to ``docs/figures/`` and rewrites the block between the
README's markers with the claims table (``feeddrive_mj.paper.report.claims_table``)::

    .venv/bin/python scripts/publish.py [--out out/reproduce] [--existing] [--workers N]
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from feeddrive_mj.paper import figures as paper_figures
from feeddrive_mj.paper.report import claims_table
from feeddrive_mj.provenance import atomic_write_text

#: The source tree this script lives in.
ROOT = Path(__file__).resolve().parents[1]
#: The README's claims block.
README_BEGIN = "<!-- claims:begin -->"
README_END = "<!-- claims:end -->"


def update_readme(report_json: str | Path | Mapping[str, Any], readme_path: str | Path) -> bool:
    """Rewrite the block between :data:`README_BEGIN` and :data:`README_END` in a README.

    Parameters
    ----------
    report_json : path to report.json, or its content
    readme_path : path of the README

    Returns
    -------
    bool
        False (and the file untouched) if the README or either marker is missing.
    """
    if isinstance(report_json, Mapping):
        report = report_json
    else:
        report = json.loads(Path(report_json).read_text(encoding="utf-8"))
    path = Path(readme_path)
    if not path.is_file():
        return False
    text = path.read_text(encoding="utf-8")
    i, j = text.find(README_BEGIN), text.find(README_END)
    if i < 0 or j < i:
        return False
    block = (
        f"{README_BEGIN}\n<!-- written by scripts/publish.py from `feeddrive reproduce`'s "
        f"report; do not edit by hand -->\n\n{claims_table(report)}\n"
    )
    new = text[:i] + block + text[j:]
    if new != text:
        atomic_write_text(path, new)
    return True


def publish_docs(report: Mapping[str, Any], out: Path, root: Path) -> None:
    """Copy the key figure to ``root/docs/figures`` and update ``root/README.md``'s claims."""
    src = out / "figures" / f"{paper_figures.KEY_FIGURE}.png"
    dst = root / "docs" / "figures" / f"{paper_figures.KEY_FIGURE}.png"
    dst.parent.mkdir(parents=True, exist_ok=True)
    tmp = dst.with_name(f".{dst.name}.part")
    shutil.copyfile(src, tmp)
    tmp.replace(dst)
    if not update_readme(report, root / "README.md"):
        print(
            f"README: no {README_BEGIN} ... {README_END} block in {root / 'README.md'}; "
            "claims table not written",
            file=sys.stderr,
        )


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", type=Path, default=ROOT / "out" / "reproduce")
    p.add_argument("--existing", action="store_true", help="publish the report already in --out")
    p.add_argument("--workers", type=int, default=None)
    args = p.parse_args()
    if not args.existing:
        from feeddrive_mj.paper.reproduce import reproduce

        reproduce(args.out, workers=args.workers)
    report = json.loads((args.out / "report.json").read_text(encoding="utf-8"))
    publish_docs(report, args.out, ROOT)
    print(f"published {paper_figures.KEY_FIGURE}.png and the README's claims from {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
