# Generated from conf/ by `quadtrav params`: edit conf/, not this file.
# `dvc exp run -S key=value` recomposes it with overrides; `dvc repro` reads it as is.
terrain:
  size_m: 10.0
  resolution_m: 0.05
  difficulty: [0.0, 1.0]
  sets:
    train60: {maps: 60, seed: 60}
    train12: {maps: 12, subset_of: train60}
    val: {maps: 16, seed: 16}
    test: {maps: 24, seed: 24}
  families:
    hills:
      slope_deg: [0.0, 40.0]
      feature_m: 1.5
    slopes:
      slope_deg: [0.0, 40.0]
      run_m: [1.5, 3.0]
      plateau_m: [1.0, 3.0]
    stairs:
      step_m: [0.0, 0.3]
      tread_m: [0.25, 0.4]
      steps: [3, 6]
      landing_m: [1.0, 2.0]
    rough:
      amplitude_m: [0.0, 0.25]
      cell_m: 0.15
    rocks:
      height_m: [0.0, 0.5]
      count: 24
      size_m: [0.2, 1.0]
      box_share: 0.5
    holes:
      depth_m: [0.0, 0.5]
      count: 12
      size_m: [0.4, 1.5]
      crater_share: 0.5
      rim_ratio: 0.25
    rails:
      height_m: [0.0, 0.3]
      width_m: [0.05, 0.2]
      spacing_m: [1.0, 2.0]
      crossed_share: 0.3
    mixed:
      base: {hills: 0.5, rough: 0.3}
      features: {rocks: 1.0, holes: 1.0, rails: 1.0, stairs: 1.0}
      features_per_map: 2
