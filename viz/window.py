"""A meshcat window with no server: the scene is kept in memory for ``static_html()``.

``meshcat.Visualizer(window=...)`` accepts any object with ``send`` and ``get_scene``.
:class:`OfflineWindow` hands each command to meshcat's own server logic
(``ZMQWebSocketBridge.handle_zmq``: the scene tree, the caching, the static-page
template) without binding sockets or starting a subprocess, so writing a page needs
no port and no network. The page embeds meshcat's ``main.min.js`` and every command
as a ``data:`` URL, so it works offline (:mod:`pmke_viz.page` then makes it light).
"""

from __future__ import annotations

from typing import Any

import meshcat
import umsgpack
from meshcat.servers.tree import SceneTree
from meshcat.servers.zmqserver import ZMQWebSocketBridge


class _Reply:
    """Stands in for the bridge's ZMQ reply socket: keeps the last reply."""

    data = b""

    def send(self, data: bytes) -> None:
        self.data = data


class _Bridge(ZMQWebSocketBridge):
    """meshcat's bridge without its sockets and event loop (only what handle_zmq uses)."""

    def __init__(self) -> None:  # deliberately not calling super(): it binds ports
        self.tree = SceneTree()
        self.websocket_pool: set = set()
        self.zmq_socket = _Reply()


class OfflineWindow:
    """The ``window`` of a :class:`meshcat.Visualizer` that records instead of serving."""

    def __init__(self) -> None:
        self._bridge = _Bridge()

    def send(self, command: Any) -> None:
        """Record one meshcat command (same framing as ``meshcat.visualizer.ViewerWindow``)."""
        data = command.lower()
        self._bridge.handle_zmq([data["type"].encode(), data["path"].encode(), umsgpack.packb(data)])

    def get_scene(self) -> str:
        """The self-contained HTML page of the recorded scene."""
        self._bridge.handle_zmq([b"get_scene"])
        return self._bridge.zmq_socket.data.decode("utf-8")


def offline_visualizer() -> meshcat.Visualizer:
    """A visualizer whose ``static_html()`` works without a server."""
    return meshcat.Visualizer(window=OfflineWindow())
