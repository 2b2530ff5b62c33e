"""TRL GRPOTrainer reward function that scores through a running `pigeon serve`.

    from pigeon_reward import pigeon_reward            # server at $PIGEON_REWARD_URL or 127.0.0.1:8000
    trainer = GRPOTrainer(..., reward_funcs=[pigeon_reward])  # token from $PIGEON_REWARD_TOKEN, if any

    # or with explicit settings:
    from pigeon_reward import make_pigeon_reward
    reward = make_pigeon_reward(url="http://10.0.0.5:8000", timeout=120)

The dataset needs an `answer` column (the pigeon answer JSON); TRL passes it,
repeated once per generation, as the `answer` keyword. Completions may be plain
strings (standard format) or assistant message lists (conversational format);
a message that TRL parsed with a response template (`{"role": "assistant",
"reasoning_content": ..., "content": ...}`) is put back together as
`<think>reasoning</think>content`, so that the server scores what the model
wrote. `$PIGEON_REWARD_URL` and `$PIGEON_REWARD_TOKEN` are read at each call,
not at import. Only the standard library is used.
"""

from __future__ import annotations

import json
import os
import time
import urllib.error
import urllib.parse
import urllib.request
from typing import Any, Callable

DEFAULT_URL = "http://127.0.0.1:8000"


class PigeonRewardError(RuntimeError):
    """The server refused the batch (4xx) or stayed unreachable after all retries."""


def completion_text(completion: Any, think_tag: str = "think") -> str:
    """The text of one TRL completion: a str, or the assistant messages of a conversational one.

    A message with `reasoning_content` (TRL's `parse_response`, used when the
    tokenizer has a response template: TRL adds one for Qwen2.5 and Qwen3 chat
    templates, and it is saved into checkpoints) has had the reasoning block
    cut out of `content`; it is put back as `<think>\\n...\\n</think>\\n\\n`
    before the content (the tag is `think_tag`, the server's `[reward]
    think_tag`), as the chat template renders it.
    """
    if isinstance(completion, str):
        return completion
    if isinstance(completion, dict):
        completion = [completion]
    parts: list[str] = []
    for message in completion or []:
        if not isinstance(message, dict) or message.get("role", "assistant") != "assistant":
            continue
        reasoning = message.get("reasoning_content")
        if isinstance(reasoning, str) and reasoning:
            parts.append(f"<{think_tag}>\n{reasoning}\n</{think_tag}>\n\n")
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
    token: str | None = None,
    token_env: str = "PIGEON_REWARD_TOKEN",
    think_tag: str | None = None,
    **kwargs: Any,
) -> list[float]:
    """`overall` reward of each completion, in order.

    url: default `$PIGEON_REWARD_URL`, else http://127.0.0.1:8000.
    token: the server's bearer token (`pigeon serve --token-env`); default
        `$PIGEON_REWARD_TOKEN` (`token_env` names another variable).
    think_tag: the reasoning tag to rebuild a parsed completion's
        `reasoning_content` with; default `config["think_tag"]`, else "think".
    When TRL passes `log_metric` (TRL >= 1.0), the batch means of `accuracy`
    and `format` are logged as `pigeon/accuracy` and `pigeon/format`.
    """
    if len(completions) != len(answer):
        raise PigeonRewardError(f"{len(completions)} completions but {len(answer)} answers")
    endpoint = _endpoint(url or os.environ.get("PIGEON_REWARD_URL") or DEFAULT_URL, "/v1/rewards")
    headers = _headers(token if token is not None else os.environ.get(token_env))
    tag = think_tag or (config or {}).get("think_tag") or "think"
    body: dict[str, Any] = {
        "items": [{"response": completion_text(c, tag), "ground_truth": a} for c, a in zip(completions, answer)]
    }
    overrides = dict(config or {})
    if format_weight is not None:
        overrides["format_weight"] = float(format_weight)
    if overrides:
        body["config"] = overrides
    results = _post_json(endpoint, body, headers, timeout, retries, backoff).get("results")
    if not isinstance(results, list) or len(results) != len(completions):
        raise PigeonRewardError(f"{endpoint} returned {len(results or [])} results for {len(completions)} items")
    log_metric = kwargs.get("log_metric")
    if callable(log_metric) and results:
        for key in ("accuracy", "format"):
            log_metric(f"pigeon/{key}", sum(float(r[key]) for r in results) / len(results))
    return [float(r["overall"]) for r in results]


def make_pigeon_reward(**settings: Any) -> Callable[..., list[float]]:
    """`pigeon_reward` with fixed url/timeout/retries/config/token; named `pigeon_reward` for TRL's logs."""

    def reward(prompts: list[Any], completions: list[Any], answer: list[Any], **kwargs: Any) -> list[float]:
        return pigeon_reward(prompts, completions, answer, **{**kwargs, **settings})

    reward.__name__ = "pigeon_reward"
    return reward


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
