# MAPPO for both layers (paper Sec. IV-D): decentralised actors on local observations, centralised critics that
# also see the global state; parameters shared across robots (robots are flattened into the batch: num_envs x N).
# Every field and its default is written once, in tihdp/config/schema.py (AlgoConfig, LayerConfig, PPOConfig,
# NetworkConfig, RewardConfig); this file states only how this recipe differs from them (nothing: the defaults
# are this recipe). See the composed values with `tihdp-train --cfg job`, override any with algo.<field>=<value>:
#   num_envs (64), num_workers (0: one per core), num_steps_per_env (64), update_threads, max_iterations (500),
#   save_interval (50), targets (policy | oracle),
#   hi / lo: ppo.{learning_rate, schedule, desired_kl, num_learning_epochs, num_mini_batches, clip_param, gamma,
#            lam, value_loss_coef, entropy_coef, max_grad_norm, use_clipped_value_loss, teacher_coef (pi_lo only)},
#            network.{hidden_dims, recurrent, rnn_hidden_dim, critic_hidden_dims, activation, obs_normalization}
#            (Table II: [256, 128, 64]; pi_hi with an LSTM),
#   reward: team_progress (eq 7), progress, nearest, approach (eq 8), near_distance (E of eq 9).
{}
