"""``pmke serve-controller``: the streaming controller for a process in another language, over loopback.

Transport: JSON lines over TCP on 127.0.0.1. Every language has a socket and a JSON parser, so a C++,
Rust or MATLAB controller needs no library of ours (ZeroMQ would need one on both sides); a line is a
message, so framing is a newline; loopback keeps it off the network. Each connection is one run: a
fresh :class:`~pmke.online.controller.Controller` on the config, closed with the connection. One client
at a time; the next waits in the listen queue. The protocol is in docs/online.md.
"""

from __future__ import annotations

import json
import math
import socketserver
from pathlib import Path
from typing import Any

from pmke.api import as_config
from pmke.config.runfile import Config
from pmke.exceptions import PmkeError
from pmke.online.controller import Controller

MAX_LINE = 65536  # bytes: a longer message is refused (a sample is well under 1 KiB)
FIELDS = {"push": {"op", "t", "x", "quat"}, "step": {"op"}, "counts": {"op"}, "bye": {"op"}}


def _no_constants(name: str) -> float:
    raise ValueError(f"{name} is not a number JSON allows")


def handle(ctrl: Controller, line: bytes) -> dict[str, Any]:
    """The reply to one message (see docs/online.md); errors are replies, never exceptions."""
    try:
        msg = json.loads(line, parse_constant=_no_constants)
    except (ValueError, UnicodeDecodeError) as exc:
        return {"ok": False, "error": f"not a JSON message: {exc}"[:300]}
    if not isinstance(msg, dict):
        return {"ok": False, "error": f"expected a JSON object, got {type(msg).__name__}"}
    op = msg.get("op")
    if op not in FIELDS:
        return {"ok": False, "error": f"op: {op!r} is not one of {', '.join(FIELDS)}"[:300]}
    extra = sorted(set(msg) - FIELDS[op])
    if extra:
        return {"ok": False, "error": f"{extra[0]}: not a field of {op} (fields: {', '.join(sorted(FIELDS[op]))})"}
    try:
        if op == "push":
            if "t" not in msg or "x" not in msg:
                return {"ok": False, "error": "push: needs t (s) and x (the task vector)"}
            ctrl.push(msg["t"], msg["x"], msg.get("quat"))
            return {"ok": True}
        if op == "step":
            c = ctrl.step()
            return {"ok": True, "t": c.t, "q": c.q.tolist(), "qd": c.qd.tolist(), "qdd": c.qdd.tolist(),
                    "status": c.status}
        if op == "counts":
            return {"ok": True, **{k: v for k, v in ctrl.counts().items() if _plain(v)}}
        return {"ok": True, "bye": True}
    except PmkeError as exc:
        return {"ok": False, "error": str(exc).splitlines()[0][:300]}


def _prepare(ctrl: Controller) -> None:
    try:
        ctrl.prepare()
    except PmkeError:  # the next step, computed at its tick instead, replies with the error
        pass


def _plain(v: Any) -> bool:
    return isinstance(v, (int, str)) or (isinstance(v, float) and math.isfinite(v))


class _Session(socketserver.StreamRequestHandler):
    def handle(self) -> None:
        ctrl = Controller(self.server.config, self.server.planner)
        try:
            while True:
                line = self.rfile.readline(MAX_LINE + 1)
                if not line:
                    return  # the client left (mid-message or not): the run ends with it
                if len(line) > MAX_LINE and not line.endswith(b"\n"):
                    while line and not line.endswith(b"\n"):  # the rest of the oversized message
                        line = self.rfile.readline(MAX_LINE + 1)
                    reply = {"ok": False, "error": f"message longer than {MAX_LINE} bytes"}
                elif not line.strip():
                    continue
                else:
                    reply = handle(ctrl, line)
                self.wfile.write((json.dumps(reply) + "\n").encode())
                self.wfile.flush()
                if reply.get("bye"):
                    return
                _prepare(ctrl)  # the reply is out: the gap before the client's next message is the next step's
        except (ConnectionError, BrokenPipeError):
            return
        finally:
            ctrl.close()


class ControllerServer(socketserver.TCPServer):
    """The loopback server of ``pmke serve-controller`` (``port`` 0: a free port, in ``server_address``)."""

    allow_reuse_address = True

    def __init__(self, config: Config | str | Path | dict, planner: str | None, port: int) -> None:
        # loaded once; the sessions run one after another on it (a free base's model is never moved by a run)
        self.config, self.planner = as_config(config), planner
        Controller(self.config, planner, background=False)  # a planner that does not stream fails here

        super().__init__(("127.0.0.1", port), _Session)
