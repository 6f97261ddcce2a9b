"""The studio in a real browser: Playwright driving Debian's Chromium (apt-get install chromium).

Skipped where Playwright or /usr/bin/chromium is missing, unless SYNTH_BROWSER_TESTS=1 (set by .ci/run), which
makes a missing browser a failure."""
import os
import shutil
import subprocess
import sys
from pathlib import Path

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


def _open(browser, url: str, ready: str = "body[data-ready='1']"):
    """A page of the studio at ``url``, once ``ready`` is shown, collecting console errors in ``.problems``."""
    pg = browser.new_page(viewport={"width": 1500, "height": 1000}, accept_downloads=True)
    problems = []
    pg.on("console", lambda m: problems.append(m.text) if m.type == "error" else None)
    pg.on("pageerror", lambda e: problems.append(str(e)))
    pg.on("requestfailed", lambda r: problems.append(f"{r.url}: {r.failure}"))
    pg.goto(url + "/")
    pg.wait_for_selector(ready, timeout=120_000)
    pg.problems = problems
    return pg


@pytest.fixture
def page(browser, live):
    pg = _open(browser, live)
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


@pytest.mark.slow  # 8 s: every part built as a solid, written as STL and STEP
def test_the_3d_parts_download_is_a_zip_of_stl_step_and_parts_json(page, tmp_path):
    """The "3D parts" button: a zip named after the finger with an STL per part of its parts.json and the STEP."""
    pytest.importorskip("build123d")
    import json
    import zipfile

    with page.expect_download(timeout=120_000) as d:
        page.click("[data-testid=download-parts]")
    assert d.value.suggested_filename == "finger_parts.zip"
    path = tmp_path / "parts.zip"
    d.value.save_as(path)
    z = zipfile.ZipFile(path)
    js = json.loads(z.read("finger_parts/parts.json"))
    names = set(z.namelist())
    assert {f"finger_parts/{p['file']}" for p in js["parts"]} <= names and "finger_parts/finger.step" in names
    assert page.problems == []


def test_the_arrow_keys_move_a_slider_by_a_step_a_workshop_makes(page):
    """A length slider steps by 0.1 mm at least and an angle by 0.5 deg at least (not 0.005 mm), and a step sends a
    value without float noise: the finger file gets the key's value to the step's digits."""
    steps = dict(page.eval_on_selector_all("input[type=range]", "els => els.map(e => [e.name, Number(e.step)])"))
    assert steps["distal_pulley_radius"] >= 0.1 and steps["proximal_length"] >= 0.1
    assert steps["spring_neutral_angle"] >= 0.5
    before = float(page.input_value("[data-testid=value-distal_pulley_radius]"))
    page.focus("input[type=range][name=distal_pulley_radius]")
    page.keyboard.press("ArrowRight")
    page.wait_for_function("document.querySelector('[data-testid=finger-toml]').value"
                           f".indexOf('distal_pulley_radius = \"{before:g} mm\"') < 0")
    text = page.input_value("[data-testid=finger-toml]")
    line = next(t for t in text.splitlines() if t.startswith("distal_pulley_radius"))
    value = float(line.split('"')[1].split()[0])
    assert value == pytest.approx(before + steps["distal_pulley_radius"], abs=1e-9)
    assert len(line.split('"')[1].split()[0].replace(".", "").strip("0")) <= 4, line  # 4.1 mm, not 4.100000000001
    assert page.problems == []


# -- n phalanges ------------------------------------------------------------------------------------
ROOT = Path(__file__).resolve().parents[2]
CURVES = "els => els.map(e => e.getAttribute('d'))"


def _cells(page, selector: str) -> list[list[str]]:
    return page.eval_on_selector_all(f"{selector} tr", "rows => rows.map(r => [...r.cells].map(c => c.textContent))")


def test_a_three_phalanx_linkage_finger_follows_its_sliders(browser, live_on):
    import synth
    from synth.model.parameters import parameters

    page = _open(browser, live_on("three_phalanx_linkage.toml"))
    names = page.eval_on_selector_all("input[type=range]", "els => els.map(e => e.name)")
    assert names == [p.name for p in parameters(3, "linkage")]
    legend = page.eval_on_selector_all("[data-testid=forces-svg] text", "els => els.map(e => e.textContent)")
    assert {"f1", "f2", "f3"} <= set(legend)
    curves = page.eval_on_selector_all("[data-testid=forces-svg] path.force-curve", CURVES)
    stage = page.get_attribute("#stage_2", "points")
    assert len(curves) == 3 and all(curves) and stage
    page.fill('input[type=range][name="stages[0].crank_length"]', "35")  # fires input: a2 = 35 mm
    page.wait_for_function(f"document.querySelector('#curve-f1').getAttribute('d') !== {curves[0]!r}")
    moved = page.eval_on_selector_all("[data-testid=forces-svg] path.force-curve", CURVES)
    assert len(moved) == 3 and all(a != b for a, b in zip(curves, moved))  # every phalanx force changed
    assert page.get_attribute("#stage_2", "points") != stage  # and the drawn crank and coupler
    f = synth.loads(page.input_value("[data-testid=finger-toml]"))  # the finger the page now shows
    assert f.design.transmission.stages[0].a == pytest.approx(0.035, abs=5e-5)
    rows = _cells(page, "[data-testid=contact-table]")
    assert rows[0][1:4] == ["f1 [N]", "f2 [N]", "f3 [N]"]
    for row, c in zip(rows[1:], synth.analyze(f).contacts):  # the numbers shown are the library's
        assert [float(x) for x in row[1:4]] == pytest.approx(c.forces, rel=6e-4)
    assert page.problems == []
    page.close()


def test_a_three_phalanx_requirements_file_designs_a_verified_finger(browser, live_on):
    import synth

    page = _open(browser, live_on("three_phalanx_design.toml"), ready="[data-testid=verdict]")  # it designs at once
    assert page.inner_text("[data-testid=verdict]").startswith("A verified design")
    table = page.inner_text("[data-testid=requirements-table]")
    assert "forces.min" in table and "forces.max" in table and "NOT met" not in table
    assert "pulley radii 12, " in page.inner_text("[data-testid=design-values]")
    page.wait_for_selector("body[data-ready='1']")  # the design, shown in the analysis
    drawn = page.evaluate("window.synthRedraws.length")
    page.click("[data-testid=open-design]")
    page.wait_for_function(f"window.synthRedraws.length > {drawn}")
    f = synth.loads(page.input_value("[data-testid=finger-toml]"))
    expected = synth.design(synth.load(ROOT / "problems/three_phalanx_design.toml")).design
    assert f.design.n == 3 and f.design.transmission.radii == pytest.approx(expected.transmission.radii, rel=1e-9)
    assert _cells(page, "[data-testid=contact-table]")[0][1:4] == ["f1 [N]", "f2 [N]", "f3 [N]"]
    assert page.is_hidden("[data-testid=grasp-state-plane]")  # its spring at joint 2 leaves the pair without one
    assert "a spring at joint 2" in page.inner_text("[data-testid=stability-note]")
    assert page.problems == []
    page.close()


HARD = """
[transmission]
type = "tendon"

[parameters]
lengths = ["45 mm", { min = "25 mm", max = "35 mm", step = "0.5 mm" }, "22 mm"]
pulley_radii = ["12 mm", { catalogue = "gt2_pulleys", min = "3 mm", max = "10 mm" },
                { same_as = "pulley_radii[1]", times = 0.5 }]
spring_stiffness = ["1 N*mm/rad", "0 N*mm/rad", "2 N*mm/rad"]
spring_neutral_angle = ["5 deg", "0 deg", "0 deg"]
actuation_torque = "0.3 N*m"

[finger]
limits = [["-20 deg", "60 deg"], [], ["0 deg", "90 deg"]]

[[targets]]
k = ["22 mm", "15 mm", "10 mm"]
theta = ["10 deg", "40 deg", "30 deg"]

[[targets]]
diameter = "40 mm"
center = ["25 mm", "30 mm"]

[forces]
min = "0.5 N"

[objective]
type = "isotropy"
"""  # a step, a catalogue, a tie, a spring and limits at joint 1 (so theta1), a joint without limits, a cylinder


def _use_in_form(page, text: str) -> str:
    """The requirements file the form writes after reading ``text`` (Design tab, "Use this file")."""
    page.click("[data-testid=tab-design]")
    if not page.is_visible("[data-testid=req-toml]"):
        page.click("#design details summary")
    forms = page.evaluate("Number(document.body.dataset.forms || 0)")
    page.fill("[data-testid=req-toml]", text)
    page.click("[data-testid=req-apply]")
    page.wait_for_function(f"Number(document.body.dataset.forms) > {forms}")
    assert page.is_hidden("[data-testid=error]"), page.inner_text("[data-testid=error]")
    return page.input_value("[data-testid=req-toml]")


@pytest.mark.parametrize("name", ["three_phalanx_design.toml", "three_phalanx_linkage_design.toml",
                                  "three_phalanx_catalogue_design.toml", "hard"])
def test_the_form_writes_the_n_phalanx_requirements_it_read(name, page):
    import synth

    text = HARD if name == "hard" else (ROOT / "problems" / name).read_text()
    written = _use_in_form(page, text)
    assert "lengths = [" in written and "[stability]" not in written
    assert synth.loads(written) == synth.loads(text)
    assert page.problems == []


@pytest.mark.parametrize("name", ["three_phalanx_tendon.toml", "three_phalanx_linkage.toml"])
def test_the_default_form_of_an_n_phalanx_finger(name, page):
    import synth

    f = synth.load(ROOT / "problems" / name)
    d, kind = f.design, f.design.transmission.kind
    expected = {f"lengths[{i}]": synth.Fixed(x) for i, x in enumerate(d.finger.lengths)}
    if kind == "tendon":  # r1 fixed (the forces depend on r_i / r_1), the others from half to twice
        expected |= {f"pulley_radii[{i}]": synth.Fixed(r) if i == 0 else synth.Free(r / 2, 2 * r)
                     for i, r in enumerate(d.transmission.radii)}
    else:  # each four-bar's lengths from half to twice, its angle fixed
        for i, s in enumerate(d.transmission.stages):
            expected |= {f"stages[{i}].{k}": synth.Free(v / 2, 2 * v) for k, v in
                         (("crank_length", s.a), ("coupler_length", s.b), ("output_length", s.c))}
            expected[f"stages[{i}].output_angle"] = synth.Fixed(s.psi)
    expected |= {"spring_stiffness": [synth.Fixed(x) for x in d.spring.stiffness],
                 "spring_neutral_angle": [synth.Fixed(x) for x in d.spring.neutral_angle],
                 "actuation_torque": synth.Fixed(d.torque)}
    modes = tuple(s.mode for s in d.transmission.stages) if kind == "linkage" else "left"
    want = synth.Requirements(kind, expected, [synth.Contact(k=c.k, theta=c.theta) for c in f.contacts],
                              assembly_mode=modes, objective="best_isotropy", limits=d.finger.limits)
    assert synth.loads(_use_in_form(page, (ROOT / "problems" / name).read_text())) == want
    assert page.problems == []


def test_a_pasted_three_phalanx_requirements_file_designs(page):
    _use_in_form(page, (ROOT / "problems/three_phalanx_linkage_design.toml").read_text())
    page.click("[data-testid=design-button]")
    page.wait_for_selector("[data-testid=verdict]", timeout=120_000)
    assert page.inner_text("[data-testid=verdict]").startswith("A verified design")
    assert "linkage.assembly" in page.inner_text("[data-testid=requirements-table]")
    assert "four-bar driving joint 3: crank" in page.inner_text("[data-testid=design-values]")
    assert page.problems == []


def test_round_off_shows_as_0_in_the_studio(browser, live_on):
    """tendon_objects.toml's κ box reaches an isotropic situation: κ min is 1.3e-16 by round-off, and the page says
    0 (as synth analyze does), not "1.295e-16"."""
    page = _open(browser, live_on("tendon_objects.toml"))
    text = page.inner_text("body")
    assert "e-16" not in text and "e-15" not in text
    assert "min 0," in text
    assert page.problems == []
