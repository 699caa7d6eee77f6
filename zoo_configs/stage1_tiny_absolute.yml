# Stage I tiny with absolute PD targets (the paper's form: actions in [-1, 1] map to each
# hinge's range). The same as stage1_tiny.yml but for the action mode and how the solo policy
# starts: cloned from open-loop PD tracking of the reference (warm_start_samples), a third
# each from tracking with 0, 0.02 and 0.05 rad of action noise (warm_start_noise: a clone of
# noise-free tracking alone was off by 0.24 rad on its own noisy rollouts and stalled), with
# the residual config's 0.02 rad of exploration noise on every joint (noise_radians; a unit of
# action is half a joint's range here, a quarter radian there), and learning rates that keep
# the per-update KL near the residual run's. Same data recipe and command
# (--config zoo_configs/stage1_tiny_absolute.yml). Measured here (docs/results/log/stage1.md): 22.8 min, the duo
# policy completes 2 of the 3 carries at its last evaluations, PD tracking none.

stage1:
  per_subset: false
  eval_freq: 50000
  warm_start_samples: 60000
  warm_start_noise: [0.0, 0.02, 0.05]
  noise_radians: 0.0205

SynAgent/SoloImitation-v0:
  n_envs: 8
  n_timesteps: 700000
  policy: MlpPolicy
  env_kwargs:
    hands: none
    action_mode: absolute
    random_start: true
    start_at_zero_prob: 0.5
  normalize: true
  n_steps: 512
  batch_size: 1024
  n_epochs: 5
  learning_rate: 1.5e-5
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs:
    log_std_init: -2.5
    net_arch: {pi: [256, 256], vf: [256, 256]}

SynAgent/DuoImitation-v0:
  n_envs: 4
  n_timesteps: 300000
  policy: CentralValuePolicy
  env_kwargs:
    hands: none
    action_mode: absolute
    random_start: true
    start_at_zero_prob: 0.5
  normalize: true
  n_steps: 512
  batch_size: 1024
  n_epochs: 5
  learning_rate: 6.0e-6
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs:
    critic_obs: local
    log_std_init: -2.5
    net_arch: {pi: [256, 256], vf: [256, 256]}
