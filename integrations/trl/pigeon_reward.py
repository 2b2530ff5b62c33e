"""TRL GRPOTrainer reward function that scores through a running `pigeon serve`.

    from pigeon_reward import pigeon_reward            # server at $PIGEON_REWARD_URL or 127.0.0.1:8000
    trainer = GRPOTrainer(..., reward_funcs=[pigeon_reward])

    # or with explicit settings:
    from pigeon_reward import make_pigeon_reward
    reward = make_pigeon_reward(url="http://10.0.0.5:8000", timeout=120)

The dataset needs an `answer` column (the pigeon answer JSON); TRL passes it,
repeated once per generation, as the `answer` keyword. Completions may be plain
strings (standard format) or assistant message lists (conversational format).
Only the standard library is used.
"""

from __future__ import annotations

import json
import os
import time
import urllib.error
import urllib.parse
import urllib.request
from typing import Any, Callable

DEFAULT_URL = os.environ.get("PIGEON_REWARD_URL", "http://127.0.0.1:8000")


class PigeonRewardError(RuntimeError):
    """The server refused the batch (4xx) or stayed unreachable after all retries."""


def completion_text(completion: Any) -> str:
    """The text of one TRL completion: a str, or the assistant messages of a conversational one."""
    if isinstance(completion, str):
        return completion
    if isinstance(completion, dict):
        completion = [completion]
    parts: list[str] = []
    for message in completion or []:
        if not isinstance(message, dict) or message.get("role", "assistant") != "assistant":
            continue
        content = message.get("content", "")
        if isinstance(content, str):
            parts.append(content)
        elif isinstance(content, list):
            parts.extend(
                block.get("text", "") for block in content if isinstance(block, dict) and block.get("type") == "text"
            )
    return "".join(parts)


def pigeon_reward(
    prompts: list[Any],
    completions: list[Any],
    answer: list[Any],
    url: str | None = None,
    timeout: float = 300.0,
    retries: int = 5,
    backoff: float = 1.0,
    format_weight: float | None = None,
    config: dict[str, Any] | None = None,
    **kwargs: Any,
) -> list[float]:
    """`overall` reward of each completion, in order.

    When TRL passes `log_metric` (TRL >= 1.0), the batch means of `accuracy`
    and `format` are logged as `pigeon/accuracy` and `pigeon/format`.
    """
    if len(completions) != len(answer):
        raise PigeonRewardError(f"{len(completions)} completions but {len(answer)} answers")
    endpoint = _endpoint(url or DEFAULT_URL, "/v1/rewards")
    body: dict[str, Any] = {
        "items": [{"response": completion_text(c), "ground_truth": a} for c, a in zip(completions, answer)]
    }
    overrides = dict(config or {})
    if format_weight is not None:
        overrides["format_weight"] = float(format_weight)
    if overrides:
        body["config"] = overrides
    results = _post_json(endpoint, body, timeout, retries, backoff).get("results")
    if not isinstance(results, list) or len(results) != len(completions):
        raise PigeonRewardError(f"{endpoint} returned {len(results or [])} results for {len(completions)} items")
    log_metric = kwargs.get("log_metric")
    if callable(log_metric) and results:
        for key in ("accuracy", "format"):
            log_metric(f"pigeon/{key}", sum(float(r[key]) for r in results) / len(results))
    return [float(r["overall"]) for r in results]


def make_pigeon_reward(**settings: Any) -> Callable[..., list[float]]:
    """`pigeon_reward` with fixed url/timeout/retries/config; named `pigeon_reward` for TRL's logs."""

    def reward(prompts: list[Any], completions: list[Any], answer: list[Any], **kwargs: Any) -> list[float]:
        return pigeon_reward(prompts, completions, answer, **{**kwargs, **settings})

    reward.__name__ = "pigeon_reward"
    return reward


def _endpoint(url: str, path: str) -> str:
    parts = urllib.parse.urlsplit(url)
    if parts.path in ("", "/"):
        return urllib.parse.urlunsplit(parts._replace(path=path))
    return url


def _json_default(value: Any) -> Any:
    if hasattr(value, "tolist"):
        return value.tolist()
    if isinstance(value, bytes):
        return value.decode("utf-8", "replace")
    raise TypeError(f"cannot send {type(value).__name__} to the reward server")


def _post_json(endpoint: str, body: dict[str, Any], timeout: float, retries: int, backoff: float) -> dict[str, Any]:
    data = json.dumps(body, default=_json_default, ensure_ascii=False).encode("utf-8")
    last_error = "no attempt made"
    for attempt in range(max(0, int(retries)) + 1):
        delay = min(30.0, backoff * (2**attempt))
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
            if retry_after and retry_after.isdigit():
                delay = max(delay, float(retry_after))
        except (urllib.error.URLError, ConnectionError, TimeoutError, OSError) as err:
            last_error = str(err)
        if attempt < retries:
            time.sleep(delay)
    raise PigeonRewardError(f"{endpoint} unreachable after {retries + 1} attempts: {last_error}")
