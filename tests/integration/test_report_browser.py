"""The report of a short real run, in headless Chromium (the Debian `chromium` package) through
Playwright: pages load without console errors, every image loads, the trial table lists every
trial and sorts, and a trial's video plays. A screenshot is kept as a test artifact.

Without /usr/bin/chromium the test skips, except when CI=true: then it fails."""

from __future__ import annotations

import functools
import shutil
import http.server
import os
import threading
from pathlib import Path

import pytest

from harness.commands.cli import main

pytestmark = pytest.mark.sim
ROOT = Path(__file__).resolve().parents[2]
CHROMIUM = Path("/usr/bin/chromium")
CHROMIUM_ARGS = [
    "--no-sandbox", "--disable-gpu", "--disable-background-networking", "--disable-component-update",
    "--disable-sync", "--no-first-run", "--disable-quic",
]  # fmt: skip
RUN = [
    "trial.duration_s=3",
    "controllers=[NC, DS]",
    "video.enabled=true",
    "trial.poses=1",
    "trial.repeats=1",
    "trial.settle_s=0.3",
    "controller.calibration.duration_s=4.0",
    "controller.calibration.transient_s=1.0",
]


def _browser_or_skip():
    missing = None
    if not CHROMIUM.exists():
        missing = f"{CHROMIUM} not found: install the Debian package `chromium` (apt-get install chromium)"
    else:
        try:
            from playwright.sync_api import sync_playwright
        except ImportError:
            missing = "playwright is not installed: pip install -e '.[test]'"
    if missing is not None:
        if os.environ.get("CI") == "true":
            pytest.fail(missing)
        pytest.skip(missing)
    os.environ.setdefault("PLAYWRIGHT_SKIP_BROWSER_DOWNLOAD", "1")
    return sync_playwright


@pytest.fixture(scope="module")
def report(tmp_path_factory, cache_dir):
    out = tmp_path_factory.mktemp("report") / "flat"
    argv = ["--cache-dir", str(cache_dir), "run", str(ROOT / "configs" / "flat.yaml"), "--out", str(out), "--workers", "2"]
    assert main(argv + [a for s in RUN for a in ("--set", s)]) == 0
    return out


@pytest.fixture(scope="module")
def server(report):
    """A static web server on localhost serving the results folder, in a thread."""
    handler = functools.partial(_QuietHandler, directory=str(report))
    httpd = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    thread = threading.Thread(target=httpd.serve_forever, daemon=True)
    thread.start()
    yield f"http://127.0.0.1:{httpd.server_address[1]}"
    httpd.shutdown()
    httpd.server_close()


class _QuietHandler(http.server.SimpleHTTPRequestHandler):
    def log_message(self, format, *args):  # noqa: A002 - the base class's signature
        return None


def _problems(page) -> list[str]:
    """Console errors and failed requests seen by the page."""
    problems: list[str] = []
    page.on("console", lambda m: problems.append(f"console {m.type}: {m.text}") if m.type == "error" else None)
    page.on("pageerror", lambda e: problems.append(f"page error: {e}"))
    page.on("requestfailed", lambda r: problems.append(f"request failed: {r.url} {r.failure}"))
    page.on("response", lambda r: problems.append(f"HTTP {r.status}: {r.url}") if r.status >= 400 else None)
    return problems


def _images_loaded(page) -> list[str]:
    page.wait_for_function("Array.from(document.images).every(i => i.complete)", timeout=30_000)
    return page.evaluate("Array.from(document.images).filter(i => !(i.naturalWidth > 0)).map(i => i.src)")


def test_report_in_chromium(report, server, tmp_path, record_property):
    sync_playwright = _browser_or_skip()
    trial_ids = sorted(p.name for p in (report / "trials").iterdir())
    assert trial_ids == ["DS_p00_r00", "NC_p00_r00"]
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
        try:
            page = browser.new_page(viewport={"width": 1200, "height": 900})
            problems = _problems(page)
            for base in (server, (report).resolve().as_uri()):  # a web server, then file://
                page.goto(f"{base}/report/index.html", wait_until="load")
                assert _images_loaded(page) == [], base
                assert page.locator("#fig5 img, #summary img").count() >= 1
                rows = page.eval_on_selector_all("#trial-table tbody tr", "rs => rs.map(r => r.dataset.id)")
                assert sorted(rows) == trial_ids, base
                # Sorting: the trial_id header sorts ascending, a second click descending.
                header = page.locator('#trial-table thead th[data-key="trial_id"]')
                header.click()
                assert page.eval_on_selector_all("#trial-table tbody tr", "rs => rs.map(r => r.dataset.id)") == trial_ids
                header.click()
                assert page.eval_on_selector_all("#trial-table tbody tr", "rs => rs.map(r => r.dataset.id)") == trial_ids[::-1]
            shot = tmp_path / "report_index.png"
            page.goto(f"{server}/report/index.html", wait_until="load")
            page.screenshot(path=str(shot), full_page=True)

            for trial_id in trial_ids:
                page.goto(f"{server}/report/trials/{trial_id}.html", wait_until="load")
                assert _images_loaded(page) == [], trial_id
                video = page.locator("#trial-video")
                assert video.count() == 1, trial_id
                assert page.evaluate("document.getElementById('trial-video').canPlayType('video/webm')") != ""
                page.evaluate("v => { v.muted = true; return v.play(); }", video.element_handle())
                page.wait_for_function(
                    "() => { const v = document.getElementById('trial-video'); return v.currentTime > 0.3 && !v.error; }",
                    timeout=30_000,
                )
                assert page.evaluate("document.getElementById('trial-video').videoWidth") == 320
            trial_shot = tmp_path / "report_trial.png"
            page.screenshot(path=str(trial_shot), full_page=True)
            assert problems == []
        finally:
            browser.close()
    assert shot.stat().st_size > 10_000 and trial_shot.stat().st_size > 10_000
    record_property("screenshot", str(shot))
    record_property("trial_screenshot", str(trial_shot))
    print(f"screenshots: {shot} {trial_shot}")


def test_report_of_a_committed_folder_in_chromium(tmp_path, cache_dir, repo_root):
    """A committed folder keeps only its tables: its report loads, every image loads, every row of
    trials.csv is listed, and the page says that the trials' folders are not there."""
    sync_playwright = _browser_or_skip()
    folder = tmp_path / "rock_pile"
    shutil.copytree(repo_root / "results" / "paper" / "rock_pile", folder, ignore=shutil.ignore_patterns("trials", "report"))
    assert main(["--cache-dir", str(cache_dir), "report", str(folder)]) == 0
    expected = sorted(line.split(",")[0] for line in (folder / "trials.csv").read_text().splitlines()[1:] if line)
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
        try:
            page = browser.new_page(viewport={"width": 1200, "height": 900})
            problems = _problems(page)
            page.goto((folder / "report" / "index.html").resolve().as_uri(), wait_until="load")
            assert _images_loaded(page) == []
            rows = page.eval_on_selector_all("#trial-table tbody tr", "rs => rs.map(r => r.dataset.id)")
            assert sorted(rows) == expected
            assert page.locator("#trial-table a").count() == 0  # no links to trial pages that are not there
            assert "have no folder under trials/" in page.locator("p.absent").inner_text()
            assert problems == []
        finally:
            browser.close()
