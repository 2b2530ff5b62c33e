"""verl reward function that scores through a running `pigeon serve`.

Use it in a verl config (see docs/integrations.md):

    reward.custom_reward_function.path=integrations/verl/pigeon_reward.py
    reward.custom_reward_function.name=compute_score
    +reward.custom_reward_function.reward_kwargs.url=http://127.0.0.1:8000

verl's reward loop schedules one asyncio task per sample and awaits this
coroutine directly, so each call is one POST /v1/reward. With aiohttp (which
verl already depends on) one pooled session per event loop is shared by all
calls; without it the standard library's urllib runs in a worker thread.
"""

from __future__ import annotations

import asyncio
import json
import os
import time
import urllib.error
import urllib.parse
import urllib.request
import weakref
from typing import Any

try:
    import aiohttp
except ImportError:  # the urllib fallback below needs nothing else
    aiohttp = None

DEFAULT_URL = os.environ.get("PIGEON_REWARD_URL", "http://127.0.0.1:8000")
RESULT_KEYS = ("overall", "accuracy", "format")

_SESSIONS: "weakref.WeakKeyDictionary[asyncio.AbstractEventLoop, Any]" = weakref.WeakKeyDictionary()


class PigeonRewardError(RuntimeError):
    """The server refused the sample (4xx) or stayed unreachable after all retries."""


async def compute_score(
    data_source: str,
    solution_str: str,
    ground_truth: Any,
    extra_info: dict[str, Any] | None = None,
    url: str = DEFAULT_URL,
    timeout: float = 60.0,
    retries: int = 5,
    backoff: float = 0.5,
    format_weight: float | None = None,
    config: dict[str, Any] | None = None,
    max_connections: int = 64,
    use_aiohttp: bool = True,
    **_ignored: Any,
) -> dict[str, float]:
    """Score one verl sample: `{"score", "overall", "accuracy", "format"}`, the same keys every time.

    `score` (what verl puts on the last response token) equals `overall`.
    ground_truth: `reward_model.ground_truth`, the pigeon answer JSON (string or dict).
    Retries connection errors and 5xx with exponential backoff; a 4xx raises
    PigeonRewardError at once (a malformed ground truth will not get better).
    """
    endpoint = _endpoint(url, "/v1/reward")
    body: dict[str, Any] = {"response": solution_str, "ground_truth": ground_truth}
    overrides = dict(config or {})
    if format_weight is not None:
        overrides["format_weight"] = float(format_weight)
    if overrides:
        body["config"] = overrides
    data = json.dumps(body, default=_json_default, ensure_ascii=False).encode("utf-8")
    if aiohttp is not None and use_aiohttp:
        result = await _post_aiohttp(endpoint, data, timeout, retries, backoff, max_connections)
    else:
        result = await asyncio.to_thread(_post_urllib, endpoint, data, timeout, retries, backoff)
    scores = {key: float(result[key]) for key in RESULT_KEYS}
    return {"score": scores["overall"], **scores}


def _endpoint(url: str, path: str) -> str:
    parts = urllib.parse.urlsplit(url)
    if parts.path in ("", "/"):
        return urllib.parse.urlunsplit(parts._replace(path=path))
    return url


def _json_default(value: Any) -> Any:
    # Ground truths read from Parquet may hold numpy scalars or arrays.
    if hasattr(value, "tolist"):
        return value.tolist()
    if isinstance(value, bytes):
        return value.decode("utf-8", "replace")
    raise TypeError(f"cannot send {type(value).__name__} to the reward server")


def _delay(attempt: int, backoff: float, retry_after: str | None) -> float:
    delay = min(30.0, backoff * (2**attempt))
    if retry_after and retry_after.isdigit():
        delay = max(delay, float(retry_after))
    return delay


def _session(max_connections: int) -> Any:
    loop = asyncio.get_running_loop()
    session = _SESSIONS.get(loop)
    if session is None or session.closed:
        connector = aiohttp.TCPConnector(limit=max_connections)
        session = aiohttp.ClientSession(connector=connector)
        _SESSIONS[loop] = session
    return session


async def close_sessions() -> None:
    """Close the pooled aiohttp session of the running event loop (optional; for clean shutdowns)."""
    session = _SESSIONS.pop(asyncio.get_running_loop(), None)
    if session is not None:
        await session.close()


async def _post_aiohttp(
    endpoint: str, data: bytes, timeout: float, retries: int, backoff: float, max_connections: int
) -> dict[str, Any]:
    session = _session(max_connections)
    headers = {"Content-Type": "application/json"}
    last_error = "no attempt made"
    for attempt in range(max(0, int(retries)) + 1):
        retry_after = None
        try:
            async with session.post(
                endpoint, data=data, headers=headers, timeout=aiohttp.ClientTimeout(total=timeout)
            ) as response:
                text = await response.text()
                if response.status < 400:
                    return json.loads(text)
                if response.status < 500:
                    raise PigeonRewardError(f"{endpoint} answered {response.status}: {text}")
                last_error = f"{response.status}: {text}"
                retry_after = response.headers.get("Retry-After")
        except (aiohttp.ClientError, asyncio.TimeoutError, OSError) as err:
            last_error = str(err) or type(err).__name__
        if attempt < retries:
            await asyncio.sleep(_delay(attempt, backoff, retry_after))
    raise PigeonRewardError(f"{endpoint} unreachable after {retries + 1} attempts: {last_error}")


def _post_urllib(endpoint: str, data: bytes, timeout: float, retries: int, backoff: float) -> dict[str, Any]:
    last_error = "no attempt made"
    for attempt in range(max(0, int(retries)) + 1):
        retry_after = None
        request = urllib.request.Request(
            endpoint, data=data, method="POST", headers={"Content-Type": "application/json"}
        )
        try:
            with urllib.request.urlopen(request, timeout=timeout) as response:
                return json.loads(response.read())
        except urllib.error.HTTPError as err:
            detail = err.read().decode("utf-8", "replace")
            if err.code < 500:
                raise PigeonRewardError(f"{endpoint} answered {err.code}: {detail}") from None
            last_error = f"{err.code}: {detail}"
            retry_after = err.headers.get("Retry-After") if err.headers else None
        except (urllib.error.URLError, ConnectionError, TimeoutError, OSError) as err:
            last_error = str(err)
        if attempt < retries:
            time.sleep(_delay(attempt, backoff, retry_after))
    raise PigeonRewardError(f"{endpoint} unreachable after {retries + 1} attempts: {last_error}")
