# MAPPO for both layers (paper Sec. IV-D): decentralised actors on local observations, centralised critics that
# also see the global state; parameters shared across robots. Fields: tihdp/config/schema.py (AlgoConfig).
# schedule: adaptive (rsl-rl's, per mini-batch) | adaptive_per_update | fixed (docs/method.md).
# value_normalization: none (rsl-rl's) | popart (targets in units of their moving mean and std; docs/method.md).
num_envs: 64              # parallel scenario copies (robots are flattened into the batch: 64 x N agents)
num_workers: 0            # simulation processes; 0 = one per core
num_steps_per_env: 64     # rollout length per PPO update
update_threads: 0         # torch threads of the updates; 0 = 1 or one per core, whichever was faster lately
max_iterations: 500       # PPO updates
save_interval: 50         # iterations between checkpoints
hi:                       # task-allocation policy pi_hi
  ppo: {learning_rate: 3.0e-4, schedule: adaptive, desired_kl: 0.01, num_learning_epochs: 5, num_mini_batches: 4,
        clip_param: 0.2, gamma: 0.99, lam: 0.95, value_loss_coef: 1.0, entropy_coef: 0.01, max_grad_norm: 1.0,
        use_clipped_value_loss: true, value_normalization: none, value_norm_rate: 0.1}
  network: {hidden_dims: [256, 128, 64], recurrent: true, rnn_hidden_dim: 128,   # Table II: [256, 128, 64] with LSTM
            critic_hidden_dims: [256, 128, 64], activation: elu, obs_normalization: true}
  actor_frozen_iterations: 0  # the run's first N updates leave the actor as it was (its critic learns)
  actor_normalizer: learn     # the actor's observation normaliser: learn | keep (the statistics loaded by init= or resume=)
  frozen_actions: sampled     # while kept: sampled (as PPO acts) | deterministic (its most likely action, as at evaluation)
lo:                       # robot-control policy pi_lo
  ppo: {learning_rate: 3.0e-4, schedule: adaptive, desired_kl: 0.01, num_learning_epochs: 5, num_mini_batches: 4,
        clip_param: 0.2, gamma: 0.99, lam: 0.95, value_loss_coef: 1.0, entropy_coef: 0.01, max_grad_norm: 1.0,
        use_clipped_value_loss: true, value_normalization: none, value_norm_rate: 0.1}
  network: {hidden_dims: [256, 128, 64], recurrent: false, rnn_hidden_dim: 128,  # Table II: [256, 128, 64]
            critic_hidden_dims: [256, 128, 64], activation: elu, obs_normalization: true}
  actor_frozen_iterations: 0  # e.g. with init=<checkpoint> init_layers=[lo]: pi_lo's critic learns first
  actor_normalizer: learn     # keep: a loaded pi_lo's inputs stay scaled as it learned them
  frozen_actions: sampled     # while kept: sampled | deterministic
lo_returns: episode       # pi_lo's returns end at the episode's end (episode) or also where l* changes (target)
lo_heavy_targets: learn   # pi_lo's policy gradient on steps whose l* is heavy: learn (the paper) | skip (advantages 0; reads the weights) | skip_understaffed (also a lone robot's medium disc)
targets: policy           # l* from pi_hi (policy, the paper) or the scripted team's assignment (oracle: pi_lo alone)
oracle:                   # with targets=oracle, probes beside the team's rule (docs/method.md); the defaults change nothing
  idle: stand             # a robot the team has no push slot for: no l* (stand), a disc another robot pushes (share) or the heavy disc (heavy)
  heavy_robots: 0         # robots (nearest to a heavy disc) whose l* is the nearest heavy disc
reward:                   # scales of eqs 7-9 (docs/method.md: the paper's 1:1:1 lets PPO farm the approach bonus)
  team_progress: 10.0     # eq 7, pi_hi
  progress: 10.0          # r_{l*} in eq 8
  nearest: 10.0           # min(0, r_nearest) in eq 8
  approach: 0.1           # e_i in eq 8
  near_distance: 0.5      # E in eq 9 (m)
  delivery: 0.0           # +bonus when an object enters its goal, - when it leaves (not in the paper; 0 = eqs 7-8)
  medium_weight: 1.0      # x r_l of medium objects (only a team moves them) in eqs 7-8 (not in the paper; 1 = eqs)
  push_point: 0.0         # x rate of nearing the point behind l* to push it at its goal (potential-based; not in the paper; 0 = eq 8)
  progress_velocity: end_of_step  # z_dot of eq 1: velocity at the end of the control step | step_mean (mean over it)
