"""Real-browser tests (headless Debian Chromium via playwright): the explorer and the report."""

import contextlib
import json
import os
import re
import socket
import statistics
import subprocess
import sys
import time
from pathlib import Path

import polars as pl
import pytest

ROOT = Path(__file__).resolve().parent.parent
CHROMIUM = "/usr/bin/chromium"
SHOTS = ROOT / "data" / "screenshots"
ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]

pytestmark = [
    pytest.mark.browser,
    pytest.mark.skipif(
        not Path(CHROMIUM).exists(),
        reason=f"{CHROMIUM} is absent (apt-get install chromium; .ci/run installs it)",
    ),
]


def free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


@pytest.fixture(scope="module")
def browser():
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        chromium = p.chromium.launch(executable_path=CHROMIUM, args=ARGS)
        yield chromium
        chromium.close()


@contextlib.contextmanager
def marimo_app(notebook: str, *args):
    """`marimo run NOTEBOOK -- ARGS` on a free local port while the block runs; yields its URL."""
    port = free_port()
    command = [sys.executable, "-m", "marimo", "run", notebook, "--headless"]
    command += ["--host", "127.0.0.1", "--port", str(port)]
    if args:
        command += ["--", *map(str, args)]
    proc = subprocess.Popen(
        command, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True
    )
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        with socket.socket() as sock:
            if sock.connect_ex(("127.0.0.1", port)) == 0:
                break
        time.sleep(0.2)
    else:
        proc.kill()
        pytest.fail("marimo run did not start: " + (proc.stdout.read() if proc.stdout else ""))
    try:
        yield f"http://127.0.0.1:{port}/"
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()


@pytest.fixture(scope="module")
def explorer_url():
    with marimo_app("notebooks/explorer.py") as url:
        yield url


def mrc_point(*args) -> dict:
    done = subprocess.run(
        [sys.executable, "-m", "mrc_core.cli", "point", "--json", *map(str, args)],
        capture_output=True,
        text=True,
        timeout=300,
        cwd=ROOT,
    )
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout)


def mrc_mach_cell(page):
    return page.locator('table#points tr[data-point="mrc"] td[data-field="mach"]')


def wait_for_mach(page, expected: float, timeout_s: float = 60.0) -> str:
    deadline = time.monotonic() + timeout_s
    value = None
    while time.monotonic() < deadline:
        cell = mrc_mach_cell(page)
        if cell.count():
            value = cell.first.get_attribute("data-value")
            if value and value != "nan" and abs(float(value) - expected) <= 1e-12 * expected:
                return cell.first.inner_text()
        time.sleep(0.2)
    pytest.fail(f"MRC Mach shown {value}, expected {expected!r}")


def test_explorer_follows_weight_and_fuel_law(browser, explorer_url):
    page = browser.new_page(viewport={"width": 1500, "height": 2600})
    page.goto(explorer_url)
    mrc_mach_cell(page).first.wait_for(timeout=90_000)
    reference = mrc_point()["mrc"]["mach"]
    assert wait_for_mach(page, reference) == f"{reference:.4f}"

    weight = page.locator("input").and_(page.get_by_label("Weight (lb)"))
    weight.fill("350000")
    weight.press("Enter")
    expected = mrc_point("--weight-lb", 350000)["mrc"]["mach"]
    assert wait_for_mach(page, expected) == f"{expected:.4f}"

    law = page.locator("select", has=page.locator("option", has_text="TSFC_ref"))
    law.select_option(label="(c) TSFC_ref·√θ·M^n")
    expected = mrc_point("--weight-lb", 350000, "--fuel-law", "c")["mrc"]["mach"]
    assert wait_for_mach(page, expected) == f"{expected:.4f}"

    status = page.locator("#status-line").inner_text()
    assert "Updated in" in status and "ms" in status
    page.locator("marimo-vega svg, marimo-vega canvas").first.wait_for(timeout=30_000)
    time.sleep(1.0)
    SHOTS.mkdir(parents=True, exist_ok=True)
    page.screenshot(path=str(SHOTS / "explorer.png"), full_page=True)
    if os.environ.get("MRC_UPDATE_README_SHOT"):
        page.screenshot(path=str(ROOT / "data" / "explorer.png"), full_page=True)

    # A selection in the charts (what a click on the LRC point sends) marks its table rows.
    lrc_row = page.locator('table#points tr[data-point="lrc"]')
    assert row_background(lrc_row) != SELECTED_BACKGROUND
    page.locator("marimo-vega").first.evaluate(
        "(el, value) => el.dispatchEvent(new CustomEvent('marimo-value-input',"
        " {bubbles: true, composed: true, detail: {value, element: el}}))",
        {"pick": {"point_id": ["lrc"]}},
    )
    page.get_by_text("Selected point(s)").wait_for(timeout=30_000)
    assert row_background(lrc_row) == SELECTED_BACKGROUND
    assert row_background(page.locator('table#points tr[data-point="mrc"]')) != (
        SELECTED_BACKGROUND
    )

    # Issue 4: every update (tables + charts) within 100 ms, as the status line reports it.
    times = update_times(page, [360_000 + 5_000 * i for i in range(10)])
    median = statistics.median(times)
    print(f"status-line update times, ms: {times}; median {median:.1f}, max {max(times):.1f}")
    assert median < 100.0, f"median update {median:.1f} ms (all: {times})"

    # One engine out: at FL330 it cannot hold level flight, which the max-level row says.
    engines = page.locator("select", has=page.locator("option", has_text="(engine out)"))
    engines.select_option(label="1 of 2 (engine out)")
    page.get_by_text("×1 (engine out) MCT").first.wait_for(timeout=30_000)
    max_level = page.locator('table#points tr[data-point="max_level"]')
    assert "no level flight" in max_level.inner_text()

    # A typo in the airplane file shows an error and leaves the flight condition as it was
    shown_weight = weight.input_value()
    airplane_file = page.locator("input").and_(page.get_by_label("Airplane file"))
    airplane_file.fill("/nonexistent/plane.toml")
    airplane_file.press("Enter")
    page.get_by_text("does not exist").first.wait_for(timeout=30_000)
    assert weight.input_value() == shown_weight and shown_weight != "400000"
    page.close()


SELECTED_BACKGROUND = "rgb(255, 243, 191)"  # #fff3bf, the explorer's highlight


def row_background(row) -> str:
    return row.evaluate("r => getComputedStyle(r).backgroundColor")


def update_times(page, weights) -> list[float]:
    """Set each weight in turn; the status line's time (ms) of each update."""
    weight = page.locator("input").and_(page.get_by_label("Weight (lb)"))
    times = []
    for value in weights:
        before = mrc_mach_cell(page).first.get_attribute("data-value")
        weight.fill(str(value))
        weight.press("Enter")
        page.wait_for_function(
            "old => { const c = document.querySelector("
            '\'table#points tr[data-point="mrc"] td[data-field="mach"]\');'
            " return c && c.dataset.value !== old; }",
            arg=before,
            timeout=60_000,
        )
        status = page.locator("#status-line").inner_text()
        match = re.search(r"Updated in ([0-9.]+) ms", status)
        assert match, status
        times.append(float(match.group(1)))
    return times


def test_report_renders_offline(browser, tmp_path):
    from test_report import cells, make_sweep

    folder = make_sweep(tmp_path)
    out = tmp_path / "report.html"
    done = subprocess.run(
        [sys.executable, "-m", "mrc_core.cli", "report", str(folder), "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=300,
        cwd=ROOT,
    )
    assert done.returncode == 0, done.stderr
    context = browser.new_context(viewport={"width": 1500, "height": 1200})
    left = []

    def block(route):
        if route.request.url.startswith("file://"):
            route.continue_()
        else:
            left.append(route.request.url)
            route.abort()

    context.route("**/*", block)
    page = context.new_page()
    page.goto(out.as_uri())
    page.wait_for_load_state("load")
    charts = page.locator("figure.chart")
    assert charts.count() >= 6
    for i in range(charts.count()):
        figure = charts.nth(i)
        drawn = figure.evaluate(
            "f => { const s = f.querySelector('svg, canvas'); if (!s) return 0;"
            " const r = s.getBoundingClientRect();"
            " if (r.width <= 50 || r.height <= 50) return 0;"
            " return s.querySelectorAll('path, rect, text').length; }"
        )
        assert drawn > 5, f"chart {figure.get_attribute('data-chart')} did not draw"
    assert left == [], f"requests left the machine: {left}"

    shown = page.evaluate(
        "() => Array.from(document.querySelectorAll('table#best tbody tr')).map(tr => ["
        "tr.dataset.point, tr.querySelector('td[data-field=mrc_range_nm]').textContent,"
        "tr.querySelector('td[data-field=mrc_mach]').dataset.value])"
    )
    data = pl.read_parquet(folder / "points" / "**" / "*.parquet", hive_partitioning=True)
    for point_id, range_text, mach in shown:
        row = data.filter(pl.col("point_id") == int(point_id)).row(0, named=True)
        assert range_text == f"{row['mrc_range_nm']:,.0f}"
        assert float(mach) == row["mrc_mach"]
    assert len(shown) == len(cells(out.read_text(), "best")) == 15
    SHOTS.mkdir(parents=True, exist_ok=True)
    page.screenshot(path=str(SHOTS / "report.png"), full_page=True)
    context.close()


def wait_for_text(page, text: str, timeout_s: float = 90.0):
    page.get_by_text(text, exact=False).first.wait_for(timeout=timeout_s * 1000)


def drawn_charts(page) -> int:
    """Charts on the page that drew (marimo renders an altair chart to a canvas: count those
    larger than 50 px)."""
    canvases = page.locator("canvas")
    drawn = 0
    for i in range(canvases.count()):
        box = canvases.nth(i).bounding_box()
        drawn += bool(box and box["width"] > 50 and box["height"] > 50)
    return drawn


@pytest.mark.parametrize("columns", [None, ["mrc_mach", "lrc_mach"]])
def test_sweep_browser_app_shows_a_dataset(browser, tmp_path, columns):
    """`marimo run notebooks/sweeps.py -- --dataset DIR` on a full dataset and on one whose
    spec kept two columns: the rows matched, the charts it can draw, and what is missing."""
    from test_report import make_subset_sweep, make_sweep

    folder = make_sweep(tmp_path) if columns is None else make_subset_sweep(tmp_path, columns)
    rows = 96 if columns is None else 16
    with marimo_app("notebooks/sweeps.py", "--dataset", folder) as url:
        context = browser.new_context(viewport={"width": 1500, "height": 1200})
        page = context.new_page()
        page.goto(url)
        wait_for_text(page, f"{rows:,} design points match the filter.")
        deadline = time.monotonic() + 60
        expected = 3 if columns is None else 2  # heat map, variation (and drag breakdown)
        while drawn_charts(page) < expected and time.monotonic() < deadline:
            time.sleep(0.3)
        assert drawn_charts(page) == expected
        missing = page.get_by_text("not in this dataset", exact=False).count()
        assert missing == (0 if columns is None else 1)  # the best designs need the range
        context.close()
