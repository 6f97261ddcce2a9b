"""A real studio server on loopback for the browser and socket tests: uvicorn in a thread on a socket bound
and listening before the thread starts, so a client can connect at once (no wait for start-up)."""
import socket
import threading

import pytest


@pytest.fixture(scope="module")
def live():
    uvicorn = pytest.importorskip("uvicorn")
    from synth.app.serve.app import create_app

    sock = socket.socket()
    sock.bind(("127.0.0.1", 0))
    sock.listen(128)
    server = uvicorn.Server(uvicorn.Config(create_app(), log_level="warning"))
    thread = threading.Thread(target=server.run, kwargs={"sockets": [sock]}, daemon=True)
    thread.start()
    yield "http://127.0.0.1:%d" % sock.getsockname()[1]
    server.should_exit = True
    thread.join(30)
    sock.close()
