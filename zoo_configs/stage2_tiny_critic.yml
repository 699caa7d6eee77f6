# Stage II on this 2-core CPU, the recipe of docs/results/log/stage2.md's thirteenth try: the
# distillation twice as long as stage2_tiny.yml's (400 k agent steps) with the critic learning
# the imitation return from round 40 while the actor stays DAgger only (intermimic schedule,
# bc_rounds 40, critic_rounds 5, ev_threshold 2.0: above 1 the PPO actor's gate never opens),
# so the base model comes with a trained critic; then MAPPO adaptation from the base model and
# from scratch, 600 k agent steps each, and the centralised ablation. Made for teachers on the
# pair subjects' own solo box carries and pair excerpts filtered by open-loop PD tracking:
#   synagent stage2 --teachers runs/teacherF2 runs/teacherG2 --dataset data/rbx \
#       --pairs data/held_pairs --config zoo_configs/stage2_tiny_critic.yml --out runs/s2c
# (the data and teacher commands: docs/results/log/stage2.md, "Twelfth try" and "Thirteenth try").
# About 70 minutes here with another training beside it.

stage2:
  eval_freq: 50000
  pair_per_subset: false
  inits: [base, scratch]
  centralised: true

SynAgent/DuoImitation-v0:
  n_envs: 4
  n_timesteps: 400000
  policy: CentralValuePolicy
  env_kwargs:
    hands: none
    action_mode: residual
    residual_scale: 0.25
    random_start: true
    start_at_zero_prob: 0.5
  normalize: true
  n_steps: 512
  batch_size: 1024
  n_epochs: 5
  learning_rate: 3.0e-4
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  schedule: intermimic
  kappa: 10
  eps: 25
  bc_rounds: 40
  critic_rounds: 5
  ev_threshold: 2.0
  bc_coef: 1.0
  teacher_std: 0.08
  policy_kwargs:
    critic_obs: local
    log_std_init: -2.5
    net_arch: {pi: [256, 256], vf: [256, 256]}

SynAgent/PairImitation-v0:
  n_envs: 4
  n_timesteps: 600000
  policy: CentralValuePolicy
  env_kwargs:
    hands: none
    action_mode: residual
    residual_scale: 0.25
    random_start: true
    start_at_zero_prob: 0.5
  normalize: true
  n_steps: 512
  batch_size: 1024
  n_epochs: 5
  learning_rate: 2.0e-4
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs:
    critic_obs: local
    log_std_init: -2.5
    net_arch: {pi: [256, 256], vf: [256, 256]}

# The centralised ablation: one PPO policy reads both agents' observations and acts both, from
# scratch; 300 k of its steps simulate as many scene steps as the decentralised runs' 600 k
# agent steps (two agents a scene step).
SynAgent/PairImitationCentral-v0:
  n_envs: 4
  n_timesteps: 300000
  policy: MlpPolicy
  env_kwargs:
    hands: none
    action_mode: residual
    residual_scale: 0.25
    random_start: true
    start_at_zero_prob: 0.5
  normalize: true
  n_steps: 512
  batch_size: 1024
  n_epochs: 5
  learning_rate: 2.0e-4
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs:
    log_std_init: -2.5
    net_arch: {pi: [256, 256], vf: [256, 256]}
