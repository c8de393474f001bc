# @package _global_
# The training-map scaling curve (docs/results.md, "How far more maps go"): both
# architectures trained on 12, 30, 60, 120 and 240 maps, 3 seeds each, the same val and test.
#   quadtrav params +profile=scaling && dvc repro scaling
# Every set is a prefix of the next (train240 continues train60's sequence, train120 and
# train30 are prefixes), so the 60 maps of the default run are walked once and reused: the
# 180 new maps' rollouts are the cost, about 40 min on 2 cores at 46x real time (more on a
# slower CPU). Each point is an ablation cell under the default grid's budget; the compare
# stage scores it on test and the scaling stage draws reports/scaling.{json,png}.
defaults:
  - override /ablation: scaling   # the curve's ten cells (conf/ablation/scaling.yaml)
  - _self_

terrain:
  sets:
    train240: {maps: 240, extends: train60}
    train120: {maps: 120, subset_of: train240}
    train30: {maps: 30, subset_of: train60}

rollouts:
  sets: [train240, train60, train12, val, test]   # train120 and train30 hold no new map

dataset:
  sets: [train240, train120, train60, train30, train12, val, test]
  train_sets: [train240, train120, train60, train30, train12]
