"""The EasyR1 configs of the paper's run (integrations/easyr1/pigeon-paper.yaml
and pigeon-paper-nokl.yaml) hold what docs/integrations.md says they hold:
the paper's GRPO hyper-parameters, only EasyR1 config fields (with the types
EasyR1 declares), a reward function that exists and whose keyword arguments
the real server accepts, and data paths and columns that match what
`pigeon collect` writes for the paper recipe's layout. EasyR1 itself (torch,
vLLM, GPUs) cannot be installed here, so its config dataclasses are written
out below.

Also: the look-alike table the detector and the agent read validates against
its schema."""

from __future__ import annotations

import importlib.util
import inspect
import json
import re
import tomllib
from pathlib import Path
from typing import Any

import pyarrow.parquet as pq
import pytest
import yaml

from conftest import ROOT, Server
from pigeon_cli import schema_validator

MAIN = ROOT / "integrations" / "easyr1" / "pigeon-paper.yaml"
NOKL = ROOT / "integrations" / "easyr1" / "pigeon-paper-nokl.yaml"
RECIPE = ROOT / "datasets" / "recipes" / "pigeon-paper.toml"

# EasyR1's config dataclasses (hiyouga/EasyR1): DataConfig, AlgorithmConfig,
# TrainerConfig and PPOConfig in verl/trainer/config.py, WorkerConfig in
# verl/workers/config.py, ActorConfig, ModelConfig and OptimConfig in
# verl/workers/actor/config.py, RolloutConfig in verl/workers/rollout/config.py,
# RewardConfig in verl/workers/reward/config.py. Every field a user may set
# (the `init=False` "auto keys" EasyR1 fills in itself are left out), with the
# Python type it declares: a section is a dict, a leaf the accepted types
# (OmegaConf refuses a value of another type when it merges the YAML in).
# FSDP, offload, critic and ref sections are not used by our configs.
# online_filtering, filter_key, filter_low and filter_high are the later
# versions' online filtering (DAPO's dynamic sampling).
INT, FLOAT, BOOL, STR = (int,), (float, int), (bool,), (str,)
OPT_STR, OPT_INT, OPT_FLOAT = (str, type(None)), (int, type(None)), (float, int, type(None))
EASYR1 = {
    "data": {
        "train_files": STR,
        "val_files": STR,
        "prompt_key": STR,
        "answer_key": STR,
        "image_key": STR,
        "max_prompt_length": INT,
        "max_response_length": INT,
        "rollout_batch_size": INT,
        "val_batch_size": INT,
        "format_prompt": OPT_STR,
        "override_chat_template": OPT_STR,
        "shuffle": BOOL,
        "seed": INT,
        "max_pixels": OPT_INT,
        "min_pixels": OPT_INT,
        "filter_overlong_prompts": BOOL,
    },
    "algorithm": {
        "gamma": FLOAT,
        "lam": FLOAT,
        "adv_estimator": STR,
        "disable_kl": BOOL,
        "use_kl_loss": BOOL,
        "kl_penalty": STR,
        "kl_coef": FLOAT,
        "kl_type": STR,
        "kl_horizon": FLOAT,
        "kl_target": FLOAT,
        "online_filtering": BOOL,
        "filter_key": STR,
        "filter_low": FLOAT,
        "filter_high": FLOAT,
    },
    "worker": {
        "hybrid_engine": BOOL,
        "actor": {
            "strategy": STR,
            "global_batch_size": INT,
            "micro_batch_size_per_device_for_update": INT,
            "micro_batch_size_per_device_for_experience": INT,
            "max_grad_norm": FLOAT,
            "clip_ratio_low": FLOAT,
            "clip_ratio_high": FLOAT,
            "clip_ratio_dual": FLOAT,
            "ppo_epochs": INT,
            "padding_free": BOOL,
            "ulysses_sequence_parallel_size": INT,
            "use_torch_compile": BOOL,
            "model": {
                "model_path": OPT_STR,
                "tokenizer_path": OPT_STR,
                "override_config": (dict,),
                "enable_gradient_checkpointing": BOOL,
                "trust_remote_code": BOOL,
                "freeze_vision_tower": BOOL,
            },
            "optim": {
                "lr": FLOAT,
                "betas": (list,),
                "weight_decay": FLOAT,
                "strategy": STR,
                "lr_warmup_ratio": FLOAT,
                "min_lr_ratio": OPT_FLOAT,
                "warmup_style": STR,
            },
        },
        "rollout": {
            "name": STR,
            "n": INT,
            "temperature": FLOAT,
            "top_p": FLOAT,
            "top_k": INT,
            "seed": INT,
            "limit_images": INT,
            "dtype": STR,
            "gpu_memory_utilization": FLOAT,
            "ignore_eos": BOOL,
            "enforce_eager": BOOL,
            "enable_chunked_prefill": BOOL,
            "tensor_parallel_size": INT,
            "max_model_len": OPT_INT,
            "max_num_batched_tokens": INT,
            "disable_log_stats": BOOL,
            "val_override_config": (dict,),
        },
        "reward": {
            "reward_type": STR,
            "reward_function": OPT_STR,
            # free-form: the reward function's own keyword arguments (checked below)
            "reward_function_kwargs": (dict,),
            "skip_special_tokens": BOOL,
            "num_cpus": INT,
        },
    },
    "trainer": {
        "total_epochs": INT,
        "max_steps": OPT_INT,
        "project_name": STR,
        "experiment_name": STR,
        "logger": (list,),
        "nnodes": INT,
        "n_gpus_per_node": INT,
        "max_try_make_batch": INT,
        "critic_warmup": INT,
        "val_freq": INT,
        "val_before_train": BOOL,
        "val_only": BOOL,
        "val_generations_to_log": INT,
        "save_freq": INT,
        "save_limit": INT,
        "save_checkpoint_path": OPT_STR,
        "load_checkpoint_path": OPT_STR,
    },
}
# EasyR1's default for worker.actor.micro_batch_size_per_device_for_experience,
# which its trainer requires to divide rollout_batch_size * n.
EXPERIENCE_MICRO_BATCH = 16

# The paper's RLVR hyper-parameter table (its appendix), as EasyR1 keys.
PAPER = {
    "algorithm.adv_estimator": "grpo",
    "data.rollout_batch_size": 256,
    "worker.rollout.n": 5,
    "worker.rollout.temperature": 1.0,
    "worker.rollout.top_p": 1.0,
    "worker.actor.optim.lr": 1.0e-6,
    "worker.actor.global_batch_size": 128,
    "trainer.max_steps": 50,
    "algorithm.kl_penalty": "low_var_kl",
}

# What the "w/o KL" file may change, and nothing else.
NOKL_CHANGES = {
    "algorithm.kl_coef",
    "algorithm.online_filtering",
    "algorithm.filter_key",
    "algorithm.filter_low",
    "algorithm.filter_high",
    "trainer.experiment_name",
}


def load_yaml(path: Path) -> dict:
    doc = yaml.safe_load(path.read_text("utf-8"))
    assert isinstance(doc, dict), f"{path.name}: not a mapping"
    return doc


def flatten(doc: dict, prefix: str = "") -> dict[str, Any]:
    """Dotted key -> leaf value; the reward function's kwargs stay one leaf."""
    out: dict[str, Any] = {}
    for key, value in doc.items():
        dotted = f"{prefix}{key}"
        if isinstance(value, dict) and dotted != "worker.reward.reward_function_kwargs":
            out.update(flatten(value, dotted + "."))
        else:
            out[dotted] = value
    return out


def field_errors(doc: dict, fields: dict, where: str) -> list[str]:
    """Keys of `doc` that are no field of `fields`, or whose value has a type the field does not take."""
    errors = []
    for key, value in doc.items():
        path = f"{where}.{key}" if where else key
        if key not in fields:
            errors.append(f"{path}: not an EasyR1 config field")
        elif isinstance(fields[key], dict):
            if not isinstance(value, dict):
                errors.append(f"{path}: a section, got {value!r}")
            else:
                errors.extend(field_errors(value, fields[key], path))
        # bool is an int in Python; EasyR1's int and float fields do not take one
        elif not isinstance(value, fields[key]) or (isinstance(value, bool) and bool not in fields[key]):
            errors.append(f"{path}: {value!r} ({type(value).__name__}) is not {'/'.join(t.__name__ for t in fields[key])}")
    return errors


def load_reward_function(spec: str):
    path, _, name = spec.rpartition(":")
    file = (ROOT / path).resolve()
    assert file.is_file(), f"reward_function {spec}: {file} does not exist"
    module_spec = importlib.util.spec_from_file_location("pigeon_reward_easyr1_config", file)
    module = importlib.util.module_from_spec(module_spec)
    module_spec.loader.exec_module(module)
    return module, getattr(module, name)


CONFIGS = pytest.mark.parametrize("path", [MAIN, NOKL], ids=lambda p: p.name)


@CONFIGS
def test_easyr1_config_uses_only_easyr1_fields_with_their_types(path):
    errors = field_errors(load_yaml(path), EASYR1, "")
    assert not errors, f"{path.name}:\n" + "\n".join(errors)


@CONFIGS
def test_easyr1_config_holds_the_papers_hyper_parameters(path):
    flat = flatten(load_yaml(path))
    for key, want in PAPER.items():
        assert flat.get(key) == want, f"{path.name} {key}: {flat.get(key)!r}, the paper's is {want!r}"
        assert type(flat[key]) is type(want), f"{path.name} {key}: {flat[key]!r} parsed as {type(flat[key]).__name__}"
    # the KL term: low_var_kl as a loss term, weight 0.01 (0 in the "w/o KL" row)
    assert flat["algorithm.use_kl_loss"] is True and flat["algorithm.disable_kl"] is False
    want_kl = 0.0 if path == NOKL else 0.01
    assert flat["algorithm.kl_coef"] == want_kl and isinstance(flat["algorithm.kl_coef"], float), flat["algorithm.kl_coef"]
    # the batch shapes EasyR1's trainer checks before it starts
    assert flat["data.rollout_batch_size"] % flat["worker.actor.global_batch_size"] == 0
    experience = flat.get("worker.actor.micro_batch_size_per_device_for_experience", EXPERIENCE_MICRO_BATCH)
    assert flat["data.rollout_batch_size"] * flat["worker.rollout.n"] % experience == 0
    assert flat["worker.actor.model.model_path"] == "Qwen/Qwen2.5-VL-7B-Instruct"


def test_easyr1_nokl_config_differs_from_the_main_one_only_in_kl_and_filtering():
    main, nokl = flatten(load_yaml(MAIN)), flatten(load_yaml(NOKL))
    changed = {k for k in main.keys() | nokl.keys() if main.get(k, "<absent>") != nokl.get(k, "<absent>")}
    assert changed == NOKL_CHANGES, sorted(changed ^ NOKL_CHANGES)
    assert nokl["algorithm.kl_coef"] == 0.0 and main["algorithm.kl_coef"] == 0.01
    # online filtering on, keeping groups whose mean overall reward is strictly inside (low, high)
    assert nokl["algorithm.online_filtering"] is True and "algorithm.online_filtering" not in main
    assert nokl["algorithm.filter_key"] == "overall"
    assert 0.0 <= nokl["algorithm.filter_low"] < nokl["algorithm.filter_high"] <= 1.0
    assert main["trainer.experiment_name"] != nokl["trainer.experiment_name"]


@CONFIGS
def test_easyr1_config_reward_function_exists_and_takes_its_kwargs(path, pigeon_server: Server):
    reward = load_yaml(path)["worker"]["reward"]
    module, fn = load_reward_function(reward["reward_function"])
    assert module.REWARD_TYPE == "batch", "EasyR1 must call it once per batch"
    kwargs = dict(reward["reward_function_kwargs"])
    named = {p.name for p in inspect.signature(fn).parameters.values() if p.kind is not inspect.Parameter.VAR_KEYWORD}
    # the function swallows unknown keywords, so a misspelt one would pass silently
    assert set(kwargs) <= named, f"{path.name}: {sorted(set(kwargs) - named)} are not parameters of compute_score"
    # the server takes the config overrides: score golden cases through the real
    # server with exactly these kwargs (the URL pointed at the test's server)
    golden = [json.loads(line) for line in (ROOT / "reward-tests" / "golden.jsonl").read_text("utf-8").splitlines() if line.strip()]
    cases = [c for c in golden if "expected" in c and "config" not in c]
    assert cases
    kwargs["url"] = pigeon_server.url
    inputs = [{"response": c["response"], "response_length": len(c["response"]) // 4, "ground_truth": c["ground_truth"]} for c in cases]
    got = fn(inputs, **kwargs)
    # selection_mode soft is the server's default, so the golden expectations hold
    assert kwargs["config"] == {"selection_mode": "soft"}
    for case, result in zip(cases, got, strict=True):
        assert all(abs(result[k] - case["expected"][k]) < 1e-9 for k in ("overall", "accuracy", "format")), case["name"]


@CONFIGS
def test_easyr1_config_data_paths_match_the_paper_recipe(path, smoke_corpus: Path):
    recipe = tomllib.loads(RECIPE.read_text("utf-8"))
    data = load_yaml(path)["data"]
    assert recipe["layout"] == "easyr1"
    # the corpus directory the YAML's own collect command writes, with one folder per split
    out = re.search(r"pigeon collect --recipe datasets/recipes/pigeon-paper\.toml --out (\S+?)/?\s", path.read_text("utf-8"))
    assert out, f"{path.name}: no collect command for the paper recipe in its comments"
    assert data["train_files"] == f"{out.group(1)}/train" and data["val_files"] == f"{out.group(1)}/val"
    # the whole validation split each time: the recipe keeps it small for that
    assert data["val_batch_size"] == -1 and recipe["target_samples"]["val"] <= 2000
    assert data["rollout_batch_size"] <= recipe["target_samples"]["train"]

    # what `pigeon collect` writes in that layout: split folders of Parquet
    # shards whose columns are the ones the config names
    assert tomllib.loads((ROOT / "datasets" / "recipes" / "smoke.toml").read_text("utf-8"))["layout"] == "easyr1"
    keep = set(recipe["tasks"]["keep"])
    most_images = 0
    for split in ("train", "val"):
        shards = sorted((smoke_corpus / split).glob("*.parquet"))
        assert shards, f"no {split} shards"
        for shard in shards:
            table = pq.read_table(shard, columns=[data["prompt_key"], data["answer_key"], data["image_key"], "task"])
            for task, images, prompt in zip(
                table["task"].to_pylist(), table[data["image_key"]].to_pylist(), table[data["prompt_key"]].to_pylist()
            ):
                assert prompt.count("<image>") == len(images)
                if task in keep:
                    most_images = max(most_images, len(images))
    assert most_images > 0
    # limit_images must admit every row the paper recipe keeps
    assert load_yaml(path)["worker"]["rollout"]["limit_images"] >= most_images


def test_lookalikes_table_validates_against_its_schema():
    table = json.loads((ROOT / "datasets" / "lookalikes" / "lookalikes.json").read_text("utf-8"))
    schema_validator("lookalikes.schema.json").validate(table)
    # every goal category of the paper's recipe has an entry
    sampler = tomllib.loads(RECIPE.read_text("utf-8"))["episodes"]["sampler"]
    assert set(sampler["categories"]) <= set(table["categories"])
    # names are pigeon's categories (the table of src/scene/category.rs), "other" never a goal
    known = set(re.findall(r'=> "([a-z_]+)", \[', (ROOT / "src" / "scene" / "category.rs").read_text("utf-8")))
    assert {"chair", "tv_monitor", "other"} <= known
    for name, entry in table["categories"].items():
        assert name in known - {"other"}, f"categories.{name}: not a goal category"
        assert set(entry["lookalikes"]) <= known, f"categories.{name}.lookalikes: {set(entry['lookalikes']) - known}"
        assert name not in entry["lookalikes"], f"categories.{name} lists itself"
