"""Each trainer path against the real running server: the EasyR1 batch
reward file, the verl async function (aiohttp and urllib), OpenRLHF's exact
--reward.remote_url payloads, and the TRL reward function.

The server here requires a token (`--token-env PIGEON_REWARD_TOKEN`), as one
reachable from other nodes should: the adapters read it from
$PIGEON_REWARD_TOKEN, OpenRLHF from the URL (docs/integrations.md)."""

from __future__ import annotations

import asyncio
import importlib.util
import json
import os
import secrets
import subprocess
import sys
import threading
import time
import urllib.parse

import jsonschema
import pytest
import requests

from conftest import ROOT, Server, free_port

GOLDEN = [json.loads(l) for l in (ROOT / "reward-tests" / "golden.jsonl").read_text("utf-8").splitlines() if l.strip()]
PLAIN = [c for c in GOLDEN if "expected" in c and "config" not in c]
TOL = 1e-9


TOKEN = "it-" + secrets.token_hex(16)


@pytest.fixture(scope="module")
def pigeon_server():
    """This module's server, with a token; the adapters find it in $PIGEON_REWARD_TOKEN."""
    saved = os.environ.get("PIGEON_REWARD_TOKEN")
    os.environ["PIGEON_REWARD_TOKEN"] = TOKEN
    server = Server("--token-env", "PIGEON_REWARD_TOKEN").wait_healthy()
    try:
        yield server
    finally:
        code = server.stop()
        if saved is None:
            os.environ.pop("PIGEON_REWARD_TOKEN", None)
        else:
            os.environ["PIGEON_REWARD_TOKEN"] = saved
        assert code == 0, server.proc.stderr.read().decode()


def openrlhf_post(server: Server, body):
    """POST as OpenRLHF does (`requests.post(url, json=...)`), the token in the URL as its password."""
    url = f"http://pigeon:{urllib.parse.quote(TOKEN)}@127.0.0.1:{server.port}/get_reward"
    r = requests.post(url, json=body, headers={"Content-Type": "application/json"}, timeout=60)
    return r.status_code, r.json()


def load(trainer: str):
    path = ROOT / "integrations" / trainer / "pigeon_reward.py"
    spec = importlib.util.spec_from_file_location(f"pigeon_reward_{trainer}", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def close(a: float, b: float) -> bool:
    return abs(a - b) < TOL


def schema(name: str):
    doc = json.loads((ROOT / "schemas" / name).read_text("utf-8"))
    return jsonschema.validators.validator_for(doc)(doc)


# --- EasyR1 -----------------------------------------------------------------


def easyr1_inputs(cases):
    return [{"response": c["response"], "response_length": len(c["response"]) // 4, "ground_truth": c["ground_truth"]} for c in cases]


def test_easyr1_batch_in_order_with_the_three_keys(pigeon_server: Server):
    easyr1 = load("easyr1")
    assert easyr1.REWARD_TYPE == "batch" and easyr1.REWARD_NAME == "pigeon"
    cases = PLAIN * 40  # > 2,560 items, sent in chunks of chunk_size
    got = easyr1.compute_score(easyr1_inputs(cases), url=pigeon_server.url, chunk_size=1000)
    assert len(got) == len(cases)
    for case, result in zip(cases, got):
        assert set(result) == {"overall", "accuracy", "format"}
        assert all(isinstance(v, float) for v in result.values())
        assert all(close(result[k], case["expected"][k]) for k in result), case["name"]


def test_easyr1_format_weight_kwarg(pigeon_server: Server):
    easyr1 = load("easyr1")
    gt = '{"v":1,"task":"floor_switch","should_switch":true}'
    inputs = [{"response": "<think>a</think><answer>0</answer>", "response_length": 9, "ground_truth": gt}]
    assert easyr1.compute_score(inputs, url=pigeon_server.url, format_weight=0.5) == [{"overall": 0.5, "accuracy": 0.0, "format": 1.0}]


def test_easyr1_malformed_ground_truth_raises_naming_the_item(pigeon_server: Server):
    easyr1 = load("easyr1")
    inputs = easyr1_inputs(PLAIN[:3])
    inputs[2]["ground_truth"] = '{"v":1,"task":"frontier_select"}'
    with pytest.raises(easyr1.PigeonRewardError) as err:
        easyr1.compute_score(inputs, url=pigeon_server.url, retries=3, backoff=0.01)
    assert '"item":2' in str(err.value) and "candidates" in str(err.value)


def test_easyr1_retries_until_the_server_comes_up(start_server):
    easyr1 = load("easyr1")
    port = free_port()
    starter = threading.Timer(0.8, lambda: start_server(port=port, wait=False))
    starter.start()
    try:
        t = time.monotonic()
        got = easyr1.compute_score(easyr1_inputs(PLAIN[:5]), url=f"http://127.0.0.1:{port}", retries=8, backoff=0.2)
        assert time.monotonic() - t >= 0.5
    finally:
        starter.join()
    assert [r["overall"] for r in got] == pytest.approx([c["expected"]["overall"] for c in PLAIN[:5]], abs=TOL)


def test_easyr1_gives_up_after_its_retries():
    easyr1 = load("easyr1")
    with pytest.raises(easyr1.PigeonRewardError, match="unreachable after 3 attempts"):
        easyr1.compute_score(easyr1_inputs(PLAIN[:1]), url=f"http://127.0.0.1:{free_port()}", retries=2, backoff=0.01)


# --- verl -------------------------------------------------------------------


@pytest.mark.parametrize("use_aiohttp", [True, False])
def test_verl_async_per_sample_same_keys(pigeon_server: Server, use_aiohttp: bool):
    verl = load("verl")
    if use_aiohttp:
        assert verl.aiohttp is not None, "aiohttp (pinned in requirements.txt) must be importable"

    async def run():
        # verl's reward loop: one task per sample, all gathered at once.
        tasks = [
            verl.compute_score("pigeon", c["response"], c["ground_truth"], {"split": "train", "index": i},
                               url=pigeon_server.url, use_aiohttp=use_aiohttp)
            for i, c in enumerate(PLAIN * 4)
        ]
        out = await asyncio.gather(*tasks)
        await verl.close_sessions()
        return out

    results = asyncio.run(run())
    for case, result in zip(PLAIN * 4, results):
        assert set(result) == {"score", "overall", "accuracy", "format"}
        assert close(result["score"], case["expected"]["overall"])
        assert all(close(result[k], case["expected"][k]) for k in ("overall", "accuracy", "format")), case["name"]


def test_verl_ground_truth_as_dict(pigeon_server: Server):
    verl = load("verl")
    gt = {"v": 1, "task": "stagnation_ban", "should_ban": False}
    result = asyncio.run(verl.compute_score("pigeon", "<think>x</think><answer>0</answer>", gt, None, url=pigeon_server.url, use_aiohttp=False))
    assert result == {"score": 1.0, "overall": 1.0, "accuracy": 1.0, "format": 1.0}


# --- OpenRLHF ---------------------------------------------------------------


def qwen_vl_query(prompt_text: str, response: str, n_image_tokens: int = 300) -> str:
    """The sequence OpenRLHF decodes with skip_special_tokens=False for Qwen2.5-VL."""
    vision = "<|vision_start|>" + "<|image_pad|>" * n_image_tokens + "<|vision_end|>"
    return (
        "<|im_start|>system\nYou are a helpful assistant.<|im_end|>\n"
        f"<|im_start|>user\n{vision}{vision}{prompt_text}<|im_end|>\n"
        f"<|im_start|>assistant\n{response}<|im_end|>\n<|endoftext|>"
    )


def test_openrlhf_length_one_vlm_payload(pigeon_server: Server):
    case = PLAIN[1]
    prompt = "<|im_start|>system\nYou are a helpful assistant.<|im_end|>\n<|im_start|>user\n<image><image>Which marker?<|im_end|>\n<|im_start|>assistant\n"
    body = {"query": [qwen_vl_query("Which marker?", case["response"])], "prompts": [prompt], "labels": [case["ground_truth"]]}
    schema("openrlhf-request.schema.json").validate(body)
    status, got = openrlhf_post(pigeon_server, body)
    assert status == 200, got
    schema("openrlhf-response.schema.json").validate(got)
    assert got["rewards"] == pytest.approx([case["expected"]["overall"]], abs=TOL)
    assert got["scores"] == got["rewards"]
    assert got["extra_logs"]["accuracy"] == pytest.approx([case["expected"]["accuracy"]], abs=TOL)
    assert got["extra_logs"]["format"] == pytest.approx([case["expected"]["format"]], abs=TOL)


def test_openrlhf_batch_with_labels_as_objects(pigeon_server: Server):
    queries = [qwen_vl_query("q", c["response"], 16) for c in PLAIN]
    labels = [json.loads(c["ground_truth"]) for c in PLAIN]
    status, got = openrlhf_post(pigeon_server, {"query": queries, "prompts": ["q"] * len(PLAIN), "labels": labels})
    assert status == 200, got
    assert got["rewards"] == pytest.approx([c["expected"]["overall"] for c in PLAIN], abs=TOL)


def test_openrlhf_empty_batch_of_the_other_urls(pigeon_server: Server):
    body = {"query": [], "prompts": [], "labels": []}
    schema("openrlhf-request.schema.json").validate(body)
    status, got = openrlhf_post(pigeon_server, body)
    assert status == 200
    schema("openrlhf-response.schema.json").validate(got)
    assert got == {"rewards": [], "scores": [], "extra_logs": {"accuracy": [], "format": []}}


# --- TRL --------------------------------------------------------------------


def test_trl_standard_and_conversational_completions(pigeon_server: Server):
    trl = load("trl")
    answers = [c["ground_truth"] for c in PLAIN]
    want = [c["expected"]["overall"] for c in PLAIN]
    logged = {}
    standard = trl.pigeon_reward(prompts=["p"] * len(PLAIN), completions=[c["response"] for c in PLAIN], answer=answers,
                                 url=pigeon_server.url, trainer_state=None, log_metric=lambda k, v: logged.setdefault(k, v))
    assert standard == pytest.approx(want, abs=TOL)
    assert set(logged) == {"pigeon/accuracy", "pigeon/format"}
    conversational = [[{"role": "assistant", "content": c["response"]}] for c in PLAIN]
    reward = trl.make_pigeon_reward(url=pigeon_server.url)
    assert reward.__name__ == "pigeon_reward"
    got = reward(prompts=[[{"role": "user", "content": [{"type": "image"}, {"type": "text", "text": "p"}]}]] * len(PLAIN),
                 completions=conversational, answer=answers, completion_ids=[[1]] * len(PLAIN))
    assert got == pytest.approx(want, abs=TOL)
    parts = [[{"role": "assistant", "content": [{"type": "text", "text": c["response"]}]}] for c in PLAIN]
    assert reward(prompts=None, completions=parts, answer=answers) == pytest.approx(want, abs=TOL)


def test_openrlhf_without_the_token_is_401_naming_it(pigeon_server: Server):
    status, got, headers = pigeon_server.post("/get_reward", {"query": [], "prompts": [], "labels": []})
    assert status == 401 and got["code"] == "unauthorized", got
    assert headers["WWW-Authenticate"] == "Bearer"
    schema("reward-response.schema.json").validate(got)


def test_trl_completion_parsed_with_a_response_template_keeps_its_reasoning(pigeon_server: Server):
    """TRL >= 1.x with a response template (added by TRL for Qwen2.5/Qwen3 chat
    templates when `tools=` is given, and saved into checkpoints) hands each
    completion over as `[parse_response(...)]`: one assistant message with the
    think block cut out of `content` into `reasoning_content`. TRL itself needs
    torch, too heavy to install here, so this is the exact dict shape its
    `parse_response` returns (read from TRL 1.20.0's chat_template_utils.py and
    grpo_trainer.py), not a run of TRL."""
    trl = load("trl")
    gt = '{"v":1,"task":"floor_switch","should_switch":true}'
    parsed = [[{"role": "assistant", "reasoning_content": "The stairs are visible.", "content": "<answer>True</answer>"}]]
    assert trl.completion_text(parsed[0]).startswith("<think>\nThe stairs are visible.\n</think>\n\n<answer>")
    reward = trl.make_pigeon_reward(url=pigeon_server.url)
    assert reward(prompts=None, completions=parsed, answer=[gt]) == [1.0]
    # Without the rebuild the same answer has format 0: what 399 of 400 items showed.
    plain = [[{"role": "assistant", "content": "<answer>True</answer>"}]]
    assert reward(prompts=None, completions=plain, answer=[gt]) == pytest.approx([0.9])
    # A configured think tag is used for the rebuild; no reasoning, nothing added.
    assert trl.completion_text(parsed[0], "reasoning").startswith("<reasoning>\nThe stairs")
    assert trl.completion_text([{"role": "assistant", "reasoning_content": None, "content": "x"}]) == "x"
    assert reward(prompts=None, completions=parsed, answer=[gt], config={"think_tag": "think"}) == [1.0]


def test_adapters_read_url_and_token_when_called_not_at_import(pigeon_server: Server, monkeypatch):
    gt = '{"v":1,"task":"floor_switch","should_switch":true}'
    monkeypatch.delenv("PIGEON_REWARD_URL", raising=False)
    monkeypatch.delenv("PIGEON_REWARD_TOKEN", raising=False)
    easyr1, verl, trl = load("easyr1"), load("verl"), load("trl")
    # Set after import, as a trainer may.
    monkeypatch.setenv("PIGEON_REWARD_URL", pigeon_server.url)
    monkeypatch.setenv("PIGEON_REWARD_TOKEN", TOKEN)
    inputs = [{"response": "<think>a</think><answer>True</answer>", "ground_truth": gt}]
    assert easyr1.compute_score(inputs)[0]["overall"] == 1.0
    assert trl.pigeon_reward(prompts=None, completions=["<think>a</think><answer>True</answer>"], answer=[gt]) == [1.0]
    for use_aiohttp in (True, False):
        got = asyncio.run(verl.compute_score("pigeon", "<think>a</think><answer>True</answer>", gt, use_aiohttp=use_aiohttp))
        assert got["score"] == 1.0
    # A wrong token is a 401: raised at once, not retried, naming the cause.
    monkeypatch.setenv("PIGEON_REWARD_TOKEN", "wrong")
    with pytest.raises(easyr1.PigeonRewardError, match="401.*unauthorized"):
        easyr1.compute_score(inputs, retries=3, backoff=5.0)
    with pytest.raises(trl.PigeonRewardError, match="401"):
        trl.pigeon_reward(prompts=None, completions=["x"], answer=[gt], retries=3, backoff=5.0)
    with pytest.raises(verl.PigeonRewardError, match="401"):
        asyncio.run(verl.compute_score("pigeon", "x", gt, retries=3, backoff=5.0))
    # An explicit token wins over the environment.
    assert easyr1.compute_score(inputs, token=TOKEN)[0]["overall"] == 1.0


def test_verl_closes_its_pooled_sessions_when_run_in_process(pigeon_server: Server):
    """Called through `asyncio.run` per batch (six loops) and from a loop left
    open, as verl's in-process managers do: no 'Unclosed client session' at exit."""
    script = f"""
import asyncio, importlib.util
spec = importlib.util.spec_from_file_location("v", {str(ROOT / "integrations" / "verl" / "pigeon_reward.py")!r})
verl = importlib.util.module_from_spec(spec); spec.loader.exec_module(verl)
gt = '{{"v":1,"task":"floor_switch","should_switch":true}}'
async def batch():
    return await asyncio.gather(*[verl.compute_score("d", "<answer>True</answer>", gt) for _ in range(4)])
for _ in range(6):
    assert all(r["accuracy"] == 1.0 for r in asyncio.run(batch()))
loop = asyncio.new_event_loop()
assert loop.run_until_complete(batch())[0]["accuracy"] == 1.0
print("ok")
"""
    env = {**os.environ, "PIGEON_REWARD_URL": pigeon_server.url, "PIGEON_REWARD_TOKEN": TOKEN, "PYTHONWARNINGS": "default"}
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=60, env=env)
    assert done.returncode == 0 and done.stdout.strip() == "ok", done.stderr
    assert "Unclosed" not in done.stderr and "Exception ignored" not in done.stderr, done.stderr


def test_adapters_send_lone_surrogates_as_escapes_that_score(pigeon_server: Server):
    """A response decoded with surrogateescape holds lone surrogates, which
    cannot be UTF-8: the adapters send them as \\u escapes, and the server
    scores them (read as U+FFFD) instead of refusing the batch."""
    easyr1, trl = load("easyr1"), load("trl")
    gt = '{"v":1,"task":"floor_switch","should_switch":true}'
    broken = b"<think>caf\xe9</think><answer>True</answer>".decode("utf-8", "surrogateescape")
    assert "\udce9" in broken
    inputs = [{"response": broken, "ground_truth": gt}, {"response": "<answer>True</answer>", "ground_truth": gt}]
    got = easyr1.compute_score(inputs, url=pigeon_server.url)
    assert [r["overall"] for r in got] == pytest.approx([1.0, 0.9])
    assert trl.pigeon_reward(prompts=None, completions=[broken], answer=[gt], url=pigeon_server.url) == [1.0]
