# Stage III on this 2-core CPU, the steering student (`pretrained:stage3-tiny-steering` is this
# entry with --seed 1): stage3_tiny.yml with a condition that looks 1.67 s along the path
# (trajectory_stride 5), a DAgger phase three times as long (bc_rounds and switch_round 105 of
# ~220 rounds: the student's own states labelled by the teacher from round 25 to 105) and 15
# epochs a round (with 5 its BC error on its own states stayed at 4.2-4.7 from round 40 on:
# under-fitted; with 15, 3.2-3.5), no ablations or baselines. Made for one start state and many
# routes (synagent data synth --branches / --branch-speeds), excerpted long enough that the
# routes part by more than the teacher's error, with a teacher trained on those excerpts:
#   synagent data synth --out pw --solo-per-subject 0 --pairs 6 --seed 2 \
#       --branches -90 -45 0 45 90 --branch-speeds 0.45 0.6 0.75
#   synagent retarget pw --out pwa --pair --hands none --workers 2 --clips <the 15 long-box clips>
#   synagent data excerpt pwa --out pwy --seconds 2.5 --lead -1.8
#   (the teacher: the Stage II pair policy trained on with MAPPO on these routes, object 0.25 m
#    / body 0.3 m termination; docs/results/log/stage3.md, "Steering gains" and "The better teacher")
#   synagent stage3 --teachers runs/tY2 --dataset pwy --config zoo_configs/stage3_tiny_steering.yml \
#       --out runs/s3_steer
#   python benchmarks/steering.py runs/s3_steer/student pwy \
#       --start pair_subj_longarm_subj_narrow_box_long_002_turn+000_v060
# Measured here (23-26 min each beside another training), seeds 0 / 1 / 2: told a trained route
# the box ends within 0.3 m of its end on 73 / 67 / 73 % of the 15 (5 epochs a round: 20 / 13 %
# for seeds 0 / 1), on 62 / 75 / 62 % of 8 held-out ones; of 16 commanded lines and arcs walked
# from rest (--accel 0.27) 7 / 9 / 8 end within 0.3 m (5 epochs: 3 / 5).

stage3:
  switch_round: 105
  ablations: []
  baselines: []
  coohoi_solo_share: 0.25   # of the student's budget, on the one-agent run
  speed: 0.5
  hold: 1.0
  threshold: 0.3

SynAgent/PairTrajectory-v0:
  n_envs: 4
  n_timesteps: 900000
  policy: CVAEPolicy
  env_kwargs:
    hands: none
    action_mode: absolute
    absolute_scale: 0.25
    random_start: true
    start_at_zero_prob: 0.5
    trajectory_horizon: 10
    trajectory_stride: 5      # the 10 points 5 steps apart: 1.67 s of the path
    teacher_obs_terms: imitation
    condition_terms: [trajectory]
  normalize: true
  n_steps: 512
  batch_size: 1024
  n_epochs: 15              # 5 under-fits the teacher's labels on the student's own states
  learning_rate: 1.0e-4
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  schedule: intermimic
  kappa: 10
  eps: 25
  bc_coef: 1.0
  bc_rounds: 105
  critic_rounds: 10
  ev_decay: 0.9
  ev_threshold: 0.6
  actor_steps: 200
  bc_floor: 0.1
  teacher_std: 0.08
  surrogate: student   # teacher-executed samples out of the PPO surrogate (their ratios overflow)
  policy_kwargs:
    critic_obs: local
    log_std_init: -2.5
    net_arch: {pi: [256, 256], vf: [256, 256]}
    latent_dim: 32
    encoder_arch: [256, 256]
    kl_coef: [0.001, 0.001]
    kl_window: [0, 300000]
