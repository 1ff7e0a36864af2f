"""The interactive pages and the replay without a browser: decimation, Markdown, tables, the
replay clock and poses, the view's host rule (tests/test_browser.py opens the pages in Chromium).
"""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

from feeddrive_mj.checks import ScenarioError
from feeddrive_mj.cli import main
from feeddrive_mj.viz.html.markdown import blocks, markdown_page
from feeddrive_mj.viz.html.page import LONG_TABLE_ROWS, Page, _cell
from feeddrive_mj.viz.html.plots import decimate, engine_series, xy_figure
from feeddrive_mj.viz.view.replay import ReplayClock
from feeddrive_mj.viz.view.studio import HOST, check_host, check_port


def test_decimate_keeps_every_extreme():
    t = np.linspace(0.0, 120.0, 24001)
    y = np.sin(37.0 * t) * np.exp(-t / 50.0) + 1e-3 * np.cos(t)
    y[12345] = 5.0  # a lone spike between buckets' regular extremes
    x2, y2 = decimate(t, y, 4000)
    assert len(x2) <= 4000
    assert np.all(np.diff(x2) > 0)  # time order, no repeats
    assert y2.max() == y.max() and y2.min() == y.min()
    # every kept point is a sample of the curve (nothing interpolated)
    idx = np.searchsorted(t, x2)
    assert np.array_equal(y[idx], y2)


def test_decimate_leaves_a_short_curve_alone():
    t = np.arange(10.0)
    x2, y2 = decimate(t, t**2, 4000)
    assert x2 is t or np.array_equal(x2, t)
    assert np.array_equal(y2, t**2)


def test_table_cells_sort_as_numbers():
    assert _cell("1.5e-10") == (1.5e-10, True)
    assert _cell("**2.0**") == (2.0, True)  # Markdown emphasis is not part of the number
    assert _cell("holds") == ("holds", False)
    value, numeric = _cell(None)
    assert numeric and math.isnan(value)  # an empty cell keeps the column numeric


MD = """# A report

Some *text* with `code`.

| name | value |
|---|---|
| a | 1e-3 |
| b | **2** |

![the caption](figures/none.png)

```toml
| not a table |
|---|
```
"""


def test_markdown_blocks_split_tables_figures_and_keep_code_fences():
    kinds = [k for k, _ in blocks(MD)]
    assert kinds == ["markdown", "table", "image", "markdown"]
    headers, rows = blocks(MD)[1][1]
    assert headers == ["name", "value"] and rows == [["a", "1e-3"], ["b", "2"]]
    assert "| not a table |" in blocks(MD)[-1][1]  # inside a code fence: text, not a table


def test_markdown_page_title_text_and_a_missing_figure(tmp_path):
    text = markdown_page(MD, tmp_path).render()
    assert "<title>A report</title>" in text
    assert "<em>text</em>" in text and "<code>code</code>" in text
    assert "not found beside the page" in text
    assert text.count("<h1>") == 1  # the title is not repeated


def test_short_tables_are_html_long_ones_sortable():
    page = Page("t")
    page.table(["a"], [[k] for k in range(LONG_TABLE_ROWS - 1)])
    page.table(["a"], [[k] for k in range(LONG_TABLE_ROWS)])
    text = page.render()
    assert text.count('<table class="md">') == 1
    assert '"type":"object","name":"DataTable"' in text.replace(" ", "")


def test_page_is_self_contained(tmp_path):
    """No script, style, image or frame comes from anywhere but the file itself."""
    page = Page("self-contained")
    t = np.linspace(0.0, 1.0, 50)
    page.bokeh(xy_figure([engine_series("mujoco", t, t)], title="t", x_label="x", y_label="y"))
    text = page.write(tmp_path / "p.html").read_text(encoding="utf-8")
    assert not re.search(r"<script[^>]*\bsrc\s*=", text)  # every script inline
    markup = re.sub(r"<script[^>]*>.*?</script>", "", text, flags=re.S)  # BokehJS's own strings
    assert not re.search(
        r"""<(link|img|iframe|video|source)[^>]+(src|href)\s*=\s*["'](?!data:)""", markup
    )
    assert "Bokeh" in text and "cdn.bokeh.org" not in text


def test_a_run_page_written_twice_is_the_same_bytes(tmp_path):
    """The page's bytes are a function of the run: Bokeh's ids (a process-wide counter, random
    document and element UUIDs) are the page's own (viz/html/page.py, ``components``)."""
    import feeddrive_mj
    from feeddrive_mj.viz.html.run import write_run_page

    sc = feeddrive_mj.preset("cycloidal-v0.04").replace(simulation={"t_end": 25.0})
    result = feeddrive_mj.run(sc, engines="reference")
    summary = result.summary()
    first = write_run_page(tmp_path / "a", sc, result.responses, summary).read_bytes()
    other = Page("another page, between the two")  # advances Bokeh's id counter
    t = np.linspace(0.0, 1.0, 5)
    other.bokeh(xy_figure([engine_series("mujoco", t, t)], title="t", x_label="x", y_label="y"))
    other.render()
    second = write_run_page(tmp_path / "b", sc, result.responses, summary).read_bytes()
    assert b'id="root-m' in first and b"Bokeh" in first
    assert first == second


def test_replay_clock_plays_pauses_seeks_and_stops_at_the_end():
    c = ReplayClock(0.0, 120.0, speed=10.0)
    assert c.time(5.0) == 0.0  # paused at the start
    c.play(100.0)
    assert c.time(103.0) == pytest.approx(30.0, abs=1e-12)
    c.set_speed(20.0, 103.0)
    assert c.time(104.0) == pytest.approx(50.0, abs=1e-12)  # no jump at the speed change
    c.pause(104.0)
    assert c.time(500.0) == pytest.approx(50.0, abs=1e-12)
    c.seek(-3.0, 500.0)
    assert c.time(501.0) == 0.0  # clamped to the run
    c.seek(119.0, 501.0)
    c.play(501.0)
    assert c.time(600.0) == 120.0 and not c.playing  # stops at the end
    c.play(601.0)
    assert c.time(601.0) == 0.0  # play at the end starts again


@pytest.mark.parametrize("speed", [0.0, -1.0, float("nan")])
def test_replay_clock_refuses_a_speed_that_does_not_advance(speed):
    with pytest.raises(ValueError, match="speed"):
        ReplayClock(0.0, 1.0, speed=speed)


@pytest.mark.parametrize("host", ["0.0.0.0", "::", "192.168.1.5", "example.org", ""])
def test_view_refuses_any_host_but_loopback(host):
    with pytest.raises(ScenarioError, match="host: feeddrive view binds 127.0.0.1 only"):
        check_host(host)
    assert check_host("localhost") == HOST == check_host("127.0.0.1")


def test_view_cli_refuses_another_host_with_one_line(capsys):
    assert main(["view", "--preset", "cycloidal-v0.01", "--host", "0.0.0.0"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "host:" in err[0] and "127.0.0.1" in err[0]


@pytest.mark.parametrize("port", [-1, 65536, 1.5])
def test_view_refuses_a_bad_port(port):
    with pytest.raises(ScenarioError, match="port"):
        check_port(port)
