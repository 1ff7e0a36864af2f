"""Self-contained interactive pages (``report.html``) drawn with Bokeh (docs/browser.md).

One file per page with BokehJS, every plot's data, figures and videos inline, so that it opens
from ``file://`` without a network. :mod:`.page` builds the page, :mod:`.plots` the figures
(time histories with the engines overlaid, x-y plots with log axes, display-only decimation),
:mod:`.markdown` turns a report's Markdown into the page's text and sortable tables, and one
module per kind of output folder writes its page: :mod:`.run`, :mod:`.modes`, :mod:`.sweep`,
:mod:`.reports` (the ``feeddrive reproduce`` and ``feeddrive design`` reports). Imports no
matplotlib (an import-linter contract).
"""
