# Stage I on this 2-core CPU in under 30 minutes: no fingers (22 bodies, 63 action dims), a
# few short clips, small networks, CPU-sized minibatches. Measured here (see
# docs/results/log/stage1.md). Made for the carry excerpts the README's recipe makes:
#   synagent data synth --out data/tiny_full --subjects agent \
#       --objects woodchair suitcase monitor --solo-per-subject 3 --pairs 0 --seed 0
#   synagent data excerpt data/tiny_full --out data/tiny_carry --seconds 2 --lead -1.5
#   synagent stage1 --dataset data/tiny_carry --config zoo_configs/stage1_tiny.yml --out runs/s1
# Both entries also work with `synagent train -conf zoo_configs/stage1_tiny.yml`.

stage1:
  per_subset: false
  eval_freq: 50000

SynAgent/SoloImitation-v0:
  n_envs: 8
  n_timesteps: 700000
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
