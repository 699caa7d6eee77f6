# Stage III on this 2-core CPU: the trajectory-conditioned cVAE student distilled by DAgger
# from the tiny Stage II pair policy (pi^m, residual actions; the student acts in absolute
# targets of the same unit, absolute_scale 0.25, so a teacher's residual action is handed
# over as the absolute target it sets). ~73 rounds of 4 scenes x 2 agents x 512 steps: the
# teacher acts always up to round 10, never from round 35 (kappa 10, eps 25); the imitation
# reward to round 35, the object-trajectory reward after. The intermimic schedule: BC only to
# round 35, then the critic ramped in over 10 rounds, the PPO actor loss once the critic's
# explained variance (EMA 0.9) reaches 0.6, ramped in over 200 gradient steps (10 rounds)
# while BC falls to a floor of 0.1 (the teachers still label the student's states); the PPO
# surrogate on the student's own samples. The paper's prose schedule (BC weight beta, gone at
# round 35) was tried first and collapsed once BC was gone (docs/results/log/stage3.md).
# Made for:
#   synagent stage3 --teachers runs/s2/adapt/all/teacher --dataset data/tiny_pairs \
#       --config zoo_configs/stage3_tiny.yml --out runs/s3
# Measured here: docs/results/log/stage3.md.

stage3:
  switch_round: 35
  ablations: [no_switch, no_dagger, mlp_student, learned_prior]
  baselines: [coohoi]       # one agent, then two from it, told only the final target
  coohoi_solo_share: 0.25   # of the student's budget, on the one-agent run
  speed: 0.5
  hold: 1.0
  threshold: 0.3

SynAgent/PairTrajectory-v0:
  n_envs: 4
  n_timesteps: 300000
  policy: CVAEPolicy
  env_kwargs:
    hands: none
    action_mode: absolute
    absolute_scale: 0.25
    random_start: true
    start_at_zero_prob: 0.5
    trajectory_horizon: 10
    teacher_obs_terms: imitation
    condition_terms: [trajectory]
  normalize: true
  n_steps: 512
  batch_size: 1024
  n_epochs: 5
  learning_rate: 1.0e-4
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  schedule: intermimic
  kappa: 10
  eps: 25
  bc_coef: 1.0
  bc_rounds: 35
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
