"""A real studio server on loopback for the browser and socket tests: uvicorn in a thread on a socket bound
and listening before the thread starts, so a client can connect at once (no wait for start-up)."""
import socket
import threading
from contextlib import ExitStack, contextmanager
from pathlib import Path

import pytest

PROBLEMS = Path(__file__).resolve().parents[2] / "problems"


@contextmanager
def _studio(start=None, app=None):
    """The URL of a studio opened on ``start`` (a finger or requirements file; None: the example), or of ``app``,
    while it runs."""
    uvicorn = pytest.importorskip("uvicorn")
    from synth.app.serve.app import create_app

    sock = socket.socket()
    sock.bind(("127.0.0.1", 0))
    sock.listen(128)
    server = uvicorn.Server(uvicorn.Config(app or create_app(start), log_level="warning"))
    thread = threading.Thread(target=server.run, kwargs={"sockets": [sock]}, daemon=True)
    thread.start()
    try:
        yield "http://127.0.0.1:%d" % sock.getsockname()[1]
    finally:
        server.should_exit = True
        thread.join(30)
        sock.close()


@pytest.fixture(scope="module")
def live():
    with _studio() as url:
        yield url


@pytest.fixture(scope="module")
def live_on():
    """The URL of a studio opened on a file of problems/ by name (``live_on("x.toml")``), one server per file."""
    urls = {}
    with ExitStack() as stack:
        def url(name: str) -> str:
            if name not in urls:
                urls[name] = stack.enter_context(_studio(PROBLEMS / name))
            return urls[name]
        yield url
