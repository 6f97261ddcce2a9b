"""The studio's HTTP API: the CLI's JSON, the files the CLI writes, and a 4xx with the CLI's message for
bad input, never a 5xx. Through Starlette's test client (in-process HTTP)."""
import json
import math

import numpy as np
import pytest

pytest.importorskip("starlette")
pytest.importorskip("httpx2")
from starlette.testclient import TestClient  # noqa: E402

import synth  # noqa: E402
from synth.app.serve.app import Limits, create_app
from tests.oracle import eq2  # noqa: E402
from tests.test_api import _timeless  # noqa: E402
from tests.test_cli import ANALYSIS, ROOT, run  # noqa: E402

FIG5 = (ROOT / "problems/fig5_tendon.toml").read_text()
LOCAL = "http://127.0.0.1:8050"  # the Host the studio answers (loopback only)
REQ = (ROOT / "problems/design_tendon_iop.toml").read_text()


@pytest.fixture(scope="module")
def client():
    with TestClient(create_app(), base_url=LOCAL, raise_server_exceptions=False) as c:
        yield c


@pytest.mark.parametrize("path", ANALYSIS, ids=lambda p: p.name)
def test_analyze_is_the_cli_json(path, client, capsys):
    rc, out, _ = run(capsys, "analyze", path, "--json")
    r = client.post("/api/analyze", json={"toml": path.read_text()})
    assert rc == 0 and r.status_code == 200 and r.json() == json.loads(out)


def test_design_is_the_cli_json_and_infeasible_is_an_answer(client, capsys):
    """The server's design of the paper's tendon IOP is eq. (6)'s: r2/r1 = k2/(k1 + k2 + l1 cos θ2) with no spring
    (solved by hand from eq. (2) with f1 = f2), and eq. (2) by hand gives f1 = f2 on it; the CLI prints the same."""
    rc, out, _ = run(capsys, "design", ROOT / "problems/design_tendon_iop.toml", "--json")
    r = client.post("/api/design", json={"toml": REQ})
    assert rc == 0 and r.status_code == 200 and _timeless(r.json()) == _timeless(json.loads(out))
    js = r.json()
    d = js["design"]
    k1, k2, th, l1 = 0.030, 0.020, math.radians(45), 0.060
    assert js["success"] and d["proximal_length"] == pytest.approx(l1)
    assert d["distal_pulley_radius"] / d["proximal_pulley_radius"] == pytest.approx(k2 / (k1 + k2 + l1 * math.cos(th)),
                                                                                    rel=1e-6)
    f1, f2 = eq2(d, k1, k2, th)
    assert f1 == pytest.approx(f2, rel=1e-6) and 0.020 <= d["distal_length"] <= 0.080
    r = client.post("/api/design", json={"toml": (ROOT / "problems/design_infeasible.toml").read_text()})
    assert r.status_code == 200 and r.json()["success"] is False and "forces.min" in r.json()["message"]


def test_exports_are_the_cli_files(client, tmp_path, capsys):
    f = ROOT / "problems/tendon_objects.toml"
    for fmt, ext in (("mjcf", "xml"), ("svg", "svg"), ("dxf", "dxf")):
        rc, _, err = run(capsys, "export", f, "--format", fmt, "--out", tmp_path / f"cli.{ext}")
        r = client.post("/api/export", json={"toml": f.read_text(), "format": fmt, "name": f.name})  # the title block
        assert rc == 0 and r.status_code == 200, err
        assert r.headers["content-disposition"].startswith("attachment")
        if fmt == "dxf":  # the same entities; the header's creation time and GUIDs differ
            (tmp_path / "web.dxf").write_bytes(r.content)
            assert _entities(tmp_path / "web.dxf") == _entities(tmp_path / "cli.dxf")
        else:
            assert r.content == (tmp_path / f"cli.{ext}").read_bytes(), fmt
    r = client.post("/api/export", json={"toml": f.read_text(), "format": "pdf"})
    assert r.status_code == 200 and r.content.startswith(b"%PDF")
    r = client.post("/api/export", json={"toml": f.read_text(), "format": "toml"})
    back = synth.loads(r.text)
    orig = synth.load(f)
    assert back.design == orig.design and back.contacts == orig.contacts and back.objects == orig.objects


def _entities(path):
    import ezdxf

    skip = {"handle", "owner"}
    return sorted((e.dxftype(), str(sorted((k, str(v)) for k, v in e.dxfattribs().items() if k not in skip)))
                  for e in ezdxf.readfile(path).modelspace())


def test_view_changes_a_parameter_and_analyzes_the_changed_file(client):
    r = client.post("/api/view", json={"toml": FIG5, "set": {"distal_pulley_radius": 0.0045}, "contact": 1})
    assert r.status_code == 200
    v = r.json()
    changed = synth.loads(v["toml"])
    assert changed.design.transmission.r2 == pytest.approx(0.0045, rel=1e-12)  # through "4.5 mm" in the file
    assert v["analysis"] == json.loads(json.dumps(synth.analyze(changed).to_dict()))
    th, f1, f2 = synth.forces_vs_theta2(changed, 1)
    assert v["curves"]["f1"] == pytest.approx(f1.tolist()) and v["curves"]["theta2_deg"] == pytest.approx(
        [math.degrees(t) for t in th])
    assert v["sketch"] == synth.sketch(changed, 1).svg()
    p = v["plane"]
    assert len(p["fate"]) == p["rows"] * p["cols"] and set(p["fate"]) <= set("01234")
    r2 = {s["name"]: s for s in v["parameters"]}["distal_pulley_radius"]
    assert r2["value"] == pytest.approx(4.5) and r2["unit"] == "mm" and r2["min"] < 4.5 < r2["max"]
    lim = client.post("/api/view", json={"toml": FIG5, "theta2_limits": [0, math.pi / 2]}).json()
    assert lim["theta2_limits"] == pytest.approx([0, 90]) and lim["analysis"]["mu_star"] == 1.0  # the paper: "a perfect 1"


def test_requirements_form_of_a_file_and_of_a_finger(client):
    f = client.post("/api/requirements", json={"toml": REQ}).json()
    req = synth.loads(REQ)
    free = {p["name"]: p for p in f["parameters"] if p["mode"] == "free"}
    assert set(free) == set(req.free_names())
    assert len(f["targets"]) == len(req.targets) and f["objective"] == req.objective
    g = client.post("/api/requirements", json={"toml": (ROOT / "problems/tendon_objects.toml").read_text()}).json()
    assert [t["type"] for t in g["targets"]] == ["cylinder", "cylinder"] and g["palm"] == 0
    rows = {p["name"]: p for p in g["parameters"]}
    assert rows["distal_pulley_radius"] == {"name": "distal_pulley_radius", "unit": "mm", "kind": "length",
                                            "mode": "free", "min": 2.0, "max": 8.0}
    assert rows["proximal_length"]["mode"] == "fixed" and rows["proximal_length"]["value"] == 50.0


def test_jobs_report_progress_and_their_result(client):
    job = client.post("/api/jobs", json={"toml": REQ})
    assert job.status_code == 202
    done = client.get(f"/api/jobs/{job.json()['id']}?wait=30").json()
    assert done["state"] == "done" and done["result"]["success"]
    assert synth.loads(done["toml"]).design is not None
    assert client.get("/api/jobs/nope").status_code == 404
    slow = client.post("/api/jobs", json={"toml": (ROOT / "problems/design_multi_object.toml").read_text()}).json()
    stopped = client.delete(f"/api/jobs/{slow['id']}").json()
    assert stopped["state"] == "stopped"
    assert client.get(f"/api/jobs/{slow['id']}?wait=30").json()["state"] == "stopped"  # not "failed" once it ends


BAD = [
    ("not json", b"{toml:", 400, "not JSON"),
    ("array", b"[]", 400, "JSON object"),
    ("no toml", b"{}", 400, "toml: is missing"),
    ("toml a number", b'{"toml": 3}', 400, "toml = 'a number': must be a string"),
    ("a typo in a key", b'{"tom": ""}', 400, "did you mean 'toml'"),
    ("typo", json.dumps({"toml": FIG5.replace("proximal_length", "proximal_lenght")}).encode(), 400,
     "did you mean 'proximal_length'"),
    ("negative", json.dumps({"toml": FIG5.replace('"60 mm"', '"-60 mm"')}).encode(), 400, "finger.proximal_length"),
    ("mm slip", json.dumps({"toml": FIG5.replace('"60 mm"', '"60 m"')}).encode(), 400, "did you mean"),
    ("requirements", json.dumps({"toml": REQ}).encode(), 400, "not a finger file"),
    ("too many points", json.dumps({"toml": FIG5.replace("points = 61", "points = 401")}).encode(), 400,
     "kappa_box.points"),
]


@pytest.mark.parametrize("name,body,status,text", BAD, ids=[b[0] for b in BAD])
def test_bad_input_is_a_4xx_with_the_message(name, body, status, text, client):
    r = client.post("/api/analyze", content=body, headers={"content-type": "application/json"})
    assert r.status_code == status and text in r.json()["error"], r.text


def test_bad_requests_of_every_kind_get_a_4xx(client):
    assert client.post("/api/export", json={"toml": FIG5, "format": "stl"}).status_code == 400
    assert client.post("/api/design", json={"toml": FIG5}).json()["error"].endswith(
        "send a file with [parameters] and [[targets]]")
    assert client.post("/api/view", json={"toml": FIG5, "set": {"distal_pulley_radus": 0.004}}).status_code == 400
    assert client.post("/api/view", json={"toml": FIG5, "contact": 7}).status_code == 400
    assert client.post("/api/view", json={"toml": FIG5, "theta2_limits": "none"}).status_code == 400
    cat = (ROOT / "problems/design_catalogue_tendon.toml").read_text().replace('"gt2_pulleys"', '"../x.csv"', 1)
    assert "cannot name a file" in client.post("/api/jobs", json={"toml": cat}).json()["error"]
    r = client.post("/api/analyze", content=b"x" * (1 << 20 | 1), headers={"content-type": "application/json"})
    assert r.status_code == 413 and "1024 KiB" in r.json()["error"]
    r = client.get("/api/analyze")
    assert r.status_code == 405 and r.headers["allow"] == "POST" and "use POST" in r.json()["error"]
    assert client.get("/nothing").status_code == 404 and "error" in client.get("/nothing").json()


@pytest.mark.parametrize("path", ["/static/../app.py", "/static/%2e%2e/app.py", "/static/..%2fapp.py",
                                  "/static/%2e%2e%2f%2e%2e%2fpyproject.toml", "/static//etc/passwd"])
def test_no_path_outside_the_static_directory(path, client):
    r = client.get(path)
    assert r.status_code == 404 and b"create_app" not in r.content and b"root:" not in r.content


def test_static_files_and_the_page(client):
    page = client.get("/")
    assert page.status_code == 200 and 'src="/static/studio.js"' in page.text
    for name in ("studio.js", "studio.css"):
        assert client.get(f"/static/{name}").status_code == 200
    assert "http" not in client.get("/static/studio.js").text.replace("http://www.w3.org/2000/svg", "")  # offline


def test_work_over_its_time_limit_is_a_503():
    with TestClient(create_app(limits=Limits(analyze_s=0.0, design_s=0.0)), base_url=LOCAL) as c:
        r = c.post("/api/analyze", json={"toml": FIG5})
        assert r.status_code == 503 and "limit" in r.json()["error"]
        r = c.post("/api/design", json={"toml": REQ})
        assert r.status_code == 503 and "longer than the server's limit" in r.json()["error"]


def test_a_full_queue_is_a_503():
    with TestClient(create_app(limits=Limits(queued=0)), base_url=LOCAL) as c:
        r = c.post("/api/jobs", json={"toml": REQ})
        assert r.status_code == 503 and "already queued" in r.json()["error"]


def test_start_on_a_requirements_file(tmp_path):
    with TestClient(create_app(ROOT / "problems/design_tendon_iop.toml"), base_url=LOCAL) as c:
        s = c.get("/api/start").json()
        assert s["kind"] == "requirements" and s["name"] == "design_tendon_iop.toml" and s["toml"] == REQ


# -- n phalanges ------------------------------------------------------------------------------------
LINKAGE3 = ROOT / "problems/three_phalanx_linkage.toml"
TENDON3 = ROOT / "problems/three_phalanx_tendon.toml"
CHAIN_REQUIREMENTS = [ROOT / f"problems/{n}.toml" for n in ("three_phalanx_design", "three_phalanx_linkage_design",
                                                            "three_phalanx_catalogue_design")]


def _cascade(l2: float) -> synth.Design:
    """problems/three_phalanx_linkage.toml built by hand, with phalanx 2 of length l2 [m]."""
    from synth.model.design import Design
    from synth.model.finger import Finger
    from synth.model.transmissions import FourBar, Linkage

    stages = [FourBar(0.031, 0.052, 0.013, math.radians(98), "right"),
              FourBar(0.034, 0.024, 0.007, math.radians(101), "right")]
    return Design(Finger(lengths=[0.050, l2, 0.025]), Linkage(stages=stages), torque=0.3)


CASCADE_CONTACTS = [([0.025, 0.018, 0.012], [0.0, math.radians(34.4), math.radians(28.6)]),
                    ([0.020, 0.020, 0.010], [0.0, math.radians(60), math.radians(45)])]


@pytest.mark.parametrize("path", [LINKAGE3, TENDON3], ids=lambda p: p.name)
def test_view_of_n_phalanges_has_a_slider_per_indexed_parameter(path, client):
    from synth.model.parameters import parameters

    f = synth.load(path)
    v = client.post("/api/view", json={"toml": path.read_text()}).json()
    assert v["phalanges"] == 3 and v["transmission"] == f.design.transmission.kind
    assert [s["name"] for s in v["parameters"]] == [p.name for p in parameters(3, f.design.transmission.kind)]
    s = {s["name"]: s for s in v["parameters"]}
    assert s["lengths[1]"]["value"] == pytest.approx(1e3 * f.design.finger.lengths[1]) and s["lengths[1]"]["unit"] == "mm"
    assert s["actuation_torque"]["value"] == pytest.approx(300) and s["actuation_torque"]["unit"] == "N·mm"
    assert all(x["min"] <= x["value"] <= x["max"] for x in v["parameters"])
    assert v["joint_limits"] == [None if x is None else pytest.approx([math.degrees(a) for a in x])
                                 for x in f.design.finger.limits]
    assert [c["k"] for c in v["contacts"]] == [list(c.k) for c in f.contacts]
    assert len(v["curves"]["forces"]) == 3 and v["curves"]["joint"] == 3
    assert v["analysis"] == json.loads(json.dumps(synth.analyze(f).to_dict()))


def test_a_set_of_an_indexed_length_changes_the_forces_as_the_design_built_by_hand(client):
    text = LINKAGE3.read_text()
    before = client.post("/api/view", json={"toml": text}).json()
    v = client.post("/api/view", json={"toml": text, "set": {"lengths[1]": 0.032}, "contact": 1}).json()
    d = _cascade(0.032)
    for (k, th), c, old in zip(CASCADE_CONTACTS, v["analysis"]["contacts"], before["analysis"]["contacts"]):
        assert c["forces"] == pytest.approx(d.contact_forces(k, th).tolist(), rel=1e-12)
        assert c["forces"] != pytest.approx(old["forces"], rel=1e-3)  # the change took effect
    assert synth.loads(v["toml"]).design.finger.lengths[1] == pytest.approx(0.032, rel=1e-12)
    # the curves: every phalanx force against theta3 with theta2 at contact 1's, as the hand-built design gives them
    k, th = CASCADE_CONTACTS[1]
    t = np.radians(v["curves"]["theta_deg"])
    F = d.contact_forces(np.tile(k, (len(t), 1)), np.column_stack([np.zeros_like(t), np.full_like(t, th[1]), t]))
    assert np.array(v["curves"]["forces"]) == pytest.approx(F.T, rel=1e-9)
    at = [np.interp(th[2], t, f) for f in v["curves"]["forces"]]  # at the contact's own angle: its forces
    assert at == pytest.approx(v["analysis"]["contacts"][1]["forces"], rel=2e-4)
    assert v["sketch"] == synth.sketch(synth.loads(v["toml"]), 1).svg()
    assert 'id="stage_2"' in v["sketch"] and 'id="stage_3"' in v["sketch"] and 'id="force_f3"' in v["sketch"]


def test_the_distal_pairs_plane_or_why_there_is_none(client):
    v = client.post("/api/view", json={"toml": TENDON3.read_text()}).json()
    p = v["plane"]
    assert p["of"] == "distal pair" and p["joint"] == 3 and p["phalanges"] == [2, 3] and p["held"] == "phalanx 1"
    assert len(p["fate"]) == p["rows"] * p["cols"] and set(p["fate"]) <= set("01234")
    assert v["analysis"]["distal_pair"]["mu_star"] == synth.analyze(synth.load(TENDON3)).stability.mu_star
    w = client.post("/api/view", json={"toml": LINKAGE3.read_text()}).json()
    assert w["plane"] is None and w["stability_why_not"] == synth.analyze(synth.load(LINKAGE3)).stability_why_not
    assert w["stability_why_not"] == w["analysis"]["distal_pair"]["not_defined"]


def test_bad_requests_for_n_phalanges_get_a_4xx_with_the_fix(client):
    text = LINKAGE3.read_text()
    r = client.post("/api/view", json={"toml": text, "set": {"stages[0].crank_lenght": 0.03}})
    assert r.status_code == 400 and "did you mean 'stages[0].crank_length'" in r.json()["error"]
    r = client.post("/api/view", json={"toml": text, "theta2_limits": [0, 1.5]})
    assert r.status_code == 400 and "[finger] limits" in r.json()["error"]
    r = client.post("/api/view", json={"toml": text, "set": {"lengths[1]": 0.015}})  # contact k2 = 18 mm is off it
    assert r.status_code == 400 and "phalanx 2" in r.json()["error"]


@pytest.mark.parametrize("path", CHAIN_REQUIREMENTS, ids=lambda p: p.name)
def test_requirements_form_of_an_n_phalanx_file(path, client):
    from synth.model.parameters import lookup
    from synth.synthesis.requirements import Fixed, Free, FromCatalogue

    req = synth.load(path)
    f = client.post("/api/requirements", json={"toml": path.read_text()}).json()
    assert f["phalanges"] == 3 and f["transmission"] == req.transmission and f["objective"] == req.objective
    rows = {p["name"]: p for p in f["parameters"]}
    assert list(rows) == [p.name for p in req.parameters()]
    for name, spec in req.params.items():
        r, k = rows[name], lookup(name, 3, req.transmission).kind
        scale = {"length": 1e3, "angle": 180 / math.pi, "stiffness": 1e3, "torque": 1e3}[k]
        if isinstance(spec, Fixed):
            assert r["mode"] == "fixed" and r["value"] == pytest.approx(spec.value * scale)
        elif isinstance(spec, Free):
            assert r["mode"] == "free" and [r["min"], r["max"]] == pytest.approx([spec.lo * scale, spec.hi * scale])
            assert r["start"] == (None if spec.start is None else pytest.approx(spec.start * scale))
        else:
            assert isinstance(spec, FromCatalogue) and r["mode"] == "catalogue" and r["catalogue"] == spec.name
            assert r["parts"] == len(spec.values) and r["min"] == pytest.approx(spec.values[0] * 1e3)
        assert r["fixed_only"] == (name.startswith(("spring", "joint1")) or name == "actuation_torque")
    assert [t["k"] for t in f["targets"]] == [pytest.approx([1e3 * x for x in t.k]) for t in req.targets]
    assert [t["theta"] for t in f["targets"]] == [pytest.approx([math.degrees(x) for x in t.theta]) for t in req.targets]
    assert f["limits"] == [None if x is None else pytest.approx([math.degrees(a) for a in x]) for x in req.limits]
    assert f["forces"] == {"min": req.force_min, "max": req.force_max}
    assert f["assembly_mode"] == (list(req.modes) if req.transmission == "linkage" else None)


def test_requirements_form_of_an_n_phalanx_finger(client):
    g = client.post("/api/requirements", json={"toml": LINKAGE3.read_text()}).json()
    rows = {p["name"]: p for p in g["parameters"]}
    assert rows["lengths[1]"]["mode"] == "fixed" and rows["lengths[1]"]["value"] == pytest.approx(35)
    assert rows["stages[1].coupler_length"] | {"min": 0, "max": 0} == {
        "name": "stages[1].coupler_length", "unit": "mm", "kind": "length", "group": "four-bar driving joint 3",
        "what": "coupler b", "fixed_only": False, "mode": "free", "min": 0, "max": 0, "start": None}
    assert [rows["stages[1].coupler_length"][x] for x in ("min", "max")] == pytest.approx([12, 48])
    assert rows["stages[0].output_angle"]["mode"] == "fixed" and g["assembly_mode"] == ["right", "right"]
    assert [t["k"] for t in g["targets"]] == [pytest.approx([1e3 * x for x in k]) for k, _ in CASCADE_CONTACTS]
    assert g["objective"] == "best_isotropy" and g["limits"] == [None, None]
    t = client.post("/api/requirements", json={"toml": TENDON3.read_text()}).json()
    rows = {p["name"]: p for p in t["parameters"]}
    assert rows["pulley_radii[0]"]["mode"] == "fixed"  # the forces depend on r_i / r_1 only
    assert [rows["pulley_radii[2]"][x] for x in ("min", "max")] == pytest.approx([0.51, 2.04])
    assert t["limits"] == [pytest.approx([0, 90])] * 2


@pytest.mark.parametrize("path", [LINKAGE3, TENDON3], ids=lambda p: p.name)
def test_analyze_of_n_phalanges_is_the_cli_json(path, client, capsys):
    rc, out, _ = run(capsys, "analyze", path, "--json")
    r = client.post("/api/analyze", json={"toml": path.read_text()})
    assert rc == 0 and r.status_code == 200 and r.json() == json.loads(out)


@pytest.mark.slow  # 5.5 s; the browser test downloads the same zip in the default run
def test_the_3d_parts_download_is_the_cli_export(client, tmp_path, capsys):
    """POST /api/export format "parts": a zip of one STL per printed part with parts.json (the CLI's, file for
    file), the STEP assembly and the MuJoCo model on those meshes, which loads with its mesh geoms."""
    pytest.importorskip("build123d")
    mujoco = pytest.importorskip("mujoco")
    import io
    import zipfile

    f = ROOT / "problems/linkage_spring.toml"
    r = client.post("/api/export", json={"toml": f.read_text(), "format": "parts", "name": f.name})
    assert r.status_code == 200 and r.headers["content-disposition"].endswith('"finger_parts.zip"')
    z = zipfile.ZipFile(io.BytesIO(r.content))
    z.extractall(tmp_path / "web")
    web = tmp_path / "web/finger_parts"
    rc, _, err = run(capsys, "export", f, "--format", "stl", "--out", tmp_path / "cli")
    assert rc == 0, err
    cli = sorted(p.name for p in (tmp_path / "cli").iterdir())
    assert sorted(p.name for p in web.iterdir()) == sorted(cli + ["finger.step", "finger.xml"])
    for name in cli:
        if name.endswith(".stl"):
            assert (web / name).read_bytes() == (tmp_path / "cli" / name).read_bytes(), name
    assert json.loads((web / "parts.json").read_text())["parts"] == \
        json.loads((tmp_path / "cli/parts.json").read_text())["parts"]
    m = mujoco.MjModel.from_xml_path(str(web / "finger.xml"))
    assert sum(m.geom_type == mujoco.mjtGeom.mjGEOM_MESH) == sum(name.endswith(".stl") for name in cli)


def test_analyze_answers_eq2_by_hand_and_the_same_json_content_as_the_cli(client, capsys):
    """The API's forces of the paper's Fig. 5 finger are eq. (2) computed here from the file's own numbers (l1 = 60
    mm, r2/r1 = 3/9, Ta = 0.5 N·m, no spring), not from the CLI that shares the code; and its JSON is the CLI's
    content, compact where the CLI indents (README: the same JSON content)."""
    d = {"transmission": "tendon", "proximal_length": 0.060, "distal_length": 0.040, "proximal_pulley_radius": 0.009,
         "distal_pulley_radius": 0.003, "actuation_torque": 0.5, "spring_stiffness": 0.0, "spring_neutral_angle": 0.0}
    r = client.post("/api/analyze", json={"toml": FIG5})
    js = r.json()
    for c, (k1, k2, th) in zip(js["contacts"], [(0.030, 0.020, math.radians(45)), (0.015, 0.030, math.radians(90))]):
        f1, f2 = eq2(d, k1, k2, th)
        assert c["f1"] == pytest.approx(f1, rel=1e-12, abs=1e-12) and c["f2"] == pytest.approx(f2, rel=1e-12)
    rc, out, _ = run(capsys, "analyze", ROOT / "problems/fig5_tendon.toml", "--json")
    assert json.loads(out) == js and b"\n" not in r.content and "\n  " in out
