import json
import math
import re

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from synth.files import catalogues
from synth.files.requirements_file import load_requirements
from synth.model.errors import CatalogueError
from synth.synthesis.solvers import catalogue as cat
from synth.synthesis.synthesize import synthesize
from tests.test_cli import ROOT, run


def test_shipped_gt2_radii_follow_the_pitch_law():
    c = catalogues.load("gt2_pulleys")
    teeth = np.array([int(re.search(r"(\d+)T", p).group(1)) for p in c.parts])
    assert sorted(teeth) == list(range(16, 81))
    assert np.allclose(c.columns["pitch_radius"], teeth * 1e-3 / math.pi, rtol=1e-6)


def test_shipped_series_and_springs():
    r40 = catalogues.load("r40_lengths").columns["length"]
    assert len(r40) == 40 and math.isclose(r40[0], 0.010) and math.isclose(r40[-1], 0.095)
    assert np.all(np.diff(np.log10(r40)) > 0.02)  # each step about 1/40 decade (rounded values)
    s = catalogues.load("torsion_springs")
    for part, k, th in zip(s.parts, s.columns["stiffness"], s.columns["max_deflection"]):
        d, D, n = map(float, re.match(r"TS-([\d.]+)x([\d.]+)x([\d.]+)", part).groups())
        k_formula = 207e3 * d**4 / (64 * D * n) * 1e-3  # N·mm/rad -> N·m/rad
        assert k == pytest.approx(k_formula, rel=1e-3)
        assert th == pytest.approx(1600 * math.pi * d**3 / (32 * k_formula * 1e3), rel=2e-3)


GOOD = "# test parts\npart,length [mm]\nL10,10\nL20,20\nL30,30\n"
BAD = [
    ("part,length\nL10,10\n", "row 1, column 2", "has no unit"),
    ("part,length [deg]\nL10,10\n", "row 1, column 2", "not a length"),
    ("part,length [mm]\nL10,10\nL10,20\n", "row 3, column 1", "duplicates the part of row 2"),
    ("part,length [mm]\nL10,10\nL11,10\n", "row 3", "duplicates the values of row 2"),
    ("part,length [mm]\nL10,10\nL0,0\n", "row 3, column 2", "positive"),
    ("part,length [mm]\nL10,10\nLx,-4\n", "row 3, column 2", "positive"),
    ("part,length [mm]\nL10,ten\n", "row 2, column 2", "not a number"),
    ("part,length [mm]\nL10,10,3\n", "row 2", "fields"),
    ("part,length [mm]\n", "", "no parts"),
    ("name,length [mm]\nL10,10\n", "row 1, column 1", "must be 'part'"),
    ("part,width [mm]\nL10,10\n", "row 1, column 2", "not a known column"),
]


@pytest.mark.parametrize("text,where,what", BAD, ids=[b[2] for b in BAD])
def test_bad_catalogue_file(tmp_path, text, where, what):
    p = tmp_path / "parts.csv"
    p.write_text(text)
    with pytest.raises(CatalogueError, match=re.escape(what)) as e:
        catalogues.load(str(p))
    assert where in str(e.value)


REQ = (ROOT / "problems/design_catalogue_linkage.toml").read_text()


@pytest.mark.parametrize("text,where,what", BAD[:3] + [(GOOD, "parameters.output_length", "has no part within")],
                         ids=["units", "kind", "duplicate", "empty after bounds"])
def test_bad_catalogue_exit_2(tmp_path, capsys, text, where, what):
    (tmp_path / "parts.csv").write_text(text)
    p = tmp_path / "r.toml"
    p.write_text(REQ.replace('output_length = { catalogue = "r20_lengths", min = "10 mm", max = "20 mm" }',
                             'output_length = { catalogue = "parts.csv", min = "11 mm", max = "19 mm" }'))
    rc, out, err = run(capsys, "design", p)
    assert rc == 2 and out == "" and err.count("\n") == 1 and what in err, err
    assert where in err


def test_unknown_catalogue_exit_2(tmp_path, capsys):
    p = tmp_path / "r.toml"
    p.write_text(REQ.replace('"r20_lengths", min = "10 mm"', '"r21_lengths", min = "10 mm"'))
    rc, _, err = run(capsys, "design", p)
    assert rc == 2 and "neither a shipped catalogue nor a readable file" in err
    # the parameter it was given for, and the shipped name it is close to
    assert err.startswith("synth: error: parameters.output_length.catalogue = 'r21_lengths'"), err
    assert "did you mean 'r20_lengths'?" in err


def small_tendon(tmp_path, teeth, k1, k2, th):
    text = (ROOT / "problems/design_catalogue_tendon.toml").read_text()
    rows = "".join(f"T{t},{t / math.pi:.6f}\n" for t in teeth)
    (tmp_path / "p.csv").write_text("part,pitch_radius [mm]\n" + rows)
    text = text.replace('{ catalogue = "gt2_pulleys" }', '{ catalogue = "p.csv" }')
    text = text.replace('k1 = "30 mm"\nk2 = "20 mm"\ntheta2 = "45 deg"', f'k1 = "{k1} mm"\nk2 = "{k2} mm"\ntheta2 = "{th} deg"')
    p = tmp_path / "r.toml"
    p.write_text(text)
    return load_requirements(p)


@pytest.mark.slow
@settings(max_examples=5, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(teeth=st.lists(st.integers(16, 80), min_size=3, max_size=9, unique=True),
       k1=st.floats(10, 50), k2=st.floats(8, 35), th=st.floats(10, 85))
def test_milp_equals_enumeration(tmp_path, teeth, k1, k2, th):
    req = small_tendon(tmp_path, teeth, k1, k2, th)
    m, e = cat.solve_milp(req, k=3), cat.enumerate_parts(req, k=3)
    assert (m.best is None) == (e.best is None)
    if m.best is not None:
        # HiGHS solves to its feasibility tolerance (1e-6 absolute); enumeration is exact
        assert m.best.value == pytest.approx(e.best.value, abs=2e-6)
        assert [c.value for c in m.runners_up] == pytest.approx([c.value for c in e.runners_up], abs=2e-6)


@pytest.mark.slow  # > 8 s; .ci/run runs it with -m slow
def test_example_is_enumerated_and_matches_the_milp(capsys, monkeypatch):
    """problems/design_catalogue_tendon.toml (71,825 choices): enumeration, in chunks of any size, finds
    the MILP's optimum and runners-up."""
    req = load_requirements(ROOT / "problems/design_catalogue_tendon.toml")
    assert cat.enumerable(req)
    m = cat.solve_milp(req, k=4)
    monkeypatch.setattr(cat, "CHUNK", 1000)  # 58 pulley pairs per chunk
    e = cat.enumerate_parts(req, k=4)
    assert e.best.value == pytest.approx(m.best.value, abs=1e-9)
    assert [c.value for c in e.runners_up] == pytest.approx([c.value for c in m.runners_up], abs=1e-9)
    monkeypatch.undo()
    rc, out, _ = run(capsys, "design", ROOT / "problems/design_catalogue_tendon.toml", "--json")
    res = json.loads(out)
    assert rc == 0 and res["catalogue"]["method"] == "enumeration" and "exhaustive" in res["catalogue"]["proof"]
    fs = res["design"]["actuation_torque"] / res["design"]["proximal_length"]  # the MILP's unit of force, Ta/l1
    assert res["catalogue"]["isotropy_error"] == pytest.approx(m.best.value * fs, rel=1e-6)
    # runners-up in N, each verified, against the MILP's runners-up (a second method)
    assert [r["isotropy_error"] for r in res["catalogue"]["runners_up"]] == pytest.approx(
        [c.value * fs for c in m.runners_up], rel=1e-6)


def small_linkage(tmp_path, values):
    (tmp_path / "l.csv").write_text("part,length [mm]\n" + "".join(f"L{v:g},{v:g}\n" for v in values))
    text = REQ.replace('"r20_lengths", min = "14 mm", max = "63 mm"', '"l.csv"') \
        .replace('"r20_lengths", min = "10 mm", max = "20 mm"', '"l.csv", max = "20 mm"')
    p = tmp_path / "r.toml"
    p.write_text(text)
    return load_requirements(p)


@pytest.mark.parametrize("values", [pytest.param((10, 12.5, 16, 31.5, 40, 50, 63), marks=pytest.mark.slow),
                                    (11.2, 14, 18, 28, 45, 56)])
def test_branch_and_bound_equals_enumeration(tmp_path, values):
    from dataclasses import replace

    req = small_linkage(tmp_path, values)
    cont = synthesize(replace(req.relaxed(), objective="best_isotropy", norm="max"))
    bb, en = cat.branch_and_bound(req, cont.result.x), cat.enumerate_all(req, cont.result.x)
    assert bb.best.parts == en.best.parts and bb.best.value == pytest.approx(en.best.value, abs=1e-12)
    assert [c.parts for c in bb.runners_up] == [c.parts for c in en.runners_up]
    assert bb.leaves < en.leaves


def test_rounding_example_avoids_closing_ejection(capsys):
    rc, out, err = run(capsys, "design", ROOT / "problems/design_catalogue_rounding.toml", "--json")
    res = json.loads(out)
    c = res["catalogue"]
    assert rc == 0 and c["differs_from_nearest"]
    assert not c["nearest_parts"]["closing_ejection_free"]
    assert "stability.closing_ejection_free" in c["nearest_parts"]["failed"]
    assert res["verification"]["closing_ejection_free"]
    a = res["design"]["pulley_ratio"]
    l1, l2 = res["design"]["proximal_length"], res["design"]["distal_length"]
    assert l2 > a * l1 / (1 - a)  # the two-step rule's bound holds for the chosen pair
    near = c["nearest_parts"]["values"]
    a_near = near["distal_pulley_radius"] / near["proximal_pulley_radius"]
    assert l2 <= a_near * l1 / (1 - a_near)  # and fails for the nearest pair


@pytest.mark.slow
def test_output_angle_in_whole_degrees(tmp_path):
    """ψ discrete (step = 1 deg): branch and bound equals enumeration over a, c and ψ.

    With the drive on by default (transmission angle in 20..160 deg over the range), no choice of these parts meets
    forces.min = 1 N: the continuous relaxation itself is infeasible (forces.min against closing.drive, best
    0.737 N), so both searches find nothing. At 0.5 N three choices (ψ = 120..122 deg) drive their range, and the
    two searches must pick the same one; the drive stays on, as a designer gets it."""
    from dataclasses import replace

    (tmp_path / "l.csv").write_text("part,length [mm]\n" + "".join(f"L{v:g},{v:g}\n" for v in (12.5, 16, 40, 45)))
    body = REQ.replace('"r20_lengths", min = "14 mm", max = "63 mm" }', '"l.csv" }', 1) \
        .replace('coupler_length = { catalogue = "r20_lengths", min = "14 mm", max = "63 mm" }', 'coupler_length = "56 mm"') \
        .replace('"r20_lengths", min = "10 mm", max = "20 mm"', '"l.csv", max = "20 mm"') \
        .replace('output_angle = { min = "60 deg", max = "150 deg" }',
                 'output_angle = { min = "120 deg", max = "135 deg", step = "1 deg" }')
    p = tmp_path / "psi.toml"
    p.write_text(body)
    req = load_requirements(p)
    assert len(req.params["output_angle"].values) == 16 and req.drive
    cont = synthesize(replace(req.relaxed(), objective="best_isotropy", norm="max"))
    assert not cont.success and "closing.drive" in cont.message
    bb, en = cat.branch_and_bound(req, cont.result.x), cat.enumerate_all(req, cont.result.x)
    assert bb.best is None and en.best is None
    p.write_text(body.replace('[forces]\nmin = "1 N"', '[forces]\nmin = "0.5 N"'))
    req = load_requirements(p)
    cont = synthesize(replace(req.relaxed(), objective="best_isotropy", norm="max"))
    assert cont.success
    bb, en = cat.branch_and_bound(req, cont.result.x), cat.enumerate_all(req, cont.result.x)
    assert en.best is not None and len(en.runners_up) >= 2
    assert bb.best.parts == en.best.parts and bb.best.value == pytest.approx(en.best.value, abs=1e-12)
    assert bb.best.parts["output_angle"].endswith(" deg")


@pytest.mark.slow  # > 8 s; .ci/run runs it with -m slow
def test_branch_and_bound_with_tolerances_holds_at_every_corner(tmp_path, capsys):
    """Linkage parts from a short series with crank ± 0.2 mm and ψ ± 0.5 deg: branch and bound (its
    relaxations carry the corner scenarios) agrees with trying every choice, and the chosen parts meet
    every hard requirement by the analysis core at each of the four corners of the box."""
    from dataclasses import replace

    from synth.synthesis.verify import verify

    small_linkage(tmp_path, (10, 16, 31.5, 50, 63))
    p = tmp_path / "robust.toml"
    p.write_text((tmp_path / "r.toml").read_text() + '\n[tolerances]\ncrank_length = "0.2 mm"\n'
                 'output_angle = "0.5 deg"\n')
    req = load_requirements(p)
    cont = synthesize(replace(req.relaxed(), objective="best_isotropy", norm="max"))
    bb, en = cat.branch_and_bound(req, cont.result.x), cat.enumerate_all(req, cont.result.x)
    assert bb.best.parts == en.best.parts and bb.best.value == pytest.approx(en.best.value, abs=1e-12)
    rc, out, err = run(capsys, "design", p, "--json")
    assert rc == 0, err
    res = json.loads(out)
    assert res["robust"]["scenarios"] == 4 and res["catalogue"]["parts"] == bb.best.parts
    values_si, psi = res["catalogue"]["values"], res["design"]["output_angle"]
    for da in (-2e-4, 2e-4):
        for dpsi in (-math.radians(0.5), math.radians(0.5)):
            corner = replace(req.choose(values_si | {"crank_length": values_si["crank_length"] + da}), tolerances=())
            assert corner.free_names() == ["output_angle"]
            ver = verify(corner, np.array([psi + dpsi]), with_mu_star=False)
            assert ver.ok, (da, dpsi, ver.failed())


@pytest.mark.parametrize("workers", [pytest.param(1, marks=pytest.mark.slow), pytest.param(2, marks=pytest.mark.slow)])
def test_enumeration_on_dask_gives_the_local_result(capsys, monkeypatch, workers):
    """problems/design_catalogue_tendon.toml on a dask.distributed cluster in 22 tasks of ≤ 3300 choices, at most
    IN_FLIGHT = 8 ahead: the same parts and runners-up as here, whatever the number of workers. With the one-machine
    limit lowered below its 71,825 choices, `synth design` alone falls back to the MILP (a second method) and
    `synth design --scheduler` still enumerates, on the cluster, to the same parts."""
    distributed = pytest.importorskip("dask.distributed")
    req = load_requirements(ROOT / "problems/design_catalogue_tendon.toml")
    local = cat.enumerate_parts(req, k=4)
    monkeypatch.setattr(cat, "TASK", 3300)
    monkeypatch.setattr(cat, "ENUMERATE_MAX", 1000)
    seen = []
    with distributed.LocalCluster(n_workers=workers, threads_per_worker=1, dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        remote = cat.enumerate_parts(req, k=4, executor=client.get_executor(), progress=lambda d, n: seen.append(d))
        rc, out, err = run(capsys, "design", ROOT / "problems/design_catalogue_tendon.toml", "--json",
                           "--scheduler", cluster.scheduler_address)
    assert [c.parts for c in [remote.best, *remote.runners_up]] == [c.parts for c in [local.best, *local.runners_up]]
    assert [c.value for c in remote.runners_up] == [c.value for c in local.runners_up]
    assert len(seen) == 22 and seen == sorted(seen) and seen[-1] == 71825
    assert rc == 0, err
    on_cluster = json.loads(out)["catalogue"]
    assert on_cluster["method"] == "enumeration" and "dask" in on_cluster["proof"]
    rc, out, err = run(capsys, "design", ROOT / "problems/design_catalogue_tendon.toml", "--json")
    alone = json.loads(out)["catalogue"]
    assert rc == 0 and "MILP" in alone["method"]
    assert on_cluster["parts"] == alone["parts"] == local.best.parts
