"""A report's Markdown as page blocks: text through markdown-it, tables and figures apart.

The Markdown reports (``report.md``, ``design.md``) stay the reference text; their page is
made from the same text, so it holds the same numbers. Three kinds of block:

- a table (a line starting with ``|`` followed by a ``|---|`` line, up to the first line that
  does not start with ``|``): the page's table (sortable when long, :meth:`Page.table`);
- a figure (a line that is only ``![caption](file.png)``): the interactive figure given for
  that file, if any, with the static file linked; otherwise the image itself, embedded; its
  caption is the alt text;
- everything else (headings, paragraphs, lists, code): HTML from markdown-it (CommonMark),
  fenced code kept whole.

The first ``# heading`` is the page's title (not repeated).
"""

from __future__ import annotations

import html
import re
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from feeddrive_mj.viz.html.page import Page

_IMAGE = re.compile(r"^!\[(?P<alt>[^\]]*)\]\((?P<src>[^)\s]+)\)\s*$")
_SEPARATOR = re.compile(r"^\|?\s*:?-{3,}:?\s*(\|\s*:?-{3,}:?\s*)*\|?\s*$")


def split_row(line: str) -> list[str]:
    """The cells of one Markdown table row (``\\|`` is a literal bar)."""
    text = line.strip()
    if text.startswith("|"):
        text = text[1:]
    if text.endswith("|") and not text.endswith("\\|"):
        text = text[:-1]
    cells = re.split(r"(?<!\\)\|", text)
    return [c.strip().replace("\\|", "|") for c in cells]


def _plain(cell: str) -> str:
    """A cell's text without Markdown emphasis and code marks."""
    return re.sub(r"(\*\*|\*|`)", "", cell)


def blocks(text: str) -> list[tuple[str, Any]]:
    """The Markdown as ("markdown", text) / ("table", (headers, rows)) / ("image", (alt, src))."""
    lines = text.splitlines()
    out: list[tuple[str, Any]] = []
    buf: list[str] = []
    fenced = False
    k = 0

    def flush() -> None:
        if any(s.strip() for s in buf):
            out.append(("markdown", "\n".join(buf)))
        buf.clear()

    while k < len(lines):
        line = lines[k]
        if line.lstrip().startswith("```"):
            fenced = not fenced
        if not fenced and line.lstrip().startswith("|") and k + 1 < len(lines):
            if _SEPARATOR.match(lines[k + 1].strip()):
                flush()
                headers = [_plain(c) for c in split_row(line)]
                rows = []
                k += 2
                while k < len(lines) and lines[k].lstrip().startswith("|"):
                    rows.append([_plain(c) for c in split_row(lines[k])])
                    k += 1
                out.append(("table", (headers, rows)))
                continue
        m = _IMAGE.match(line.strip()) if not fenced else None
        if m:
            flush()
            out.append(("image", (m["alt"], m["src"])))
        else:
            buf.append(line)
        k += 1
    flush()
    return out


def _to_html(text: str) -> str:
    from markdown_it import MarkdownIt

    return MarkdownIt("commonmark", {"html": False}).render(text)


def markdown_page(
    text: str,
    folder: Path,
    *,
    interactive: Mapping[str, Any] | None = None,
    provenance: Mapping[str, Any] | None = None,
    title: str | None = None,
) -> Page:
    """A page from a Markdown report (see the module docstring).

    Parameters
    ----------
    text : str
        The Markdown.
    folder : Path
        The report's folder: image paths are relative to it.
    interactive : mapping, optional
        Image path (as written in the Markdown) -> the Bokeh figure shown in its place.
    provenance : mapping, optional
        Shown at the end of the page.
    title : str, optional
        The page title; default the first ``# heading``.
    """
    interactive = dict(interactive or {})
    parts = blocks(text)
    if title is None:
        for kind, obj in parts:
            if kind == "markdown":
                m = re.search(r"^# (.+)$", obj, flags=re.M)
                if m:
                    title = m[1].strip()
                    break
    page = Page(title or folder.name, provenance or {})
    for kind, obj in parts:
        if kind == "markdown":
            if title is not None:
                obj = re.sub(rf"^# {re.escape(title)}\s*$", "", obj, count=1, flags=re.M)
            page.html(_to_html(obj))
        elif kind == "table":
            headers, rows = obj
            page.table(headers, rows)
        else:
            alt, src = obj
            if src in interactive:
                page.bokeh(interactive[src], alt)
                page.html(
                    f'<p class="note">Static figure: <a href="{html.escape(src)}">'
                    f"{html.escape(src)}</a> (beside this page).</p>"
                )
            elif (folder / src).is_file():
                page.image(folder / src, alt)
            else:
                page.text(f"{alt} ({src}: not found beside the page)", "note")
    return page


def write_markdown_page(
    markdown_path: str | Path,
    *,
    interactive: Mapping[str, Any] | None = None,
    provenance: Mapping[str, Any] | None = None,
    videos: list[Path] | None = None,
    name: str = "report.html",
) -> Path:
    """Write the page of a Markdown report beside it (``report.html``); returns its path.

    ``videos`` are embedded at the end, under a heading "Videos".
    """
    md = Path(markdown_path)
    page = markdown_page(
        md.read_text(encoding="utf-8"), md.parent, interactive=interactive, provenance=provenance
    )
    if videos:
        page.heading("Videos")
        for v in videos:
            page.video(v, v.name)
    return page.write(md.parent / name)
