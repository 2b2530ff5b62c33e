"""A stand-in for a served VLM (vLLM's OpenAI-compatible chat-completions
endpoint), since a 7B model cannot run here. It speaks the real wire
protocol: POST /v1/chat/completions with a JSON body, answers a
chat.completion object with `choices[0].message.content` and `usage`.

Every request is checked against schemas/vlm-chat-request.schema.json and its
images are decoded; what it answers depends on `mode`:
- "first": `<think>...</think><answer>1</answer>` (marker 1, or yes);
- "garbage": prose with no readable answer;
- "flaky": a 503 for every odd-numbered attempt (with one request in flight
  at a time: the first attempt of each decision), else "first";
- "down": a 500 for everything;
- "slow": sleeps `delay` seconds, then "first".
With `token` set, a request without `Authorization: Bearer <token>` gets 401.
"""

import base64
import io
import json
import pathlib
import threading
import time
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

import jsonschema
from PIL import Image

SCHEMA = json.loads(
    (pathlib.Path(__file__).resolve().parents[2] / "schemas" / "vlm-chat-request.schema.json").read_text()
)


class MockVlm:
    def __init__(self, mode="first", token=None, delay=0.0):
        self.mode = mode
        self.token = token
        self.delay = delay
        self.requests = []  # (body, images as PIL sizes) of every accepted request
        self.attempts = 0
        self.errors = []  # protocol problems the mock saw (must stay empty)
        self.in_flight = 0
        self.max_in_flight = 0
        self._lock = threading.Lock()
        mock = self

        class Handler(BaseHTTPRequestHandler):
            def log_message(self, *args):
                pass

            def do_POST(self):
                mock._handle(self)

        self.server = ThreadingHTTPServer(("127.0.0.1", 0), Handler)
        self.url = f"http://127.0.0.1:{self.server.server_address[1]}"
        self.thread = threading.Thread(target=self.server.serve_forever, daemon=True)

    def __enter__(self):
        self.thread.start()
        return self

    def __exit__(self, *exc):
        self.server.shutdown()
        self.server.server_close()

    def _reply(self, handler, status, obj):
        data = json.dumps(obj).encode()
        handler.send_response(status)
        handler.send_header("Content-Type", "application/json")
        handler.send_header("Content-Length", str(len(data)))
        handler.end_headers()
        handler.wfile.write(data)

    def _handle(self, handler):
        with self._lock:
            self.attempts += 1
            self.in_flight += 1
            self.max_in_flight = max(self.max_in_flight, self.in_flight)
        try:
            self._answer(handler)
        finally:
            with self._lock:
                self.in_flight -= 1

    def _answer(self, handler):
        if handler.path != "/v1/chat/completions":
            return self._reply(handler, 404, {"error": {"message": f"no route {handler.path}"}})
        if self.token is not None and handler.headers.get("Authorization") != f"Bearer {self.token}":
            return self._reply(handler, 401, {"error": {"message": "bad or missing API key"}})
        raw = handler.rfile.read(int(handler.headers.get("Content-Length", 0)))
        try:
            body = json.loads(raw)
            jsonschema.validate(body, SCHEMA)
            sizes = []
            for part in body["messages"][0]["content"]:
                if part["type"] == "image_url":
                    data = base64.b64decode(part["image_url"]["url"].split(",", 1)[1])
                    img = Image.open(io.BytesIO(data))
                    assert img.format == "JPEG", img.format
                    sizes.append(img.size)
        except Exception as e:  # noqa: BLE001 - reported to the test
            with self._lock:
                self.errors.append(repr(e))
            return self._reply(handler, 400, {"error": {"message": repr(e)}})
        if self.mode == "down":
            return self._reply(handler, 500, {"error": {"message": "model crashed"}})
        if self.mode == "flaky":
            with self._lock:
                odd = self.attempts % 2 == 1
            if odd:
                return self._reply(handler, 503, {"error": {"message": "warming up"}})
        if self.mode == "slow":
            time.sleep(self.delay)
        with self._lock:
            self.requests.append((body, sizes))
        text = (
            "I could go left or right, hard to say really."
            if self.mode == "garbage"
            else "<think>Marker 1 leads on.</think><answer>1</answer>"
        )
        self._reply(handler, 200, {
            "id": f"chatcmpl-{len(self.requests)}",
            "object": "chat.completion",
            "created": 0,
            "model": body["model"],
            "choices": [{"index": 0, "message": {"role": "assistant", "content": text}, "finish_reason": "stop"}],
            "usage": {"prompt_tokens": 100, "completion_tokens": 9, "total_tokens": 109},
        })
