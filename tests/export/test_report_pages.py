"""Every page of the design-review PDF, for a feasible and an infeasible design and for 3 phalanges: no text runs off
its page or over another text, no page is nearly empty, legends are 8 pt or more, the checks read as checks (no
"0 deg <= 0 deg"), and an infeasible design says so in a wrapped sentence, not under "the design found"."""
import re

import numpy as np
import pytest

from tests.test_cli import ROOT
from tests.test_plots import _overlapping, render_pdf

pdfium = pytest.importorskip("pypdfium2")
import pypdfium2.raw as pdfium_raw  # noqa: E402

CASES = {  # id: (command, file, exit code)
    "feasible": ("design", "design_multi_object.toml", 0),
    "infeasible": ("design", "design_infeasible.toml", 1),
    "three-design": ("design", "three_phalanx_design.toml", 0),
    "three-analysis": ("analyze", "three_phalanx_tendon.toml", 0),
    "pair-analysis": ("analyze", "tendon_objects.toml", 0),
}
# the entries of the report's legends (their text, as the figures label them)
LEGEND = ("f1, contact 0", "joint limits", "equilibrium curve f1 = 0", "stable", "force ≤ 0",
          "first (nearest the palm) with force ≤ 0")


def _pages(path):
    """Per page: (width, height) [pt], its text, and per character (char, font size [pt], box (l, b, r, t))."""
    out = []
    for page in pdfium.PdfDocument(str(path)):
        tp = page.get_textpage()
        chars = [(tp.get_text_range(i, 1), pdfium_raw.FPDFText_GetFontSize(tp.raw, i), tp.get_charbox(i))
                 for i in range(tp.count_chars())]
        rects = [tp.get_rect(i) for i in range(tp.count_rects())]
        out.append((page.get_size(), tp.get_text_range(), chars, rects))
    return out


@pytest.fixture(scope="module", params=list(CASES), ids=list(CASES))
def report(request, tmp_path_factory):
    command, name, code = CASES[request.param]
    tmp = tmp_path_factory.mktemp(request.param)
    from synth.app.cli import main

    rc = main([command, str(ROOT / "problems" / name), "--report", str(tmp / "r.pdf")])
    assert rc == code
    return request.param, tmp / "r.pdf"


def test_no_text_runs_off_a_page_or_over_another(report):
    case, path = report
    for p, ((w, h), _, chars, rects) in enumerate(_pages(path)):
        off = [c for c, _, (l, b, r, t) in chars if c.strip() and (l < 1 or b < 1 or r > w - 1 or t > h - 1)]
        assert not off, f"{case} page {p + 1}: text off the page: {''.join(off)[:80]!r}"
        assert not _overlapping(rects), f"{case} page {p + 1}: {_overlapping(rects)[:2]}"


def test_legends_are_8_pt_or_more(report):
    case, path = report
    found = 0
    for (_, _), text, chars, _ in _pages(path):
        for label in LEGEND:
            for m in re.finditer(rf"(?m)^{re.escape(label)}\r?$", text):  # a line of its own: a legend entry
                sizes = {round(chars[i][1], 1) for i in range(m.start(), m.start() + len(label)) if chars[i][0].strip()}
                found += 1
                assert min(sizes) >= 8, f"{case}: legend {label!r} at {sizes} pt"
    assert found, f"{case}: no legend found"


def test_no_page_is_nearly_empty(report, tmp_path):
    """The ink of every page reaches at least 55 % of the way down it (page 2 was three-quarters empty; a last page
    of figures is filled towards 90 %, one that holds a single figure reaches about 60 %)."""
    import matplotlib.image as mpimg

    case, path = report
    pngs = render_pdf(path, tmp_path / "page")
    assert len(pngs) >= 2
    for p, png in enumerate(pngs):
        img = mpimg.imread(png)[..., :3].mean(axis=2)
        rows = np.flatnonzero((img < 0.85).any(axis=1))
        assert rows.size and rows[-1] / img.shape[0] >= 0.55, f"{case} page {p + 1} ends at {rows[-1] / img.shape[0]:.0%}"


def test_checks_read_as_checks_and_the_verdict_is_wrapped(report):
    case, path = report
    pages = _pages(path)
    first = pages[0][1]
    assert not re.search(r"(?<![\d.])(0 (deg|mm|N)) <= \1(?![\d.])", first), "a tautological check"
    assert not re.search(r"\b(\d+) == \1\b", first), "a count shown as 'n == n'"
    if case == "infeasible":
        assert "the design found" not in first and "NO DESIGN: forces.min" in first
        assert "closest" in first
        (w, _), _, chars, _ = pages[0]
        start = first.index("NO DESIGN")
        lines = {round(chars[i][2][1]) for i in range(start, start + 200) if chars[i][0].strip()}
        assert len(lines) >= 2, "the NO DESIGN sentence is one line: it cannot fit the page"
    else:
        assert "NO DESIGN" not in first


@pytest.mark.parametrize("name", ["linkage_spring.toml", "three_phalanx_linkage.toml"])
def test_a_drawing_pdf_is_one_page_fitted_to_the_drawing(name, tmp_path):
    """`synth export --format pdf` writes the drawing at 1:1 on one page of its own size: its ink reaches within
    15 % of every edge, so no page has an empty bottom."""
    import matplotlib.image as mpimg

    from synth.app.cli import main

    assert main(["export", str(ROOT / "problems" / name), "--format", "pdf", "--out", str(tmp_path / "d.pdf")]) == 0
    pngs = render_pdf(tmp_path / "d.pdf", tmp_path / "page")
    assert len(pngs) == 1
    img = mpimg.imread(pngs[0])[..., :3].mean(axis=2)
    rows, cols = np.flatnonzero((img < 0.85).any(axis=1)), np.flatnonzero((img < 0.85).any(axis=0))
    h, w = img.shape
    assert rows[0] < 0.15 * h and rows[-1] > 0.85 * h and cols[0] < 0.15 * w and cols[-1] > 0.85 * w


def test_a_report_is_titled_by_the_design_not_its_file_name(tmp_path):
    """The title is the design's name where given, else the problem file's stem: never "design.toml"."""
    import synth
    from synth.exports.report import report_title

    assert report_title(ROOT / "problems/tendon_objects.toml") == "tendon_objects"
    assert report_title("out/design.toml", "soft gripper, v2") == "soft gripper, v2"
    assert report_title("problems/design_infeasible.toml", None, "no design; the closest one") == \
        "design_infeasible: no design; the closest one"
    path = ROOT / "problems/fig5_tendon.toml"
    first = _pages(synth.report_pdf(path, tmp_path / "r.pdf", report_title(path)))[0][1]
    lines = [x.strip() for x in first.splitlines()]
    assert "fig5_tendon" in lines and "fig5_tendon.toml" not in first
