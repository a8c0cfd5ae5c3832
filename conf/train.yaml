# tihdp-train: train a method on a scenario with MAPPO. Example:
#   tihdp-train task=paper_2L1M1H_3R method=tihdp seed=0 algo.max_iterations=300
defaults:
  - base/task               # every scenario field's default (tihdp/config/schema.py)
  - task: paper_2L1M1H_3R   # the training scenario of Table I
  - physics: default
  - base/method             # every method field's default (tihdp/config/schema.py: MethodConfig)
  - method: tihdp           # tihdp | tihdp_nocom | two_layer_local | two_layer_global
  - base/algo               # every algo field's default (AlgoConfig)
  - algo: mappo
  - _self_
  - suite: null              # a named batch (conf/suite/), used with -m: suite=table3 | table3_train

seed: 0                     # networks, sampling and episodes
device: cpu                 # learner device: cpu, cuda, cuda:0
resume: null                # a run directory or checkpoint to continue from
init: null                  # a run directory, checkpoint or pretrained policy whose weights start a new run
init_layers: [hi, lo]       # the layers init= loads: [hi], [lo] or [hi, lo]; a layer left out starts fresh

hydra:
  callbacks:
    batch_progress:         # a status line after each job of a multirun (tihdp/cli/batch.py)
      _target_: tihdp.cli.batch.BatchProgress
  run:
    dir: runs/train/${hydra:runtime.choices.task}/${hydra:runtime.choices.method}/seed${seed}_${now:%Y-%m-%d_%H-%M-%S-%f}
  sweep:
    dir: runs/train-multirun/${now:%Y-%m-%d_%H-%M-%S-%f}
    subdir: ${hydra:job.num}_${hydra:runtime.choices.method}_seed${seed}
  job:
    chdir: false
