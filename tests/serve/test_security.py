"""Only the studio's own pages may use it, and every bad value gets a 4xx with a one-line JSON error (issue 30):
Host and Origin checks, content types, frame headers, the token beyond loopback, and the JSON API fuzzed by type
for every key. Through Starlette's test client (in-process HTTP)."""
import json
import math

import pytest

pytest.importorskip("starlette")
pytest.importorskip("httpx2")
from starlette.testclient import TestClient  # noqa: E402

from synth.app.serve.app import Limits, create_app  # noqa: E402
from tests.test_cli import ROOT  # noqa: E402

LOCAL = "http://127.0.0.1:8050"
FIG5 = (ROOT / "problems/fig5_tendon.toml").read_text()
REQ = (ROOT / "problems/design_tendon_iop.toml").read_text()
LINKAGE3 = (ROOT / "problems/three_phalanx_linkage.toml").read_text()


@pytest.fixture(scope="module")
def client():
    with TestClient(create_app(), base_url=LOCAL, raise_server_exceptions=False) as c:
        yield c


def _one_line_error(r, status=None):
    assert r.status_code < 500, (r.status_code, r.text)
    if status is not None:
        assert r.status_code == status, r.text
    err = r.json()["error"]
    assert "\n" not in err and "Traceback" not in err and "internal error" not in err, err
    return err


# -- Host: a DNS-rebinding name is refused ------------------------------------------------------------------------
@pytest.mark.parametrize("host", ["evil.example:8050", "evil.example", "127.0.0.1.evil.example:8050",
                                  "localhost.evil.example", "0.0.0.0:8050", "[::2]:8050", ""])
def test_a_foreign_host_can_neither_start_nor_read(host, client):
    for method, path, body in (("GET", "/api/start", None), ("GET", "/", None),
                               ("POST", "/api/analyze", {"toml": FIG5}), ("POST", "/api/jobs", {"toml": REQ})):
        r = client.request(method, path, json=body, headers={"host": host})
        assert r.status_code == 421 and "not this server's address" in r.json()["error"], (method, path)
        assert "toml" not in r.json() and "kind" not in r.json()
        assert r.headers["x-frame-options"] == "DENY"


@pytest.mark.parametrize("host", ["127.0.0.1:8050", "localhost:8050", "LOCALHOST", "[::1]:8050", "127.0.0.1"])
def test_the_loopback_names_are_served(host, client):
    r = client.get("/api/start", headers={"host": host})
    assert r.status_code == 200 and r.json()["kind"] == "finger"


def test_the_host_it_was_started_on_is_served():
    with TestClient(create_app(hosts=("127.0.0.1", "studio.lan")), base_url="http://studio.lan:8050") as c:
        assert c.get("/api/start").status_code == 200
        assert c.get("/api/start", headers={"host": "other.lan:8050"}).status_code == 421


# -- Origin and content type: another site's page starts nothing -------------------------------------------------
CROSS = [{"origin": "http://evil.example"}, {"origin": "null"}, {"origin": "http://127.0.0.1:9999"},
         {"origin": "http://localhost:8050"}, {"sec-fetch-site": "cross-site"}, {"sec-fetch-site": "same-site"}]


@pytest.mark.parametrize("headers", CROSS, ids=lambda h: "-".join(h.values()))
@pytest.mark.parametrize("path,body", [("/api/analyze", {"toml": FIG5}), ("/api/jobs", {"toml": REQ}),
                                       ("/api/design", {"toml": REQ}),
                                       ("/api/export", {"toml": FIG5, "format": "pdf"})])
def test_a_post_from_another_origin_is_refused(path, body, headers, client):
    r = client.post(path, json=body, headers=headers)
    assert r.status_code == 403 and "may not use this studio" in _one_line_error(r)
    assert not client.app.state.studio.jobs.jobs  # no synthesis was started


def test_a_delete_from_another_origin_is_refused(client):
    job = client.post("/api/jobs", json={"toml": REQ}).json()
    r = client.delete(f"/api/jobs/{job['id']}", headers={"origin": "http://evil.example"})
    assert r.status_code == 403
    assert client.get(f"/api/jobs/{job['id']}?wait=30").json()["state"] == "done"  # it ran to its end


@pytest.mark.parametrize("ctype", ["text/plain", "application/x-www-form-urlencoded", "multipart/form-data; b=x",
                                   None, "application/jsonp", "text/json"])
def test_a_post_that_is_not_json_is_refused(ctype, client):
    """The content types a form or a no-cors fetch can send without a preflight: refused before the body is read."""
    headers = {} if ctype is None else {"content-type": ctype}
    for path, body in (("/api/analyze", {"toml": FIG5}), ("/api/jobs", {"toml": REQ})):
        r = client.post(path, content=json.dumps(body), headers=headers)
        assert r.status_code == 415 and "application/json" in _one_line_error(r)


def test_the_studios_own_page_is_served(client):
    """Same origin (what the page's fetch sends): answered; and with no Origin (curl, scripts) too."""
    for headers in ({"origin": LOCAL}, {"origin": LOCAL, "sec-fetch-site": "same-origin"}, {}):
        r = client.post("/api/analyze", json={"toml": FIG5}, headers=headers)
        assert r.status_code == 200 and r.json()["contacts"]


@pytest.mark.parametrize("path", ["/", "/api/start", "/static/studio.js", "/nothing", "/api/analyze"])
def test_no_answer_may_be_framed(path, client):
    r = client.get(path)
    assert r.headers["x-frame-options"] == "DENY"
    assert "frame-ancestors 'none'" in r.headers["content-security-policy"]


# -- the token beyond loopback ---------------------------------------------------------------------------------
def test_a_token_is_needed_for_everything_and_the_printed_url_sets_it():
    with TestClient(create_app(token="s3cret-token"), base_url=LOCAL, follow_redirects=False) as c:
        for method, path in (("GET", "/"), ("GET", "/api/start"), ("GET", "/static/studio.js"),
                             ("POST", "/api/analyze")):
            r = c.request(method, path, json={"toml": FIG5})
            assert r.status_code == 401 and "token" in r.json()["error"], path
        assert c.get("/api/start", headers={"authorization": "Bearer wrong"}).status_code == 401
        assert c.get("/?token=wrong").status_code == 401
        assert c.get("/api/start", headers={"authorization": "Bearer s3cret-token"}).status_code == 200
        r = c.get("/?token=s3cret-token")  # the URL synth serve prints
        assert r.status_code == 303 and r.headers["location"] == "/"
        assert "httponly" in r.headers["set-cookie"].lower() and "samesite=strict" in r.headers["set-cookie"].lower()
        assert c.get("/").status_code == 200 and c.post("/api/analyze", json={"toml": FIG5}).status_code == 200


# -- bad values: 4xx with one line --------------------------------------------------------------------------------
@pytest.mark.parametrize("fmt", [[], {}, None, 5, True, "PDF", "", "pdf\x00"], ids=repr)
def test_an_export_format_that_is_not_one(fmt, client):
    err = _one_line_error(client.post("/api/export", json={"toml": FIG5, "format": fmt}), 400)
    assert err.startswith("format") and "toml, mjcf, svg, dxf, pdf" in err


@pytest.mark.parametrize("fmt", ["svg", "pdf"])
@pytest.mark.parametrize("name", ["a\x00b", "\x1b[31m", "a\ud800b", "\udfff"], ids=repr)
def test_an_export_name_no_title_can_show(fmt, name, client):
    body = json.dumps({"toml": FIG5, "format": fmt, "name": name})  # \ud800 as JSON escapes it
    r = client.post("/api/export", content=body, headers={"content-type": "application/json"})
    assert _one_line_error(r, 400).startswith("name")


def test_a_report_named_like_mathtext_is_drawn(client):
    r = client.post("/api/export", json={"toml": FIG5, "format": "pdf", "name": "$\\frac{$"})
    assert r.status_code == 200 and r.content.startswith(b"%PDF")
    r = client.post("/api/export", json={"toml": FIG5, "format": "svg", "name": "<&>$\\frac{$"})
    import xml.etree.ElementTree as ET

    assert r.status_code == 200 and "<&>$\\frac{$" in "".join(ET.fromstring(r.content).itertext())


@pytest.mark.parametrize("wait", ["nan", "NaN", "inf", "-inf", "1e999", "x", "", "1" * 400])
def test_a_wait_that_is_not_a_finite_number(wait, client):
    job = client.post("/api/jobs", json={"toml": REQ}).json()
    assert _one_line_error(client.get(f"/api/jobs/{job['id']}?wait={wait}"), 400).startswith("wait")
    client.get(f"/api/jobs/{job['id']}?wait=30")


@pytest.mark.parametrize("body", [b'{"toml": 1' + b"1" * 5000 + b"}", b'{"toml": NaN}', b'{"toml": Infinity}',
                                  b'{"toml": -Infinity}', b'{"toml": 1e999}', b'{"toml": "' + b"[" * 100 + b'"}',
                                  b'{"toml": "x = ' + b"1" * 4400 + b'"}', b"\xff\xfe{}", b'"\\ud800"'])
def test_bodies_that_no_json_parser_should_accept(body, client):
    r = client.post("/api/analyze", content=body, headers={"content-type": "application/json"})
    _one_line_error(r, 400)


def test_the_toml_integer_of_more_than_4300_digits(client):
    r = client.post("/api/analyze", json={"toml": FIG5.replace("points = 61", "points = " + "1" * 4400)})
    assert "more than 4300 digits" in _one_line_error(r, 400)


# -- the caps: counted before any work ----------------------------------------------------------------------------
ONE = '\n[[contacts]]\nk1 = "30 mm"\nk2 = "20 mm"\ntheta2 = "45 deg"\n'


def test_contacts_over_the_studios_cap(client):
    n = Limits().contacts + 1 - 2  # fig5 has 2
    err = _one_line_error(client.post("/api/export", json={"toml": FIG5 + ONE * n, "format": "pdf"}), 400)
    assert err.startswith("contacts") and f"({Limits().contacts})" in err


def test_contacts_box_and_resolution_are_counted_together(client):
    """Each within its own cap, over the studio's work together: 48 contacts (0.75), a 121-point box (1.0), a
    resolution of 200 (0.25) = 2.0 > 1.5."""
    text = FIG5.replace("points = 61", "points = 121") + ONE * 46 + "\n[mu_star]\nresolution = 200\n"
    err = _one_line_error(client.post("/api/analyze", json={"toml": text}), 400)
    assert "work 2.00" in err and "1.5" in err
    ok = FIG5.replace("points = 61", "points = 121")  # 2/64 + 1 + (100/400)^2 = 1.09
    assert client.post("/api/analyze", json={"toml": ok}).status_code == 200


# -- the JSON API fuzzed by type, for every key -------------------------------------------------------------------
TYPES = [None, True, False, 0, -1, 7, 10 ** 25, 1.5, -0.0, 1e308, "", "x", "\x00", "\u202e", "1e999", [], [1],
         [0, 1.5], [None, None], [[1]], {}, {"a": 1}, {"distal_pulley_radius": 1e308}, {"": None}]
ENDPOINTS = {"/api/analyze": {"toml": FIG5}, "/api/requirements": {"toml": REQ},
             "/api/view": {"toml": FIG5, "set": {}, "theta2_limits": None, "contact": 0},
             "/api/export": {"toml": FIG5, "format": "svg", "name": "x"}}
CASES = [(path, key) for path, body in ENDPOINTS.items() for key in body] + [("/api/view", "toml3")]


@pytest.mark.parametrize("path,key", CASES, ids=lambda v: str(v))
def test_every_key_of_every_request_by_type(path, key, client):
    """Every JSON type (and some edge values) in each key of each request, the others valid: 2xx or 4xx with a
    one-line error, never a 5xx."""
    base = dict(ENDPOINTS[path])
    if key == "toml3":
        base, key = {"toml": LINKAGE3, "set": {}, "contact": 0}, "set"
    for v in TYPES + ([{"lengths[1]": x} for x in TYPES[:12]] if key == "set" else []):
        r = client.post(path, json=base | {key: v})
        if r.status_code >= 300:
            _one_line_error(r)
        else:
            assert r.status_code == 200


@pytest.mark.parametrize("v", TYPES, ids=repr)
def test_a_synthesis_job_of_every_type_is_refused_at_once(v, client):
    for path in ("/api/jobs", "/api/design"):
        _one_line_error(client.post(path, json={"toml": v}), 400)


def test_the_theta2_limits_of_huge_numbers(client):
    for lim in ([0, 10 ** 400], [-(10 ** 30), 10 ** 30], [0, math.pi * 3]):
        r = client.post("/api/view", content=json.dumps({"toml": FIG5, "theta2_limits": lim}),
                        headers={"content-type": "application/json"})
        _one_line_error(r, 400)
