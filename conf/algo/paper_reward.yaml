# MAPPO with the training signal of the paper: the rewards as its eqs 7 and 8 write them (the approach bonus e_i of
# eq 9 instead of the default's potential-based shaping, no delivery bonus) and pi_lo learning by PPO alone, without
# the default's scripted-pusher teacher. The scales are the ones the shipped policies were trained with
# (10 / 10 / 0.1; the paper's 1 : 1 : 1 lets PPO farm e_i, docs/method.md). Everything else is the default recipe
# (conf/algo/mappo.yaml).
#   tihdp-train algo=paper_reward
reward:
  approach: 0.1          # e_i of eq 8
  shaping: 0.0           # no shaping term
  delivery: 0.0          # no bonus for entering the goal
lo:
  ppo:
    teacher_coef: 0.0    # pi_lo learns by PPO alone, as in the paper
    schedule: adaptive   # rsl-rl's adaptive rate, which the shipped policies were trained with
