"""The studio on a real socket: clients that go away mid-request or mid-synthesis leave it serving."""
import json
import socket
from urllib.request import Request, urlopen

from tests.test_cli import ROOT

FIG5 = (ROOT / "problems/fig5_tendon.toml").read_text()


def _post(url: str, body: dict, timeout: float = 120):
    req = Request(url, json.dumps(body).encode(), {"content-type": "application/json"})
    with urlopen(req, timeout=timeout) as r:
        return r.status, json.loads(r.read())


def _raw(live: str, data: bytes) -> socket.socket:
    host, port = live.removeprefix("http://").split(":")
    s = socket.create_connection((host, int(port)))
    s.sendall(data)
    return s


def test_clients_that_go_away_leave_the_server_serving(live):
    body = json.dumps({"toml": FIG5}).encode()
    head = (f"POST /api/analyze HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\n"
            f"Content-Length: {len(body)}\r\n\r\n").encode()
    _raw(live, head + body[: len(body) // 2]).close()  # half a body, then gone
    _raw(live, b"GET / HTT").close()  # half a request line
    s = _raw(live, head + body)  # a whole request whose answer nobody reads
    s.shutdown(socket.SHUT_RDWR)
    s.close()
    req = (ROOT / "problems/design_tendon_iop.toml").read_text()
    s = _raw(live, (f"POST /api/design HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\nContent-Length: "
                    f"{len(json.dumps({'toml': req}))}\r\n\r\n{json.dumps({'toml': req})}").encode())
    s.close()  # gone while its synthesis runs
    status, a = _post(live + "/api/analyze", {"toml": FIG5})
    import synth

    assert status == 200 and a == json.loads(json.dumps(synth.analyze(ROOT / "problems/fig5_tendon.toml").to_dict()))
    status, d = _post(live + "/api/design", {"toml": req})
    assert status == 200 and d["success"]
