import json
import math
import os
import re
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from synth.analysis.stability import mu_star
from synth.files.finger_file import load_analysis
from tests.test_cli import ANALYSIS, ROOT, forces_by_jacobian, run

OBJECTS = ROOT / "problems/tendon_objects.toml"


def gids(fig) -> set[str]:
    return {a.get_gid() for a in fig.findobj() if a.get_gid()}


def legend_labels(fig) -> list[str]:
    return [t.get_text() for ax in fig.axes if ax.get_legend() for t in ax.get_legend().get_texts()]


def clear_of_axes(fig, ax) -> bool:
    """The axes' legend lies wholly outside the axes (to the right or below): it covers no data."""
    fig.canvas.draw()
    lb, ab = ax.get_legend().get_window_extent(), ax.get_window_extent()
    return lb.x0 >= ab.x1 - 1 or lb.y1 <= ab.y0 + 1


@pytest.mark.parametrize("path", ANALYSIS, ids=lambda p: p.name)
def test_analyze_plots_render(path, tmp_path, capsys):
    rc, out, err = run(capsys, "analyze", path, "--plot", tmp_path)
    assert rc == 0, err
    names = {p.name for p in tmp_path.iterdir()}
    assert {"grasp_state_plane.png", "forces_vs_theta2.png"} <= names
    assert any(n.startswith("finger") for n in names)
    for p in tmp_path.iterdir():
        assert p.stat().st_size > 5000 and p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_finger_drawing_has_object_palm_pulleys_tendon_and_limits_in_mm():
    from synth.plots.figures import finger_figure

    inp = load_analysis(OBJECTS)
    c = inp.contacts[1]
    obj, th1 = inp.object_at(c)
    fig = finger_figure(inp.design, c, th1, obj, inp.palm)
    ax = fig.axes[0]
    assert {"object", "palm", "pulley_proximal", "pulley_distal", "tendon", "joint_limits", "force_f1",
            "force_f2", "proximal_phalanx", "distal_phalanx"} <= gids(fig)
    assert "[mm]" in ax.get_xlabel() and "[mm]" in ax.get_ylabel()
    assert clear_of_axes(fig, ax)
    # drawn in mm: the object's circle has the file's radius and centre, and both phalanges touch it
    circle = next(a for a in fig.findobj() if a.get_gid() == "object")
    assert circle.get_radius() == pytest.approx(obj.diameter / 2 * 1e3)
    centre = np.array(circle.center)
    assert centre == pytest.approx([obj.x * 1e3, obj.y * 1e3])
    tendon = np.column_stack(next(a for a in fig.findobj() if a.get_gid() == "tendon").get_data())
    for A, B in zip(tendon, tendon[1:]):  # the tendon runs inside the phalanges, never through the object
        s = np.clip(np.dot(centre - A, B - A) / max(np.dot(B - A, B - A), 1e-300), 0, 1)
        assert np.linalg.norm(centre - (A + s * (B - A))) >= circle.get_radius()
    l1 = inp.design.l1 * 1e3
    O1 = l1 * np.array([math.cos(th1), math.sin(th1)])
    e2 = np.array([math.cos(th1 + c.theta2), math.sin(th1 + c.theta2)])
    for P, u in ((np.zeros(2), O1 / l1), (O1, e2)):  # distance from the centre to each phalanx's line = radius
        rel = centre - P
        assert abs(rel[0] * u[1] - rel[1] * u[0]) == pytest.approx(circle.get_radius(), rel=1e-9)
    # force labels stay off the phalanges (at least 3 % of l1 from either segment)
    labels = [t for t in ax.texts if t.get_text()]
    assert {t.get_text() for t in labels} == {"f1", "f2"}
    for t in labels:
        p = np.array(t.get_position())
        for A, B in ((np.zeros(2), O1), (O1, O1 + inp.design.l2 * 1e3 * e2)):
            s = np.clip(np.dot(p - A, B - A) / np.dot(B - A, B - A), 0, 1)
            assert np.linalg.norm(p - (A + s * (B - A))) > 0.03 * l1, t.get_text()
    assert any(lab.startswith("f1 = ") and lab.endswith(" N") for lab in legend_labels(fig))


def test_linkage_drawing_shows_the_four_bar():
    from synth.plots.figures import finger_figure

    inp = load_analysis(ROOT / "problems/linkage_spring.toml")
    fig = finger_figure(inp.design, inp.contacts[0])
    assert {"linkage", "joint_limits", "force_f1", "force_f2"} <= gids(fig)
    assert "tendon" not in gids(fig) and "object" not in gids(fig)


def test_forces_figure_has_a_curve_pair_per_contact_targets_limits_and_negative_f1_shading():
    from synth.plots.figures import forces_figure

    inp = load_analysis(ROOT / "problems/fig5_tendon.toml")
    d = inp.design
    fig = forces_figure(d, inp.contacts)
    g = gids(fig)
    assert {"f1_contact_0", "f2_contact_0", "f1_contact_1", "f2_contact_1", "target_0", "target_1"} <= g
    # contact 0 (k1 = 30 mm, k2 = 20 mm) has f1 < 0 at theta2 = 0 by an independent J^T f = tau solve,
    # contact 1 nowhere on the sampled range: only the first is shaded
    assert forces_by_jacobian(d, inp.contacts[0].k1, inp.contacts[0].k2, 0.0)[0] < 0
    th = np.linspace(-math.pi, math.pi, 361)
    assert all(forces_by_jacobian(d, inp.contacts[1].k1, inp.contacts[1].k2, t)[0] >= -1e-12 for t in th)
    assert "f1_negative_0" in g and "f1_negative_1" not in g
    assert clear_of_axes(fig, fig.axes[0])
    limited = load_analysis(ROOT / "problems/linkage_spring.toml")
    assert {"joint_limit_0", "joint_limit_1"} <= gids(forces_figure(limited.design, limited.contacts))


@pytest.mark.parametrize("name,present", [("fig5_tendon.toml", {"stable", "closing-ejection", "opening-ejection"}),
                                          ("linkage_spring.toml", {"stable"})])
def test_grasp_state_plane_title_legend_and_caption(name, present):
    from synth.plots.figures import grasp_state_plane_figure

    d = load_analysis(ROOT / "problems" / name).design
    fig = grasp_state_plane_figure(d)
    m = mu_star(d, 120)
    title = fig.axes[0].get_title()
    assert f"μ* = {m.mu_star:.3f}" in title and f"closing-ejection {m.closing_ejection:.3f}" in title
    fates = set(legend_labels(fig)) - {"equilibrium curve f1 = 0"}
    assert fates == present
    assert clear_of_axes(fig, fig.axes[0])
    caption = [t.get_text() for t in fig.texts]
    assert any("Arrows" in t and "Dotted lines" in t for t in caption)


def test_atlas_figures_name_the_metric_with_units(tmp_path, capsys):
    lk = ROOT / "problems/linkage_spring.toml"
    rc, _, err = run(capsys, "atlas", lk, "--vary", "crank_length=20mm:40mm:8", "--vary", "output_angle=90deg:150deg:7",
                     "--metric", "closing_ejection_free", "--out", tmp_path / "b", "--format", "svg")
    assert rc == 0, err
    svg = (tmp_path / "b/atlas.svg").read_text()
    assert 'id="map"' in svg and 'id="current_design"' in svg
    assert "free of closing-ejection" in svg and "closing-ejection possible" in svg
    assert "crank length [mm]" in svg and "output angle [deg]" in svg

    from synth.plots.figures import contour_figure

    x, y = np.linspace(0.1, 0.9, 9), np.linspace(0.3, 2, 8)
    Z = np.add.outer(y, x)
    fig = contour_figure(x, y, Z, "r2/r1", "l2/l1", "test", mark=(0.3, 1.0), metric="mu_star")
    cbar = fig.axes[1]
    assert cbar.get_ylabel().startswith("μ*")
    assert any(re.fullmatch(r"[0-9.]+", t.get_text()) for t in fig.axes[0].texts)  # valued contour lines
    assert clear_of_axes(fig, fig.axes[0])
    fig = contour_figure(x, y, Z, "spring_stiffness", "l2/l1", "test", metric="f2", xkind="stiffness")
    assert fig.axes[1].get_ylabel() == "f2 [N]" and fig.axes[0].get_xlabel() == "spring stiffness [N·mm/rad]"


@pytest.mark.parametrize("fmt", [pytest.param("svg", marks=pytest.mark.slow), pytest.param("pdf", marks=pytest.mark.slow)])
def test_analysis_plots_in_other_formats(fmt, tmp_path, capsys):
    rc, _, err = run(capsys, "analyze", OBJECTS, "--plot", tmp_path, "--format", fmt)
    assert rc == 0, err
    files = sorted(tmp_path.iterdir())
    assert files and all(p.suffix == f".{fmt}" for p in files)
    if fmt == "svg":
        svg = (tmp_path / "finger_contact_0.svg").read_text()
        for gid in ("object", "palm", "tendon", "pulley_proximal", "joint_limits"):
            assert f'id="{gid}"' in svg
    else:
        assert all(p.read_bytes()[:5] == b"%PDF-" for p in files)


def render_pdf(path, out_prefix):
    """PNG pages of a PDF by poppler's pdftoppm, or pypdfium2 where poppler is not installed."""
    if shutil.which("pdftoppm"):
        subprocess.run(["pdftoppm", "-r", "50", "-png", str(path), str(out_prefix)], check=True)
        return sorted(out_prefix.parent.glob(out_prefix.name + "*.png"))
    pdfium = pytest.importorskip("pypdfium2")
    pages = []
    for i, page in enumerate(pdfium.PdfDocument(str(path))):
        p = out_prefix.parent / f"{out_prefix.name}-{i + 1}.png"
        page.render(scale=50 / 72).to_pil().save(p)
        pages.append(p)
    return pages


def _pdf_text(path):
    """Per page: the text, and the boxes of its text runs [pt] (pypdfium2)."""
    pdfium = pytest.importorskip("pypdfium2")
    pages = []
    for page in pdfium.PdfDocument(str(path)):
        tp = page.get_textpage()
        rects = [tp.get_rect(i) for i in range(tp.count_rects())]
        pages.append((tp.get_text_range(), rects))
    return pages


def _overlapping(rects, pad=0.3):
    """Pairs of text boxes (left, bottom, right, top) that overlap by more than ``pad`` pt."""
    out = []
    for i, a in enumerate(rects):
        for b in rects[i + 1:]:
            if a[0] + pad < b[2] and b[0] + pad < a[2] and a[1] + pad < b[3] and b[1] + pad < a[3]:
                out.append((a, b))
    return out


def test_analyze_report_shows_every_contact_the_checks_and_explains_its_numbers(tmp_path, capsys):
    import matplotlib.image as mpimg

    rc, out, err = run(capsys, "analyze", OBJECTS, "--report", tmp_path / "report.pdf", "--json")
    assert rc == 0, err
    pages = _pdf_text(tmp_path / "report.pdf")
    first = pages[0][0]
    assert "tendon_objects.toml" not in first  # titled by the problem, not its file name
    for word in ("tendon_objects", "synth 0.1.0", "tendon tension", "Ta/r1", "isotropy error", "clearance",
                 "kappa max / mean", "|f2 - f1|/f2", "checks", "contact 0: f1, f2 > 0", "closing-ejection free",
                 "warnings"):
        assert word in first, word
    everything = "".join(t for t, _ in pages)
    assert "contact 0 (object)" in everything and "contact 1 (object)" in everything  # both cylinders drawn
    assert "contact forces against θ2" in everything and "equilibrium curve f1 = 0" in everything
    assert not _overlapping(pages[0][1]), _overlapping(pages[0][1])[:3]  # no run of text over another
    png = render_pdf(tmp_path / "report.pdf", tmp_path / "page")
    img = mpimg.imread(png[-1])[..., :3]
    assert (img.mean(axis=2) < 0.9).mean() > 0.02  # forces and the grasp-state plane drawn
    h, w = img.shape[:2]
    assert h / w == pytest.approx(297 / 210, rel=0.02)  # A4, portrait


def test_design_report_gives_the_requirements_met_or_not_and_the_plots(tmp_path, capsys):
    rc, out, err = run(capsys, "design", ROOT / "problems/design_multi_object.toml", "--report",
                       tmp_path / "r.pdf", "--plot", tmp_path / "plots", "--json")
    assert rc == 0, err
    res = json.loads(out)
    assert res["report"] == str(tmp_path / "r.pdf") and len(res["plots"]) == 5  # 3 cylinders, forces, plane
    pages = _pdf_text(tmp_path / "r.pdf")
    first = pages[0][0]
    assert "design_multi_object: the design found" in first and "meets every hard requirement" in first
    for name in res["requirements"]:
        assert name in first, name
    assert "3 target contacts, all on the phalanges" in first
    assert "each phalanx closes onto every cylinder target" in first and "the usual 40..140 deg" in first  # a warning
    assert "contact 2 (object)" in "".join(t for t, _ in pages)
    assert not _overlapping(pages[0][1])


def test_report_must_be_a_pdf(tmp_path, capsys):
    rc, _, err = run(capsys, "analyze", OBJECTS, "--report", tmp_path / "report.png")
    assert rc == 2 and "--report" in err and ".pdf" in err


def test_importing_plots_leaves_matplotlib_alone():
    """A notebook keeps its backend and rcParams: synth.plots.figures styles each figure inside a context, and makes
    plain Figure objects without pyplot. (dict.items reads rcParams raw: RcParams['backend'] itself would
    resolve the backend by importing pyplot.)"""
    code = ("import matplotlib, json, sys; raw = lambda: dict.__getitem__(matplotlib.rcParams, 'backend'); "
            "b = raw(); rc = dict(dict.items(matplotlib.rcParams)); "
            "import synth.plots.figures as P; from synth.files.finger_file import load_analysis; "
            "inp = load_analysis('problems/fig5_tendon.toml'); fig = P.finger_figure(inp.design); "
            "changed = [k for k, v in dict.items(matplotlib.rcParams) if rc[k] != v]; "
            "print(json.dumps([b == raw(), changed, type(fig).__name__, 'matplotlib.pyplot' in sys.modules, "
            "fig.axes[0].xaxis.label.get_fontsize()]))")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=ROOT,
                       env={k: v for k, v in os.environ.items() if k != "MPLBACKEND"})
    same_backend, changed, kind, pyplot, title_size = json.loads(r.stdout)
    assert same_backend and changed == [] and kind == "Figure" and not pyplot
    assert title_size == 10  # the figure still has synth's style


def _svg(fig, tmp_path, name="f.svg"):
    from synth.plots.figures import save

    return save(fig, tmp_path / name).read_text()


def test_a_constant_map_says_so_instead_of_an_offset_colourbar(tmp_path):
    from synth.plots.figures import contour_figure

    Z = np.ones((4, 5))
    svg = _svg(contour_figure(np.linspace(0.1, 0.5, 5), np.linspace(0.3, 2, 4), Z, "r2/r1", "l2/l1", "flat"), tmp_path)
    assert "everywhere (constant over this sweep)" in svg and "1e" not in svg.split("everywhere")[0][-40:]


def test_a_front_of_one_design_says_there_is_no_trade_off(tmp_path):
    from synth.exports.report import pareto_summary
    from synth.plots.figures import pareto_figure
    from synth.synthesis.pareto import Objective, ParetoFront, ParetoPoint

    d = load_analysis(ROOT / "problems/fig5_tendon.toml").design
    pt = ParetoPoint({"isotropy_error": 4.726904547, "length": 0.1}, d)
    front = ParetoFront(True, "", (Objective("isotropy_error", "min", "N"), Objective("length", "min", "m")),
                        (pt, pt), 2, 10, 0.1, "eps", 0, 2.8e-39, {"isotropy_error": 5.0, "length": 0.11})
    svg = _svg(pareto_figure(front, ["distal_pulley_radius"]), tmp_path)
    assert "no trade-off between isotropy_error and length" in svg and "1e-12" not in svg
    assert "no trade-off" in pareto_summary(front, ["distal_pulley_radius"])


def test_robust_figures_show_every_quantity_and_explain_the_tornado(tmp_path):
    from synth.plots.figures import robust_figures
    from synth.synthesis.robust import robust

    res = robust(load_analysis(ROOT / "problems/robust_linkage.toml"), samples=64)
    hist, tor = robust_figures(res)
    hsvg, tsvg = _svg(hist, tmp_path, "h.svg"), _svg(tor, tmp_path, "t.svg")
    for k in res.quantities:  # f1 − f2 and every contact included
        assert f'id="hist_{k}' in hsvg, k
    assert "rises with the parameter" in tsvg and "falls as the parameter rises" in tsvg
    flat = [k for k, q in res.quantities.items() if not any(abs(v) > 1e-12 for v in q.sensitivity.values())]
    for k in flat:  # an empty panel says why
        assert f'id="tornado_{k}_empty' in tsvg


def test_coinciding_curves_are_marked_and_force_bounds_drawn(tmp_path):
    from synth.model.finger import Contact
    from synth.plots.figures import forces_figure

    d = load_analysis(ROOT / "problems/fig5_tendon.toml").design
    c = Contact(0.03, 0.02, 0.5)
    svg = _svg(forces_figure(d, [c, Contact(0.03, 0.02, 0.9), Contact(0.03, 0.02, 1.2), Contact(0.04, 0.02, 0.5)],
                             bounds=(1.0, 15.0)), tmp_path)
    assert "f1, contact 1 (on contact 0" in svg and "f1, contact 2 (on contact 0" in svg  # one k1, k2: one curve
    assert "f1, contact 3 (on" not in svg
    assert 'id="force_bound_min' in svg and 'id="force_bound_max' in svg
    dash = _dashes(svg)
    for f in ("f1", "f2"):  # curves on one another each differ, so those below show through
        assert len({dash[f"{f}_contact_{i}"] for i in range(3)}) == 3, dash
    assert all(dash[f"f1_contact_{i}"] != dash[f"f2_contact_{i}"] for i in range(4))
    assert dash["f1_contact_3"] == dash["f1_contact_0"] == ""  # a curve of its own stays solid
    # the two cylinders of tendon_objects.toml: k1 34.04 vs 34.18 mm, each curve within 1 % of the axis of the other
    inp = load_analysis(OBJECTS)
    dash = _dashes(_svg(forces_figure(inp.design, inp.contacts), tmp_path, "o.svg"))
    assert dash["f1_contact_1"] != dash["f1_contact_0"] and dash["f2_contact_1"] != dash["f2_contact_0"]


def _dashes(svg: str) -> dict:
    """gid → a force curve's dash pattern and offset as drawn in the SVG ("" for a solid line)."""
    dash = {}
    for g in ET.fromstring(svg).iter("{http://www.w3.org/2000/svg}g"):
        if g.get("id", "").startswith(("f1_contact_", "f2_contact_")):
            style = g.find("{http://www.w3.org/2000/svg}path").get("style")
            dash[g.get("id")] = "".join(x.split(":")[1].strip() for x in style.split(";") if "dash" in x)
    return dash


def test_atlas_csv_headers_have_units(tmp_path, capsys):
    rc, _, err = run(capsys, "atlas", ROOT / "problems/soft_gripper.toml", "--vary", "r2/r1=0.1:0.5:3",
                     "--vary", "distal_length=20mm:40mm:3", "--metric", "isotropy_error", "--out", tmp_path)
    assert rc == 0, err
    head = (tmp_path / "atlas.csv").read_text().splitlines()[0]
    assert head == "r2/r1 [ratio],distal_length [m],isotropy_error [N]"


def test_the_kappa_box_figure_names_the_box_it_shows_and_where_it_passes_the_joint_range(tmp_path):
    """The loss-of-contact figure says which box it counts over and its joint-angle ranges: box (15) (0..90°) for
    the file as shipped; a file's own [kappa_box] with its ranges, each beside the joint's limits where it reaches
    past them."""
    from synth import analyze
    from synth.plots.figures import phalanx_figures

    src = (ROOT / "problems/three_phalanx_tendon.toml").read_text()
    _, box = phalanx_figures(analyze(load_analysis(ROOT / "problems/three_phalanx_tendon.toml")))
    assert box.axes[0].get_title().startswith("box (15): θ2, θ3 0..90°, ")
    own = src.replace('limits = [["0 deg", "90 deg"], ["0 deg", "90 deg"]]', 'limits = [["0 deg", "75 deg"], '
                      '["0 deg", "90 deg"]]').replace('\n[[contacts]]', '\n[kappa_box]\nk = [["10 mm", "30 mm"], '
                      '["8 mm", "20 mm"], ["5 mm", "15 mm"]]\ntheta = [["0 deg", "80 deg"], ["10 deg", "80 deg"]]\n'
                      'points = 5\n\n[[contacts]]', 1)
    (tmp_path / "own.toml").write_text(own)
    _, box = phalanx_figures(analyze(load_analysis(tmp_path / "own.toml")))
    assert box.axes[0].get_title().startswith("κ box: θ2 0..80° (joint 2: 0..75°); θ3 10..80°, 3125 situations")


@pytest.mark.parametrize("name", ["three_phalanx_tendon.toml", "soft_gripper_10.toml"])
def test_the_kappa_box_figure_has_tick_labels_apart(name):
    """Every phalanx's bar is labelled, no label over another (ten "phalanx i" labels ran into each other)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    from synth import analyze
    from synth.plots.figures import phalanx_figures

    inp = load_analysis(ROOT / "problems" / name)
    _, fig = phalanx_figures(analyze(inp))
    r = FigureCanvasAgg(fig).get_renderer()
    fig.draw(r)
    labels = [t for t in fig.axes[0].get_xticklabels() if t.get_text()]
    assert len(labels) == inp.design.n
    boxes = sorted((t.get_window_extent(r) for t in labels), key=lambda b: b.x0)
    assert all(a.x1 <= b.x0 for a, b in zip(boxes, boxes[1:])), [(b.x0, b.x1) for b in boxes]
