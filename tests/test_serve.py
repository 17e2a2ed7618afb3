"""``pmke serve-controller``: a client on loopback, the server in its own process. Bounded loops and socket
timeouts throughout; no verdict depends on the clock."""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
import time

import numpy as np
import pytest

import pmke

from helpers import PAPER

CONFIG = PAPER / "sim1.yaml"


@pytest.fixture(scope="module")
def server():
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1")
    proc = subprocess.Popen([sys.executable, "-m", "pmke", "serve-controller", str(CONFIG), "--port", "0",
                             "--planner", "pmke"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=env)
    line = proc.stdout.readline()  # "... listens on 127.0.0.1:PORT ..."
    assert "listens on 127.0.0.1:" in line, line + proc.stderr.read()
    port = int(line.split("127.0.0.1:")[1].split()[0])
    yield port
    proc.terminate()
    proc.wait(timeout=30)


class _Client:
    def __init__(self, port: int) -> None:
        self.sock = socket.create_connection(("127.0.0.1", port), timeout=60)
        self.file = self.sock.makefile("rb")

    def send(self, raw: bytes) -> dict:
        self.sock.sendall(raw if raw.endswith(b"\n") else raw + b"\n")
        return json.loads(self.file.readline())

    def call(self, **msg) -> dict:
        return self.send(json.dumps(msg).encode())

    def close(self) -> None:
        self.file.close()
        self.sock.close()


def test_a_client_streams_a_whole_run_and_gets_batch_pmkes_motion(server):
    cfg = pmke.load_config(CONFIG)
    t = np.arange(cfg.path.steps(cfg.dt) + 1) * cfg.dt
    x = cfg.path.sample(t)[0]
    client = _Client(server)
    for ti, xi in zip(t, x, strict=True):
        assert client.call(op="push", t=float(ti), x=xi.tolist()) == {"ok": True}
    q = [client.call(op="step") for _ in range(len(t) - 1)]
    counts = client.call(op="counts")
    assert client.call(op="bye")["bye"]
    client.close()
    assert all(r["ok"] for r in q) and counts["late_windows"] == 0
    np.testing.assert_allclose([r["q"] for r in q], pmke.plan(CONFIG, "pmke").motion.q[1:], atol=1e-9, rtol=0)


BAD = {
    "malformed": (b'{"op": "push", "t": 0.1', "not a JSON message"),
    "not an object": (b'[1, 2, 3]', "expected a JSON object"),
    "an unknown op": (b'{"op": "jump"}', "op: 'jump' is not one of"),
    "an unknown field": (b'{"op": "step", "speed": 2}', "speed: not a field of step"),
    "a NaN": (b'{"op": "push", "t": 0.5, "x": [NaN, 0.1]}', "not a number JSON allows"),
    "time going backwards": (b'{"op": "push", "t": 0.0, "x": [0.4, 0.1]}', "not after"),
    "a push without x": (b'{"op": "push", "t": 0.7}', "needs t (s) and x"),
    "an oversized frame": (b'{"op": "push", "x": [' + b"0.1, " * 20000 + b'0.1]}', "longer than 65536 bytes"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_a_bad_message_gets_an_error_reply_and_the_controller_stays_up(server, case):
    cfg = pmke.load_config(CONFIG)
    x0 = cfg.path.sample([0.0, 0.01])[0]
    client = _Client(server)
    assert client.call(op="push", t=0.0, x=x0[0].tolist())["ok"]
    assert client.call(op="push", t=0.01, x=x0[1].tolist())["ok"]
    raw, needle = BAD[case]
    reply = client.send(raw)
    assert reply["ok"] is False and needle in reply["error"] and "\n" not in reply["error"]
    step = client.call(op="step")  # the same run goes on
    assert step["ok"] and step["status"] in ("ok", "limit") and len(step["q"]) == 3
    client.close()


def test_the_server_survives_a_client_that_leaves_mid_message(server):
    sock = socket.create_connection(("127.0.0.1", server), timeout=60)
    sock.sendall(b'{"op": "push", "t": 0.0, "x": [0.4')  # and gone
    sock.close()
    deadline = 50  # attempts, not seconds: the server takes the next client once the last one's run is closed
    for _ in range(deadline):
        try:
            client = _Client(server)
            break
        except OSError:
            time.sleep(0.1)
    assert client.call(op="counts")["ok"]
    client.close()


def test_serve_controller_refuses_a_bad_port_or_planner_in_one_line(cli, one_line_error):
    one_line_error(cli("serve-controller", str(CONFIG), "--port", "70000"), "--port", "0..65535")
    one_line_error(cli("serve-controller", str(CONFIG), "--planner", "glob"), "planner", "glob")
