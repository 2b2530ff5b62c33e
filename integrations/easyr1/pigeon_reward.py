"""EasyR1 reward function that scores through a running `pigeon serve`.

Use it in an EasyR1 config (see docs/integrations.md):

    worker:
      reward:
        reward_function: ./integrations/easyr1/pigeon_reward.py:compute_score
        reward_function_kwargs:
          url: http://127.0.0.1:8000

EasyR1 loads this file inside its reward Ray actor and calls `compute_score`
once per reward computation with the whole batch (rollout_batch_size x n items,
e.g. 2,560). Only the standard library is used, so nothing has to be installed
in the actor's environment.

Without a `url`, the server is `$PIGEON_REWARD_URL` (default
http://127.0.0.1:8000); a server started with `--token-env` gets the bearer
token from `$PIGEON_REWARD_TOKEN` (or the variable `token_env` names). Both
are read at each call, so a trainer may set them after importing this file.
"""

from __future__ import annotations

import json
import os
import time
import urllib.error
import urllib.parse
import urllib.request
from typing import Any

REWARD_NAME = "pigeon"
REWARD_TYPE = "batch"

DEFAULT_URL = "http://127.0.0.1:8000"
RESULT_KEYS = ("overall", "accuracy", "format")


class PigeonRewardError(RuntimeError):
    """The server refused the batch (4xx) or stayed unreachable after all retries."""


def compute_score(
    reward_inputs: list[dict[str, Any]],
    url: str | None = None,
    timeout: float = 300.0,
    retries: int = 5,
    backoff: float = 1.0,
    format_weight: float | None = None,
    config: dict[str, Any] | None = None,
    chunk_size: int = 8192,
    token: str | None = None,
    token_env: str = "PIGEON_REWARD_TOKEN",
    **_ignored: Any,
) -> list[dict[str, float]]:
    """Score an EasyR1 batch; one `{"overall", "accuracy", "format"}` per input, in order.

    reward_inputs: EasyR1's `RewardInput` dicts (`response`, `response_length`,
        `ground_truth`); `ground_truth` is the dataset's `answer` column (the
        pigeon answer JSON, as a string or already decoded).
    url: the server's base URL (or the full `/v1/rewards` URL); default
        `$PIGEON_REWARD_URL`, else http://127.0.0.1:8000.
    timeout: seconds per HTTP request.
    retries: extra attempts on connection errors and 5xx answers, with
        exponential backoff starting at `backoff` seconds (a 503's Retry-After
        is honoured). A 4xx is never retried: it means a malformed ground truth.
    format_weight: overrides the server's format weight w in
        overall = (1 - w) * accuracy + w * format.
    config: any other `[reward]` keys to override for this batch.
    chunk_size: items per HTTP request, so huge validation batches stay under
        the server's body limit.
    token: the server's bearer token (`pigeon serve --token-env`); default
        `$PIGEON_REWARD_TOKEN` (`token_env` names another variable). Better
        in the environment than in a config file.
    """
    endpoint = _endpoint(url or os.environ.get("PIGEON_REWARD_URL") or DEFAULT_URL, "/v1/rewards")
    headers = _headers(token if token is not None else os.environ.get(token_env))
    overrides = dict(config or {})
    if format_weight is not None:
        overrides["format_weight"] = float(format_weight)
    results: list[dict[str, float]] = []
    step = max(1, int(chunk_size))
    for start in range(0, len(reward_inputs), step):
        chunk = reward_inputs[start : start + step]
        body: dict[str, Any] = {
            "items": [{"response": item["response"], "ground_truth": item["ground_truth"]} for item in chunk]
        }
        if overrides:
            body["config"] = overrides
        answer = _post_json(endpoint, body, headers, timeout, retries, backoff)
        scored = answer.get("results")
        if not isinstance(scored, list) or len(scored) != len(chunk):
            raise PigeonRewardError(f"{endpoint} returned {len(scored or [])} results for {len(chunk)} items")
        results.extend({key: float(r[key]) for key in RESULT_KEYS} for r in scored)
    return results


def _endpoint(url: str, path: str) -> str:
    parts = urllib.parse.urlsplit(url)
    if parts.path in ("", "/"):
        return urllib.parse.urlunsplit(parts._replace(path=path))
    return url


def _headers(token: str | None) -> dict[str, str]:
    headers = {"Content-Type": "application/json"}
    if token and token.strip():
        headers["Authorization"] = f"Bearer {token.strip()}"
    return headers


def _encode(body: dict[str, Any]) -> bytes:
    """The body as UTF-8 JSON. A string with lone surrogates (from
    `surrogateescape` decoding) cannot be UTF-8: it is sent with \\u escapes
    instead, which the server reads as U+FFFD."""
    try:
        return json.dumps(body, default=_json_default, ensure_ascii=False).encode("utf-8")
    except UnicodeEncodeError:
        return json.dumps(body, default=_json_default).encode("ascii")


def _json_default(value: Any) -> Any:
    # Ground truths read from Parquet may hold numpy scalars or arrays.
    if hasattr(value, "tolist"):
        return value.tolist()
    if isinstance(value, bytes):
        return value.decode("utf-8", "replace")
    raise TypeError(f"cannot send {type(value).__name__} to the reward server")


def _post_json(
    endpoint: str, body: dict[str, Any], headers: dict[str, str], timeout: float, retries: int, backoff: float
) -> dict[str, Any]:
    data = _encode(body)
    last_error = "no attempt made"
    for attempt in range(max(0, int(retries)) + 1):
        delay = min(30.0, backoff * (2**attempt))
        request = urllib.request.Request(endpoint, data=data, method="POST", headers=headers)
        try:
            with urllib.request.urlopen(request, timeout=timeout) as response:
                return json.loads(response.read())
        except urllib.error.HTTPError as err:
            detail = err.read().decode("utf-8", "replace")
            if err.code < 500:
                raise PigeonRewardError(f"{endpoint} answered {err.code}: {detail}") from None
            last_error = f"{err.code}: {detail}"
            retry_after = err.headers.get("Retry-After") if err.headers else None
            if retry_after and retry_after.isdigit():
                delay = max(delay, float(retry_after))
        except (urllib.error.URLError, ConnectionError, TimeoutError, OSError) as err:
            last_error = str(err)
        if attempt < retries:
            time.sleep(delay)
    raise PigeonRewardError(f"{endpoint} unreachable after {retries + 1} attempts: {last_error}")
