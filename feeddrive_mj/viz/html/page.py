"""One self-contained HTML page: text, Bokeh plots and tables, images and video, all inline.

A :class:`Page` collects blocks in order and :meth:`Page.write` renders them into one file:
BokehJS itself (only the bundles the page uses: core, widgets, tables; no MathJax, no WebGL)
inside ``<script>`` tags, every plot's data in the document's JSON, PNG figures and videos as
``data:`` URIs. Nothing is fetched when the page opens, so it works from ``file://`` on a
machine without a network (tests/test_browser.py opens every kind of page with the network
blocked). The plotting is Bokeh's; the page adds no script of its own.
"""

from __future__ import annotations

import base64
import html
import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from feeddrive_mj.provenance import atomic_write_text
from feeddrive_mj.viz.style import HTML_CSS, HTML_TABLE_ROW_HEIGHT

#: A table with at least this many rows is a sortable DataTable; a shorter one plain HTML
#: (its text wraps, which a DataTable's cells do not).
LONG_TABLE_ROWS = 8
#: Height of a DataTable: at most this many rows show at once (it scrolls) [rows].
TABLE_VISIBLE_ROWS = 20
#: Numbers in a DataTable: 4 significant digits, scientific outside 1e-3 .. 1e5.
NUMBER_FORMAT: dict[str, Any] = dict(
    precision=4, power_limit_low=-3, power_limit_high=5, nan_format="-", null_format="-"
)
#: Media types of the files a page embeds.
MEDIA_TYPES = {
    ".png": "image/png",
    ".svg": "image/svg+xml",
    ".mp4": "video/mp4",
    ".gif": "image/gif",
}


def _bokeh_resources() -> Any:
    from bokeh.resources import Resources

    return Resources(mode="inline", components=["bokeh", "bokeh-widgets", "bokeh-tables"])


def components(models: Mapping[str, Any]) -> tuple[str, dict[str, str]]:
    """Bokeh's ``bokeh.embed.components`` for models of no document, with ids of the page's own.

    Bokeh names each model by a process-wide counter and the document and its root elements by
    random UUIDs, so the same page written twice would differ in its ids. Here every model (and
    the document's config) is numbered in the order Bokeh's ``collect_models`` walks them from
    the roots, the document is
    ``doc`` and the roots ``root-<key>``: the page's bytes are a function of its content
    (tests/test_html.py writes one page twice). Returns the ``<script>`` and one ``<div>`` per key.
    """
    from bokeh.core.templates import MACROS, ROOT_DIV
    from bokeh.core.types import ID
    from bokeh.document import Document
    from bokeh.embed.bundle import Script, bundle_for_objs_and_resources
    from bokeh.embed.elements import script_for_render_items
    from bokeh.embed.util import RenderItem
    from bokeh.model import collect_models

    roots = list(models.values())
    if any(m.document is not None for m in roots):
        raise ValueError("components: a model of the page belongs to a document already")
    doc = Document()
    # before the roots join the document (it indexes them by id); its config is not indexed
    for k, m in enumerate(collect_models(*roots, doc.config)):
        m._id = ID(f"p{1000 + k}")
    for m in roots:
        doc.add_root(m)
    doc.validate()
    item = RenderItem(docid=ID("doc"), roots={m: ID(f"root-{key}") for key, m in models.items()})
    bundle = bundle_for_objs_and_resources(None, None)  # as Bokeh's components: no resources
    bundle.add(Script(script_for_render_items({ID("doc"): doc.to_json(deferred=False)}, [item])))
    script = bundle.scripts(tag=True)
    divs = {
        key: ROOT_DIV.render(root=root, macros=MACROS)
        for key, root in zip(models, item.roots, strict=True)
    }
    return script, divs


def data_uri(path: Path) -> str:
    """The file as a ``data:`` URI (base64)."""
    kind = MEDIA_TYPES.get(path.suffix.lower())
    if kind is None:
        raise ValueError(
            f"{path.name}: cannot embed a {path.suffix} file ({', '.join(MEDIA_TYPES)})"
        )
    return f"data:{kind};base64," + base64.b64encode(path.read_bytes()).decode("ascii")


def _cell(v: Any) -> tuple[Any, bool]:
    """A table cell as a number where it reads as one (for sorting), else its text.

    An empty cell (None, "", "-") is a number (NaN, shown as "-") so that it does not turn its
    column into text.
    """
    if v is None or (isinstance(v, str) and v.strip() in ("", "-")):
        return float("nan"), True
    if isinstance(v, bool):
        return str(v), False
    if isinstance(v, int | float):
        return float(v), True
    text = str(v).strip().strip("*").strip()
    try:
        return float(text), True
    except ValueError:
        return str(v), False


def data_table(headers: Sequence[str], rows: Sequence[Sequence[Any]]) -> Any:
    """A sortable Bokeh DataTable (click a header to sort); numeric columns sort as numbers."""
    from bokeh.models import ColumnDataSource, DataTable, ScientificFormatter, TableColumn

    cols: dict[str, list[Any]] = {}
    columns = []
    for j, head in enumerate(headers):
        cells = [_cell(r[j] if j < len(r) else "") for r in rows]
        numeric = all(is_num for _, is_num in cells) and bool(cells)
        key = f"c{j}"
        if numeric:
            cols[key] = [c for c, _ in cells]
            kw: dict[str, Any] = {"formatter": ScientificFormatter(**NUMBER_FORMAT)}
        else:
            cols[key] = ["" if (c != c) else str(c) for c, _ in cells]  # NaN: empty text
            kw = {}
        columns.append(TableColumn(field=key, title=str(head), **kw))
    n_show = min(len(rows), TABLE_VISIBLE_ROWS)
    return DataTable(
        source=ColumnDataSource(cols),
        columns=columns,
        sortable=True,
        index_position=None,
        reorderable=False,  # column dragging needs jquery-ui, which BokehJS does not bundle
        height=HTML_TABLE_ROW_HEIGHT * (n_show + 1) + 4,
        row_height=HTML_TABLE_ROW_HEIGHT,
        sizing_mode="stretch_width",
        css_classes=["feeddrive-table"],
    )


def html_table(headers: Sequence[str], rows: Sequence[Sequence[Any]]) -> str:
    """A plain HTML table (cells escaped)."""
    head = "".join(f"<th>{html.escape(str(h))}</th>" for h in headers)
    body = "".join(
        "<tr>" + "".join(f"<td>{html.escape(str(c))}</td>" for c in r) + "</tr>" for r in rows
    )
    return f'<table class="md"><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>'


@dataclass
class Page:
    """An HTML page built block by block; :meth:`write` renders it (see the module docstring).

    Attributes
    ----------
    title : str
        The page's title and first heading.
    provenance : mapping
        Versions, git revision and date (and the scenario), shown at the end as JSON.
    """

    title: str
    provenance: Mapping[str, Any] = field(default_factory=dict)
    _blocks: list[tuple[str, Any]] = field(default_factory=list)

    def html(self, fragment: str) -> None:
        """Raw HTML (already escaped where it holds text)."""
        self._blocks.append(("html", fragment))

    def heading(self, text: str, level: int = 2) -> None:
        """A heading (text escaped)."""
        self.html(f"<h{level}>{html.escape(text)}</h{level}>")

    def text(self, text: str, css: str = "") -> None:
        """A paragraph (text escaped); ``css`` a class (``note``, ``caption``)."""
        cls = f' class="{css}"' if css else ""
        self.html(f"<p{cls}>{html.escape(text)}</p>")

    def bokeh(self, model: Any, caption: str | None = None) -> None:
        """A Bokeh plot, layout or table, with an optional caption under it."""
        self._blocks.append(("bokeh", model))
        if caption:
            self.text(caption, "caption")

    def table(
        self, headers: Sequence[str], rows: Sequence[Sequence[Any]], caption: str = ""
    ) -> None:
        """A table: sortable DataTable when long (:data:`LONG_TABLE_ROWS`), else plain HTML."""
        if len(rows) >= LONG_TABLE_ROWS:
            self.bokeh(data_table(headers, rows))
        else:
            self.html(html_table(headers, rows))
        if caption:
            self.text(caption, "caption")

    def image(self, path: Path, caption: str = "") -> None:
        """A PNG or SVG figure, embedded, with its caption."""
        alt = html.escape(caption or path.name)
        self.html(f'<img src="{data_uri(path)}" alt="{alt}">')
        if caption:
            self.text(caption, "caption")

    def video(self, path: Path, caption: str = "") -> None:
        """An MP4 (a ``<video>`` with controls) or GIF, embedded."""
        if path.suffix.lower() == ".gif":
            self.image(path, caption)
            return
        self.html(f'<video controls muted style="max-width:100%" src="{data_uri(path)}"></video>')
        if caption:
            self.text(caption, "caption")

    def render(self) -> str:
        """The page's HTML text."""
        models = {f"m{k}": obj for k, (kind, obj) in enumerate(self._blocks) if kind == "bokeh"}
        script, divs = components(models) if models else ("", {})
        body = []
        for k, (kind, obj) in enumerate(self._blocks):
            body.append(divs[f"m{k}"] if kind == "bokeh" else obj)
        prov = html.escape(json.dumps(dict(self.provenance), indent=2, sort_keys=True))
        res = _bokeh_resources() if models else None
        return "\n".join(
            [
                "<!DOCTYPE html>",
                '<html lang="en">',
                "<head>",
                '<meta charset="utf-8">',
                f"<title>{html.escape(self.title)}</title>",
                f"<style>{HTML_CSS}</style>",
                res.render_js() if res is not None else "",
                script,
                "</head>",
                "<body>",
                f"<h1>{html.escape(self.title)}</h1>",
                *body,
                *([f"<h2>Provenance</h2>\n<pre>{prov}</pre>"] if self.provenance else []),
                "</body>",
                "</html>",
                "",
            ]
        )

    def write(self, path: str | Path) -> Path:
        """Write the page atomically (temporary name, then rename); returns the path."""
        return atomic_write_text(Path(path), self.render())
