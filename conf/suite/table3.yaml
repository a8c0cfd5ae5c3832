# @package _global_
# The paper's Table III as one batch: 4 scenarios x the 12 shipped policies (4 methods x seeds 0-2), 128 episodes
# a cell; the report pools a method's seeds.
#   tihdp-eval -m suite=table3                        # sequential; add hydra/launcher=parallel for 2 jobs at once
#   tihdp-report runs/eval-multirun/<time> --paper    # the table (markdown, CSV, JSON) beside the paper's numbers
# two_layer_global runs only on the N and M it was trained on: its other cells are written as unsupported ("—").
# Any key can still be overridden, e.g. `episodes=8` for a quick check, or `checkpoint=<run>,<run>` to evaluate your
# own runs (run dirs or model files, comma-separated; a sweep on the command line replaces the suite's list).
episodes: 128
seed: 0
skip_unsupported: true
hydra:
  sweeper:
    params:
      task: paper_2L1M1H_3R,paper_3L1M1H_3R,paper_3L2M1H_3R,paper_3L2M1H_4R
      checkpoint: pretrained/tihdp/seed0,pretrained/tihdp/seed1,pretrained/tihdp/seed2,pretrained/tihdp_nocom/seed0,pretrained/tihdp_nocom/seed1,pretrained/tihdp_nocom/seed2,pretrained/two_layer_local/seed0,pretrained/two_layer_local/seed1,pretrained/two_layer_local/seed2,pretrained/two_layer_global/seed0,pretrained/two_layer_global/seed1,pretrained/two_layer_global/seed2
