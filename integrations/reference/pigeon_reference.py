"""Pure-Python reference scorer for pigeon's verifiable rewards (docs/rewards.md).

Standard library only. It implements the same rules as the Rust engine
(``src/reward``) and gives the same numbers on every golden vector in
``reward-tests/golden.jsonl``; it is the parity oracle of the test suite and
the baseline of ``pigeon bench reward``. The rules and every edge-case
decision are written down in ``docs/rewards.md``.

    >>> score("<think>near</think><answer>2</answer>",
    ...       '{"v":1,"task":"frontier_select","candidates":[1,2],"distances":[4.0,1.0]}')
    {'overall': 1.0, 'accuracy': 1.0, 'format': 1.0}

A malformed target raises :class:`AnswerError` (a ``ValueError``) whose
``field`` names the offending field (``"distances[2]"``, ``"task"``, ``"v"``;
``"$"`` for the document as a whole). A model response never raises.
"""

from __future__ import annotations

import json
import math
import re
import struct

ANSWER_VERSION = 1
DEFAULT_PRESENT_THRESHOLD = 0.01
DEFAULT_ABSENT_THRESHOLD = 0.0005
MAX_MARKER_ID = 2**32 - 1
MAX_COUNT = 2**64 - 1

TASKS = ("frontier_select", "stair_select", "object_confirm", "floor_switch", "stagnation_ban", "stair_type")
TASK_FIELDS = {
    "frontier_select": ("candidates", "distances"),
    "stair_select": ("candidates", "distances"),
    "object_confirm": ("pixel_count", "image_pixels", "present_threshold", "absent_threshold"),
    "floor_switch": ("should_switch",),
    "stagnation_ban": ("should_ban",),
    "stair_type": ("stair",),
}
STAIR_WAYS = ("up", "down", "none")
SELECTION_MODES = ("soft", "binary", "random")
DEFAULT_CONFIG = {
    "format_weight": 0.1,
    "think_tag": "think",
    "answer_tag": "answer",
    "selection_mode": "soft",
}

MARKER_ID_RULE = "must be a marker id (an integer from 1 to 4294967295)"
DISTANCE_RULE = "must be a non-negative number of metres, or null if unreachable"


class AnswerError(ValueError):
    """A ground-truth target that cannot be used; ``field`` is the path at fault."""

    def __init__(self, field: str, message: str):
        super().__init__(message)
        self.field = field


class ConfigError(ValueError):
    """A reward config setting that cannot be used; ``key`` names it."""

    def __init__(self, key: str, message: str):
        super().__init__(f"reward config `{key}`: {message}")
        self.key = key


# --------------------------------------------------------------------------- targets


def _field_error(field: str, message: str) -> AnswerError:
    return AnswerError(field, f"answer field `{field}`: {message}")


def _reject_constant(name: str):
    raise AnswerError("$", f"answer is not valid JSON: {name} is not a JSON number")


def _finite_float(text: str) -> float:
    value = float(text)
    if math.isinf(value):
        raise AnswerError("$", f"answer is not valid JSON: number out of range: {text}")
    return value


def _bounded_int(text: str) -> int:
    # serde_json reads an integer beyond u64 as a float, and one beyond any
    # float as an error; match that so both scorers reject the same documents.
    value = int(text)
    if abs(value) > 1.7976931348623157e308:
        raise AnswerError("$", f"answer is not valid JSON: number out of range: {text[:40]}")
    return value


def _is_int(x) -> bool:
    return isinstance(x, int) and not isinstance(x, bool)


def _is_number(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool)


MAX_NESTING = 127  # serde_json's recursion limit: 128 nested arrays/objects are refused


def _nesting_depth(text: str) -> int:
    depth = deepest = 0
    in_string = escaped = False
    for ch in text:
        if in_string:
            if escaped:
                escaped = False
            elif ch == "\\":
                escaped = True
            elif ch == '"':
                in_string = False
        elif ch == '"':
            in_string = True
        elif ch in "[{":
            depth += 1
            deepest = max(deepest, depth)
        elif ch in "]}":
            depth -= 1
    return deepest


def _all_strings_encodable(value) -> bool:
    if isinstance(value, str):
        try:
            value.encode("utf-8")
        except UnicodeEncodeError:
            return False
        return True
    if isinstance(value, list):
        return all(map(_all_strings_encodable, value))
    if isinstance(value, dict):
        return all(_all_strings_encodable(k) and _all_strings_encodable(v) for k, v in value.items())
    return True


def parse_answer(text: str) -> dict:
    """Parse and check a target document; checks run in the Rust engine's order."""
    if text.count("[") + text.count("{") > MAX_NESTING and _nesting_depth(text) > MAX_NESTING:
        raise AnswerError("$", "answer is not valid JSON: recursion limit exceeded")
    try:
        doc = json.loads(
            text, parse_constant=_reject_constant, parse_float=_finite_float, parse_int=_bounded_int
        )
    except AnswerError:
        raise
    except (ValueError, TypeError, RecursionError) as e:
        raise AnswerError("$", f"answer is not valid JSON: {e}") from None
    if "\\u" in text and not _all_strings_encodable(doc):
        # serde_json refuses an escaped lone surrogate ("\ud800"); Python keeps it.
        raise AnswerError("$", "answer is not valid JSON: lone surrogate in a \\u escape")
    if not isinstance(doc, dict):
        raise _field_error("$", "must be a JSON object")

    if "v" not in doc:
        raise _field_error("v", "is required (the answer format version, 1)")
    v = doc["v"]
    if not (_is_int(v) and 0 <= v <= MAX_COUNT):
        raise _field_error("v", "must be the integer 1")
    if v > ANSWER_VERSION:
        raise AnswerError("v", f"answer version {v} is newer than this scorer ({ANSWER_VERSION})")
    if v < 1:
        raise _field_error("v", "must be the integer 1")

    names = ", ".join(TASKS)
    if "task" not in doc:
        raise _field_error("task", f"is required (one of {names})")
    task = doc["task"]
    if not isinstance(task, str):
        raise _field_error("task", f"must be a string (one of {names})")
    if task not in TASK_FIELDS:
        raise _field_error("task", f"unknown task `{task}` (expected one of {names})")

    allowed = {"v", "task", "goal", *TASK_FIELDS[task]}
    unknown = [k for k in doc if k not in allowed]
    if unknown:
        # Smallest name first, as the Rust engine reports it (code-point order).
        # An empty key would give an empty path; name it as the JSON `""`.
        raise _field_error(min(unknown) or '""', f"is not a field of a {task} answer")

    goal = doc.get("goal")
    if goal is not None and not isinstance(goal, str):
        raise _field_error("goal", "must be a string (a category name)")

    answer = {"task": task, "goal": goal}
    if task in ("frontier_select", "stair_select"):
        answer.update(_read_selection(doc))
        _validate_selection(answer)
    elif task == "object_confirm":
        answer.update(_read_confirmation(doc))
        _validate_confirmation(answer)
    elif task == "stair_type":
        if "stair" not in doc:
            raise _field_error("stair", "is required")
        if not (isinstance(doc["stair"], str) and doc["stair"] in STAIR_WAYS):
            raise _field_error("stair", 'must be "up", "down" or "none"')
        answer["stair"] = doc["stair"]
    else:
        field = TASK_FIELDS[task][0]
        if field not in doc:
            raise _field_error(field, "is required")
        if not isinstance(doc[field], bool):
            raise _field_error(field, "must be true or false")
        answer["truth"] = doc[field]
    return answer


def _read_selection(doc: dict) -> dict:
    if "candidates" not in doc:
        raise _field_error("candidates", "is required")
    ids = doc["candidates"]
    if not isinstance(ids, list):
        raise _field_error("candidates", "must be an array of marker ids")
    for i, c in enumerate(ids):
        if not (_is_int(c) and 0 <= c <= MAX_MARKER_ID):
            raise _field_error(f"candidates[{i}]", MARKER_ID_RULE)
    if "distances" not in doc:
        raise _field_error("distances", "is required")
    ds = doc["distances"]
    if not isinstance(ds, list):
        raise _field_error("distances", "must be an array of metres (or null), one per candidate")
    distances = []
    for i, d in enumerate(ds):
        if d is None:
            distances.append(None)
        elif _is_number(d):
            distances.append(float(d))
        else:
            raise _field_error(f"distances[{i}]", DISTANCE_RULE)
    return {"candidates": list(ids), "distances": distances}


def _validate_selection(answer: dict) -> None:
    ids, ds = answer["candidates"], answer["distances"]
    if not ids:
        raise _field_error("candidates", "must not be empty")
    seen = set()
    for i, c in enumerate(ids):
        if c == 0:
            raise _field_error(f"candidates[{i}]", MARKER_ID_RULE)
        if c in seen:
            raise _field_error(f"candidates[{i}]", f"repeats marker id {c}")
        seen.add(c)
    if len(ds) != len(ids):
        raise _field_error("distances", f"has {len(ds)} entries but candidates has {len(ids)}")
    for i, d in enumerate(ds):
        if d is not None and not (math.isfinite(d) and d >= 0.0):
            raise _field_error(f"distances[{i}]", DISTANCE_RULE)


def _read_count(doc: dict, field: str) -> int:
    if field not in doc:
        raise _field_error(field, "is required")
    n = doc[field]
    if not (_is_int(n) and 0 <= n <= MAX_COUNT):
        raise _field_error(field, "must be a non-negative integer (pixels)")
    return n


def _read_fraction(doc: dict, field: str, default: float) -> float:
    if field not in doc:
        return default
    x = doc[field]
    if not _is_number(x):
        raise _field_error(field, "must be a number (a fraction of the view)")
    return float(x)


def _read_confirmation(doc: dict) -> dict:
    return {
        "pixel_count": _read_count(doc, "pixel_count"),
        "image_pixels": _read_count(doc, "image_pixels"),
        "present_threshold": _read_fraction(doc, "present_threshold", DEFAULT_PRESENT_THRESHOLD),
        "absent_threshold": _read_fraction(doc, "absent_threshold", DEFAULT_ABSENT_THRESHOLD),
    }


def _validate_confirmation(c: dict) -> None:
    if c["image_pixels"] == 0:
        raise _field_error("image_pixels", "must be at least 1")
    p, a = c["present_threshold"], c["absent_threshold"]
    if not (math.isfinite(p) and 0.0 < p <= 1.0):
        raise _field_error("present_threshold", "must be a fraction of the view in (0, 1]")
    if not (math.isfinite(a) and 0.0 <= a < 1.0):
        raise _field_error("absent_threshold", "must be a fraction of the view in [0, 1)")
    if c["pixel_count"] > c["image_pixels"]:
        raise _field_error(
            "pixel_count",
            f"is {c['pixel_count']} but a view has only {c['image_pixels']} pixels",
        )
    if a >= p:
        raise _field_error("absent_threshold", f"must be below present_threshold ({p})")


# --------------------------------------------------------------------------- config

_TAG_NAME = re.compile(r"[A-Za-z0-9_.:-]+")


def make_config(config: dict | None = None) -> dict:
    """Defaults overlaid with ``config`` (the ``[reward]`` table), validated."""
    cfg = dict(DEFAULT_CONFIG)
    for key, value in (config or {}).items():
        if key not in DEFAULT_CONFIG:
            raise ConfigError(key, "unknown key")
        cfg[key] = value
    w = cfg["format_weight"]
    if not (_is_number(w) and math.isfinite(w) and 0.0 <= w <= 1.0):
        raise ConfigError("format_weight", f"must be between 0 and 1 (got {w})")
    for key in ("think_tag", "answer_tag"):
        tag = cfg[key]
        if not (isinstance(tag, str) and _TAG_NAME.fullmatch(tag)):
            raise ConfigError(key, f"`{tag}` is not a tag name")
    if cfg["think_tag"].lower() == cfg["answer_tag"].lower():
        raise ConfigError("answer_tag", "must differ from think_tag")
    if cfg["selection_mode"] not in SELECTION_MODES:
        raise ConfigError("selection_mode", f"must be one of {', '.join(SELECTION_MODES)}")
    cfg["format_weight"] = float(w)
    cfg["_think"] = cfg["think_tag"].lower()
    cfg["_answer"] = cfg["answer_tag"].lower()
    return cfg


# --------------------------------------------------------------------------- responses

_WS = " \t\n\r\x0b\x0c"
# `<` name `>` or `<` `/` name `>`, whitespace allowed after `<`, around `/`, before `>`.
# (The optional `/` group keeps the two whitespace runs apart, so matching stays linear.)
_TAG = re.compile(r"<[ \t\n\r\x0b\x0c]*(?:(/)[ \t\n\r\x0b\x0c]*)?([A-Za-z0-9_.:-]+)[ \t\n\r\x0b\x0c]*>")
THINK_OPEN, THINK_CLOSE, ANSWER_OPEN, ANSWER_CLOSE = range(4)


def _is_space(text: str) -> bool:
    return not text.strip(_WS)


def read_structure(response: str, think: str, answer: str) -> tuple[bool, str]:
    """(format is exact, the text the answer is read from)."""
    format_ok = True
    events = 0
    prev_end = 0
    answer_open = answer_close = None
    after_think = 0
    fallback_close = None
    for m in _TAG.finditer(response):
        name = m.group(2).lower()
        closing = m.group(1) is not None
        if name == think:
            tag = THINK_CLOSE if closing else THINK_OPEN
        elif name == answer:
            tag = ANSWER_CLOSE if closing else ANSWER_OPEN
        else:
            continue
        start, end = m.span()
        if format_ok:
            gap_must_be_space = tag in (THINK_OPEN, ANSWER_OPEN)
            if events != tag or (gap_must_be_space and not _is_space(response[prev_end:start])):
                format_ok = False
        events += 1
        prev_end = end
        if tag == ANSWER_OPEN:
            answer_open, answer_close = end, None
        elif tag == ANSWER_CLOSE:
            if answer_open is not None and answer_close is None:
                answer_close = start
            if fallback_close is None:
                fallback_close = start
        elif tag == THINK_CLOSE:
            after_think, fallback_close = end, None
    format_ok = format_ok and events == 4 and _is_space(response[prev_end:])
    if answer_open is not None:
        text = response[answer_open : answer_close if answer_close is not None else len(response)]
    else:
        text = response[after_think : fallback_close if fallback_close is not None else len(response)]
    return format_ok, text


_NON_ASCII_SEPARATORS = (
    "\u00a0\u2000\u2001\u2002\u2003\u2004\u2005\u2006\u2007\u2008\u2009\u200a\u200b"
    "\u2013\u2014\u2018\u2019\u201c\u201d\u2026\u3000\u3001\u3002\uff0c\uff1a\uff0e\ufeff"
)
# A word: a run of characters that are neither ASCII non-alphanumerics nor listed separators.
_WORD = re.compile("[^\\x00-\\x2f\\x3a-\\x40\\x5b-\\x60\\x7b-\\x7f" + _NON_ASCII_SEPARATORS + "]+")
_FILLER = frozenset(
    ("final", "answer", "the", "is", "marker", "poi", "frontier", "candidate", "option", "choice", "stair", "id")
)
_KEYWORDS = {
    "true": "yes", "yes": "yes",
    "false": "no", "no": "no",
    "unconfirmed": "unconfirmed", "uncertain": "unconfirmed", "unsure": "unconfirmed",
    "outdoor": "outdoor", "outdoors": "outdoor", "outside": "outdoor",
    # stair_type's words, kept apart from the others' values
    "up": ("stair", "up"), "down": ("stair", "down"), "none": ("stair", "none"),
}
_ASCII_DIGITS = frozenset("0123456789")


def _is_separator(ch: str) -> bool:
    if ch.isascii():
        return not ch.isalnum()
    return ch in _NON_ASCII_SEPARATORS


def read_value(text: str):
    """The single value of an answer text: a number as ``(negative, magnitude)``,
    "yes", "no", "unconfirmed", "outdoor", or a stair word as ``("stair", word)``
    (up, down, none); None when it cannot be read."""
    value = None
    for m in _WORD.finditer(text):
        word = m.group()
        if _ASCII_DIGITS.issuperset(word):
            start = m.start()
            negative = start > 0 and text[start - 1] == "-" and (start == 1 or _is_separator(text[start - 2]))
            kind = (negative, int(word))
        elif word.isascii() and word.lower() in _KEYWORDS:
            kind = _KEYWORDS[word.lower()]
        elif word.isascii() and word.lower() in _FILLER:
            if value is None:
                continue
            return None
        else:
            return None
        if value is not None:
            return None
        value = kind
    return value


# --------------------------------------------------------------------------- rewards


def _fnv1a(data: bytes, h: int = 0xCBF29CE484222325) -> int:
    for b in data:
        h = ((h ^ b) * 0x100000001B3) & 0xFFFFFFFFFFFFFFFF
    return h


def random_draw(response: str, task: str, candidates: list, distances: list) -> float:
    """The reproducible value in [0, 1) of selection_mode = "random" (docs/rewards.md)."""
    parts = [response.encode("utf-8", "surrogatepass"), b"\xff", task.encode(), b"\xff"]
    parts.extend(struct.pack("<I", c) for c in candidates)
    parts.extend(b"\xff" * 8 if d is None else struct.pack("<d", d) for d in distances)
    z = _fnv1a(b"".join(parts))
    mask = 0xFFFFFFFFFFFFFFFF
    z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & mask
    z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & mask
    z ^= z >> 31
    return (z >> 11) / float(1 << 53)


def _candidate_reward(d, dmin: float, dmax: float, mode: str) -> float:
    if d is None:
        return 0.0
    if mode == "binary":
        return 1.0 if d == dmin else 0.0
    if dmax == dmin:
        return 1.0
    return (dmax - d) / (dmax - dmin)


def selection_accuracy(answer: dict, value, mode: str, response: str) -> float:
    if not isinstance(value, tuple) or value[0] == "stair":
        return 0.0  # unreadable, or a word where a marker number belongs
    if mode == "random":
        return random_draw(response, answer["task"], answer["candidates"], answer["distances"])
    finite = [d for d in answer["distances"] if d is not None]
    if not finite:
        return 0.0  # nothing reachable: no pick is good
    dmin, dmax = min(finite), max(finite)
    ids, ds = answer["candidates"], answer["distances"]
    negative, magnitude = value
    if not negative and magnitude in ids:
        return _candidate_reward(ds[ids.index(magnitude)], dmin, dmax, mode)
    total = 0.0
    for d in ds:  # left-to-right, like the Rust engine (not math.fsum)
        total += _candidate_reward(d, dmin, dmax, mode)
    return total / len(ds)


def confirm_accuracy(answer: dict, value) -> float:
    if value == "unconfirmed":
        return 0.5
    if value == "yes":
        says_present = True
    elif value in ("no", "outdoor"):
        says_present = False
    else:
        return 0.0
    pixels = float(answer["pixel_count"])
    view = float(answer["image_pixels"])
    if pixels >= answer["present_threshold"] * view:
        return 1.0 if says_present else 0.0
    if pixels <= answer["absent_threshold"] * view:
        return 0.0 if says_present else 1.0
    return 0.5


def binary_accuracy(truth: bool, value) -> float:
    if value in ("yes", (False, 1)):
        said = True
    elif value in ("no", (False, 0)):
        said = False
    else:
        return 0.0
    return 1.0 if said == truth else 0.0


def stair_accuracy(truth: str, value) -> float:
    """stair_type: 1 for the right word (up, down, none), anything else 0."""
    return 1.0 if value == ("stair", truth) else 0.0


def score_answer(response: str, answer: dict, cfg: dict) -> dict:
    """Score ``response`` against a parsed target with a config from :func:`make_config`."""
    format_ok, text = read_structure(response, cfg["_think"], cfg["_answer"])
    value = read_value(text)
    task = answer["task"]
    if task in ("frontier_select", "stair_select"):
        accuracy = selection_accuracy(answer, value, cfg["selection_mode"], response)
    elif task == "object_confirm":
        accuracy = confirm_accuracy(answer, value)
    elif task == "stair_type":
        accuracy = stair_accuracy(answer["stair"], value)
    else:
        accuracy = binary_accuracy(answer["truth"], value)
    fmt = 1.0 if format_ok else 0.0
    w = cfg["format_weight"]
    return {"overall": (1.0 - w) * accuracy + w * fmt, "accuracy": accuracy, "format": fmt}


def model_text(response: str) -> str:
    """``response`` as the server reads it from JSON: a lone surrogate (what
    ``surrogateescape`` decoding leaves, and ``json.dumps`` writes as a
    ``\\udc80`` escape) becomes U+FFFD; a surrogate pair becomes its character."""
    if not _SURROGATE.search(response):
        return response
    return response.encode("utf-16-le", "surrogatepass").decode("utf-16-le", "replace")


_SURROGATE = re.compile("[\ud800-\udfff]")


def score(response: str, ground_truth_json: str, config: dict | None = None) -> dict:
    """Score one response against its target JSON (the dataset's ``answer`` string).

    Returns ``{"overall", "accuracy", "format"}``; raises :class:`AnswerError`
    (a ``ValueError`` with ``.field``) for a malformed target and
    :class:`ConfigError` for a bad config. A response is never an error: lone
    surrogates in it are read as U+FFFD, as the server reads them.
    """
    return score_answer(model_text(response), parse_answer(ground_truth_json), make_config(config))
