# tihdp-eval: roll a controller out on a scenario and report TCR / FTCR (paper Sec. V-D).
# Example: tihdp-eval policy=scripted task=paper_2L1M1H_3R episodes=20 seed=0
defaults:
  - base/task               # every scenario field's default (tihdp/config/task_schema.py), so task.<field>= always works
  - task: paper_2L1M1H_3R   # a file of tasks/ (or of <dir>/task/ with --config-dir <dir>)
  - physics: default        # conf/physics/
  - policy: scripted        # conf/policy/: scripted | scripted_team | random
  - _self_
  - suite: null              # a named batch (conf/suite/), used with -m: suite=table3 | table3_train

episodes: 20                # evaluation episodes; episode e is reset with seed + e
seed: 0                     # seed of the first episode
out: null                   # optional extra path for the JSON summary (also written to <run dir>/eval.json)
num_envs: 16                # episodes simulated in parallel; the numbers do not depend on it
num_workers: 0              # simulation processes; 0 = one per core
checkpoint: null            # a trained policy: model_<it>.pt, its run dir, or a shipped one: pretrained (TIHDP),
                            #   pretrained/<method>, pretrained/<method>/seed<s>; evaluated instead of `policy`
skip_unsupported: false     # true: a checkpoint that cannot run on the task writes eval.json {status: unsupported}
                            #   and exits 0, so that one cell of a batch suite does not stop the others
record: 0                   # record the first N episodes step by step to <run dir>/episodes.mcap (docs/logging.md)
actions: deterministic      # a checkpoint's actions: deterministic (each layer's most likely, as rsl-rl's inference
                            #   policy) | sampled (both layers, as in training) | sampled_hi | sampled_lo; sampled
                            #   episodes draw from their own seed, so the numbers still do not depend on num_envs
targets: policy             # a checkpoint's l*: policy (its pi_hi) | nearest (each robot's nearest undelivered disc)
                            #   | oracle (the scripted team's assignment, which reads the weights): pi_lo without pi_hi

hydra:
  callbacks:
    batch_progress:         # a status line after each job of a multirun (tihdp/cli/batch.py)
      _target_: tihdp.cli.batch.BatchProgress
  run:
    dir: runs/eval/${hydra:runtime.choices.task}/${now:%Y-%m-%d_%H-%M-%S-%f}
  sweep:
    dir: runs/eval-multirun/${now:%Y-%m-%d_%H-%M-%S-%f}
    subdir: ${hydra:job.num}_${hydra:runtime.choices.task}
  job:
    chdir: false
