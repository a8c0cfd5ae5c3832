# @package _global_
# Beyond the paper: the scenarios Table III did not run, one larger than every row (beyond_4L2M1H_6R: 6 robots,
# 7 discs) and one with two heavy discs (beyond_2L1M2H_3R), x the shipped policies that run on any N and M
# (TIHDP w/ and w/o com, two-layer local; seeds 0-2), 128 episodes a cell.
#   tihdp-eval -m suite=beyond hydra/launcher=parallel num_workers=1
#   tihdp-report table <sweep dir>                     # the table; the scripted team: policy=scripted_team task=<row>
# two_layer_global has an input for every robot and object of its training scenario, so it is not listed.
episodes: 128
seed: 0
skip_unsupported: true
hydra:
  sweeper:
    params:
      task: beyond_4L2M1H_6R,beyond_2L1M2H_3R
      checkpoint: pretrained/tihdp/seed0,pretrained/tihdp/seed1,pretrained/tihdp/seed2,pretrained/tihdp_nocom/seed0,pretrained/tihdp_nocom/seed1,pretrained/tihdp_nocom/seed2,pretrained/two_layer_local/seed0,pretrained/two_layer_local/seed1,pretrained/two_layer_local/seed2
