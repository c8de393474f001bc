# A quick variant of the default terrain for trying the pipeline and for tests:
# smaller, coarser maps and fewer of them, every family still present in every set.
defaults:
  - default
  - _self_

size_m: 6.0
resolution_m: 0.1
sets:
  train60: {maps: 16, seed: 60}
  train12: {maps: 8, subset_of: train60}
  val: {maps: 8, seed: 16}
  test: {maps: 8, seed: 24}
