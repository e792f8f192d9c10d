"""The live animation server: meshcat's websocket bridge in this process, bound to one interface.

The recorded scene commands are loaded into the server's scene tree, which it sends to every browser
that connects.
"""

from __future__ import annotations

import socket
from typing import Any

from flexpin.errors import OutputError

__all__ = ["start_bridge"]


def _port_free(host: str, port: int) -> bool:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        try:
            s.bind((host, port))
        except OSError:
            return False
    return True


def start_bridge(
    commands: list[tuple[str, str, bytes]], host: str, port: int, tries: int = 100
) -> tuple[Any, str]:
    """Start meshcat's websocket server in this process on ``host:port`` (or the next free port).

    The recorded commands are loaded into the server's scene tree, which it sends to every browser that
    connects; the animation is stored last so that it binds to objects that exist.

    Args:
        commands: Recorded ``(type, path, msgpack bytes)``.
        host: Interface to bind (the web page and meshcat's zmq socket).
        port: Preferred web port.
        tries: How many consecutive ports to try.

    Returns:
        (the ``ZMQWebSocketBridge``, the page URL).

    Raises:
        OutputError: No free port in ``port .. port + tries - 1``.
    """
    from meshcat.servers.tree import find_node
    from meshcat.servers.zmqserver import ZMQWebSocketBridge

    class _Bridge(ZMQWebSocketBridge):  # type: ignore[misc]
        def make_app(self) -> Any:  # meshcat listens on every interface; bind only `host`
            app = super().make_app()
            listen = app.listen
            app.listen = lambda p, **kw: listen(p, address=self.host, **kw)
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
