"""A stand-in for a served VLM (vLLM's OpenAI-compatible chat-completions
endpoint), since a 7B model cannot run here. It speaks the real wire
protocol: POST /v1/chat/completions with a JSON body, answers a
chat.completion object with `choices[0].message.content` and `usage`.

Every request is checked against schemas/vlm-chat-request.schema.json and its
images are decoded; what it answers depends on `mode`:
- "first": `<think>...</think><answer>1</answer>` (marker 1, or yes), and
  `up` for a stair's type (`stair_type`, whose answer is a word);
- "garbage": prose with no readable answer;
- "flaky": a 503 for every odd-numbered attempt (with one request in flight
  at a time: the first attempt of each decision), else "first";
- "down": a 500 for everything;
- "slow": sleeps `delay` seconds, then "first";
- "script": each new decision (a request body not seen before) gets the
  next kind of `script`, cycling: "ok" (marker 1, True, no, up), "zero" (0
  for a selection, Unconfirmed for a confirmation, 0 for yes/no, none for a
  stair's type), "garbage",
  "e500" / "e429" (that status, then "ok" when the same body comes again),
  "slow" (sleeps `delay` seconds, past the client's timeout, then "ok" on
  the retry), "drop" (closes the connection unanswered, then "ok"). Every
  decision is tallied in `decisions` as (kind, task, answered text).
  `script` may also be a dict of such lists by task ("*" for the others),
  each cycled on its own;
- "answers": the n-th request gets `answers[n]` (a list of (prompt, text));
  its prompt must equal the request's text (the oracle-speaking test).
`die_after` = N: after N answered decisions the server stops listening
(connections are refused), as a crashed server does.
GET /v1/models lists `model`, as vLLM and SGLang do.
With `token` set, a request without `Authorization: Bearer <token>` gets 401.
"""

import base64
import hashlib
import io
import json
import math
import pathlib
import threading
import time
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

import jsonschema
from PIL import Image

SCHEMA = json.loads(
    (pathlib.Path(__file__).resolve().parents[2] / "schemas" / "vlm-chat-request.schema.json").read_text()
)


# the first sentence of each prompt template says which task it is
TASK_OF_PROMPT = [
    ("camera views below show places at the edge", "frontier_select"),
    ("about to take the stairs", "stair_select"),
    ("You check object sightings", "object_confirm"),
    ("stop searching this floor", "floor_switch"),
    ("walking toward one place for a long time", "stagnation_ban"),
    ("just reported a staircase", "stair_type"),
]

SELECTIONS = ("frontier_select", "stair_select")
STAIR_TYPE_PHRASE = next(phrase for phrase, task in TASK_OF_PROMPT if task == "stair_type")


def task_of(prompt):
    for phrase, task in TASK_OF_PROMPT:
        if phrase in prompt:
            return task
    raise ValueError(f"no task recognised in prompt {prompt[:120]!r}")


def answer_text(kind, task):
    if kind == "garbage":
        return "I could go left or right, hard to say really."
    if kind == "zero":
        value = {"object_confirm": "Unconfirmed", "stair_type": "none"}.get(task, "0")
    elif task == "stair_type":
        value = "up"
    elif task in SELECTIONS:
        value = "1"
    elif task == "object_confirm":
        value = "True"
    else:
        value = "no"
    return f"<think>Looking at the views for {task}.</think><answer>{value}</answer>"


class MockVlm:
    def __init__(self, mode="first", token=None, delay=0.0, script=None, answers=None, die_after=None,
                 model="qwen2.5-vl-7b-pigeon", client_timeout=None):
        self.mode = mode
        self.token = token
        self.delay = delay
        # a "slow" request leaves the flight when the client gives up on it
        # (its retry takes the slot), not when the mock wakes up
        self.client_timeout = client_timeout
        self.script = script or ["ok"]
        self.answers = answers or []
        self.die_after = die_after
        self.model = model
        self.decisions = []  # script mode: (kind, task, text answered) per decision
        self.pending = {}  # script mode: body hash -> (kind, task) waiting for its retry
        self.answered = 0
        self.requests = []  # (body, images as PIL sizes) of every accepted request
        self.formats = []  # PIL format of every accepted image ("PNG" or "JPEG")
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

            def do_GET(self):
                if self.path == "/v1/models":
                    mock._reply(self, 200, {"object": "list", "data": [{"id": mock.model, "object": "model"}]})
                else:
                    mock._reply(self, 404, {"error": {"message": f"no route {self.path}"}})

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
        # a request leaves the flight before its last bytes go out: the
        # client may send its next one the moment it has them
        self._land(handler)
        handler.wfile.write(data)

    def _land(self, handler):
        with self._lock:
            if getattr(handler, "in_flight", False):
                handler.in_flight = False
                self.in_flight -= 1

    def _handle(self, handler):
        handler.arrived = time.monotonic()
        with self._lock:
            self.attempts += 1
            self.in_flight += 1
            handler.in_flight = True
            self.max_in_flight = max(self.max_in_flight, self.in_flight)
        try:
            self._answer(handler)
        finally:
            self._land(handler)

    def _answer(self, handler):
        if handler.path != "/v1/chat/completions":
            return self._reply(handler, 404, {"error": {"message": f"no route {handler.path}"}})
        if self.token is not None and handler.headers.get("Authorization") != f"Bearer {self.token}":
            return self._reply(handler, 401, {"error": {"message": "bad or missing API key"}})
        raw = handler.rfile.read(int(handler.headers.get("Content-Length", 0)))
        try:
            body = json.loads(raw)
            jsonschema.validate(body, SCHEMA)
            sizes, formats = [], []
            for part in body["messages"][0]["content"]:
                if part["type"] == "image_url":
                    head, data = part["image_url"]["url"].split(",", 1)
                    img = Image.open(io.BytesIO(base64.b64decode(data)))
                    # the data URL says what the bytes are
                    assert head == f"data:image/{img.format.lower()};base64", (head, img.format)
                    img.load()
                    sizes.append(img.size)
                    formats.append(img.format)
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
        prompt = "".join(p.get("text", "") for p in body["messages"][0]["content"])
        if self.mode == "script":
            text = self._scripted(handler, raw, prompt)
            if text is None:
                return
        elif self.mode == "answers":
            with self._lock:
                n = len(self.requests)
            if n >= len(self.answers):
                self.errors.append(f"request {n} beyond the {len(self.answers)} answers")
                return self._reply(handler, 400, {"error": {"message": "no answer left"}})
            expected, text = self.answers[n]
            if expected != prompt:
                self.errors.append(f"request {n}: prompt differs from the recorded one")
        elif self.mode == "garbage":
            text = "I could go left or right, hard to say really."
        elif STAIR_TYPE_PHRASE in prompt:
            text = "<think>The steps rise away from this floor.</think><answer>up</answer>"
        else:
            text = "<think>Marker 1 leads on.</think><answer>1</answer>"
        with self._lock:
            self.requests.append((body, sizes))
            self.formats.extend(formats)
        self._answer_text(handler, body, text)

    def _scripted(self, handler, raw, prompt):
        """The text for a scripted request, or None when this attempt fails."""
        key = hashlib.sha256(raw).hexdigest()
        with self._lock:
            retry = self.pending.pop(key, None)
            if retry is None:
                task = task_of(prompt)
                if isinstance(self.script, dict):
                    cycle = self.script.get(task, self.script["*"])
                    n = sum(1 for d in self.decisions if (d[1] == task) == (task in self.script))
                else:
                    cycle, n = self.script, len(self.decisions)
                kind = cycle[n % len(cycle)]
                entry = [kind, task, None]
                self.decisions.append(entry)
                if kind in ("e500", "e429", "slow", "drop"):
                    self.pending[key] = entry
            else:
                kind, entry = "retried", retry
        if kind == "e500":
            return self._reply(handler, 500, {"error": {"message": "CUDA out of memory"}})
        if kind == "e429":
            return self._reply(handler, 429, {"error": {"message": "too many requests"}})
        if kind == "slow":
            self._outwait(handler)
            return None  # the client gave up long ago; its retry gets the answer
        if kind == "drop":
            handler.close_connection = True
            return None
        text = answer_text("ok" if kind == "retried" else kind, entry[1])
        with self._lock:
            entry[2] = text
        return text

    def _outwait(self, handler):
        """Holds a "slow" request unanswered for `delay` seconds from its
        arrival. It leaves the flight a quarter second before the client's
        own deadline, measured from its arrival here: the client's clock
        started earlier (connecting, sending), so by the deadline as the
        mock sees it the client may already have sent its next request."""
        end = handler.arrived + self.delay
        leave = end if self.client_timeout is None else min(end, handler.arrived + self.client_timeout - 0.25)
        time.sleep(max(0.0, leave - time.monotonic()))
        self._land(handler)
        time.sleep(max(0.0, end - time.monotonic()))

    def _answer_text(self, handler, body, text):
        with self._lock:
            self.answered += 1
            die = self.die_after is not None and self.answered >= self.die_after
        try:
            self._reply(handler, 200, self._completion(body, text))
        except OSError:
            pass  # the client timed out and left
        if die:
            self.die_after = None
            threading.Thread(target=self._die, daemon=True).start()

    def _die(self):
        self.server.shutdown()
        self.server.server_close()

    def _completion(self, body, text):
        choice = {"index": 0, "message": {"role": "assistant", "content": text}, "finish_reason": "stop"}
        if body.get("logprobs"):
            k = body["top_logprobs"]
            alternatives = [{"token": f"t{j}", "logprob": math.log(p), "bytes": None}
                            for j, p in enumerate(token_probabilities(k))]
            chunks = [text[i:i + 4] for i in range(0, len(text), 4)] or [""]
            choice["logprobs"] = {"content": [
                {"token": chunk, "logprob": alternatives[0]["logprob"], "bytes": None, "top_logprobs": alternatives}
                for chunk in chunks]}
        return {
            "id": f"chatcmpl-{len(self.requests)}",
            "object": "chat.completion",
            "created": 0,
            "model": body["model"],
            "choices": [choice],
            "usage": {"prompt_tokens": 100, "completion_tokens": tokens_of(text), "total_tokens": 100 + tokens_of(text)},
        }


def token_probabilities(k):
    """The top-k probabilities the mock gives every token when logprobs are
    asked for: 0.5, then halving, so some mass is always left over."""
    return [0.5 ** (j + 1) for j in range(k)]


def token_entropy(k):
    """The entropy pigeon should compute for each of the mock's tokens: the
    top k as they are, the mass they leave over as one more outcome."""
    ps = token_probabilities(k)
    rest = 1.0 - sum(ps)
    return -sum(p * math.log(p) for p in ps) - (rest * math.log(rest) if rest > 0 else 0.0)


def tokens_of(text):
    """The token count the mock reports for an answer (about four characters a token)."""
    return len(text) // 4 + 1
