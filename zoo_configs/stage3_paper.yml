# Stage III at the paper's scale (GPU; not run here). The paper gives no Stage III numbers
# beyond Algorithm 1; these are the nearest public code's (../shared/design/SYNAGENT.md):
# DAgger's kappa 500, eps 5000 rounds (InterMimic), the paper's prose schedule (PPO weight
# 1 - beta, BC weight beta, the critic throughout); PULSE's cVAE: latent 32, encoder
# [1536, 1024, 512] SiLU, learned prior, log-variances clamped to [-5, 2], decoder
# [3096, 2048, 1024] SiLU, fixed log-std -2.9, KL weight 0.01 until round 2500, then linear to
# 0.001 at round 5000 (rounds of 2048 scenes x 2 agents x 16 steps = 65,536 agent steps:
# 163.8 M and 327.7 M steps); the reward switches at round 5000, when the teachers stop.
# Full hands, absolute targets, 4096 slots, minibatch 8192, 6 epochs, lr 2e-5.

stage3:
  switch_round: 5000
  ablations: [no_switch, no_dagger, mlp_student, learned_prior]
  baselines: [coohoi]       # one agent, then two from it, told only the final target
  coohoi_solo_share: 0.25   # of the student's budget, on the one-agent run
  speed: 0.5
  hold: 1.0
  threshold: 0.3

SynAgent/PairTrajectory-v0:
  n_envs: 2048
  n_timesteps: 1000000000
  policy: CVAEPolicy
  env_kwargs:
    hands: full
    action_mode: absolute
    random_start: true
    start_at_zero_prob: 0.5
    trajectory_horizon: 10
    teacher_obs_terms: imitation
    condition_terms: [trajectory]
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
  schedule: prose
  kappa: 500
  eps: 5000
  bc_coef: 1.0
  teacher_std: 0.055
  surrogate: student
  policy_kwargs:
    critic_obs: local
    log_std_init: -2.9
    fixed_std: true
    activation_fn: SiLU
    net_arch: {pi: [3096, 2048, 1024], vf: [1024, 1024, 512]}
    latent_dim: 32
    encoder_arch: [1536, 1024, 512]
    prior: learned
    prior_arch: [1536, 1024, 512]
    logvar_clamp: [-5.0, 2.0]
    kl_coef: [0.01, 0.001]
    kl_window: [163840000, 327680000]
