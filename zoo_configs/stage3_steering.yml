# The steering student from nothing, one command (issue 30):
#   synagent steering --config zoo_configs/stage3_steering.yml --out runs/steering
# 1. pair carries along routes (synagent data synth --routes): straight, +-45 and +-90 degree
#    turns on a 1 m radius, each ending in a 1 s hold, at 0.4 and 0.6 m/s, several subject
#    pairs and both boxes; retargeted without fingers, the closed hands laid 7 cm into the
#    box, the soles kept on the floor, each person's heights scaled to the agent's legs;
#    excerpts of 8 s from 1.8 s after the lift;
# 2. the teacher: the base model (the shipped Stage I duo policy) adapted to those carries by
#    MAPPO (the pair entry below); then train-to-filter's rule: the clips it holds from frame 0
#    at least as long as its mean are reported ('filter.md'), but the student gets every clip
#    ('student_clips: all': on the ninth run's data and teacher, 21 % within 0.3 m on the
#    held-out trials against 10 % on the 10 kept clips, which left out every tall + short one);
# 3. the student: Stage III (cVAE, DAgger schedule, reward switch) from that teacher, with the
#    CooHOI-style baseline of the same budget trained beside it in a second process (the
#    'stage3:' section);
# 4. the held-out evaluation of docs/results/log/steering.md on starts of other seeds.
# Resumable: the same command again continues where it stopped. 1 h 38 min in one piece on a
# 2-core CPU (docs/results/log/steering.md, the tenth run).

steering:
  seed: 11                      # the training data's synthetic seed
  pairs: 5                      # subject pairs: each of the 5 subjects with the next one
  pair_objects: [box_long, box_large]
  routes: ["1.5,0,1,0,1", "1,45,1,1,1", "1,-45,1,1,1", "1,90,1,1,1", "1,-90,1,1,1"]
  speeds: [0.4, 0.6]
  excerpt_seconds: 8.0
  excerpt_lead: -1.8
  grip_depth: 0.07              # closed hands laid 7 cm into the box (retarget --grip-depth)
  sole_floor: true              # the soles kept on the floor (retarget --sole-floor)
  scale_heights: true           # every agent standing (retarget --scale-heights)
  base: pretrained:stage1-tiny  # the teacher's start (a run folder or a shipped model)
  teachers: one                 # or per_pair: a teacher per pair of people, each n_timesteps
  student_clips: all            # or kept: only the clips the filter kept
  heldout_seed: 9001            # the held-out starts: never used in training or tuning
  heldout_pairs: 6
  heldout_route: "3,0,1,0,1"
  heldout_seconds: 2.5
  heldout_lead: -1.8
  heldout_speed: 0.6
  heldout_accel: 0.27
  heldout_hold: 1.0
  compare: [pretrained:stage3-steering, pretrained:stage3-tiny-steering]

stage3:
  switch_round: 140
  ablations: []
  baselines: [coohoi]
  coohoi_solo_share: 0.25
  baselines_beside: true        # trained in a second process beside the student (2 cores)
  paths: {}                     # the held-out set is step 4's
  speed: 0.6
  hold: 1.0
  threshold: 0.3

# The teacher: stage2_tiny_critic.yml's pair entry, lr 1e-4, terminating at 0.25 m object /
# 0.3 m body error (the route teacher of docs/results/log/steering.md), 6 M agent steps (the
# ninth run's teacher had 9 M, in three legs of 3 M)
SynAgent/PairImitation-v0:
  n_envs: 4
  n_timesteps: 6000000
  policy: CentralValuePolicy
  env_kwargs:
    hands: none
    action_mode: residual
    residual_scale: 0.25
    random_start: true
    start_at_zero_prob: 0.5
    termination: {object_error: 0.25, body_error: 0.3}
  normalize: true
  n_steps: 512
  batch_size: 1024
  n_epochs: 5
  learning_rate: 1.0e-4
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs:
    critic_obs: local
    log_std_init: -2.5
    net_arch: {pi: [256, 256], vf: [256, 256]}

# The student: stage3_tiny_steering.yml's entry on the longer budget (BC to round 140 of ~580;
# at 1.2 M steps, 140 of ~290: one arrival fewer in 72 held-out trials, 2 cm farther)
SynAgent/PairTrajectory-v0:
  n_envs: 4
  n_timesteps: 2400000
  policy: CVAEPolicy
  env_kwargs:
    hands: none
    action_mode: absolute
    absolute_scale: 0.25
    random_start: true
    start_at_zero_prob: 0.5
    trajectory_horizon: 10
    trajectory_stride: 5
    teacher_obs_terms: imitation
    condition_terms: [trajectory]
  normalize: true
  n_steps: 512
  batch_size: 1024
  n_epochs: 15
  learning_rate: 1.0e-4
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  schedule: intermimic
  kappa: 10
  eps: 25
  bc_coef: 1.0
  bc_rounds: 140
  critic_rounds: 10
  ev_decay: 0.9
  ev_threshold: 0.6
  actor_steps: 200
  bc_floor: 0.1
  teacher_std: 0.08
  surrogate: student
  policy_kwargs:
    critic_obs: local
    log_std_init: -2.5
    net_arch: {pi: [256, 256], vf: [256, 256]}
    latent_dim: 32
    encoder_arch: [256, 256]
    kl_coef: [0.001, 0.001]
    kl_window: [0, 300000]
