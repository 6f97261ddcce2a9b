"""The printed parts read back and checked against the design, not against the code that made them: STEP and STL
files parsed here, bore axes from the STEP's cylindrical faces, joints by forward kinematics from the design's
lengths, four-bar lengths from the file, interference by boolean intersection of the solids, MuJoCo's forces on the
mesh model against the statics of eq. (2)."""
import json
import math
import sys

import numpy as np
import pytest

import synth
from synth.model.finger import cylinder_situation
from tests.export.solids import bores, edge_defects, joints, near, read_stl, stl_volume
from tests.test_cli import ROOT, run

bd = pytest.importorskip("build123d")

TENDON3 = ROOT / "problems/three_phalanx_tendon.toml"
CASCADE3 = ROOT / "problems/three_phalanx_linkage.toml"
FOURBAR2 = ROOT / "problems/linkage_spring.toml"
OBJECTS2 = ROOT / "problems/tendon_objects.toml"
FAST = [TENDON3, CASCADE3, FOURBAR2]
STEEL = 7850.0  # kg/m³: the pins, as parts.json states them


class Export:
    """One finger's STL directory, parts.json and STEP assembly (posed at its first contact, else open)."""

    def __init__(self, path, tmp):
        self.path, self.file = path, synth.load(path)
        self.dir = tmp / "stl"
        self.dir.mkdir()
        synth.export(self.file, self.dir, fmt="stl")
        self.js = json.loads((self.dir / "parts.json").read_text())
        self.step = synth.export(self.file, tmp / "finger.step")
        self.theta = np.asarray(self.file.contacts[0].theta, float) if self.file.contacts else np.zeros(
            self.file.design.n)
        shape = bd.import_step(str(self.step))
        self.solids = {c.label: c for c in shape.children}


_CACHE = {}


def export_of(path, tmp_path_factory) -> Export:
    if path not in _CACHE:
        _CACHE[path] = Export(path, tmp_path_factory.mktemp(path.stem))
    return _CACHE[path]


@pytest.fixture(scope="module", params=FAST, ids=lambda p: p.stem)
def ex(request, tmp_path_factory):
    return export_of(request.param, tmp_path_factory)


def g_of(ex) -> float:
    return ex.js["workshop"]["fit_clearance"]


def pin_diameters(ex) -> list[float]:
    d = ex.js["workshop"]["pin_diameter"]
    return list(d) if isinstance(d, list) else [d] * ex.file.design.n


# -- the STEP assembly --------------------------------------------------------------------------------------------
def test_step_reads_back_with_every_part_named(ex):
    """The STEP opens with one solid per printed part and per pin, spacer and spring, each named, and each printed
    part's volume is the one parts.json gives."""
    names = {p["name"] for p in ex.js["parts"]} | {h["name"] for h in ex.js["hardware"]}
    assert set(ex.solids) == names
    for p in ex.js["parts"]:
        assert ex.solids[p["name"]].volume * 1e-9 == pytest.approx(p["volume_m3"], rel=1e-6)


def test_joint_axes_lie_at_the_design_pins(ex):
    """In the assembly posed at the first contact, each phalanx has a bore of its pin + fit clearance at joint i and
    joint i + 1, where forward kinematics of the design's lengths puts them, to 0.01 mm; the base's at the origin."""
    d = ex.file.design
    J = joints(d.finger.lengths, ex.theta)
    pins, g = pin_diameters(ex), g_of(ex)
    names = [p["name"] for p in ex.js["parts"] if p["kind"] == "phalanx"]
    assert len(names) == d.n
    assert near(J[0], bores(ex.solids["base"], (pins[0] + g) / 2 * 1e3))
    for i, name in enumerate(names):
        axes = bores(ex.solids[name], (pins[i] + g) / 2 * 1e3)
        assert near(J[i], axes, 1e-5), (name, J[i], axes)
        if i + 1 < d.n:
            assert near(J[i + 1], bores(ex.solids[name], (pins[i + 1] + g) / 2 * 1e3), 1e-5), name


def test_parts_json_pins_match_the_design_lengths(ex):
    """parts.json: each phalanx's joint pins l_i apart; each four-bar plate's pins a, b or c apart (the file's
    lengths); each pulley's radius the file's r_i; to 0.01 mm."""
    d = ex.file.design
    parts = {p["name"]: p for p in ex.js["parts"]}
    for p in ex.js["parts"]:
        assert {"name", "file", "volume_m3", "mass_kg", "pins"} <= set(p) and p["volume_m3"] > 0
    phal = [p for p in ex.js["parts"] if p["kind"] == "phalanx"]
    for i, p in enumerate(phal[:-1]):
        a, b = [np.array(q["center_m"][:2]) for q in p["pins"] if not q["name"].startswith(("stop", "dowel"))]
        assert np.hypot(*(a - b)) == pytest.approx(d.finger.lengths[i], abs=1e-5)
    if d.transmission.kind == "tendon":
        radii = [q["radius_m"] for q in ex.js["pulleys"]]
        assert radii == pytest.approx(list(d.transmission.radii), abs=1e-12)
        return
    dists = {name: sorted(math.dist(q["center_m"][:2], r["center_m"][:2]) for q in p["pins"] for r in p["pins"]
                          if q["name"] < r["name"] and "dowel" not in (q["name"], r["name"]))
             for name, p in parts.items() if p["kind"] in ("crank", "coupler", "rocker", "output")}
    found = sorted(x for v in dists.values() for x in v)
    want = sorted([s.a for s in d.transmission.stages] + [s.b for s in d.transmission.stages]
                  + [s.c for s in d.transmission.stages])
    # a rocker also holds the distance between the next stage's A and this stage's B: drop the extras
    for w in want:
        k = int(np.argmin([abs(x - w) for x in found]))
        assert abs(found.pop(k) - w) <= 1e-5, (w, dists)


def test_four_bar_plates_meet_at_their_pins_at_psi(ex):
    """A four-bar's plates in the assembly: every bore of a link lies on a bore of another solid (the pins join them),
    and the last output link's bore B is c from the distal joint at ψ from the distal phalanx, measured on the
    solids."""
    d = ex.file.design
    if d.transmission.kind != "linkage":
        pytest.skip("a tendon finger has no plates")
    g, dl = g_of(ex), pin_diameters(ex)[0]
    links = [p for p in ex.js["parts"] if p["kind"] in ("crank", "coupler", "rocker", "output")]
    r = (dl + g) / 2 * 1e3
    all_axes = {name: bores(s, r) for name, s in ex.solids.items() if name in {p["name"] for p in ex.js["parts"]}}
    for p in links:
        for ax in all_axes[p["name"]]:
            assert any(near(ax, v) for k, v in all_axes.items() if k != p["name"]), (p["name"], ax)
    J = joints(d.finger.lengths, ex.theta)
    phi = float(np.sum(ex.theta))
    st = d.transmission.stages[-1]
    out = next(p for p in links if p["kind"] == "output")
    Bs = [ax for ax in all_axes[out["name"]] if abs(np.hypot(*(ax - J[-1])) - st.c) < 1e-5]
    assert Bs, "no bore of the output link at c from the distal joint"
    u = Bs[0] - J[-1]
    angle = abs(math.remainder(math.atan2(u[1], u[0]) - phi, 2 * math.pi))
    assert angle == pytest.approx(st.psi, abs=1e-6)


# -- the STL files ------------------------------------------------------------------------------------------------
def test_every_stl_is_watertight_with_positive_volume(ex):
    """Each STL parsed here: every edge shared by exactly two triangles running opposite ways, positive volume within
    0.5 % of parts.json's (facets), and its mass that volume at the stated density."""
    files = sorted(x.name for x in ex.dir.glob("*.stl"))
    assert files == sorted(p["file"] for p in ex.js["parts"])
    for p in ex.js["parts"]:
        tris = read_stl(ex.dir / p["file"])
        assert edge_defects(tris) == 0, p["file"]
        v = stl_volume(tris) * 1e-9
        assert v > 0 and v == pytest.approx(p["volume_m3"], rel=5e-3), p["file"]
        assert p["mass_kg"] == pytest.approx(p["volume_m3"] * ex.js["workshop"]["density"], rel=1e-12)


def test_bill_of_materials(ex):
    """The BOM: a pin per joint of that joint's diameter, long enough to pass through the finger's width; each spring
    of the file's rate; a tendon finger's tendon shortens by Σ r_i θ_i from open to the pose (its pulleys' arcs)."""
    d = ex.file.design
    hw = {h["name"]: h for h in ex.js["hardware"]}
    for j, dj in enumerate(pin_diameters(ex), 1):
        assert hw[f"pin_j{j}"]["diameter_m"] == pytest.approx(dj) and hw[f"pin_j{j}"]["length_m"] >= ex.js["width_m"]
        h = hw[f"pin_j{j}"]
        assert h["mass_kg"] == pytest.approx(math.pi / 4 * h["diameter_m"] ** 2 * h["length_m"] * STEEL, rel=1e-9)
    rates = {s["joint"]: s["rate_N_m_per_rad"] for s in ex.js["springs"]}
    for j in range(2, d.n + 1):
        k = np.atleast_1d(d.spring.stiffness)[j - 2]
        if k > 0:
            assert rates[j] == pytest.approx(k, rel=2e-2)  # a designed spring's coil count is rounded to 0.01
    if d.transmission.kind == "tendon":
        t = ex.js["tendon"]
        drop = float(np.dot(d.transmission.radii, ex.theta))
        assert t["length_open_m"] - t["length_at_pose_m"] == pytest.approx(drop, abs=1e-12)
        assert "anchored" in t["routing"]


# -- interference -------------------------------------------------------------------------------------------------
def _placed(path, theta):
    from synth.exports import cad

    lay = synth.parts_layout(path)
    return cad.placed(cad.build(lay), theta)


def _volume(shape) -> float:
    """[mm³] of a boolean's result (None when empty)."""
    return sum(s.volume for s in shape.solids()) if shape is not None else 0.0


def _common(solids) -> dict:
    """Volume [mm³] common to each pair, computed here by boolean intersection."""
    names = sorted(solids)
    out = {}
    for i, a in enumerate(names):
        for b in names[i + 1:]:
            c = solids[a] & solids[b]
            v = sum(s.volume for s in c.solids()) if c is not None else 0.0
            if v > 1e-4:
                out[(a, b)] = v
    return out


def _poses(f, per: int):
    """θ (θ1 = 0) on a grid of ``per`` values over each joint's limits (0..90° where it has none) that the four-bars
    close at, and each contact's pose."""
    d = f.design
    axes = []
    for j in range(2, d.n + 1):
        lim = d.finger.joint_limits(j)
        lo, hi = lim if lim is not None else (0.0, math.pi / 2)
        axes.append(np.linspace(lo, hi, per))
    grid = np.array(np.meshgrid(*axes, indexing="ij")).reshape(d.n - 1, -1).T
    th = np.hstack([np.zeros((len(grid), 1)), grid])
    th = np.vstack([th] + [np.asarray(c.theta, float)[None] for c in f.contacts])
    if d.transmission.kind == "linkage":
        th = th[np.all(d.transmission.closure_margin(d.finger, th) > 0, axis=0)]
    return th


@pytest.mark.slow  # 7-14 s: keeps the default run under 5 minutes
@pytest.mark.parametrize("path", FAST, ids=lambda p: p.stem)
def test_no_two_parts_intersect_at_the_ends_of_the_range(path):
    """Every pair of solids (parts, pins, spacers, springs) shares no volume at the ends of each joint's range and
    at each contact."""
    f = synth.load(path)
    from synth.exports import cad

    b = cad.build(synth.parts_layout(f))
    for th in _poses(f, 2):
        assert _common(cad.placed(b, th)) == {}, np.degrees(th)


@pytest.mark.slow
@pytest.mark.parametrize("path", FAST + [OBJECTS2], ids=lambda p: p.stem)
def test_no_two_parts_intersect_over_the_range(path):
    """As above on a grid of 5 angles per joint."""
    f = synth.load(path)
    from synth.exports import cad

    b = cad.build(synth.parts_layout(f))
    for th in _poses(f, 5):
        assert _common(cad.placed(b, th)) == {}, np.degrees(th)


def test_the_stops_are_the_joint_limits():
    """The three-phalanx tendon finger's joints 2 and 3 stop at 0 and 90 deg: its steel stop pins share no volume with
    the proximal phalanx inside the limits and run into it 1 deg beyond either."""
    from synth.exports import cad

    f = synth.load(TENDON3)
    b = cad.build(synth.parts_layout(f))
    for j in (2, 3):
        lo, hi = f.design.finger.joint_limits(j)
        for angle, inside in ((lo + 0.01, True), (hi - 0.01, True), (lo - math.radians(1), False),
                              (hi + math.radians(1), False)):
            th = np.array([0.0, 0.5, 0.5])
            th[j - 1] = angle
            pl = cad.placed(b, th)
            hit = sum(_volume(pl[f"stop_pin_j{j}{k}"] & pl[f"phalanx{j - 1}"]) for k in "ab")
            assert (hit < 1e-4) == inside, (j, math.degrees(angle), hit)


def test_parts_clear_the_cylinders_and_the_palm():
    """A tendon finger with cylinders and a palm: at each cylinder's wrap no solid shares volume with that cylinder
    (a solid cylinder made here), the base with its palm plate included among the parts."""
    from synth.exports import cad

    f = synth.load(OBJECTS2)
    b = cad.build(synth.parts_layout(f))
    assert "palm" in b.layout.part("base").what
    for o in f.objects:
        th = cylinder_situation(f.design.finger, o.x, o.y, o.diameter / 2)[1]
        pl = cad.placed(b, th)
        assert _common(pl) == {}
        cyl = bd.Pos(o.x * 1e3, o.y * 1e3, -100) * bd.Cylinder(o.diameter / 2 * 1e3, 200,
                                                               align=(bd.Align.CENTER, bd.Align.CENTER, bd.Align.MIN))
        for name, s in pl.items():
            c = s & cyl
            assert (sum(x.volume for x in c.solids()) if c is not None else 0.0) < 1e-4, name


# -- MuJoCo on the mesh model -------------------------------------------------------------------------------------
def test_mesh_model_carries_the_solids_and_agrees_with_the_statics(ex):
    """The MJCF with --meshes: a mesh geom per printed part, each body's mass the STL volumes × density plus its pins
    (computed here); MuJoCo's contact forces on it are eq. (2)'s within 1e-4."""
    mujoco = pytest.importorskip("mujoco")
    xml = synth.export(ex.file, ex.dir / "finger.xml", meshes=ex.dir)
    m = mujoco.MjModel.from_xml_path(str(xml))
    meshes = [m.geom(i).name for i in range(m.ngeom) if m.geom_type[i] == mujoco.mjtGeom.mjGEOM_MESH]
    assert sorted(meshes) == sorted(f"mesh_{p['name']}" for p in ex.js["parts"])
    host = {p["name"]: p["body"] for p in ex.js["parts"]}
    want = {}
    for p in ex.js["parts"]:
        want[p["body"]] = want.get(p["body"], 0.0) + stl_volume(read_stl(ex.dir / p["file"])) * 1e-9 * \
            ex.js["workshop"]["density"]
    for h in ex.js["hardware"]:
        vol = math.pi / 4 * (h["diameter_m"] ** 2 - h.get("inner_diameter_m", 0.0) ** 2) * h["length_m"]
        want[host[h["host"]]] = want.get(host[h["host"]], 0.0) + vol * STEEL
    for body, mass in want.items():
        if body != "world":
            assert m.body(body).mass[0] == pytest.approx(mass, rel=5e-3), body
    sim = synth.simulate(ex.file, meshes=ex.dir)
    d = ex.file.design
    for c, row in zip(ex.file.contacts, sim.contacts):
        f_model = np.asarray(d.contact_forces(c.k, c.theta), float)
        f_mj = np.asarray(row.forces_sim, float)
        assert np.max(np.abs(f_mj - f_model) / np.abs(f_model)) < 1e-4


def test_meshes_of_another_design_are_refused(tmp_path_factory, capsys):
    """--meshes DIR made for the three-phalanx tendon finger, given with the cascade (also three phalanges): exit 2,
    naming the parts.json, for the model and for simulate."""
    other = export_of(TENDON3, tmp_path_factory)
    for args in (("export", CASCADE3, "--format", "mjcf", "--meshes", other.dir, "--out", other.dir / "x.xml"),
                 ("simulate", CASCADE3, "--meshes", other.dir)):
        rc, _, err = run(capsys, *args)
        assert rc == 2 and "was made for another design" in err, err


def test_simulate_grasp_on_the_mesh_model(tmp_path, capsys):
    """`synth simulate --grasp --meshes DIR` closes the tendon finger on each of its cylinders and rests where the
    closed-form wrap says, with eq. (2)'s forces."""
    pytest.importorskip("mujoco")
    out = tmp_path / "stl"
    rc, _, err = run(capsys, "export", OBJECTS2, "--format", "stl", "--out", out)
    assert rc == 0, err
    rc, text, err = run(capsys, "simulate", OBJECTS2, "--grasp", "--meshes", out, "--json")
    assert rc == 0, err
    f = synth.load(OBJECTS2)
    assert [g["outcome"] for g in json.loads(text)["grasps"]] == ["two_contacts"] * len(f.objects)
    sim = synth.simulate(f, grasp=True, meshes=out)
    for gr, o in zip(sim.grasps, f.objects):
        k, th = cylinder_situation(f.design.finger, o.x, o.y, o.diameter / 2)
        want = np.asarray(f.design.contact_forces(k, th), float)
        got = np.asarray(gr.forces_sim, float)
        assert np.max(np.abs(got - want) / np.abs(want)) < 1e-4, gr


# -- the command ---------------------------------------------------------------------------------------------------
def test_export_says_what_it_does_and_poses_the_step(tmp_path, capsys):
    """`synth export --format step` prints what it is building on stderr and the time taken; --pose open puts
    every phalanx on the x axis (the last phalanx's distal bore... the base at x = 0): the distal phalanx's joint bore
    at l1 + l2."""
    out = tmp_path / "open.step"
    rc, _, err = run(capsys, "export", FOURBAR2, "--format", "step", "--out", out, "--pose", "open")
    assert rc == 0, err
    assert "loading build123d" in err and "building proximal" in err and f"wrote {out}" in err and " s" in err
    f = synth.load(FOURBAR2)
    solids = {c.label: c for c in bd.import_step(str(out)).children}
    r = (f.workshop.pins(2)[1] + f.workshop.fit_clearance) / 2 * 1e3
    assert near((f.design.finger.lengths[0], 0.0), bores(solids["distal"], r))


def test_small_pins_in_thick_plates_make_one_solid_per_part(tmp_path, capsys):
    """0.5 mm pins in 5 mm plates: shallow phalanges, the base still deep enough for its mounting holes; every part
    one watertight STL."""
    text = FOURBAR2.read_text() + '\n[build]\npin_diameter = "0.5 mm"\nwall = "0.5 mm"\nthickness = "5 mm"\n'
    (tmp_path / "f.toml").write_text(text)
    rc, _, err = run(capsys, "export", tmp_path / "f.toml", "--format", "stl", "--out", tmp_path / "out")
    assert rc == 0, err
    for p in json.loads((tmp_path / "out/parts.json").read_text())["parts"]:
        tris = read_stl(tmp_path / "out" / p["file"])
        assert edge_defects(tris) == 0 and stl_volume(tris) > 0, p["name"]


def test_analyze_and_import_do_not_load_build123d():
    """build123d (seconds of OpenCascade) is loaded by the STEP and STL exports alone."""
    import subprocess

    code = ("import sys; from synth.app.cli import main; rc = main(['analyze', %r]); "
            "sys.exit(10 + rc if 'build123d' in sys.modules or 'OCP' in sys.modules else rc)") % str(FOURBAR2)
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT)
    assert p.returncode == 0, p.stderr[-500:]


# -- the README's design (synth design problems/design_multi_object.toml): every Done-when claim ------------------
@pytest.fixture(scope="module")
def readme(tmp_path_factory):
    out = tmp_path_factory.mktemp("readme")
    res = synth.design(ROOT / "problems/design_multi_object.toml")
    assert res.success
    (out / "design.toml").write_text(res.toml())
    return Export(out / "design.toml", out)


@pytest.mark.slow
def test_the_readme_design_as_parts(readme):
    """The README's four-bar design with its palm and three cylinders: the STEP reads back named, every STL is
    watertight, the pins are the design's, no two solids meet over the range, none meets a cylinder at its wrap,
    and MuJoCo on the mesh model agrees with the statics at each wrap within 1e-4."""
    ex = readme
    test_step_reads_back_with_every_part_named(ex)
    test_joint_axes_lie_at_the_design_pins(ex)
    test_parts_json_pins_match_the_design_lengths(ex)
    test_four_bar_plates_meet_at_their_pins_at_psi(ex)
    test_every_stl_is_watertight_with_positive_volume(ex)
    test_bill_of_materials(ex)
    test_mesh_model_carries_the_solids_and_agrees_with_the_statics(ex)
    from synth.exports import cad

    f = ex.file
    b = cad.build(synth.parts_layout(f))
    assert "palm" in b.layout.part("base").what
    for th in _poses(f, 6):
        assert _common(cad.placed(b, th)) == {}, np.degrees(th)
    for o in f.objects:
        th = cylinder_situation(f.design.finger, o.x, o.y, o.diameter / 2)[1]
        pl = cad.placed(b, th)
        assert _common(pl) == {}
        cyl = bd.Pos(o.x * 1e3, o.y * 1e3, -100) * bd.Cylinder(o.diameter / 2 * 1e3, 200,
                                                               align=(bd.Align.CENTER, bd.Align.CENTER, bd.Align.MIN))
        for name, s in pl.items():
            assert _volume(s & cyl) < 1e-4, (o.diameter, name)
    sim = synth.simulate(f, grasp=True, meshes=ex.dir)
    for gr, o in zip(sim.grasps, f.objects):
        k, th = cylinder_situation(f.design.finger, o.x, o.y, o.diameter / 2)
        want = np.asarray(f.design.contact_forces(k, th), float)
        assert np.max(np.abs(np.asarray(gr.forces_sim) - want) / np.abs(want)) < 1e-4, gr
