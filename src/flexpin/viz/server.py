"""The live animation server: meshcat's websocket bridge in this process, for this machine only.

The recorded scene commands are loaded into the server's scene tree, which it sends to every browser
that connects. Three things keep it local:

- the web server listens on one interface (loopback by default), not on every one as meshcat would;
- it answers only requests whose ``Host`` header names that interface or loopback (``127.0.0.1:PORT``,
  ``localhost:PORT``, ``[::1]:PORT``), on the page and on the websocket, else 403: a web page of another
  site cannot reach it through a DNS name rebound to 127.0.0.1 (tornado's own check compares the
  websocket's ``Origin`` with ``Host`` only, and it stays);
- meshcat's command socket (zmq, which it would bind to ``tcp://127.0.0.1:6000`` upwards, without
  authentication, so that any local user could drive the scene) is an ``inproc://`` socket: only this
  process can reach it. Messages that browsers send over the websocket are ignored.
"""

from __future__ import annotations

import socket
import uuid
from typing import Any

from flexpin.errors import OutputError

__all__ = ["start_bridge", "stop_bridge", "allowed_hosts", "LOOPBACK_NAMES"]

LOOPBACK_NAMES = ("127.0.0.1", "localhost", "[::1]")
"""Host names (without the port) that the live server answers besides the interface it is bound to."""


def allowed_hosts(host: str, port: int) -> frozenset[str]:
    """The ``Host`` header values (lower case) that the server on ``host:port`` answers.

    Args:
        host: The interface the server is bound to (an address or a name).
        port: Its web port.

    Returns:
        ``NAME:PORT`` for each loopback name and ``host`` (an IPv6 address in brackets); also ``NAME``
        alone when the port is 80 (a browser leaves the default port out).
    """
    bound = f"[{host}]" if ":" in host and not host.startswith("[") else host
    names = {n.lower() for n in (*LOOPBACK_NAMES, bound) if n not in ("0.0.0.0", "[::]", "")}
    return frozenset({f"{n}:{port}" for n in names} | (names if port == 80 else set()))


def _port_free(host: str, port: int) -> bool:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        try:
            s.bind((host, port))
        except OSError:
            return False
    return True


def _quiet(future: Any) -> None:
    """Retrieve a sent message's outcome: a browser that left early is not an error."""
    if not future.cancelled():
        future.exception()


def _handlers() -> tuple[type, type]:
    """Meshcat's page and websocket handlers, refusing a foreign ``Host`` (imported on first use)."""
    import tornado.web
    from meshcat.servers.tree import walk
    from meshcat.servers.zmqserver import StaticFileHandlerNoCache, WebSocketHandler
    from tornado.websocket import WebSocketClosedError

    def check_host(handler: Any) -> None:
        host = handler.request.headers.get("Host", "").strip().lower()
        if host not in handler.allowed_hosts:
            raise tornado.web.HTTPError(403, "Host %r is not this machine's loopback", host)

    class Page(StaticFileHandlerNoCache):  # type: ignore[misc]
        def initialize(self, allowed_hosts: frozenset[str], **kwargs: Any) -> None:
            self.allowed_hosts = allowed_hosts
            super().initialize(**kwargs)

        def prepare(self) -> None:
            check_host(self)

    class Socket(WebSocketHandler):  # type: ignore[misc]
        def initialize(self, allowed_hosts: frozenset[str]) -> None:
            self.allowed_hosts = allowed_hosts

        def prepare(self) -> None:
            check_host(self)

        def open(self) -> None:  # meshcat's prints a line per browser and a traceback if one leaves early
            self.bridge.websocket_pool.add(self)
            blobs = []
            for node in walk(self.bridge.tree):
                blobs += [node.object] if node.object is not None else []
                blobs += node.properties
                blobs += [b for b in (node.transform, node.animation) if b is not None]
            try:
                for blob in blobs:
                    self.write_message(blob, binary=True).add_done_callback(_quiet)
            except WebSocketClosedError:
                self.bridge.websocket_pool.discard(self)

        def on_message(self, message: Any) -> None:  # meshcat forwards images to zmq; nobody asks here
            return None

        def on_close(self) -> None:
            self.bridge.websocket_pool.discard(self)

    return Page, Socket


def start_bridge(
    commands: list[tuple[str, str, bytes]], host: str, port: int, tries: int = 100
) -> tuple[Any, str]:
    """Start meshcat's websocket server in this process on ``host:port`` (or the next free port).

    The recorded commands are loaded into the server's scene tree, which it sends to every browser that
    connects; the animation is stored last so that it binds to objects that exist. Stop it with
    :func:`stop_bridge`.

    Args:
        commands: Recorded ``(type, path, msgpack bytes)``.
        host: Interface to bind the web server to.
        port: Preferred web port.
        tries: How many consecutive ports to try.

    Returns:
        (the ``ZMQWebSocketBridge``, the page URL).

    Raises:
        OutputError: No free port in ``port .. port + tries - 1``.
    """
    import tornado.web
    from meshcat.servers.tree import find_node
    from meshcat.servers.zmqserver import VIEWER_HTML, VIEWER_ROOT, ZMQWebSocketBridge

    page, websocket = _handlers()

    class _Bridge(ZMQWebSocketBridge):  # type: ignore[misc]
        def __init__(self, host: str, port: int) -> None:
            self.allowed_hosts = allowed_hosts(host, port)
            self.http_servers: list[Any] = []
            super().__init__(zmq_url=f"inproc://flexpin-{uuid.uuid4().hex}", host=host, port=port)

        def make_app(self) -> Any:  # meshcat listens on every interface; bind only `host`
            hosts = self.allowed_hosts
            static = {"path": VIEWER_ROOT, "default_filename": VIEWER_HTML, "allowed_hosts": hosts}
            app: Any = tornado.web.Application(
                [
                    (r"/static/(.*)", page, static),
                    (r"/", websocket, {"bridge": self, "allowed_hosts": hosts}),
                ]
            )
            listen = app.listen

            def bound(p: int, **kw: Any) -> Any:
                server = listen(p, address=self.host, **kw)
                self.http_servers.append(server)
                return server

            app.listen = bound
            return app

    bridge = None
    for candidate in range(port, min(port + tries, 65536)):
        if not _port_free(host, candidate):
            continue
        try:
            bridge = _Bridge(host=host, port=candidate)
        except OSError:
            continue
        break
    if bridge is None:
        raise OutputError(f"no free port on {host} in {port}..{port + tries - 1}; pass another --port")
    if bridge.fileserver_port != port:
        print(f"port {port} on {host} is taken; serving on port {bridge.fileserver_port} instead", flush=True)
    animation = None
    for kind, path_text, blob in commands:
        path = [p for p in path_text.split("/") if p]
        node = find_node(bridge.tree, path)
        if kind == "set_object":
            node.object, node.properties = blob, []
        elif kind == "set_transform":
            node.transform = blob
        elif kind == "set_property":
            node.properties.append(blob)
        elif kind == "set_animation":
            animation = blob
    if animation is not None:
        find_node(bridge.tree, ["zz_flexpin_animation"]).animation = animation
    return bridge, bridge.web_url


def stop_bridge(bridge: Any) -> None:
    """Stop listening and close the command socket of a bridge from :func:`start_bridge`."""
    for server in getattr(bridge, "http_servers", ()):
        server.stop()
    bridge.zmq_socket.close(linger=0)
