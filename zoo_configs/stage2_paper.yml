# Stage II at the paper's scale (GPU; not run here): InterMimic's released distillation numbers
# (../shared/design/SYNAGENT.md): kappa 500, eps 5000 rounds, BC only for 5000 rounds, the critic
# ramped in over 1000, the PPO actor loss gated on the critic's explained variance (EMA 0.99 >=
# 0.6) and ramped in over 4000 gradient steps while BC falls to 0.1; MLP [1024, 1024, 512],
# log-std -2.9, lr 2e-5, critic coefficient 5, 4096 environments x 16 steps, minibatch 8192,
# 6 epochs. With two agents a scene, 2048 scenes give InterMimic's 4096 slots.

stage2:
  eval_freq: 5000000
  pair_per_subset: true

SynAgent/DuoImitation-v0:
  n_envs: 2048
  n_timesteps: 500000000
  policy: CentralValuePolicy
  env_kwargs:
    hands: full
    action_mode: absolute
    random_start: true
    start_at_zero_prob: 0.5
  normalize: true
  n_steps: 16
  batch_size: 8192
  n_epochs: 6
  learning_rate: 2.0e-5
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 5.0
  schedule: intermimic
  kappa: 500
  eps: 5000
  bc_rounds: 5000
  critic_rounds: 1000
  ev_decay: 0.99
  ev_threshold: 0.6
  actor_steps: 4000
  bc_floor: 0.1
  bc_coef: 1.0
  teacher_std: 0.055
  policy_kwargs:
    critic_obs: local
    log_std_init: -2.9
    activation_fn: ReLU
    net_arch: {pi: [1024, 1024, 512], vf: [1024, 1024, 512]}

# Part 2, the adaptation per two-person subset (pi^m): MAPPO at the teachers' scale.
SynAgent/PairImitation-v0:
  n_envs: 2048
  n_timesteps: 200000000
  policy: CentralValuePolicy
  env_kwargs:
    hands: full
    action_mode: absolute
    random_start: true
    start_at_zero_prob: 0.5
  normalize: true
  n_steps: 16
  batch_size: 8192
  n_epochs: 6
  learning_rate: 2.0e-5
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 5.0
  policy_kwargs:
    critic_obs: local
    log_std_init: -2.9
    activation_fn: ReLU
    net_arch: {pi: [1024, 1024, 512], vf: [1024, 1024, 512]}

# The centralised ablation at the same scale (scene steps matched: half the agent steps).
SynAgent/PairImitationCentral-v0:
  n_envs: 2048
  n_timesteps: 100000000
  policy: MlpPolicy
  env_kwargs:
    hands: full
    action_mode: absolute
    random_start: true
    start_at_zero_prob: 0.5
  normalize: true
  n_steps: 16
  batch_size: 8192
  n_epochs: 6
  learning_rate: 2.0e-5
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 5.0
  policy_kwargs:
    log_std_init: -2.9
    activation_fn: ReLU
    net_arch: {pi: [1024, 1024, 512], vf: [1024, 1024, 512]}
