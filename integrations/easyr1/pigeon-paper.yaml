# EasyR1 config for the paper's GRPO run on the pigeon-paper corpus
# (datasets/recipes/pigeon-paper.toml), in EasyR1's own layout (the fields
# of its PPOConfig: data, algorithm, worker, trainer). Collect the corpus,
# start the reward server, then train:
#
#   pigeon collect --recipe datasets/recipes/pigeon-paper.toml --out corpus-paper/
#   pigeon serve --addr 127.0.0.1:8000 &
#   python3 -m verl.trainer.main config=integrations/easyr1/pigeon-paper.yaml
#
# Paths are relative to the directory the trainer starts in (here: the
# repository root, with the corpus in corpus-paper/); override any key on
# the command line, e.g. data.train_files=/data/corpus-paper/train.
# integrations/easyr1/pigeon-paper-nokl.yaml is the paper's best row
# ("w/o KL"). docs/integrations.md explains every key.
#
# Whose values (paper: its RLVR hyper-parameter table; ours: pigeon's
# corpus and reward server, or EasyR1's defaults made explicit):
#
# | key                                  | value                  | whose |
# | ------------------------------------ | ---------------------- | ----- |
# | algorithm.adv_estimator              | grpo                   | paper |
# | data.rollout_batch_size              | 256                    | paper |
# | worker.rollout.n                     | 5                      | paper |
# | worker.rollout.temperature           | 1.0                    | paper |
# | worker.rollout.top_p                 | 1.0                    | paper |
# | worker.actor.optim.lr                | 1.0e-6                 | paper |
# | worker.actor.global_batch_size       | 128                    | paper |
# | trainer.max_steps                    | 50                     | paper |
# | algorithm.use_kl_loss                | true                   | paper (a KL loss term) |
# | algorithm.kl_penalty                 | low_var_kl             | paper |
# | algorithm.kl_coef                    | 1.0e-2                 | paper |
# | worker.actor.model.model_path        | Qwen2.5-VL-7B-Instruct | paper (Qwen2.5-VL-7B) |
# | trainer.n_gpus_per_node              | 8                      | paper (8 H100s) |
# | data.train_files / val_files         | corpus-paper/...       | ours  |
# | data.prompt_key / answer_key         | prompt / answer        | ours (corpus columns) |
# | data.image_key                       | images                 | ours (corpus column) |
# | data.format_prompt                   | null                   | ours (prompts are complete) |
# | data.max_prompt_length               | 4096                   | ours (4 views of 640 x 480) |
# | data.max_response_length             | 1024                   | ours |
# | worker.rollout.limit_images          | 4                      | ours (the corpus's max_images) |
# | worker.reward.*                      | pigeon_reward.py       | ours |
# | trainer.val_freq / save_freq / names | 5 / 10 / pigeon        | ours |

data:
  train_files: corpus-paper/train     # a directory of Parquet shards
  val_files: corpus-paper/val
  prompt_key: prompt                  # the prompt text, one <image> tag per image
  answer_key: answer                  # the pigeon answer JSON -> ground_truth
  image_key: images                   # list of {bytes, path} (HF Image feature)
  format_prompt: null                 # pigeon's prompts already ask for <think>/<answer>
  max_prompt_length: 4096             # counts the image tokens: 4 views of 640 x 480 fit
  max_response_length: 1024
  rollout_batch_size: 256
  val_batch_size: -1                  # the whole validation split (1,250 rows)
  shuffle: true
  seed: 1
  filter_overlong_prompts: true

algorithm:
  adv_estimator: grpo
  disable_kl: false
  use_kl_loss: true
  kl_penalty: low_var_kl
  kl_coef: 1.0e-2

worker:
  actor:
    global_batch_size: 128
    model:
      model_path: Qwen/Qwen2.5-VL-7B-Instruct
    optim:
      lr: 1.0e-6
  rollout:
    n: 5
    temperature: 1.0
    top_p: 1.0
    limit_images: 4                   # the most images a row of this corpus holds
  reward:
    reward_function: ./integrations/easyr1/pigeon_reward.py:compute_score
    reward_function_kwargs:
      url: http://127.0.0.1:8000      # pigeon serve; or set $PIGEON_REWARD_URL
      config:
        selection_mode: soft          # the paper's distance-scaled selection reward

trainer:
  max_steps: 50
  project_name: pigeon
  experiment_name: pigeon_paper_qwen2_5_vl_7b
  n_gpus_per_node: 8
  nnodes: 1
  val_freq: 5
  val_before_train: true
  save_freq: 10
