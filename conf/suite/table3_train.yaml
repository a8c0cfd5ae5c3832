# @package _global_
# Training for Table III: the four methods on the training scenario (paper_2L1M1H_3R, Table I), three seeds each.
#   tihdp-train -m suite=table3_train                          # 12 runs, one after another
#   tihdp-train -m suite=table3_train hydra/launcher=slurm      # one SLURM job per run (conf/hydra/launcher/)
# Each run writes <sweep dir>/<job>_<method>_seed<s>/ (config, checkpoints, train.mcap); a run cut short
# continues with tihdp-train resume=<that dir>.
# 900 iterations (3.69 M env steps a run) is the budget of the shipped policies (docs/results.md).
algo:
  max_iterations: 900
hydra:
  sweeper:
    params:
      method: tihdp,tihdp_nocom,two_layer_local,two_layer_global
      seed: 0,1,2
