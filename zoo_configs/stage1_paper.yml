# Stage I at the paper's scale: full hands (52 bodies, 153 action dims), every one-person clip,
# one solo policy and one duo policy per subset. For machines with many cores: hours to days of
# CPU. Read by `synagent stage1 --config zoo_configs/stage1_paper.yml` (both entries and the
# `stage1:` section) and, entry by entry, by `synagent train -conf`.
# The network and PPO settings follow InterMimic's public ones where the paper gives none
# (MLP 1024-1024-512, fixed-scale Gaussian, small learning rate, large batches).

stage1:
  per_subset: true
  eval_freq: 2000000
  filter_rounds: 3
  filter_round_steps: 20000000
  filter_tolerance: 2.0

SynAgent/SoloImitation-v0:
  n_envs: 64
  n_timesteps: 200000000
  policy: MlpPolicy
  env_kwargs:
    hands: full
    action_mode: absolute
    random_start: true
    start_at_zero_prob: 0.1
  normalize: true
  n_steps: 64
  batch_size: 4096
  n_epochs: 5
  learning_rate: 2.0e-5
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 1.0
  policy_kwargs:
    log_std_init: -2.9
    net_arch: {pi: [1024, 1024, 512], vf: [1024, 1024, 512]}

SynAgent/DuoImitation-v0:
  n_envs: 32
  n_timesteps: 100000000
  policy: CentralValuePolicy
  env_kwargs:
    hands: full
    action_mode: absolute
    random_start: true
    start_at_zero_prob: 0.1
    duplicate_offset: 0.3
  normalize: true
  n_steps: 64
  batch_size: 4096
  n_epochs: 5
  learning_rate: 2.0e-5
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 1.0
  policy_kwargs:
    critic_obs: local
    log_std_init: -2.9
    net_arch: {pi: [1024, 1024, 512], vf: [1024, 1024, 512]}
