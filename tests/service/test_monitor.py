"""The monitor page in headless Chromium (Debian's chromium driven by Playwright)."""

from __future__ import annotations

import pytest

from .conftest import chromium_path, need, submit

pytestmark = [pytest.mark.service, pytest.mark.slow, pytest.mark.timeout(120)]


@pytest.fixture
def page():
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        sync_playwright = None
    need(sync_playwright is not None, "playwright is not installed (pip install playwright)")
    executable = chromium_path()
    need(executable is not None, "no chromium on PATH (apt-get install chromium)")
    with sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=executable, headless=True,
                                     args=["--no-sandbox", "--disable-gpu"])
        page = browser.new_page()
        errors = []
        page.on("pageerror", lambda e: errors.append(str(e)))
        yield page
        browser.close()
        assert not errors, errors


def test_monitor_shows_a_job_reaching_100_percent(embedded, shot_dir, page):
    embedded.wait_healthy(2)
    page.goto(embedded.url + "/")
    page.wait_for_selector("#workers tbody tr[data-state='idle']")
    job_id = submit(embedded.client, shot_dir, "shot.usda", "monitor/f.####.exr", "1:8", chunk=2)
    row = f"#jobs tr[data-job='{job_id}']"
    page.wait_for_selector(f"{row}[data-state='done']", timeout=60_000)
    assert page.inner_text(f"{row} .pct") == "100%"
    assert page.get_attribute(f"{row} .bar > div", "style").replace(" ", "") == "width:100%;"

    page.click(row)  # the detail panel: frame grid, thumbnails, log tail
    page.wait_for_selector("#frame-grid .cell.done >> nth=7")
    assert page.locator("#frame-grid .cell").count() == 8
    page.wait_for_function(
        "() => [...document.querySelectorAll('#thumbs img')].filter("
        "i => i.complete && i.naturalWidth > 0).length === 8", timeout=30_000)
    assert f"job {job_id} done" in page.inner_text("#log")
