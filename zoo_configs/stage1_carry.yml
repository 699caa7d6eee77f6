# Stage I on this 2-core CPU for long carries: the tiny entries trained 2.3 M solo steps on
# 8 s carries of the agent's own body, five objects, half of them walked backwards (the way a
# pair's front carrier walks), then 0.3 M duo steps. Made for the steering teacher's start
# (`base:` of stage3_steering.yml); measured in docs/results/log/steering.md. The data:
#   synagent data synth --out data/carry_fwd_full --subjects agent --solo-per-subject 10 \
#       --pairs 0 --seed 21
#   synagent data synth --out data/carry_back_full --subjects agent --solo-per-subject 10 \
#       --pairs 0 --seed 21 --solo-backward
#   synagent data excerpt data/carry_fwd_full --out data/carry_fwd --seconds 8 --lead -1.8
#   synagent data excerpt data/carry_back_full --out data/carry_back --seconds 8 --lead -1.8
#   synagent data merge data/carry_fwd data/carry_back --out data/carry
#   synagent stage1 --dataset data/carry --config zoo_configs/stage1_carry.yml --out runs/s1c \
#       --seed 5 --torch-threads 1 --physics-threads 1

stage1:
  per_subset: false
  eval_freq: 50000

SynAgent/SoloImitation-v0:
  n_envs: 8
  n_timesteps: 2300000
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
  learning_rate: 5.0e-5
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
    action_mode: residual
    residual_scale: 0.25
    random_start: true
    start_at_zero_prob: 0.5
  normalize: true
  n_steps: 512
  batch_size: 1024
  n_epochs: 5
  learning_rate: 2.0e-5
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs:
    critic_obs: local
    log_std_init: -2.5
    net_arch: {pi: [256, 256], vf: [256, 256]}
