"""verl reward function that scores through a running `pigeon serve`.

Use it in a verl config (see docs/integrations.md):

    reward.custom_reward_function.path=integrations/verl/pigeon_reward.py
    reward.custom_reward_function.name=compute_score
    +reward.custom_reward_function.reward_kwargs.url=http://127.0.0.1:8000

verl's reward loop schedules one asyncio task per sample and awaits this
coroutine directly, so each call is one POST /v1/reward. With aiohttp (which
verl already depends on) one pooled session per event loop is shared by all
calls, and closed when that loop shuts down (`asyncio.run` ends, or at
exit); without aiohttp the standard library's urllib runs in a worker thread.

Without a `url`, the server is `$PIGEON_REWARD_URL` (default
http://127.0.0.1:8000); a server started with `--token-env` gets the bearer
token from `$PIGEON_REWARD_TOKEN` (or the variable `token_env` names). Both
are read at each call, so a trainer may set them after importing this file.
"""

from __future__ import annotations

import asyncio
import atexit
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

DEFAULT_URL = "http://127.0.0.1:8000"
RESULT_KEYS = ("overall", "accuracy", "format")

# One pooled session per event loop, with the async generator that closes it
# when the loop shuts its generators down.
_SESSIONS: "weakref.WeakKeyDictionary[asyncio.AbstractEventLoop, tuple[Any, Any]]" = weakref.WeakKeyDictionary()


class PigeonRewardError(RuntimeError):
    """The server refused the sample (4xx) or stayed unreachable after all retries."""


async def compute_score(
    data_source: str,
    solution_str: str,
    ground_truth: Any,
    extra_info: dict[str, Any] | None = None,
    url: str | None = None,
    timeout: float = 60.0,
    retries: int = 5,
    backoff: float = 0.5,
    format_weight: float | None = None,
    config: dict[str, Any] | None = None,
    max_connections: int = 64,
    use_aiohttp: bool = True,
    token: str | None = None,
    token_env: str = "PIGEON_REWARD_TOKEN",
    **_ignored: Any,
) -> dict[str, float]:
    """Score one verl sample: `{"score", "overall", "accuracy", "format"}`, the same keys every time.

    `score` (what verl puts on the last response token) equals `overall`.
    ground_truth: `reward_model.ground_truth`, the pigeon answer JSON (string or dict).
    Retries connection errors and 5xx with exponential backoff; a 4xx raises
    PigeonRewardError at once (a malformed ground truth will not get better).
    url: default `$PIGEON_REWARD_URL`, else http://127.0.0.1:8000.
    token: the server's bearer token (`pigeon serve --token-env`); default
        `$PIGEON_REWARD_TOKEN` (`token_env` names another variable).
    """
    endpoint = _endpoint(url or os.environ.get("PIGEON_REWARD_URL") or DEFAULT_URL, "/v1/reward")
    headers = _headers(token if token is not None else os.environ.get(token_env))
    body: dict[str, Any] = {"response": solution_str, "ground_truth": ground_truth}
    overrides = dict(config or {})
    if format_weight is not None:
        overrides["format_weight"] = float(format_weight)
    if overrides:
        body["config"] = overrides
    data = _encode(body)
    if aiohttp is not None and use_aiohttp:
        result = await _post_aiohttp(endpoint, data, headers, timeout, retries, backoff, max_connections)
    else:
        result = await asyncio.to_thread(_post_urllib, endpoint, data, headers, timeout, retries, backoff)
    scores = {key: float(result[key]) for key in RESULT_KEYS}
    return {"score": scores["overall"], **scores}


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


def _delay(attempt: int, backoff: float, retry_after: str | None) -> float:
    delay = min(30.0, backoff * (2**attempt))
    if retry_after and retry_after.isdigit():
        delay = max(delay, float(retry_after))
    return delay


async def _session(max_connections: int) -> Any:
    loop = asyncio.get_running_loop()
    entry = _SESSIONS.get(loop)
    if entry is not None and not entry[0].closed:
        return entry[0]
    connector = aiohttp.TCPConnector(limit=max_connections)
    session = aiohttp.ClientSession(connector=connector)
    # An async generator started in this loop is closed by the loop's
    # shutdown_asyncgens() (which asyncio.run calls before closing the loop);
    # its `finally` closes the session then, so no "Unclosed client session"
    # is reported when the loop goes away.
    closer = _close_at_loop_shutdown(session)
    await closer.__anext__()
    _SESSIONS[loop] = (session, closer)
    return session


async def _close_at_loop_shutdown(session: Any):
    try:
        yield
    finally:
        if not session.closed:
            await session.close()


async def close_sessions() -> None:
    """Close the pooled aiohttp session of the running event loop (optional; it is closed at loop shutdown)."""
    entry = _SESSIONS.pop(asyncio.get_running_loop(), None)
    if entry is not None:
        await entry[1].aclose()


@atexit.register
def _close_sessions_at_exit() -> None:
    """Close the sessions of loops still open at exit (a loop that was run,
    stopped and never closed, as a Ray actor's may be)."""
    for loop, (session, closer) in list(_SESSIONS.items()):
        if session.closed or loop.is_closed():
            continue
        try:
            # Closing the generator runs its `finally`, which closes the session.
            if loop.is_running():
                asyncio.run_coroutine_threadsafe(closer.aclose(), loop).result(timeout=5)
            else:
                loop.run_until_complete(closer.aclose())
        except Exception:  # exiting anyway: nothing better to do with it
            pass
    _SESSIONS.clear()


async def _post_aiohttp(
    endpoint: str,
    data: bytes,
    headers: dict[str, str],
    timeout: float,
    retries: int,
    backoff: float,
    max_connections: int,
) -> dict[str, Any]:
    session = await _session(max_connections)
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


def _post_urllib(
    endpoint: str, data: bytes, headers: dict[str, str], timeout: float, retries: int, backoff: float
) -> dict[str, Any]:
    last_error = "no attempt made"
    for attempt in range(max(0, int(retries)) + 1):
        retry_after = None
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
        except (urllib.error.URLError, ConnectionError, TimeoutError, OSError) as err:
            last_error = str(err)
        if attempt < retries:
            time.sleep(_delay(attempt, backoff, retry_after))
    raise PigeonRewardError(f"{endpoint} unreachable after {retries + 1} attempts: {last_error}")
