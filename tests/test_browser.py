"""Every kind of report.html and ``feeddrive view``, in a real browser (Debian's Chromium).

Driven by playwright for Python pointed at /usr/bin/chromium (never a downloaded browser), a
fresh profile per test module, the network blocked: a page from ``file://`` may load nothing
but itself, and ``feeddrive view``'s page nothing but 127.0.0.1. Under CI (CI=true) a missing
Chromium or playwright fails these tests instead of skipping them (.ci/run installs both).
"""

from __future__ import annotations

import io
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

#: The reproduce page is the session's reproduce job's (tests/conftest.py), shared with
#: tests/test_reproduce.py.
pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("reproduce-job")]

CHROMIUM = Path("/usr/bin/chromium")
#: Chromium's switches: headless, no sandbox (root in a container), software rendering (no
#: GPU: WebGL runs on SwiftShader), and nothing that reaches out on its own.
CHROMIUM_ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]
VIEWPORT = {"width": 1200, "height": 800}
#: A page is idle (BokehJS has drawn it) within this long [ms]; generous: CI machines are shared.
IDLE_TIMEOUT_MS = 120_000
#: A drawn plot has at least this many colours on its canvas (axes, text, curves: hundreds;
#: a blank canvas has one).
MIN_PLOT_COLOURS = 20
#: The run page's size budget for a 120-time-unit run [bytes].
RUN_PAGE_BUDGET = 5_000_000


def _need_browser():
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        sync_playwright = None
    missing = [] if CHROMIUM.exists() else [str(CHROMIUM)]
    if sync_playwright is None:
        missing.append("playwright (pip)")
    if missing:
        msg = f"browser tests need {', '.join(missing)} (apt-get install chromium)"
        if os.environ.get("CI") == "true":
            pytest.fail(msg)
        pytest.skip(msg)
    return sync_playwright


@pytest.fixture(scope="module")
def browser(tmp_path_factory):
    sync_playwright = _need_browser()
    profile = tmp_path_factory.mktemp("chromium-profile")
    with sync_playwright() as p:
        ctx = p.chromium.launch_persistent_context(
            str(profile),
            executable_path=str(CHROMIUM),
            args=CHROMIUM_ARGS,
            headless=True,
            viewport=VIEWPORT,
        )
        yield ctx
        ctx.close()


def _block_network(ctx, allow: tuple[str, ...] = ("file:", "data:")):
    requested: list[str] = []

    def route(r):
        url = r.request.url
        if url.startswith(allow):
            r.continue_()
        else:
            requested.append(url)
            r.abort()

    ctx.unroute("**/*")
    ctx.route("**/*", route)
    return requested


def _open(ctx, url: str, allow: tuple[str, ...] = ("file:", "data:")):
    """A new tab at ``url`` with the network blocked; returns (page, console errors, blocked)."""
    blocked = _block_network(ctx, allow)
    page = ctx.new_page()
    errors: list[str] = []
    page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.goto(url)
    return page, errors, blocked


#: The plot canvases of a page (in every shadow root), each with its number of colours.
CANVAS_COLOURS = """() => {
  const out = [];
  const walk = (root) => {
    for (const el of root.querySelectorAll('*')) {
      if (el.tagName === 'CANVAS' && el.width >= 200 && el.height >= 100) {
        const d = el.getContext('2d').getImageData(0, 0, el.width, el.height).data;
        const seen = new Set();
        for (let i = 0; i < d.length; i += 4) seen.add((d[i] << 16) | (d[i + 1] << 8) | d[i + 2]);
        const r = el.getBoundingClientRect();
        out.push({x: r.x, y: r.y + window.scrollY, colours: seen.size});
      }
      if (el.shadowRoot) walk(el.shadowRoot);
    }
  };
  walk(document);
  return out;
}"""
N_FIGURES = "() => [...Bokeh.documents[0].all_models].filter(m => m.type === 'Figure').length"


def _check_page(ctx, path: Path, min_figures: int, min_tables: int = 0):
    """Open a report.html from file:// offline; every plot drawn, no console error."""
    page, errors, blocked = _open(ctx, path.as_uri())
    page.wait_for_function(
        "() => window.Bokeh && Bokeh.documents.length > 0 && Bokeh.documents[0].is_idle",
        timeout=IDLE_TIMEOUT_MS,
    )
    n_figs = page.evaluate(N_FIGURES)
    assert n_figs >= min_figures
    canvases = page.evaluate(CANVAS_COLOURS)
    # a plot may stack a few canvases at one place (layers): the plot has drawn if one has
    places: dict[tuple[int, int], int] = {}
    for c in canvases:
        key = (round(c["x"]), round(c["y"]))
        places[key] = max(places.get(key, 0), c["colours"])
    assert len(places) >= n_figs
    blank = [k for k, n in places.items() if n < MIN_PLOT_COLOURS]
    assert not blank, f"{path.name}: blank plots at {blank}"
    assert page.locator(".slick-header-column").count() >= min_tables
    assert errors == [], f"{path.name}: console errors {errors}"
    assert blocked == [], f"{path.name}: tried to load {blocked}"
    _screenshot(page, path.parent.name)
    return page


def _screenshot(page, name: str, full_page: bool = True) -> None:
    """With FEEDDRIVE_SCREENSHOTS=DIR, keep a screenshot of the page as DIR/<name>.png."""
    folder = os.environ.get("FEEDDRIVE_SCREENSHOTS")
    if folder:
        Path(folder).mkdir(parents=True, exist_ok=True)
        page.screenshot(
            path=str(Path(folder) / f"{name}.png"), full_page=full_page,
            timeout=SCREENSHOT_TIMEOUT_MS,
        )  # fmt: skip


# ------------------------------------------------------------------------------ the pages


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    """cycloidal-v0.01 on both engines: a 120-time-unit run (24 001 samples)."""
    import feeddrive_mj

    out = tmp_path_factory.mktemp("pages") / "run"
    feeddrive_mj.run("cycloidal-v0.01").write(out)
    return out


def test_run_page_draws_zooms_sorts_and_fits_its_budget(browser, run_dir):
    path = run_dir / "report.html"
    assert path.stat().st_size < RUN_PAGE_BUDGET
    page = _check_page(browser, path, min_figures=6, min_tables=1)
    assert "Display only" in page.content()  # the page says its curves are thinned
    # zoom: the wheel over the h1 plot narrows its time axis (and, linked, every other one)
    rng = """(n) => { const f = Bokeh.documents[0].get_model_by_name(n);
                      return [f.x_range.start, f.x_range.end]; }"""
    before = page.evaluate(rng, "time-history:h1")
    box = page.locator("canvas").first.bounding_box()
    page.mouse.move(box["x"] + box["width"] / 2, box["y"] + box["height"] / 2)
    page.mouse.wheel(0, -400)
    span = before[1] - before[0]
    page.wait_for_function(
        f"() => {{ const r = ({rng})('time-history:h1'); return r[1] - r[0] < {span}; }}",
        timeout=IDLE_TIMEOUT_MS,
    )
    after = page.evaluate(rng, "time-history:h1")
    assert after[1] - after[0] < 0.9 * (before[1] - before[0])
    assert page.evaluate(rng, "time-history:theta_B") == after  # the time axes are linked
    # sort: the peaks table by its "peak" column, ascending then descending
    headers = page.locator(".slick-header-column")
    col = [headers.nth(i).inner_text() for i in range(headers.count())].index("peak")

    def column() -> list[float]:
        rows = page.locator(".slick-row")
        cells = [rows.nth(i).locator(".slick-cell").nth(col).inner_text() for i in range(8)]
        return [float(c) for c in cells]

    headers.nth(col).click()
    page.wait_for_timeout(300)
    up = column()
    headers.nth(col).click()
    page.wait_for_timeout(300)
    down = column()
    assert up == sorted(up) and down == sorted(down, reverse=True) and up != down
    page.close()


def test_modes_page(browser, tmp_path):
    from feeddrive_mj.inputs.presets import preset
    from feeddrive_mj.runs.modes import map_positions, modes_map

    sc = preset("cycloidal-v0.01")
    result = modes_map(sc, map_positions(sc, count=5), ["reference:corrected", "mujoco"])
    written = result.write(tmp_path)
    _check_page(browser, written["report.html"], min_figures=3, min_tables=1).close()


SWEEP = """
[base]
preset = "cycloidal-v0.01"
unset = ["motion.duration"]
"simulation.t_end" = 90.0

[sweep]
"motion.v_max" = [0.01, 0.02, 0.04]
"""


def test_sweep_page(browser, tmp_path):
    from feeddrive_mj.inputs.sweep import load_sweep
    from feeddrive_mj.runs.sweep import run_sweep

    (tmp_path / "sweep.toml").write_text(SWEEP)
    run_sweep(load_sweep(tmp_path / "sweep.toml"), tmp_path / "out", ["reference:corrected"],
              workers=1, progress=False)  # fmt: skip
    page = _check_page(browser, tmp_path / "out" / "report.html", min_figures=16, min_tables=1)
    assert "p = 3.01" in page.content()  # the h1 just after the stop ~ v_max^3 fit, in a legend
    page.close()


def test_design_page(browser, tmp_path):
    from feeddrive_mj.design.report import design
    from feeddrive_mj.design.settings import Settings

    settings = Settings(bases=("cycloidal", "constant-acceleration", "polynomial-7"),
                        shapers=("ZV",), robustness=False)  # fmt: skip
    written = design("cycloidal-v0.01", tmp_path, settings=settings, workers=1, progress=False)
    page = _check_page(browser, written["report.html"], min_figures=1)
    assert page.locator("img").count() >= 1  # the figures/ PNGs, embedded
    page.close()


def test_reproduce_page(browser, reproduce_job):
    out, _, _ = reproduce_job
    page = _check_page(browser, out / "report.html", min_figures=10, min_tables=1)
    page.close()
    _check_page(browser, out / "runs" / "cycloidal-v0.04" / "report.html", 6).close()


# ------------------------------------------------------------------------------ feeddrive view

#: The time slider of the Replay window: its row and its horizontal extent in the viewport
#: [px] (feeddrive_mj/viz/view/studio.py places the window at CONTROLS_POS, CONTROLS_SIZE).
SLIDER_Y = 51
SLIDER_X = (18, 418)
#: The viewer's tab is smaller than the reports' (software WebGL draws every pixel on the CPU).
VIEW_VIEWPORT = {"width": 800, "height": 600}
#: The 3D area compared between two times: below the Replay window, above the status bar.
SCENE_BOX = (0, 200, 800, 560)
#: A screenshot of the WebGL page waits for a frame: slow on a loaded machine [ms].
SCREENSHOT_TIMEOUT_MS = 120_000
#: The machine has drawn when the 3D area holds this many colours (the empty backdrop: few).
MIN_SCENE_COLOURS = 200
#: The table (blue) covers at least this many pixels of the 3D area when it is drawn.
MIN_TABLE_PX = 500
#: Two poses differ when this share of the 3D area's pixels changed.
MIN_CHANGED_SHARE = 0.002
#: How long the viewer may take to show the machine (WebAssembly and software WebGL) [s].
VIEW_TIMEOUT_S = 180.0


def _scene(page) -> np.ndarray:
    from PIL import Image

    shot = page.screenshot(timeout=SCREENSHOT_TIMEOUT_MS)
    img = np.asarray(Image.open(io.BytesIO(shot)).convert("RGB"))
    x0, y0, x1, y1 = SCENE_BOX
    return img[y0:y1, x0:x1].astype(int)


def _blue(img: np.ndarray) -> int:
    """Pixels of the table's blue (models/feeddrive.xml, table_mat: rgba 0.2 0.45 0.75)."""
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    return int(np.sum((b > r + 80) & (b > g + 30)))


def _colours(img: np.ndarray) -> int:
    return len(np.unique(img.reshape(-1, 3) @ np.array([65536, 256, 1])))


def _wait_for(predicate, what: str, timeout: float = VIEW_TIMEOUT_S):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = predicate()
        if value is not None:
            return value
        time.sleep(1.0)
    pytest.fail(f"feeddrive view: {what} within {timeout:g} s")


def test_view_serves_the_machine_and_the_time_slider_moves_it(browser, run_dir):
    proc = subprocess.Popen(
        [sys.executable, "-m", "feeddrive_mj.cli", "view", str(run_dir), "--port", "0"],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        env={**os.environ, "PYTHONUNBUFFERED": "1"},
    )
    try:
        url = None
        for line in proc.stdout:
            m = re.search(r"feeddrive view: (http://127\.0\.0\.1:\d+/)", line)
            if m:
                url = m[1]
                break
        assert url is not None, "feeddrive view printed no address"
        page, errors, blocked = _open(browser, url, allow=(url.rstrip("/"), "data:", "blob:"))
        page.set_viewport_size(VIEW_VIEWPORT)

        def drawn():
            img = _scene(page)
            return (
                img if _colours(img) >= MIN_SCENE_COLOURS and _blue(img) >= MIN_TABLE_PX else None
            )

        _wait_for(drawn, "the machine drawn")
        time.sleep(2.0)  # the stream settles (the first frames arrive as the page starts)
        first = _scene(page)
        # the time slider, clicked near its right end: t = 0 -> about 0.9 t_end
        x = SLIDER_X[0] + 0.9 * (SLIDER_X[1] - SLIDER_X[0])
        page.mouse.move(x, SLIDER_Y)
        page.mouse.down()
        time.sleep(0.5)
        page.mouse.up()

        def moved():
            now = _scene(page)
            share = np.mean(np.any(now != first, axis=2))
            return share if share > MIN_CHANGED_SHARE else None

        _wait_for(moved, "a new pose after the time slider moved", 60.0)
        _screenshot(page, "view", full_page=False)
        assert blocked == [], f"the viewer's page tried to load {blocked}"
        assert proc.poll() is None  # still serving
        page.close()
    finally:
        proc.send_signal(signal.SIGINT)  # Ctrl-C
        try:
            rc = proc.wait(timeout=60)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()  # reaped: no running subprocess left for a later test's warning
            raise
        finally:
            proc.stdout.close()
    assert rc == 130  # docs/reliability.md: interrupted
