# Generated from conf/ by `quadtrav params`: edit conf/, not this file.
# `dvc exp run -S key=value` recomposes it with overrides; `dvc repro` reads it as is.
terrain:
  size_m: 10.0
  resolution_m: 0.05
  difficulty: [0.5, 1.0]
  sets:
    train60: {maps: 60, seed: 60}
    train12: {maps: 12, subset_of: train60}
    val: {maps: 16, seed: 16}
    test: {maps: 24, seed: 24}
  families:
    hills:
      slope_deg: [0.0, 60.0]
      feature_m: 1.5
    slopes:
      slope_deg: [0.0, 40.0]
      run_m: [2.5, 4.0]
      plateau_m: [1.0, 3.0]
    stairs:
      step_m: [0.0, 0.3]
      tread_m: [0.25, 0.4]
      steps: [4, 8]
      landing_m: [1.0, 2.0]
    rough:
      amplitude_m: [0.0, 0.25]
      cell_m: 0.15
    rocks:
      height_m: [0.0, 0.5]
      count: 60
      size_m: [0.2, 1.0]
      box_share: 0.5
    holes:
      depth_m: [0.0, 0.5]
      count: 30
      size_m: [0.4, 1.5]
      crater_share: 0.5
      rim_ratio: 0.25
    rails:
      height_m: [0.0, 0.3]
      width_m: [0.05, 0.2]
      spacing_m: [0.6, 1.5]
      crossed_share: 0.3
    mixed:
      base: {hills: 0.5, rough: 0.3}
      features: {rocks: 1.0, holes: 1.0, rails: 1.0, stairs: 1.0}
      features_per_map: 2
robot:
  name: anymal_like
  body:
    mass: 19.2
    inertia_size: [1.05, 0.32, 0.18]
    collision_size: [0.78, 0.3, 0.18]
    haa_pos: [0.3, 0.104, 0.0]
    hfe_offset: [0.06, 0.086, 0.0]
  leg:
    hip_mass: 2.8
    thigh_mass: 3.1
    shank_mass: 0.6
    thigh_length: 0.285
    shank_length: 0.3275
    thigh_radius: 0.04
    shank_radius: 0.025
    foot_radius: 0.03
    touch_site_scale: 1.3
    haa_range: [-0.72, 0.49]
    hfe_range: [-1.6, 1.6]
    kfe_range: [0.15, 2.8]
    armature: 0.03
    damping: 0.3
    frictionloss: 0.1
  actuator: {torque_limit: 80.0, kp: 120.0, kv: 3.0}
  sim: {timestep: 0.002, control_decimation: 5, integrator: implicitfast, solver_iterations: 30,
    ls_iterations: 10, foot_friction: 0.9, terrain_friction: 1.0, contact_timeconst: 0.015,
    hfield_base: 0.5}
  gait:
    height: 0.48
    stance_width: 0.2
    stance_x_offset: 0.0
    period: 0.8
    duty: 0.6
    swing_height: 0.18
    stumble_height: 0.1
    lift_fraction: 0.25
    touchdown_min_phase: 0.6
    stumble_window: [0.05, 0.5]
    raibert_gain: 0.12
    max_step: 0.25
    search_speed: 0.6
    search_depth: 0.15
    contact_threshold: 15.0
    stop_threshold: 0.02
    kp_height: 60.0
    kd_height: 12.0
    kv_xy: 3.0
    ki_xy: 4.0
    vel_integral_max: 0.5
    stance_feedforward: 3.0
    kp_attitude: 80.0
    kd_attitude: 10.0
    kp_yaw: 16.0
    kd_yaw: 8.0
    heading_error_max: 0.3
    body_inertia: [0.9, 2.5, 2.8]
    friction_coef: 0.6
    slope_follow: 0.6
    stance: mpc
    ground_filter: 5.0
    height_filter: 6.0
  mpc:
    horizon: 10
    dt: 0.04
    decimation: 2
    weights: [200.0, 200.0, 50.0, 0.0, 0.0, 200.0, 2.0, 2.0, 2.0, 20.0, 20.0, 5.0]
    force_weight: 1.0e-05
    f_min: 5.0
    f_max: 600.0
  perception: {controller: blind, clearance_m: 0.08, swing_samples: 8, foothold_window_m: 0.1,
    foothold_cells: 5, distance_weight: 10.0, slope_weight: 1.0, edge_weight: 2.0,
    rough_weight: 20.0, edge_step_m: 0.04, edge_radius_m: 0.06, noise_m: 0.0, foot_normals: true}
rollouts:
  seed: 0
  sets: [train60, train12, val, test]
  trials_per_map: 24
  simulated_s_per_map: 480.0
  max_trials_per_map: 400
  set_budget: {}
  repeats: 3
  jitter_m: 0.02
  jitter_deg: 2.0
  duration_s: 20.0
  speed_mps: 0.45
  yaw_rate: 0.0
  record_hz: 20.0
  start_margin_m: 1.0
  batch_size: 48
  workers: 0
  end: {edge_margin_m: 0.6, max_tilt_deg: 50.0, max_speed_mps: 5.0}
dataset:
  sets: [train60, train12, val, test]
  label: {window_s: 2.0, threshold_share: 0.6, reference: distance, warmup_s: 1.0}
  rules:
    sets: [val, train60]
    traversable_range: [0.35, 0.7]
    candidates:
    - {window_s: 1.5, threshold_share: 0.5, reference: time}
    - {window_s: 1.0, threshold_share: 0.5, reference: time}
    - {window_s: 3.0, threshold_share: 0.5, reference: time}
    - {window_s: 1.0, threshold_share: 0.5, reference: distance}
    - {window_s: 1.5, threshold_share: 0.5, reference: distance}
    - {window_s: 1.5, threshold_share: 0.6, reference: distance}
    - {window_s: 2.0, threshold_share: 0.6, reference: distance}
    - {window_s: 3.0, threshold_share: 0.5, reference: distance}
  patch: {size: 32, side_m: 1.6, ahead_m: 0.3, heights: base}
  calibration: {robots: 8, duration_s: 10.0}
  same_patch: {xy_m: 0.1, yaw_deg: 5.0}
  balance: none
  train_sets: [train60, train12]
  seed: 0
models:
  baseline:
    optimizer: {name: adadelta, lr: 1.0, rho: 0.95, eps: 1.0e-06, weight_decay: 0.0}
    train_set: train12
    patch_size: 32
    input_scale: 10.0
    filters: [5, 5, 5]
    kernel_size: 3
    padding: valid
    batchnorm: false
    pool: last
    pool_size: 2
    dense: 128
    dropout: 0.0
    zero_sum_first_layer: true
  improved:
    optimizer:
      name: adam
      lr: 0.001
      betas: [0.9, 0.999]
      eps: 1.0e-08
      weight_decay: 0.0
    train_set: train60
    patch_size: 32
    input_scale: 10.0
    filters: [32, 64, 128]
    kernel_size: 3
    padding: valid
    batchnorm: true
    pool: each
    pool_size: 2
    dense: 128
    dropout: 0.5
    zero_sum_first_layer: true
train: {seed: 0, max_samples: 1750000, epoch_samples: 88000, max_epochs: 100, patience: 3,
  batch_size: 256, val_set: val, num_workers: 0, accelerator: auto, deterministic: true,
  num_threads: 2, progress_bar: true, target: hard, mirror: true, schedule: constant}
optimizers:
  adam:
    name: adam
    lr: 0.001
    betas: [0.9, 0.999]
    eps: 1.0e-08
    weight_decay: 0.0
  adadelta: {name: adadelta, lr: 1.0, rho: 0.95, eps: 1.0e-06, weight_decay: 0.0}
  sgd: {name: sgd, lr: 0.01, momentum: 0.9, nesterov: false, weight_decay: 0.0}
ablation:
  seeds: [0, 1, 2]
  max_samples: 200000
  epoch_samples: 100000
  patience: 2
  workers: 0
  cells:
    baseline-train12-adadelta: {model: baseline, train_set: train12, optimizer: adadelta}
    baseline-train60-adadelta: {model: baseline, train_set: train60, optimizer: adadelta}
    improved-train12-adam: {model: improved, train_set: train12, optimizer: adam}
    improved-train60-adam: {model: improved, train_set: train60, optimizer: adam}
    baseline-train12-adam: {model: baseline, train_set: train12, optimizer: adam}
    improved-train60-adadelta: {model: improved, train_set: train60, optimizer: adadelta}
study:
  seeds: [0, 1, 2]
  max_samples: 200000
  epoch_samples: 100000
  patience: 2
  setups:
    baseline: {model: baseline, train_set: train12, optimizer: adadelta}
    improved: {model: improved, train_set: train60, optimizer: adam}
  reference: mirror
  levers:
    mirror:
      about: the project's recipe, the paper's with left-right mirror augmentation
      patch: {size: 32, side_m: 1.6, ahead_m: 0.3, heights: base}
      mirror: true
    paper: {about: 'the paper''s recipe, no augmentation'}
    soft: {about: soft targets (the walks' success fraction p), mirror: true, target: soft}
    cosine-decay: {about: cosine learning rate and weight decay 1e-4, mirror: true,
      schedule: cosine, weight_decay: 0.0001}
    heights-standard:
      about: each patch less its mean, in units of its standard deviation
      patch: {size: 32, side_m: 1.6, ahead_m: 0.3, heights: standard}
      mirror: true
    ahead-1.9m-48:
      about: the patch reaching 1.9 m ahead at the map's 0.05 m (48 x 48)
      patch: {size: 48, side_m: 2.4, ahead_m: 0.7, heights: base}
      mirror: true
  test_set: test
  threshold: 0.5
protocols:
  setups: {baseline: baseline-train12-adadelta, improved: improved-train60-adam}
  protocols: [terrains, trajectories, patches, patches_test_as_val]
  holdout_share: 0.2
  fractions: [0.8, 0.1, 0.1]
  budget: {checks_per_pass: 4, patience_passes: 0.75, max_passes: 2}
  seeds: [0]
  held_out_runs: headline
  train_scored: 10000
  workers: 0
  leakage:
    radii_m: [0.025, 0.05, 0.1]
    yaw_deg: 5.0
    reference_m: 0.05
  memorizer: {metres_per_degree: 0.01, content_queries: 2000}
  bootstrap: 1000
  seed: 0
protocols_long:
  setups: {baseline: baseline-train12-adadelta, improved: improved-train60-adam}
  protocols: [terrains, trajectories, patches, patches_test_as_val]
  holdout_share: 0.2
  fractions: [0.8, 0.1, 0.1]
  budget: {checks_per_pass: 4, patience_passes: 2, max_passes: 30}
  seeds: [0]
  held_out_runs: trained
  train_scored: 10000
  workers: 0
  leakage:
    radii_m: [0.025, 0.05, 0.1]
    yaw_deg: 5.0
    reference_m: 0.05
  memorizer: {metres_per_degree: 0.01, content_queries: 2000}
  bootstrap: 1000
  seed: 0
evaluate:
  test_set: test
  models: [baseline, improved]
  threshold: 0.5
  geometric: {fit_set: train60}
  bootstrap: {resamples: 1000, level: 0.95, seed: 0}
  maps: {headings: 32, stride: 5}
  paper:
    baseline: {accuracy: 0.82, cell: baseline-train12-adadelta, setup: '12 heightmaps,
        5-5-5, Adadelta'}
    improved: {accuracy: 0.96, cell: improved-train60-adam, setup: '60 heightmaps,
        32-64-128, Adam'}
calibration: {set: val, bins: 15}
ceiling:
  sets: [test, val]
  poses: 400
  repeats: 8
  approach_m: 1.5
  max_duration_s: 10.0
  bootstrap: 200
  seed: 0
  workers: 0
robot_compare:
  set: val
  probe: true
  robots:
    blind: {controller: blind}
    perceptive: {controller: perceptive}
    perceptive-harder:
      controller: perceptive
      difficulty: [0.65, 1.0]
    perceptive-hardest:
      controller: perceptive
      difficulty: [0.85, 1.0]
    perceptive-noise-1cm:
      controller: perceptive
      settings: [perception.noise_m=0.01]
    perceptive-noise-2cm:
      controller: perceptive
      settings: [perception.noise_m=0.02]
arrival:
  sets: [val, test]
  lookback_s: 1.0
  min_advance_share: 0.88
  max_roll_deg: 7.0
  choice: {set: val, flat_m: 0.02, advance_quantile: 0.05, roll_quantile: 0.99}
dwa: {v_min: 0.0, v_max: 0.45, w_max: 0.8, a_max: 0.5, alpha_max: 1.6, dt: 0.1, horizon_s: 3.0,
  v_samples: 20, w_samples: 20, heading_gain: 0.2, progress_gain: 1.0, speed_gain: 1.0,
  traversability_gain: 1.0, risk_gain: 0.0, reject_below: 0.5, goal_tolerance: 0.5}
navigate:
  terrain_set: test
  sources: [none, geometric, baseline, improved]
  episodes_per_terrain: 8
  seed: 0
  timeout_s: 60.0
  stuck_window_s: 15.0
  stuck_progress_m: 0.25
  workers: 0
  episodes: {cell_m: 0.25, footprint_m: 0.8, max_slope_deg: 25.0, max_step_m: 0.2,
    edge_margin_m: 1.0, min_distance_m: 4.0, max_distance_m: 7.0, candidates: 400}
  tune:
    set: val
    reject_below: [0.3, 0.5, 0.7]
    risk_gain: [0.0, 1.0]
model:
  optimizer:
    name: adam
    lr: 0.001
    betas: [0.9, 0.999]
    eps: 1.0e-08
    weight_decay: 0.0
  train_set: train60
  patch_size: 32
  input_scale: 10.0
  filters: [32, 64, 128]
  kernel_size: 3
  padding: valid
  batchnorm: true
  pool: each
  pool_size: 2
  dense: 128
  dropout: 0.5
  zero_sum_first_layer: true
optimizer:
  name: adam
  lr: 0.001
  betas: [0.9, 0.999]
  eps: 1.0e-08
  weight_decay: 0.0
experiment: {seed: 0, max_samples: 200000, epoch_samples: 100000, patience: 2, num_threads: 1,
  eval_set: test}
