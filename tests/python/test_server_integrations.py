"""Each trainer path against the real running server: the EasyR1 batch
reward file, the verl async function (aiohttp and urllib), OpenRLHF's exact
--reward.remote_url payloads, and the TRL reward function."""

from __future__ import annotations

import asyncio
import importlib.util
import json
import threading
import time

import jsonschema
import pytest

from conftest import ROOT, Server, free_port

GOLDEN = [json.loads(l) for l in (ROOT / "reward-tests" / "golden.jsonl").read_text("utf-8").splitlines() if l.strip()]
PLAIN = [c for c in GOLDEN if "expected" in c and "config" not in c]
TOL = 1e-9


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
    status, got, _ = pigeon_server.post("/get_reward", body)
    assert status == 200, got
    schema("openrlhf-response.schema.json").validate(got)
    assert got["rewards"] == pytest.approx([case["expected"]["overall"]], abs=TOL)
    assert got["scores"] == got["rewards"]
    assert got["extra_logs"]["accuracy"] == pytest.approx([case["expected"]["accuracy"]], abs=TOL)
    assert got["extra_logs"]["format"] == pytest.approx([case["expected"]["format"]], abs=TOL)


def test_openrlhf_batch_with_labels_as_objects(pigeon_server: Server):
    queries = [qwen_vl_query("q", c["response"], 16) for c in PLAIN]
    labels = [json.loads(c["ground_truth"]) for c in PLAIN]
    status, got, _ = pigeon_server.post("/get_reward", {"query": queries, "prompts": ["q"] * len(PLAIN), "labels": labels})
    assert status == 200, got
    assert got["rewards"] == pytest.approx([c["expected"]["overall"] for c in PLAIN], abs=TOL)


def test_openrlhf_empty_batch_of_the_other_urls(pigeon_server: Server):
    body = {"query": [], "prompts": [], "labels": []}
    schema("openrlhf-request.schema.json").validate(body)
    status, got, _ = pigeon_server.post("/get_reward", body)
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
