"""The public Python API: the same answers as the CLI's JSON, typed results, InputError for bad input."""
import dataclasses
import json
import math
import subprocess
import sys

import pytest

import synth
from tests.test_cli import ANALYSIS, ROOT, forces_by_jacobian, run

REQUIREMENTS = sorted(p for p in (ROOT / "problems").glob("design_*.toml") if "infeasible" not in p.name
                      and "catalogue_linkage" not in p.name)


def _timeless(x):
    """The JSON without wall times, which differ from run to run."""
    if isinstance(x, dict):
        return {k: _timeless(v) for k, v in x.items() if k != "wall_time_s"}
    if isinstance(x, list):
        return [_timeless(v) for v in x]
    return x


@pytest.mark.parametrize("path", ANALYSIS, ids=lambda p: p.name)
def test_analyze_equals_the_cli_json(path, capsys):
    rc, out, _ = run(capsys, "analyze", path, "--json")
    assert rc == 0
    assert json.loads(json.dumps(synth.analyze(path).to_dict())) == json.loads(out)


@pytest.mark.parametrize("path", REQUIREMENTS[:4], ids=lambda p: p.name)
def test_design_equals_the_cli_json(path, capsys):
    rc, out, _ = run(capsys, "design", path, "--json")
    res = synth.design(path)
    assert rc == (0 if res.success else 1)
    assert _timeless(json.loads(json.dumps(res.to_dict()))) == _timeless(json.loads(out))


def test_design_a_finger_in_a_few_lines():
    """The README's example: requirements in Python, a verified design, its analysis at the target."""
    req = synth.Requirements("tendon", {"proximal_length": synth.Fixed(0.05), "distal_length": synth.Free(0.02, 0.05),
                                        "actuation_torque": synth.Fixed(0.5)},
                             (synth.Contact(0.03, 0.02, math.radians(45)),))
    res = synth.design(req)
    assert res.success and isinstance(res.design, synth.Design) and res.isotropy_error < 1e-9
    assert all(r.met for r in res.requirements if r.hard)
    a = synth.analyze(res, contacts=[(0.03, 0.02, math.radians(45))])
    f1, f2 = forces_by_jacobian(res.design, 0.03, 0.02, math.radians(45))  # an independent solve of Jᵀf = τ
    assert a.contacts[0].f1 == pytest.approx(f1, rel=1e-12) and a.contacts[0].f2 == pytest.approx(f2, rel=1e-12)
    assert a.contacts[0].f1 == pytest.approx(a.contacts[0].f2, rel=1e-9)  # isotropic, as designed
    assert "μ*" in a._repr_markdown_() and "requirement" in res._repr_markdown_()
    with pytest.raises(dataclasses.FrozenInstanceError):
        a.mu_star = 0.5


def test_analyze_a_design_object(fig5):
    a = synth.analyze(fig5, contacts=[(0.02, 0.01, 0.5)])
    assert a.kappa is not None and a.kappa.box.n == 61  # box (15) by default
    f1, f2 = forces_by_jacobian(fig5, 0.02, 0.01, 0.5)
    assert a.contacts[0].f1 == pytest.approx(f1, rel=1e-12)
    assert 0 <= a.mu_star <= 1 and sum(a.mu_star_parts.values()) == pytest.approx(1.0)


@pytest.mark.parametrize("call, field", [
    (lambda d: synth.analyze(d, contacts=[(-0.01, 0.02, 0.5)]), "contacts[0]"),
    (lambda d: synth.analyze(d, resolution=3), "resolution"),
    (lambda d: synth.analyze("no/such/file.toml"), None),
    (lambda d: synth.design(d), "requirements"),
    (lambda d: synth.analyze(ROOT / "problems/design_tendon_iop.toml"), "FILE"),  # the CLI's message
    (lambda d: synth.export(d, "finger.obj"), "path"),  # .stl is a format now (a directory of parts)
])
def test_bad_python_input_raises_input_error(fig5, call, field):
    with pytest.raises(synth.InputError) as e:
        call(fig5)
    assert isinstance(e.value, ValueError)
    if field:
        assert e.value.field.startswith(field)


def test_load_tells_the_kinds_apart():
    assert isinstance(synth.load(ROOT / "problems/design_tendon_iop.toml"), synth.Requirements)
    assert isinstance(synth.load(ROOT / "problems/fig5_tendon.toml").design, synth.Design)


def test_export_writes_what_the_cli_writes(tmp_path, capsys):
    path = ROOT / "problems/tendon_objects.toml"
    rc, _, _ = run(capsys, "export", path, "--format", "mjcf", "--out", tmp_path / "cli.xml")
    assert rc == 0
    assert synth.export(path, tmp_path / "api.xml").read_text() == (tmp_path / "cli.xml").read_text()
    run(capsys, "export", path, "--format", "svg", "--out", tmp_path / "cli.svg")
    assert synth.export(path, tmp_path / "api.svg").read_text() == (tmp_path / "cli.svg").read_text()


def test_simulate_from_python():
    pytest.importorskip("mujoco")
    s = synth.simulate(ROOT / "problems/tendon_objects.toml", grasp=True)
    assert s.agrees and s.grasp_outcomes == ("two_contacts", "two_contacts") and s.worst_rel_diff < 1e-4
    assert s.to_dict()["grasps"][0]["f1"] == pytest.approx(s.to_dict()["grasps"][0]["f1_analysis"], rel=1e-3)


def test_import_synth_is_light():
    """`import synth` brings in no solver, plotting or optional engine; the API functions load on first use."""
    code = ("import sys, synth; heavy = ('casadi', 'cvxpy', 'matplotlib', 'mujoco', 'dask', 'ezdxf', 'pymoo', "
            "'scipy'); print(sorted(m for m in heavy if m in sys.modules)); "
            "print(all(callable(getattr(synth, n)) for n in ('load', 'analyze', 'design', 'simulate', 'export')))")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=ROOT)
    first, second = r.stdout.split("\n")[:2]
    assert first == "[]" and second == "True"


def _untimed(x):
    if isinstance(x, dict):
        return {k: _untimed(v) for k, v in x.items() if k not in ("wall_time_s", "timing_s")}
    if isinstance(x, list):
        return [_untimed(v) for v in x]
    return x


def test_pareto_and_robust_equal_the_cli_json(capsys):
    path = ROOT / "problems/pareto_tendon.toml"
    rc, out, _ = run(capsys, "pareto", path, "--objectives", "isotropy_error,length", "--points", "4", "--json")
    front = synth.pareto(path, ("isotropy_error", "length"), points=4)
    assert rc == 0 and front.success and _untimed(json.loads(json.dumps(front.to_dict()))) == _untimed(json.loads(out))
    for d, v in zip(front.designs, front.values):  # each point's design has the length it reports
        assert d.l1 + d.l2 == pytest.approx(v["length"], rel=1e-12)
    table = front._repr_markdown_().splitlines()[4:]  # one row per point, its length in m
    assert [float(r.split("|")[3]) for r in table] == pytest.approx([v["length"] for v in front.values], rel=1e-3)
    path = ROOT / "problems/robust_linkage.toml"
    rc, out, _ = run(capsys, "robust", path, "--samples", "64", "--json")
    res = synth.robust(path, samples=64)
    assert rc == 0 and _untimed(json.loads(json.dumps(res.to_dict()))) == _untimed(json.loads(out))
    assert len(res.values["mu_star"]) == 64
    w = res.quantities["mu_star"].worst_case  # the samples lie inside the reported worst case
    assert w.lo <= res.values["mu_star"].min() and res.values["mu_star"].max() <= w.hi
    assert "assembles_over_the_range" in res._repr_markdown_()
    with pytest.raises(synth.InputError, match="from 16"):
        synth.robust(path, samples=3)
    with pytest.raises(synth.InputError, match="not an objective"):
        synth.pareto(ROOT / "problems/pareto_tendon.toml", "isotropy_error,lenght")


def test_atlas_equals_the_cli(tmp_path, capsys):
    import numpy as np

    path = ROOT / "problems/soft_gripper.toml"
    rc, out, _ = run(capsys, "atlas", path, "--vary", "r2/r1=0.1:0.9:9", "--vary", "l2/l1=0.5:1.5:3", "--out",
                     tmp_path, "--json")
    a = synth.atlas(path, ["r2/r1=0.1:0.9:9", "l2/l1=0.5:1.5:3"])
    cli = json.loads(out)
    assert rc == 0 and {k: v for k, v in cli.items() if k not in ("grid", "csv", "plot", "wall_time_s")} == \
        {k: v for k, v in a.to_dict().items() if k != "wall_time_s"}
    assert np.array_equal(np.load(tmp_path / "atlas.npz")["values"], a.values) and a.values.shape == (3, 9)
    # the soft gripper's row at l2/l1 = 1 against μ* of each design on its own (circle quadrature)
    from synth.analysis.stability import mu_star_circles
    from synth.synthesis.atlas import apply

    d = synth.load(path).design
    for j, ratio in enumerate(a.x):
        one = apply(apply(d, "r2/r1", ratio), "l2/l1", 1.0)
        assert a.values[1, j] == pytest.approx(mu_star_circles(one), abs=1e-12)
    with pytest.raises(synth.InputError, match="at most"):
        synth.atlas(path, ["r2/r1=0.1:0.9:1001", "l2/l1=0.5:1.5:1001"])


def test_requirement_names_are_the_typed_ones():
    """Every requirement a design reports is one of verify.RequirementName (robust.* over a tolerance box)."""
    from typing import get_args

    from synth.synthesis.verify import RequirementName

    names = set()
    for path in REQUIREMENTS + [ROOT / "problems/design_robust_tendon.toml", ROOT / "problems/design_infeasible.toml"]:
        names |= {r.name.removeprefix("robust.") for r in synth.design(path).requirements}
    assert names <= set(get_args(RequirementName)) and {"contact", "forces.min"} <= names


@pytest.mark.parametrize("contacts, field", [
    ([(0.03, 0.01)], "contacts[0]"), ((0.03, 0.01, 0.5), "contacts"), ([{"k1": 0.03}], "contacts[0]"),
    ([(0.03, 0.01, 100.0)], "contacts[0].theta2"), ([(float("nan"), 0.01, 0.5)], "contacts[0].k1"),
])
def test_malformed_contacts_are_input_errors(fig5, contacts, field):
    with pytest.raises(synth.InputError) as e:
        synth.analyze(fig5, contacts=contacts)
    assert e.value.field == field


def test_loads_reads_text_as_load_reads_files():
    for name in ("fig5_tendon.toml", "design_tendon_iop.toml"):
        path = ROOT / "problems" / name
        a, b = synth.load(path), synth.loads(path.read_text())
        assert type(a) is type(b)
        if isinstance(a, synth.Requirements):
            assert a.bounds()[0].tolist() == b.bounds()[0].tolist()
        else:
            assert a.design == b.design and a.contacts == b.contacts
    with pytest.raises(synth.InputError, match="proximal_lenght.*did you mean 'proximal_length'"):
        synth.loads((ROOT / "problems/fig5_tendon.toml").read_text().replace("proximal_length", "proximal_lenght"))
    with pytest.raises(synth.InputError, match="not valid TOML"):
        synth.loads("[finger\n")


def test_loads_names_no_server_file():
    """Text has no directory: a catalogue given as a path is refused; the shipped ones are fine."""
    text = (ROOT / "problems/design_catalogue_tendon.toml").read_text()
    assert isinstance(synth.loads(text), synth.Requirements)
    with pytest.raises(synth.InputError, match="not a shipped catalogue.*cannot name a file"):
        synth.loads(text.replace('"gt2_pulleys"', '"/etc/passwd"', 1))


def test_warnings_name_what_a_designer_should_not_miss():
    """Fig. 5's finger (no joint limits): the tip test passes, yet μ* counts closing-ejection; opening-ejection
    with no lower limit; contact 0 (k1 30, k2 20 mm, 45°) has f1 < 0. The soft gripper's contact sits on the
    equilibrium curve (f1 = 0)."""
    a = synth.analyze(ROOT / "problems/fig5_tendon.toml")
    assert a.closing_ejection_free and a.mu_star_closing_ejection > 0 and a.contacts[0].f1 < 0
    text = "\n".join(a.warnings)
    assert "fingertip test" in text and "opening-ejection" in text and "contact 0: f1 < 0" in text
    assert a.to_dict()["warnings"] == list(a.warnings)
    soft = synth.analyze(ROOT / "problems/soft_gripper.toml")
    assert abs(soft.contacts[0].f1) < 1e-9 and any("f1 = 0 within round-off" in w for w in soft.warnings)
    limited = synth.Design(synth.Finger(0.06, 0.02, 0.0, math.pi / 2), synth.Tendon(0.01, 0.005), synth.Spring(0, 0), 0.5)
    w = synth.analyze(limited).warnings  # α = 0.5: e(0) = α l1/(1 − α) = 60 mm > l2 = 20 mm
    assert any("not free of closing-ejection" in x and "60 mm" in x for x in w)
    assert not any("opening-ejection" in x for x in w)  # theta2_min = 0 prevents it


def test_to_toml_reads_back_the_same_finger():
    for name in ("fig5_tendon.toml", "tendon_objects.toml", "linkage_spring.toml", "robust_linkage.toml"):
        a = synth.load(ROOT / "problems" / name)
        b = synth.loads(synth.to_toml(a))
        assert b.design == a.design and b.contacts == a.contacts and b.objects == a.objects and b.palm == a.palm
        assert b.tolerances == a.tolerances and b.box == a.box


def test_with_parameters_changes_the_design_and_checks_it_as_a_file():
    f = synth.load(ROOT / "problems/tendon_objects.toml")
    g = synth.with_parameters(f, {"distal_pulley_radius": 0.005}, theta2_limits=None)
    assert g.design.transmission.r2 == 0.005 and not g.design.finger.limited and len(g.objects) == 2
    c = g.contacts[0]  # the first cylinder's wrap, recomputed on the changed finger
    f1, f2 = forces_by_jacobian(g.design, c.k1, c.k2, c.theta2)
    a = synth.analyze(g).contacts[0]
    assert (a.f1, a.f2) == pytest.approx((f1, f2), rel=1e-9)
    with pytest.raises(synth.InputError, match="did you mean 'distal_pulley_radius'"):
        synth.with_parameters(f, {"distal_pulley_radus": 0.004})
    with pytest.raises(synth.InputError, match="must be > 0"):
        synth.with_parameters(f, {"proximal_length": -0.05})
    with pytest.raises(synth.InputError, match="objects\\[0\\].*cannot be wrapped"):
        synth.with_parameters(f, {"proximal_length": 0.001})


def test_forces_vs_theta2_and_the_sketch_follow_eq2_and_the_geometry():
    f = synth.load(ROOT / "problems/fig5_tendon.toml")
    th, f1, f2 = synth.forces_vs_theta2(f, 1)
    c = f.contacts[1]
    for i in (0, 100, 250):
        assert (f1[i], f2[i]) == pytest.approx(forces_by_jacobian(f.design, c.k1, c.k2, th[i]), rel=1e-9)
    sk = synth.sketch(f, 1)
    l1, l2 = 1e3 * f.design.l1, 1e3 * f.design.l2
    assert math.dist(sk.O, sk.O1) == pytest.approx(l1) and math.dist(sk.O1, sk.tip) == pytest.approx(l2)
    assert math.degrees(math.atan2(sk.tip[1] - sk.O1[1], sk.tip[0] - sk.O1[0])) == pytest.approx(90)
    a, b = sk.forces  # arrows to one scale: their lengths in the ratio of the forces
    ff1, ff2 = forces_by_jacobian(f.design, c.k1, c.k2, c.theta2)
    assert math.dist(a.start, a.end) / math.dist(b.start, b.end) == pytest.approx(abs(ff1 / ff2), rel=1e-9)
    assert math.dist(a.start, sk.O) == pytest.approx(1e3 * c.k1)
    svg = sk.svg()
    for part in ('id="proximal_phalanx"', 'id="tendon"', 'id="pulley_distal"', 'id="force_f2"',
                 'data-testid="finger-drawing"'):
        assert part in svg
    with pytest.raises(synth.InputError, match="not the index"):
        synth.sketch(f, 2)
