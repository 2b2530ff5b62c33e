"""A minimal robot client for `pigeon deploy` (docs/deploy.md): open a
session, post one observation per step, do what the answer says. Start
from `drive`: give it your robot's `observe()` and `execute(action)`.
Needs `requests` and `Pillow`."""

import base64
import io
import time

import requests
from PIL import Image


def b64(data):
    return base64.b64encode(data).decode("ascii")


def jpeg(rgb, width, height, quality=90):
    """RGB bytes (row-major, top row first) as JPEG."""
    out = io.BytesIO()
    Image.frombytes("RGB", (width, height), rgb).save(out, "JPEG", quality=quality)
    return out.getvalue()


def png16(depth_mm, width, height):
    """Depth in millimetres (little-endian uint16 bytes, 0 = no reading) as a 16-bit PNG."""
    out = io.BytesIO()
    Image.frombytes("I;16", (width, height), depth_mm).save(out, "PNG")
    return out.getvalue()


class Session:
    """One agent session on a `pigeon deploy` server (`robot` is the
    POST /v1/sessions body without the goal: cameras, depth range, mount, steps)."""

    def __init__(self, url, goal, robot, token=None, timeout=10.0):
        self.url, self.timeout = url.rstrip("/"), timeout
        self.http = requests.Session()
        if token:
            self.http.headers["Authorization"] = f"Bearer {token}"
        self.id = self._call("POST", "/v1/sessions", {"goal": goal, **robot})["session"]

    def _call(self, method, path, body=None):
        r = self.http.request(method, self.url + path, json=body, timeout=self.timeout)
        if r.status_code >= 400:  # the server's error shape: code, message, field
            e = r.json()
            raise RuntimeError(f"{method} {path}: {r.status_code} {e['code']} ({e['field']}): {e['message']}")
        return r.json()

    def step(self, rgb_jpeg, depth_png16, pose, detections=None, timestamp=None):
        """Post one observation; the answer's `command` is an action, wait or stop."""
        body = {"timestamp": time.time() if timestamp is None else timestamp,
                "rgb": {"format": "jpeg", "data": b64(rgb_jpeg)},
                "depth": {"format": "png16_mm", "data": b64(depth_png16)},
                "pose": pose, "detections": detections}
        return self._call("POST", f"/v1/sessions/{self.id}/step", body)

    def state(self):
        return self._call("GET", f"/v1/sessions/{self.id}")

    def close(self):
        return self._call("DELETE", f"/v1/sessions/{self.id}")


def drive(session, observe, execute, max_steps=500, wait_s=0.05):
    """Run an episode: `observe()` gives (rgb_jpeg, depth_png16, pose, detections);
    `execute(action)` does MOVE_FORWARD, TURN_LEFT, ... Returns the last answer."""
    answer = None
    for _ in range(max_steps):
        answer = session.step(*observe())
        command = answer["command"]
        if command["kind"] == "stop":
            break
        if command["kind"] == "wait":  # a decision is pending: stand still
            time.sleep(wait_s)
            continue
        execute(command["action"])
    return answer
