"""The live server answers this machine only: the ``Host`` header, the websocket's ``Origin``, no zmq port.

One server runs (in a subprocess, through :func:`flexpin.viz.serve`) for the module; each test speaks
raw HTTP to it so that the ``Host`` header is exactly the one under test. The server's URL line is read
from its output (no fixed sleep: the line is printed once it listens).
"""

from __future__ import annotations

import base64
import os
import re
import socket
from collections.abc import Iterator

import pytest

from flexpin.viz.server import allowed_hosts
from tests.viz.helpers import live_server

TIMEOUT_S = 30.0


@pytest.fixture(scope="module")
def server() -> Iterator[tuple[int, int]]:
    """(the web port, the server's process id) of a running live server on 127.0.0.1."""
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    proc = live_server(port)
    try:
        assert proc.stdout is not None
        line = proc.stdout.readline()  # printed once the server listens
        found = re.search(r"http://127\.0\.0\.1:(\d+)/static/", line)
        assert found, (line, proc.stderr.read() if proc.poll() is not None and proc.stderr else "")
        yield int(found.group(1)), proc.pid
    finally:
        proc.terminate()
        _, err = proc.communicate(timeout=TIMEOUT_S)
    assert "Traceback" not in err, err  # not even for the browsers that left before the scene was sent


def _ask(port: int, request: str) -> tuple[int, bytes]:
    """Send a raw HTTP request to 127.0.0.1:port; return (status code, the first bytes after the head)."""
    with socket.create_connection(("127.0.0.1", port), timeout=TIMEOUT_S) as conn:
        conn.sendall(request.encode("latin-1"))
        data = b""
        while b"\r\n\r\n" not in data:
            chunk = conn.recv(65536)
            if not chunk:
                break
            data += chunk
        head, _, rest = data.partition(b"\r\n\r\n")
        status = int(head.split(b" ", 2)[1])
        if status == 101:  # a websocket: wait for the first frame of the scene
            while len(rest) < 2:
                chunk = conn.recv(65536)
                if not chunk:
                    break
                rest += chunk
        return status, rest


def _page(port: int, host: str | None) -> int:
    header = "" if host is None else f"Host: {host}\r\n"
    return _ask(port, f"GET /static/ HTTP/1.1\r\n{header}Connection: close\r\n\r\n")[0]


def _websocket(port: int, host: str, origin: str | None) -> tuple[int, bytes]:
    key = base64.b64encode(os.urandom(16)).decode()
    origin_line = "" if origin is None else f"Origin: {origin}\r\n"
    return _ask(
        port,
        f"GET / HTTP/1.1\r\nHost: {host}\r\n{origin_line}Upgrade: websocket\r\nConnection: Upgrade\r\n"
        f"Sec-WebSocket-Key: {key}\r\nSec-WebSocket-Version: 13\r\n\r\n",
    )


def test_allowed_hosts():
    assert allowed_hosts("127.0.0.1", 7000) == {"127.0.0.1:7000", "localhost:7000", "[::1]:7000"}
    assert "[::1]:80" in allowed_hosts("::1", 80) and "localhost" in allowed_hosts("127.0.0.1", 80)
    assert "arm.lan:7000" in allowed_hosts("ARM.lan", 7000)  # the interface asked for, by its name
    assert allowed_hosts("0.0.0.0", 7000) == allowed_hosts("127.0.0.1", 7000)  # "every interface" names none


def test_the_page_answers_loopback_host_names(server):
    port, _ = server
    for host in (f"127.0.0.1:{port}", f"localhost:{port}", f"LOCALHOST:{port}", f"[::1]:{port}"):
        assert _page(port, host) == 200, host


@pytest.mark.parametrize(
    "host",
    [
        "evil.example",
        "evil.example:{port}",
        "127.0.0.1",
        "127.0.0.1:{other}",
        "127.0.0.1.evil.example:{port}",
        "",
    ],
)
def test_the_page_refuses_other_host_names(server, host):
    port, _ = server
    assert _page(port, host.format(port=port, other=port + 1)) == 403, host


def test_the_page_refuses_a_request_without_host(server):
    port, _ = server
    assert _ask(port, "GET /static/ HTTP/1.0\r\n\r\n")[0] == 403


def test_the_websocket_streams_the_scene_to_a_loopback_page(server):
    port, _ = server
    status, first = _websocket(port, f"127.0.0.1:{port}", f"http://127.0.0.1:{port}")
    assert status == 101
    assert first[0] & 0x0F == 0x2  # a binary frame: the first command of the scene


@pytest.mark.parametrize(
    ("host", "origin"),
    [
        ("evil.example:{port}", "http://evil.example:{port}"),  # DNS rebinding: both name the attacker
        ("evil.example", None),
        ("127.0.0.1:{port}", "http://evil.example"),  # another site's page: tornado's Origin check
    ],
)
def test_the_websocket_refuses_other_hosts_and_origins(server, host, origin):
    port, _ = server
    status, _ = _websocket(port, host.format(port=port), None if origin is None else origin.format(port=port))
    assert status == 403


def test_the_server_listens_on_its_web_port_only(server):
    """Meshcat's zmq command socket is in-process (``inproc://``): no tcp port 6000+ to drive the scene."""
    psutil = pytest.importorskip("psutil", reason="psutil lists a process's sockets")
    port, pid = server
    listening = {
        (c.laddr.ip, c.laddr.port)
        for c in psutil.Process(pid).net_connections(kind="inet")
        if c.status == psutil.CONN_LISTEN
    }
    assert listening == {("127.0.0.1", port)}, listening


def test_a_browser_that_leaves_at_once_is_not_an_error(server):
    port, _ = server
    key = base64.b64encode(os.urandom(16)).decode()
    for _ in range(5):
        with socket.create_connection(("127.0.0.1", port), timeout=TIMEOUT_S) as conn:
            conn.setsockopt(socket.SOL_SOCKET, socket.SO_LINGER, b"\x01\x00\x00\x00\x00\x00\x00\x00")
            conn.sendall(
                f"GET / HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
                f"Sec-WebSocket-Key: {key}\r\nSec-WebSocket-Version: 13\r\n\r\n".encode()
            )  # closed with a reset, before the scene is read
    assert _page(port, f"127.0.0.1:{port}") == 200  # still serving; the fixture checks its stderr
