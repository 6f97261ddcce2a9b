"""The studio's HTTP API: the CLI's JSON, the files the CLI writes, and a 4xx with the CLI's message for
bad input, never a 5xx. Through Starlette's test client (in-process HTTP)."""
import json
import math

import pytest

pytest.importorskip("starlette")
pytest.importorskip("httpx2")
from starlette.testclient import TestClient  # noqa: E402

import synth  # noqa: E402
from synth.app.serve.app import Limits, create_app
from tests.test_api import _timeless  # noqa: E402
from tests.test_cli import ANALYSIS, ROOT, run  # noqa: E402

FIG5 = (ROOT / "problems/fig5_tendon.toml").read_text()
REQ = (ROOT / "problems/design_tendon_iop.toml").read_text()


@pytest.fixture(scope="module")
def client():
    with TestClient(create_app(), raise_server_exceptions=False) as c:
        yield c


@pytest.mark.parametrize("path", ANALYSIS, ids=lambda p: p.name)
def test_analyze_is_the_cli_json(path, client, capsys):
    rc, out, _ = run(capsys, "analyze", path, "--json")
    r = client.post("/api/analyze", json={"toml": path.read_text()})
    assert rc == 0 and r.status_code == 200 and r.json() == json.loads(out)


def test_design_is_the_cli_json_and_infeasible_is_an_answer(client, capsys):
    rc, out, _ = run(capsys, "design", ROOT / "problems/design_tendon_iop.toml", "--json")
    r = client.post("/api/design", json={"toml": REQ})
    assert rc == 0 and r.status_code == 200 and _timeless(r.json()) == _timeless(json.loads(out))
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
    with TestClient(create_app(limits=Limits(analyze_s=0.0, design_s=0.0))) as c:
        r = c.post("/api/analyze", json={"toml": FIG5})
        assert r.status_code == 503 and "limit" in r.json()["error"]
        r = c.post("/api/design", json={"toml": REQ})
        assert r.status_code == 503 and "longer than the server's limit" in r.json()["error"]


def test_a_full_queue_is_a_503():
    with TestClient(create_app(limits=Limits(queued=0))) as c:
        r = c.post("/api/jobs", json={"toml": REQ})
        assert r.status_code == 503 and "already queued" in r.json()["error"]


def test_start_on_a_requirements_file(tmp_path):
    with TestClient(create_app(ROOT / "problems/design_tendon_iop.toml")) as c:
        s = c.get("/api/start").json()
        assert s["kind"] == "requirements" and s["name"] == "design_tendon_iop.toml" and s["toml"] == REQ
