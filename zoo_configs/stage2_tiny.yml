# Stage II on this 2-core CPU. Part 1: the tiny Stage I teachers (zoo_configs/stage1_tiny.yml,
# residual actions, no fingers) distilled into one base model by DAgger only: the intermimic
# schedule with bc_rounds past the run's ~49 rounds (4 scenes x 2 agents x 512 steps = 4,096
# agent steps a round), so the critic and PPO never enter; the teacher acts always up to round
# 10 and never from round 35, the student's own states labelled from then on. Part 2: the base
# model adapted with MAPPO on the two-person excerpts (collisions on), against the same run
# from scratch and from one teacher, 600 k agent steps each at lr 2e-4, on two-person box
# excerpts where open-loop PD drops the box after 11-31 of 60 steps. Made for:
#   synagent stage1 --dataset data/tiny_carry --config zoo_configs/stage1_tiny.yml \
#       --out runs/tA --clips agent_suitcase_002 agent_woodchair_001
#   synagent stage1 --dataset data/tiny_carry --config zoo_configs/stage1_tiny.yml \
#       --out runs/tB --clips agent_monitor_000
#   synagent data synth --out data/pairs_people --solo-per-subject 0 --pairs 6 --seed 2
#   synagent retarget data/pairs_people --out data/pairs_agent --pair --hands none
#   synagent data excerpt data/pairs_agent --out data/tiny_pairs --seconds 2 --lead -1.5 \
#       --subsets pair_box
#   synagent stage2 --teachers runs/tA runs/tB --dataset data/tiny_carry \
#       --pairs data/tiny_pairs --config zoo_configs/stage2_tiny.yml --out runs/s2
# Measured here: docs/results/log/stage2.md.

stage2:
  eval_freq: 50000
  pair_per_subset: false
  inits: [base, scratch, teacher]

SynAgent/DuoImitation-v0:
  n_envs: 4
  n_timesteps: 200000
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
  bc_rounds: 1000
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
