"""Limits that hold, on a real socket (issue 30): work past its limit or for a client that hung up is stopped (its
worker process killed before the slot comes back), slow bodies get a 408, reports drawn 2 and 4 at a time are each
the report drawn alone, and the children of `synth serve` die with it, even by SIGKILL."""
import json
import os
import re
import select
import signal
import socket
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from urllib.error import HTTPError
from urllib.request import Request, urlopen

import pytest

from tests.serve.conftest import _studio
from tests.test_cli import ROOT

pytest.importorskip("uvicorn")
from synth.app.serve.app import Limits, create_app  # noqa: E402

FILE = ROOT / "problems/tendon_objects.toml"
FIG5 = (ROOT / "problems/fig5_tendon.toml").read_text()
ONE = '\n[[contacts]]\nk1 = "30 mm"\nk2 = "20 mm"\ntheta2 = "45 deg"\n'
HEAVY = {"toml": FIG5 + ONE * 60, "format": "pdf"}  # 11 pages: seconds of drawing


def _post(url: str, body: dict, timeout: float = 120):
    req = Request(url, json.dumps(body).encode(), {"content-type": "application/json"})
    try:
        with urlopen(req, timeout=timeout) as r:
            return r.status, r.read()
    except HTTPError as e:
        return e.code, e.read()


def _alive(pid: int) -> bool:
    """The process exists and is not a zombie."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] != "Z"
    except FileNotFoundError:
        return False


def _timeless(pdf: bytes) -> bytes:
    return re.sub(rb"/CreationDate \(D:\d+Z?\)", b"", pdf)


def test_work_past_its_limit_is_stopped_before_the_503():
    """The worker drawing a heavy report is killed at the limit: when the 503 arrives its process is gone, and the
    next request is served by a fresh worker."""
    app = create_app(limits=Limits(analyze_s=1.0, work=100, contacts=500))
    workers = app.state.studio.workers
    with _studio(app=app) as url:
        status, body = _post(url + "/api/export", HEAVY)
        assert status == 503 and b"stopped" in body
        [(pid, seconds)] = workers.kills
        assert not _alive(pid) and seconds < 1.0
        assert not workers.busy  # no worker runs on
        status, body = _post(url + "/api/analyze", {"toml": FIG5})
        assert status == 200 and json.loads(body)["contacts"]


def test_work_for_a_client_that_hung_up_is_stopped():
    app = create_app(limits=Limits(work=100, contacts=500))
    workers = app.state.studio.workers
    with _studio(app=app) as url:
        host, port = url.removeprefix("http://").split(":")
        body = json.dumps(HEAVY).encode()
        s = socket.create_connection((host, int(port)))
        s.sendall(f"POST /api/export HTTP/1.1\r\nHost: {host}\r\nContent-Type: application/json\r\n"
                  f"Content-Length: {len(body)}\r\n\r\n".encode() + body)
        assert workers.started.wait(60), "the export never reached a worker"  # it has started: then hang up
        s.close()
        assert workers.killed.wait(60), "the work went on after the client hung up"
        [(pid, _)] = workers.kills
        assert not _alive(pid)


def test_a_body_that_does_not_arrive_gets_a_408():
    with _studio(app=create_app(limits=Limits(body_s=0.5))) as url:
        host, port = url.removeprefix("http://").split(":")
        s = socket.create_connection((host, int(port)))
        s.settimeout(60)  # a safety net: the server answers at its own limit
        s.sendall(f"POST /api/analyze HTTP/1.1\r\nHost: {host}\r\nContent-Type: application/json\r\n"
                  "Content-Length: 1000\r\n\r\n{\"toml\": ".encode())
        answer = b""
        while chunk := s.recv(65536):  # to the end: the server closes the connection after its answer
            answer += chunk
        s.close()
        assert answer.startswith(b"HTTP/1.1 408") and b"took longer than 0.5 s" in answer


@pytest.mark.parametrize("count,at_once", [(4, 2), pytest.param(10, 2, marks=pytest.mark.slow),
                                           pytest.param(10, 4, marks=pytest.mark.slow)])
def test_reports_drawn_at_once_are_each_the_report_drawn_alone(count, at_once):
    """10 PDF exports (4 in the default run), 2 and 4 at a time: each whole and the same as one drawn alone,
    creation date aside (threads drawing into one matplotlib aborted the server, gave FT_Load_Glyph 500s and mixed
    up text)."""
    body = {"toml": FILE.read_text(), "format": "pdf", "name": FILE.name}
    with _studio() as url:
        status, alone = _post(url + "/api/export", body)
        assert status == 200 and alone.startswith(b"%PDF") and alone.rstrip().endswith(b"%%EOF")
        with ThreadPoolExecutor(at_once) as pool:
            answers = list(pool.map(lambda _: _post(url + "/api/export", body), range(count)))
    assert [s for s, _ in answers] == [200] * count
    assert all(_timeless(pdf) == _timeless(alone) for _, pdf in answers)


def _wait_gone(pids, timeout: float) -> None:
    """Wait until each process has ended (its pidfd turns readable at its exit), or ``timeout`` s in all: a safety
    net, not the synchronisation."""
    deadline = time.monotonic() + timeout
    for pid in pids:
        try:
            fd = os.pidfd_open(pid)
        except ProcessLookupError:
            continue  # gone already
        try:
            select.select([fd], [], [], max(deadline - time.monotonic(), 0.0))
        finally:
            os.close(fd)


def _children(pid: int) -> set[int]:
    """Every descendant of a process (from /proc)."""
    kids = {}
    for p in os.listdir("/proc"):
        if p.isdigit():
            try:
                with open(f"/proc/{p}/stat") as f:
                    kids.setdefault(int(f.read().rsplit(")", 1)[1].split()[1]), []).append(int(p))
            except (FileNotFoundError, ProcessLookupError, IndexError):
                pass
    out, todo = set(), [pid]
    while todo:
        for c in kids.get(todo.pop(), []):
            out.add(c)
            todo.append(c)
    return out


@pytest.mark.slow
def test_the_children_of_synth_serve_die_with_it_even_by_sigkill():
    """synth serve with a synthesis running and a worker process: SIGKILL to the server, and every process it
    started (the forkserver, the worker, the synthesis) ends."""
    proc = subprocess.Popen([sys.executable, "-m", "synth", "serve", "--port", "0"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=os.environ | {"PYTHONUNBUFFERED": "1"})
    try:
        url = re.search(r"open (http://\S+)/", proc.stdout.readline()).group(1)
        assert _post(url + "/api/analyze", {"toml": FIG5})[0] == 200  # a worker
        slow = (ROOT / "problems/design_multi_object.toml").read_text()
        status, job = _post(url + "/api/jobs", {"toml": slow})
        job = json.loads(job)
        deadline = time.monotonic() + 60  # a safety net: the job runs as soon as a process is forked for it
        while json.loads(urlopen(f"{url}/api/jobs/{job['id']}?wait=0", timeout=60).read())["state"] != "running":
            assert time.monotonic() < deadline, "the job never started"
        kids = _children(proc.pid)
        assert len(kids) >= 3, kids  # the forkserver, a worker, the synthesis
        proc.send_signal(signal.SIGKILL)
        proc.wait(30)
        _wait_gone(kids, 30)
        assert not [k for k in kids if _alive(k)]
    finally:
        if proc.poll() is None:
            proc.kill()


def test_a_worker_over_its_memory_cap_is_a_503_not_the_machines_swap():
    """Each worker's address space is capped (RLIMIT_AS): with a cap below what a report needs (it peaks near
    430 MB), the export is a 503 and the server serves on."""
    with _studio(app=create_app(limits=Limits(worker_memory=200 << 20))) as url:
        status, body = _post(url + "/api/export", {"toml": FILE.read_text(), "format": "pdf"})
        assert status == 503 and b"memory" in body, body
        status, _ = _post(url + "/api/export", {"toml": FILE.read_text(), "format": "pdf"})
        assert status == 503  # again: a fresh worker, the same cap


def test_beyond_loopback_synth_serve_prints_a_token_url_and_requires_it():
    proc = subprocess.Popen([sys.executable, "-m", "synth", "serve", "--host", "0.0.0.0", "--port", "0"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=os.environ | {"PYTHONUNBUFFERED": "1"})
    try:
        m = re.search(r"open (http://\S+)/\?token=(\S+)", proc.stdout.readline())
        assert m, "no token in the URL"
        url, token = m.groups()
        with pytest.raises(HTTPError) as e:
            urlopen(url + "/api/start", timeout=60)
        assert e.value.code == 401
        req = Request(url + "/api/start", headers={"authorization": f"Bearer {token}"})
        with urlopen(req, timeout=60) as r:
            assert r.status == 200 and json.loads(r.read())["kind"] == "finger"
    finally:
        proc.terminate()
        proc.wait(30)
