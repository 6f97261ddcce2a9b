"""The studio in a real browser: Playwright driving Debian's Chromium (apt-get install chromium).

Skipped where Playwright or /usr/bin/chromium is missing, unless SYNTH_BROWSER_TESTS=1 (set by .ci/run), which
makes a missing browser a failure."""
import os
import shutil
import subprocess
import sys

import pytest

CHROMIUM = "/usr/bin/chromium"
REQUIRED = os.environ.get("SYNTH_BROWSER_TESTS") == "1"
try:
    from playwright.sync_api import sync_playwright
except ImportError:  # pragma: no cover - depends on the machine
    sync_playwright = None
if (sync_playwright is None or not shutil.which(CHROMIUM)) and not REQUIRED:
    pytest.skip("needs playwright and Debian's chromium (apt-get install chromium)", allow_module_level=True)


@pytest.fixture(scope="module")
def browser():
    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM)
        yield b
        b.close()


@pytest.fixture
def page(browser, live):
    pg = browser.new_page(viewport={"width": 1500, "height": 1000}, accept_downloads=True)
    problems = []
    pg.on("console", lambda m: problems.append(m.text) if m.type == "error" else None)
    pg.on("pageerror", lambda e: problems.append(str(e)))
    pg.on("requestfailed", lambda r: problems.append(f"{r.url}: {r.failure}"))
    pg.goto(live + "/")
    pg.wait_for_selector("body[data-ready='1']")
    pg.problems = problems
    yield pg
    pg.close()


def test_the_page_loads_with_no_console_errors(page, live):
    assert page.problems == []
    assert page.locator("[data-testid=finger-drawing]").count() == 1
    assert page.inner_text("[data-testid=mu-star]") == "1.0000"  # the example: limits 0..110 deg
    names = page.eval_on_selector_all("input[type=range]", "els => els.map(e => e.name)")
    assert names == ["proximal_length", "distal_length", "proximal_pulley_radius", "distal_pulley_radius",
                     "spring_stiffness", "spring_neutral_angle", "actuation_torque"]
    assert all(r.startswith(live) for r in page.evaluate("performance.getEntriesByType('resource').map(e => e.name)"))


def test_moving_a_slider_changes_mu_star(page):
    before = page.inner_text("[data-testid=mu-star]")
    page.fill("input[type=range][name=distal_pulley_radius]", "6")  # fires input: α = 0.6
    page.wait_for_function(f"document.querySelector('[data-testid=mu-star]').textContent !== '{before}'")
    after = float(page.inner_text("[data-testid=mu-star]"))
    import synth

    f = synth.loads(page.input_value("[data-testid=finger-toml]"))  # the finger the page now shows
    assert f.design.transmission.r2 == pytest.approx(0.006, abs=4e-5)  # 6 mm, to the slider's step
    assert after == pytest.approx(synth.analyze(f).mu_star, abs=5e-5)  # the number shown is the library's
    page.fill("[data-testid=value-distal_pulley_radius]", "3.5")  # the number field: exact
    page.dispatch_event("[data-testid=value-distal_pulley_radius]", "change")
    page.wait_for_function("document.querySelector('[data-testid=finger-toml]').value.includes('distal_pulley_radius = \"3.5 mm\"')")
    assert page.problems == []


def test_design_shows_a_verified_result_and_an_infeasible_message(page):
    page.click("[data-testid=tab-design]")
    page.click("[data-testid=design-button]")
    page.wait_for_selector("[data-testid=verdict]", timeout=120_000)
    assert page.inner_text("[data-testid=verdict]").startswith("A verified design")
    table = page.inner_text("[data-testid=requirements-table]")
    assert "forces.min" in table and "stability.closing_ejection_free" in table
    page.fill("[data-testid=req-force-min]", "50")
    page.dispatch_event("[data-testid=req-force-min]", "change")
    page.click("[data-testid=design-button]")
    page.wait_for_function("(document.querySelector('[data-testid=verdict]')?.textContent || '').startsWith('No design')",
                           timeout=120_000)
    text = page.inner_text("[data-testid=verdict]")
    assert "forces.min" in text and "best achievable" in text
    assert page.problems == []


def test_a_download_is_a_file_synth_analyze_reads(page, tmp_path):
    with page.expect_download() as d:
        page.click("[data-testid=download-toml]")
    path = tmp_path / d.value.suggested_filename
    d.value.save_as(path)
    r = subprocess.run([sys.executable, "-m", "synth", "analyze", str(path), "--json"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    with page.expect_download() as d:
        page.click("[data-testid=download-pdf]")
    pdf = tmp_path / "report.pdf"
    d.value.save_as(pdf)
    assert pdf.read_bytes().startswith(b"%PDF")
