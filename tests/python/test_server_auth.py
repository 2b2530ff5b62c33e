"""Bearer-token authentication against the real binary: a missing, a wrong
and the right token on every route (`/healthz` needs none), the token as a
URL password (OpenRLHF), a token variable that is not set, and the warning
for a server beyond loopback without a token."""

from __future__ import annotations

import base64
import json
import os
import secrets
import subprocess
import time
import urllib.error
import urllib.request

import jsonschema
import pytest

from conftest import ROOT, Server, pigeon_bin

TOKEN = "auth-" + secrets.token_hex(16)
GT = '{"v":1,"task":"floor_switch","should_switch":true}'
SCHEMA = json.loads((ROOT / "schemas" / "reward-response.schema.json").read_text("utf-8"))

# (method, path, body, status with the right token)
ROUTES = [
    ("POST", "/v1/rewards", {"items": [{"response": "<think>a</think><answer>True</answer>", "ground_truth": GT}]}, 200),
    ("POST", "/v1/reward", {"response": "<think>a</think><answer>True</answer>", "ground_truth": GT}, 200),
    ("POST", "/get_reward", {"query": ["<|im_start|>assistant\n<answer>True</answer>"], "labels": [GT]}, 200),
    ("GET", "/metrics", None, 200),
    ("GET", "/openapi.json", None, 200),
    ("GET", "/no/such/route", None, 404),
    ("GET", "/v1/rewards", None, 405),
]


@pytest.fixture(scope="module")
def server():
    os.environ["PIGEON_TEST_AUTH_TOKEN"] = TOKEN
    try:
        s = Server("--token-env", "PIGEON_TEST_AUTH_TOKEN").wait_healthy()
    finally:
        del os.environ["PIGEON_TEST_AUTH_TOKEN"]
    yield s
    assert s.stop() == 0, s.proc.stderr.read().decode()


def call(server: Server, method: str, path: str, body, authorization: str | None):
    headers = {"Content-Type": "application/json"}
    if authorization is not None:
        headers["Authorization"] = authorization
    data = None if body is None else json.dumps(body).encode()
    req = urllib.request.Request(server.url + path, data=data, method=method, headers=headers)
    try:
        with urllib.request.urlopen(req, timeout=30) as r:
            return r.status, r.read(), r.headers
    except urllib.error.HTTPError as e:
        return e.code, e.read(), e.headers


def assert_401(status, raw, headers, what):
    assert status == 401, (what, status, raw)
    got = json.loads(raw)
    jsonschema.validate(got, SCHEMA)
    assert got["code"] == "unauthorized" and got["item"] is None and got["field"] is None, got
    assert headers["WWW-Authenticate"] == "Bearer"


@pytest.mark.parametrize("method,path,body,ok", ROUTES, ids=[f"{m} {p}" for m, p, _, _ in ROUTES])
def test_every_route_but_healthz_needs_the_token(server: Server, method, path, body, ok):
    for authorization in (None, "Bearer wrong-token", f"Bearer {TOKEN}x", "Basic " + base64.b64encode(b"pigeon:nope").decode(), TOKEN):
        status, raw, headers = call(server, method, path, body, authorization)
        assert_401(status, raw, headers, authorization)
        assert b"wrong" in raw or b"missing" in raw
    for authorization in (f"Bearer {TOKEN}", f"bearer {TOKEN}", "Basic " + base64.b64encode(f"pigeon:{TOKEN}".encode()).decode()):
        status, raw, _ = call(server, method, path, body, authorization)
        assert status == ok, (authorization, status, raw)


def test_healthz_needs_no_token(server: Server):
    for authorization in (None, "Bearer wrong-token", f"Bearer {TOKEN}"):
        status, raw, _ = call(server, "GET", "/healthz", None, authorization)
        assert status == 200 and json.loads(raw)["status"] == "ok"


def test_401s_are_counted_by_route(server: Server):
    call(server, "POST", "/v1/reward", {}, None)
    status, raw, _ = call(server, "GET", "/metrics", None, f"Bearer {TOKEN}")
    assert status == 200
    assert 'pigeon_http_requests_total{route="/v1/reward",status="401"}' in raw.decode()


def test_token_variable_not_set_stops_the_server_naming_it():
    env = {k: v for k, v in os.environ.items() if k != "PIGEON_NO_SUCH_TOKEN"}
    done = subprocess.run(
        [pigeon_bin(), "serve", "--addr", "127.0.0.1:0", "--token-env", "PIGEON_NO_SUCH_TOKEN"],
        capture_output=True, text=True, timeout=30, env=env,
    )
    assert done.returncode != 0
    assert "PIGEON_NO_SUCH_TOKEN" in done.stderr and "not set" in done.stderr, done.stderr
    done = subprocess.run(
        [pigeon_bin(), "serve", "--addr", "127.0.0.1:0", "--token-env", "PIGEON_EMPTY_TOKEN"],
        capture_output=True, text=True, timeout=30, env={**env, "PIGEON_EMPTY_TOKEN": "  "},
    )
    assert done.returncode != 0 and "PIGEON_EMPTY_TOKEN" in done.stderr and "empty" in done.stderr, done.stderr


def test_beyond_loopback_without_a_token_warns():
    # Bound on all interfaces only for an instant; nothing is sent to it.
    proc = subprocess.Popen(
        [pigeon_bin(), "serve", "--addr", "0.0.0.0:0"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        env={**os.environ, "PIGEON_LOG": "info", "NO_COLOR": "1"},
    )
    try:
        deadline = time.monotonic() + 20
        lines = []
        while time.monotonic() < deadline:
            line = proc.stderr.readline()
            lines.append(line)
            if "without a token" in line:
                break
        assert any("WARN" in l and "without a token" in l and "--token-env" in l for l in lines), lines
    finally:
        proc.terminate()
        proc.wait(timeout=30)
