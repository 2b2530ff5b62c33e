"""`pigeon deploy` against the REAL binary: a toy robot (tests/python/toy_robot.py)
drives sessions through the Python client of integrations/robot/, every
answer checked against schemas/deploy.schema.json; the served VLM's
decisions answer "wait" while they are pending; bad input gets a clear
4xx (or 502 for a detector that is down) and the session lives on; a
detector service speaking the documented contract supplies detections."""

import base64
import io
import json
import os
import signal
import subprocess
import sys
import threading
import time
import urllib.request
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

import jsonschema
import pytest
import requests
from PIL import Image

from conftest import free_port
from mock_vlm import MockVlm
from pigeon_cli import ROOT, pigeon_bin
import toy_robot

sys.path.insert(0, str(ROOT / "integrations" / "robot"))
import pigeon_robot  # noqa: E402

SCHEMA = json.loads((ROOT / "schemas" / "deploy.schema.json").read_text())
DETECTOR_SCHEMA = json.loads((ROOT / "schemas" / "detector.schema.json").read_text())
jsonschema.Draft202012Validator.check_schema(SCHEMA)
jsonschema.Draft202012Validator.check_schema(DETECTOR_SCHEMA)


def check(name, value, schema=SCHEMA):
    jsonschema.Draft202012Validator({"$ref": f"#/$defs/{name}", "$defs": schema["$defs"]}).validate(value)


class Deploy:
    """A running `pigeon deploy` process."""

    def __init__(self, tmp_path, config, *args, env=None):
        self.port = free_port()
        self.url = f"http://127.0.0.1:{self.port}"
        path = tmp_path / f"deploy-{self.port}.toml"
        path.write_text(config)
        self.proc = subprocess.Popen(
            [pigeon_bin(), "deploy", "--config", str(path), "--addr", f"127.0.0.1:{self.port}", *args],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE,
            env={**os.environ, "PIGEON_LOG": "info", "NO_COLOR": "1", **(env or {})},
        )
        deadline = time.monotonic() + 20
        while time.monotonic() < deadline:
            if self.proc.poll() is not None:
                raise RuntimeError(f"pigeon deploy exited: {self.proc.stderr.read().decode()}")
            try:
                with urllib.request.urlopen(self.url + "/healthz", timeout=1):
                    return
            except OSError:
                time.sleep(0.05)
        raise RuntimeError("pigeon deploy not healthy")

    def stop(self):
        self.proc.send_signal(signal.SIGTERM)
        code = self.proc.wait(timeout=30)
        assert code == 0, self.proc.stderr.read().decode()


@pytest.fixture
def deploy(tmp_path):
    started = []

    def start(config, *args, env=None):
        d = Deploy(tmp_path, config, *args, env=env)
        started.append(d)
        return d

    yield start
    for d in started:
        d.stop()


def frames(robot):
    """A robot's observation as the client sends it."""
    rgb, depth, pose, detections = robot.observe()
    w, h = toy_robot.W, toy_robot.H
    return pigeon_robot.jpeg(rgb, w, h), pigeon_robot.png16(depth, w, h), pose, detections


class Recorder:
    """Wraps a client session: every answer checked against the schema."""

    def __init__(self, session):
        self.session, self.answers = session, []
        self._step = session.step

        def step(*args, **kwargs):
            answer = self._step(*args, **kwargs)
            check("StepResponse", answer)
            self.answers.append(answer)
            return answer

        session.step = step


# The protocol tests start with a suspect bed in view; passive confirmation
# off, so the first answer is the opening turn and not a pending question
# (the confirmation flow has its own tests below).
RANDOM = '[deploy]\npolicy = "random"\nseed = 7\n[agent]\npassive_confirmation = false\n'


def test_a_session_end_to_end_with_the_python_client(deploy):
    server = deploy(RANDOM)
    robot = toy_robot.ToyRobot()
    session = pigeon_robot.Session(server.url, "bed", toy_robot.ROBOT)
    seen = Recorder(session)
    last = pigeon_robot.drive(session, lambda: frames(robot), robot.execute, max_steps=400, wait_s=0.0)
    kinds = [a["command"]["kind"] for a in seen.answers]
    assert kinds.count("action") == robot.steps > 12
    # the opening turn in place, then decisions; every used observation is one agent step
    # (a passive confirmation may come during the turn, as an answer without an action)
    actions = [a["command"]["action"] for a in seen.answers if a["command"]["kind"] == "action"]
    assert actions[:12] == ["TURN_LEFT"] * 12
    decisions = [d for a in seen.answers for d in a["decisions"]]
    assert decisions and all(d["task"] in SCHEMA["$defs"]["Decision"]["properties"]["task"]["enum"] for d in decisions)
    assert any(p["kind"] == "frontier" for a in seen.answers for p in a["agent"]["pois"])
    used = sum(a["observation_used"] for a in seen.answers)
    state = session.state()
    check("SessionState", state)
    assert state["observations_used"] == used == state["agent"]["step"]
    assert state["decisions"] == len(decisions)
    if last["command"]["kind"] == "stop":
        assert state["stopped"] and state["last_command"] == "STOP"
    closed = session.close()
    check("SessionClosed", closed)
    r = requests.get(f"{server.url}/v1/sessions/{session.id}")
    assert r.status_code == 404
    check("Error", r.json())


def test_a_pending_vlm_decision_answers_wait_and_the_command_comes_after(deploy):
    with MockVlm(mode="slow", delay=0.4) as mock:
        server = deploy(f'[vlm]\nendpoint = "{mock.url}"\nmodel = "{mock.model}"\ntimeout_s = 10\n')
        robot = toy_robot.ToyRobot()
        session = pigeon_robot.Session(server.url, "bed", toy_robot.ROBOT)
        seen = Recorder(session)
        waits, pending, started = 0, None, time.monotonic()
        while not any(a["decisions"] for a in seen.answers):
            assert time.monotonic() - started < 60
            answer = session.step(*frames(robot))
            if answer["command"]["kind"] == "wait":
                waits += 1
                assert answer["decode_ms"] == answer["act_ms"] == 0
                # only the step that raised the decision was taken in
                assert answer["observation_used"] == (pending is None)
                if answer["pending"]:
                    pending = pending or answer["pending"]
                time.sleep(0.05)
            elif answer["command"]["kind"] == "action":
                robot.execute(answer["command"]["action"])
        # the decision took 0.4 s: the robot was told to wait meanwhile, and
        # a wait answers at once, showing the decision in progress
        assert waits >= 3
        assert pending["task"] == "object_confirm" and pending["candidates"]
        decisions = seen.answers[-1]["decisions"]
        assert decisions[0]["task"] == "object_confirm" and decisions[0]["step"] == pending["step"]
        assert decisions[0]["reply"].endswith("<answer>1</answer>") and decisions[0]["latency_ms"] >= 350
        # the command came for the observation that raised the decision, not a later one
        assert seen.answers[-1]["command"]["observation"] == pending["step"]
        assert seen.answers[-1]["observation_used"] is False
        assert mock.errors == [] and len(mock.requests) == len(decisions)
        state = session.state()
        assert state["pending"] is None and state["policy"] == "vlm"
        session.close()


def raw_step(server, session_id, robot, **changes):
    rgb, depth, pose, detections = frames(robot)
    body = {"timestamp": time.time(), "rgb": {"format": "jpeg", "data": pigeon_robot.b64(rgb)},
            "depth": {"format": "png16_mm", "data": pigeon_robot.b64(depth)}, "pose": pose, "detections": detections}
    body.update(changes)
    return requests.post(f"{server.url}/v1/sessions/{session_id}/step", json=body, timeout=30)


def png16_of(values, w, h):
    import struct
    return pigeon_robot.png16(struct.pack(f"<{len(values)}H", *values), w, h)


def test_bad_input_gets_a_clear_4xx_and_the_session_lives_on(deploy):
    server = deploy(RANDOM)
    robot = toy_robot.ToyRobot()
    session = pigeon_robot.Session(server.url, "bed", toy_robot.ROBOT)

    def refused(r, status, code, field):
        assert r.status_code == status, r.text
        e = r.json()
        check("Error", e)
        assert (e["code"], e["field"]) == (code, field), e
        return e["message"]

    w, h = toy_robot.W, toy_robot.H
    big = pigeon_robot.jpeg(bytes(3 * 2 * w * h), 2 * w, h)
    msg = refused(raw_step(server, session.id, robot, rgb={"format": "jpeg", "data": pigeon_robot.b64(big)}),
                  400, "invalid_field", "rgb")
    assert f"{2 * w}x{h}" in msg and f"{w}x{h}" in msg
    # depth in metres written into a 16-bit PNG meant for millimetres
    metres = png16_of([2] * (w * h), w, h)
    msg = refused(raw_step(server, session.id, robot, depth={"format": "png16_mm", "data": pigeon_robot.b64(metres)}),
                  400, "invalid_field", "depth")
    assert "millimetres" in msg
    refused(raw_step(server, session.id, robot, depth={"format": "tiff", "data": ""}), 400, "invalid_field", "depth.format")
    refused(raw_step(server, session.id, robot, rgb={"format": "jpeg", "data": "%%%"}), 400, "invalid_field", "rgb.data")
    refused(raw_step(server, "no-such-session", robot), 404, "not_found", None)
    r = requests.post(f"{server.url}/v1/sessions", json={**toy_robot.ROBOT, "goal": "unicorn"})
    refused(r, 400, "invalid_field", "goal")
    # none of that was taken in: the session goes on from its first step
    r = raw_step(server, session.id, robot)
    assert r.status_code == 200 and r.json()["command"] == {"kind": "action", "action": "TURN_LEFT", "waypoint": None,
                                                            "observation": 0}
    session.close()


def test_a_step_after_stop_is_a_409(deploy):
    server = deploy(RANDOM)
    # a robot whose depth sees nothing: the agent turns around, looks around once more and stops
    session = pigeon_robot.Session(server.url, "bed", toy_robot.ROBOT)
    w, h = toy_robot.W, toy_robot.H
    blind = png16_of([0] * (w * h), w, h)
    rgb = pigeon_robot.jpeg(bytes(3 * w * h), w, h)
    answers = []
    for t in range(40):
        pose = {"x": 0.0, "y": 0.0, "z": 0.88, "yaw": t * 0.5236}
        answers.append(session.step(rgb, blind, pose, timestamp=float(t)))
        if answers[-1]["command"]["kind"] == "stop":
            break
    assert answers[-1]["command"] == {"kind": "stop", "end": "nothing_left", "observation": 24}
    r = requests.post(f"{server.url}/v1/sessions/{session.id}/step",
                      json={"timestamp": 99.0, "rgb": {"format": "jpeg", "data": pigeon_robot.b64(rgb)},
                            "depth": {"format": "png16_mm", "data": pigeon_robot.b64(blind)},
                            "pose": {"x": 0, "y": 0, "z": 0.88, "yaw": 0}})
    assert r.status_code == 409 and r.json()["code"] == "session_ended", r.text
    assert session.state()["stopped"]


def test_the_token_is_needed_except_for_healthz(deploy):
    server = deploy(RANDOM, "--token-env", "DEPLOY_TEST_TOKEN", env={"DEPLOY_TEST_TOKEN": "s3cret"})
    r = requests.post(f"{server.url}/v1/sessions", json={**toy_robot.ROBOT, "goal": "bed"})
    assert r.status_code == 401 and r.json()["code"] == "unauthorized"
    assert requests.get(f"{server.url}/healthz").status_code == 200
    session = pigeon_robot.Session(server.url, "bed", toy_robot.ROBOT, token="s3cret")
    robot = toy_robot.ToyRobot()
    assert session.step(*frames(robot))["command"]["kind"] == "action"
    session.close()


def test_openapi_is_served_and_matches_the_schema_file(deploy):
    server = deploy(RANDOM)
    doc = requests.get(f"{server.url}/openapi.json").json()
    assert doc["openapi"].startswith("3.1")
    from openapi_spec_validator import validate

    validate(doc)
    defs = json.loads(json.dumps(SCHEMA["$defs"]).replace("#/$defs/", "#/components/schemas/"))
    assert doc["components"]["schemas"] == defs


class RedDetector:
    """A detector service speaking the documented contract: it finds the
    toy bed's red pixels in the posted JPEG and answers box + run lengths."""

    def __init__(self):
        self.requests = []
        outer = self

        class Handler(BaseHTTPRequestHandler):
            def log_message(self, *args):
                pass

            def do_POST(self):
                body = json.loads(self.rfile.read(int(self.headers["Content-Length"])))
                check("DetectorRequest", body, DETECTOR_SCHEMA)
                outer.requests.append(body)
                img = Image.open(io.BytesIO(base64.b64decode(body["image"]["data"]))).convert("RGB")
                assert img.size == (body["width"], body["height"])
                px = img.load()
                red = {(u, v) for v in range(img.height) for u in range(img.width)
                       if px[u, v][0] > 150 and px[u, v][1] < 90 and px[u, v][2] < 90}
                found = toy_robot.detections_of(red, confidence=0.8)
                answer = {"detections": [{"category": d["category"], "score": d["confidence"], "box": d["box"],
                                          "rle": d["rle"]} for d in found]
                          + [{"category": "person", "score": 0.9, "box": [0, 0, 4, 4]}]}
                check("DetectorResponse", answer, DETECTOR_SCHEMA)
                data = json.dumps(answer).encode()
                self.send_response(200)
                self.send_header("Content-Type", "application/json")
                self.send_header("Content-Length", str(len(data)))
                self.end_headers()
                self.wfile.write(data)

        self.server = ThreadingHTTPServer(("127.0.0.1", 0), Handler)
        self.url = f"http://127.0.0.1:{self.server.server_address[1]}/detect"
        threading.Thread(target=self.server.serve_forever, daemon=True).start()

    def close(self):
        self.server.shutdown()
        self.server.server_close()


def test_a_detector_service_supplies_the_detections(deploy):
    detector = RedDetector()
    try:
        server = deploy(RANDOM + f'[detector]\nendpoint = "{detector.url}"\n')
        robot = toy_robot.ToyRobot(x=2.5, y=2.5, yaw=0.8)  # facing the bed
        session = pigeon_robot.Session(server.url, "bed", toy_robot.ROBOT)
        rgb, depth, pose, _ = frames(robot)
        answers = [session.step(rgb, depth, pose, detections=None) for _ in range(1)]
        assert answers[0]["command"]["kind"] == "action"
        assert len(detector.requests) == 1
        # the bed the detector saw is in the agent's map: a suspect PoI follows
        for _ in range(30):
            robot.execute(answers[-1]["command"].get("action", "TURN_LEFT"))
            rgb, depth, pose, _ = frames(robot)
            answers.append(session.step(rgb, depth, pose, detections=None))
            if answers[-1]["command"]["kind"] == "stop":
                break
        assert any(p["kind"] == "suspect_object" for a in answers for p in a["agent"]["pois"]) or any(
            a["agent"]["target"] for a in answers), answers[-1]["agent"]
        session.close()
    finally:
        detector.close()


def test_a_detector_that_is_down_is_a_502_and_the_session_lives_on(deploy):
    down = f"http://127.0.0.1:{free_port()}/detect"
    server = deploy(RANDOM + f'[detector]\nendpoint = "{down}"\ntimeout_s = 1\n')
    robot = toy_robot.ToyRobot()
    session = pigeon_robot.Session(server.url, "bed", toy_robot.ROBOT)
    rgb, depth, pose, detections = frames(robot)
    with pytest.raises(RuntimeError, match="502 detector_failed") as e:
        session.step(rgb, depth, pose, detections=None)
    assert down in str(e.value)
    # the robot's own detections need no detector: the session goes on
    answer = session.step(rgb, depth, pose, detections=detections)
    assert answer["command"] == {"kind": "action", "action": "TURN_LEFT", "waypoint": None, "observation": 0}
    session.close()


FIXTURES = ROOT / "datasets" / "procthor-fixtures"


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    """Episodes on a procedural and a ProcTHOR-schema house, recorded by
    `pigeon eval --record` with a deterministic mock VLM, which stays up."""
    tmp = tmp_path_factory.mktemp("deploy-check")
    bin_ = pigeon_bin()
    r = subprocess.run([bin_, "scene", "import-procthor", str(FIXTURES / "houses.jsonl.gz"), "--out", str(tmp / "thor"),
                        "--asset-db", str(FIXTURES / "test-asset-database.json"), "--log", "warn"],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    thor = tmp / "thor" / "houses-2.json"
    lines = []
    # a procedural house whose episode asks decisions; the ProcTHOR fixture
    # houses are small enough that the goal is in sight after the first turn
    for scenes, name in (("procedural:10", "proc"), (str(thor), "thor")):
        out = tmp / f"{name}.jsonl"
        subprocess.run([bin_, "episodes", "sample", scenes, "--count", "1", "--seed", "4", "--out", str(out)],
                       check=True, capture_output=True)
        lines.append(out.read_text().splitlines()[0])
    episodes = tmp / "episodes.jsonl"
    episodes.write_text("\n".join(lines) + "\n")
    (tmp / "eval.toml").write_text("[vlm]\nmax_in_flight = 2\n[record]\ncamera_every = 5\n")
    mock = MockVlm("first").__enter__()
    r = subprocess.run([bin_, "eval", "--episodes", str(episodes), "--endpoint", mock.url, "--model", mock.model,
                        "--config", str(tmp / "eval.toml"), "--out", str(tmp / "eval"), "--record", "--log", "error"],
                       capture_output=True, text=True, timeout=900)
    assert r.returncode == 0, r.stderr
    rows = [json.loads(line) for line in (tmp / "eval" / "episodes.jsonl").read_text().splitlines()]
    yield tmp / "eval" / "recordings", rows, mock
    mock.__exit__(None, None, None)


def test_every_step_is_recorded_losslessly_for_the_check(recorded):
    from mcap.reader import make_reader

    recordings, rows, _ = recorded
    observation_schema = json.loads((ROOT / "schemas" / "mcap" / "pigeon.Observation.schema.json").read_text())
    for row in rows:
        path = recordings / f"{row['episode_id']}.mcap"
        with open(path, "rb") as f:
            seen = [json.loads(m.data) for _, c, m in make_reader(f).iter_messages() if c.topic == "/pigeon/observation"]
        assert [o["step"] for o in seen] == list(range(row["metrics"]["steps"]))
        for o in seen[:3] + seen[-1:]:
            jsonschema.validate(o, observation_schema)
            d = o["depth_camera"]
            assert len(base64.b64decode(o["depth"]["data"])) == 4 * d["width"] * d["height"]
            assert Image.open(io.BytesIO(base64.b64decode(o["rgb"]["data"]))).size == (
                o["rgb_camera"]["width"], o["rgb_camera"]["height"])


def test_deploy_check_passes_on_eval_recordings_with_the_same_endpoint(recorded, deploy, tmp_path):
    recordings, rows, mock = recorded
    server = deploy(f'[vlm]\nendpoint = "{mock.url}"\nmodel = "{mock.model}"\n')
    report = tmp_path / "check.json"
    r = subprocess.run([pigeon_bin(), "deploy", "check", str(recordings), "--addr", server.url, "--json", str(report)],
                       capture_output=True, text=True, timeout=900)
    assert r.returncode == 0, r.stdout + r.stderr
    checked = json.loads(report.read_text())["recordings"]
    assert len(checked) == len(rows) == 2
    by_id = {row["episode_id"]: row for row in rows}
    for c in checked:
        row = by_id[os.path.basename(c["recording"])[:-len(".mcap")]]
        assert c["ok"] and c["first_mismatch"] is None
        assert c["steps"] == c["steps_matched"] == row["metrics"]["steps"]
        assert c["decisions"] == c["decisions_matched"] == row["policy_calls"]
        assert c["waits"] >= (1 if row["policy_calls"] else 0)  # a decision answers "wait" first
    assert sum(c["decisions"] for c in checked) > 0
    assert r.stdout.count("ok  ") == 2


def test_deploy_check_fails_naming_the_step_when_the_model_answers_otherwise(recorded, deploy):
    recordings, rows, _ = recorded
    with MockVlm("script", script=["zero"]) as other:
        server = deploy(f'[vlm]\nendpoint = "{other.url}"\nmodel = "{other.model}"\n')
        r = subprocess.run([pigeon_bin(), "deploy", "check", str(recordings), "--addr", server.url],
                           capture_output=True, text=True, timeout=900)
    assert r.returncode == 1
    # an episode with decisions fails at its first one; one without has none to differ
    asked = sum(1 for row in rows if row["policy_calls"] > 0)
    assert asked >= 1
    assert r.stdout.count("FAIL") == asked and r.stdout.count("ok  ") == len(rows) - asked
    assert "first mismatch at step" in r.stdout and "decision 0" in r.stdout
    assert f"{asked} of {len(rows)} recordings do not match" in r.stderr


def test_every_session_is_recorded_and_replayable(deploy, tmp_path):
    from mcap.reader import make_reader

    with MockVlm("first") as mock:
        server = deploy(f'[vlm]\nendpoint = "{mock.url}"\nmodel = "{mock.model}"\n'
                        f'[deploy]\nrecord_dir = "{tmp_path / "runs"}"\n[record]\ncamera_every = 2\n')
        robot = toy_robot.ToyRobot()
        session = pigeon_robot.Session(server.url, "bed", toy_robot.ROBOT)
        seen = Recorder(session)
        pigeon_robot.drive(session, lambda: frames(robot), robot.execute, max_steps=400, wait_s=0.01)
        closed = session.close()
    path = tmp_path / "runs" / f"{session.id}.mcap"
    assert closed["recording"] == str(path) and path.is_file()
    counts, schemas = {}, {}
    with open(path, "rb") as f:
        for sch, channel, message in make_reader(f).iter_messages():
            if channel.topic not in schemas:
                schemas[channel.topic] = jsonschema.Draft202012Validator(json.loads(sch.data))
            schemas[channel.topic].validate(json.loads(message.data))
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
    used = closed["observations_used"]
    assert counts["/pigeon/session"] == 1 and "/pigeon/episode" not in counts
    assert counts["/pigeon/step"] == counts["/pigeon/observation"] == counts["/tf"] == used
    assert counts["/camera/rgb"] == (used + 1) // 2
    assert counts["/pigeon/decision"] == closed["decisions"] == sum(len(a["decisions"]) for a in seen.answers) > 0
    r = subprocess.run([pigeon_bin(), "replay", str(path)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert f"deploy session {session.id}" in r.stdout and f"decisions ({closed['decisions']})" in r.stdout


def test_the_config_schema_names_the_tables_it_shares(tmp_path):
    import tomllib

    config = json.loads((ROOT / "schemas" / "deploy-config.schema.json").read_text())
    jsonschema.Draft202012Validator.check_schema(config)
    server = json.loads((ROOT / "schemas" / "server-config.schema.json").read_text())
    agent = json.loads((ROOT / "schemas" / "agent-config.schema.json").read_text())
    assert config["properties"]["server"] == server["properties"]["server"]
    assert config["properties"]["agent"]["properties"] == agent["properties"]
    # the configs these tests start servers with, and the documented one
    doc = (ROOT / "docs" / "deploy.md").read_text()
    example = doc.split("## deploy.toml\n\n```toml\n", 1)[1].split("```", 1)[0]
    for text in (RANDOM, RANDOM + '[detector]\nendpoint = "http://127.0.0.1:9/detect"\n',
                 '[vlm]\nendpoint = "http://127.0.0.1:9"\nmodel = "m"\n[record]\ncamera_every = 2\n', example):
        jsonschema.validate(tomllib.loads(text), config)
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate(tomllib.loads('[deploy]\npolicy = "oracle"\n'), config)
    # and the binary refuses what the schema refuses, naming the key
    bad = tmp_path / "bad.toml"
    bad.write_text('[deploy]\npolicy = "random"\n[record]\ncamera_every = 0\n')
    r = subprocess.run([pigeon_bin(), "deploy", "--config", str(bad)], capture_output=True, text=True, timeout=30)
    assert r.returncode == 1 and "camera_every" in r.stderr
