"""Graceful shutdown of the real binary: SIGTERM while a large request is
still being uploaded; the request completes with every result, new
connections are refused afterwards, and the process exits 0."""

from __future__ import annotations

import json
import signal
import socket
import time

from conftest import Server

GT = '{"v":1,"task":"frontier_select","candidates":[1,2,3],"distances":[2.0,4.0,null]}'


def read_response(sock: socket.socket) -> tuple[int, dict]:
    data = b""
    while b"\r\n\r\n" not in data:
        chunk = sock.recv(65536)
        assert chunk, f"connection closed before the answer: {data!r}"
        data += chunk
    head, body = data.split(b"\r\n\r\n", 1)
    lines = head.decode().split("\r\n")
    status = int(lines[0].split()[1])
    length = next(int(l.split(":", 1)[1]) for l in lines if l.lower().startswith("content-length:"))
    while len(body) < length:
        chunk = sock.recv(65536)
        assert chunk, "connection closed mid-answer"
        body += chunk
    return status, json.loads(body)


def test_sigterm_finishes_the_request_in_flight(start_server):
    server: Server = start_server("--shutdown-grace-secs", "20")
    items = [{"response": "<think>" + "step " * 300 + "</think><answer>1</answer>", "ground_truth": GT}] * 3000
    body = json.dumps({"items": items}).encode()
    head = (f"POST /v1/rewards HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\n"
            f"Content-Length: {len(body)}\r\n\r\n").encode()
    sock = socket.create_connection(("127.0.0.1", server.port), timeout=30)
    half = len(body) // 2
    sock.sendall(head + body[:half])
    time.sleep(0.3)
    server.proc.send_signal(signal.SIGTERM)
    time.sleep(0.5)
    assert server.proc.poll() is None, "the server exited with a request in flight"
    # The listener is closed: new connections are refused.
    try:
        socket.create_connection(("127.0.0.1", server.port), timeout=2).close()
        refused = False
    except OSError:
        refused = True
    assert refused, "a new connection was accepted after SIGTERM"
    sock.sendall(body[half:])
    status, answer = read_response(sock)
    sock.close()
    assert status == 200, answer
    assert len(answer["results"]) == 3000
    assert answer["results"][0] == {"overall": 1.0, "accuracy": 1.0, "format": 1.0}
    assert server.proc.wait(timeout=20) == 0
    log = server.proc.stderr.read().decode()
    assert "shutdown requested" in log and "server stopped" in log, log


def test_sigint_with_idle_keepalive_connections_exits_promptly(start_server):
    server: Server = start_server()
    sock = socket.create_connection(("127.0.0.1", server.port), timeout=10)
    sock.sendall(b"GET /healthz HTTP/1.1\r\nHost: x\r\n\r\n")
    status, _ = read_response(sock)
    assert status == 200
    t = time.monotonic()
    server.proc.send_signal(signal.SIGINT)
    assert server.proc.wait(timeout=10) == 0
    assert time.monotonic() - t < 5, "an idle keep-alive connection held the shutdown"
    sock.close()
