"""Shared fixtures: the REAL release binary serving rewards on a free loopback port.

`pigeon_server` is one server for the whole session; `start_server(*args)`
starts extra ones with their own flags (config files, small limits) and stops
them after the test. Every server is stopped with SIGTERM, as a process
manager would, and must exit cleanly.
"""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import time
import urllib.request
from pathlib import Path

import pytest

from pigeon_cli import ROOT, pigeon_bin  # noqa: F401  (ROOT and pigeon_bin are used by the server tests too)


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Server:
    """A running `pigeon serve` process."""

    def __init__(self, *args: str, port: int | None = None):
        self.port = port or free_port()
        self.url = f"http://127.0.0.1:{self.port}"
        self.proc = subprocess.Popen(
            [pigeon_bin(), "serve", "--addr", f"127.0.0.1:{self.port}", *args],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            env={**os.environ, "PIGEON_LOG": "info", "NO_COLOR": "1"},
        )

    def wait_healthy(self, timeout: float = 20.0) -> "Server":
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if self.proc.poll() is not None:
                raise RuntimeError(f"pigeon serve exited with {self.proc.returncode}: {self.proc.stderr.read().decode()}")
            try:
                with urllib.request.urlopen(self.url + "/healthz", timeout=1) as r:
                    if r.status == 200:
                        return self
            except OSError:
                time.sleep(0.05)
        raise RuntimeError(f"pigeon serve on {self.url} not healthy after {timeout} s")

    def stop(self, timeout: float = 30.0) -> int:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
        try:
            return self.proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            raise

    def post(self, path: str, body, content_type: str = "application/json", timeout: float = 60.0):
        """POST and return (status, decoded JSON body, headers); never raises on 4xx/5xx."""
        data = body if isinstance(body, bytes) else json.dumps(body).encode()
        req = urllib.request.Request(self.url + path, data=data, method="POST", headers={"Content-Type": content_type})
        try:
            with urllib.request.urlopen(req, timeout=timeout) as r:
                return r.status, json.loads(r.read()), r.headers
        except urllib.error.HTTPError as e:
            return e.code, json.loads(e.read()), e.headers

    def get(self, path: str):
        with urllib.request.urlopen(self.url + path, timeout=10) as r:
            return r.status, r.read().decode(), r.headers


@pytest.fixture(scope="session")
def pigeon_server():
    server = Server().wait_healthy()
    yield server
    assert server.stop() == 0, server.proc.stderr.read().decode()


@pytest.fixture
def start_server():
    started: list[Server] = []

    def start(*args: str, port: int | None = None, wait: bool = True) -> Server:
        server = Server(*args, port=port)
        started.append(server)
        return server.wait_healthy() if wait else server

    yield start
    for server in started:
        server.stop()


@pytest.fixture(scope="session")
def smoke_corpus(tmp_path_factory) -> Path:
    """The shipped smoke recipe collected once by the real binary, its
    `--progress jsonl` lines checked against schemas/collect-progress.schema.json."""
    from pigeon_cli import schema_validator

    out = tmp_path_factory.mktemp("smoke") / "corpus"
    recipe = ROOT / "datasets" / "recipes" / "smoke.toml"
    run = subprocess.run(
        [pigeon_bin(), "collect", "--recipe", str(recipe), "--out", str(out), "--progress", "jsonl"],
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert run.returncode == 0, run.stderr
    lines = [json.loads(line) for line in run.stderr.splitlines() if line.startswith("{")]
    validator = schema_validator("collect-progress.schema.json")
    for line in lines:
        validator.validate(line)
    assert [line["event"] for line in lines].count("done") == 1 and lines[-1]["event"] == "done"
    assert lines[-1]["rows"] == {"train": 200, "val": 40}, lines[-1]
    return out
