# Terrain generation: the paper's 12 vs 60 training maps, plus validation and held-out test.
#
# Maps are 10 x 10 m (IDSIA's size) sampled every 0.05 m: 201 x 201 heights. Finer grids
# cost simulation speed (MuJoCo ran a 500 x 500 hfield at half the speed of 200 x 200);
# at 0.05 m a 0.3 m stair tread still spans 6 samples and a 0.1 m bar 2.
size_m: 10.0
resolution_m: 0.05
# Maps of a set span this range of difficulty (0 = flat, 1 = impossible). Re-spanned for the
# MPC trot, which walks much more than the virtual-model trot did: with [0.3, 1] the test set
# was 76% traversable and hills 99.8% (one class); with [0.5, 1] and hills up to 60 degrees
# it is 59%, every family between 31% (rough) and 76% (holes). Measured on the test set,
# rollouts.repeats=3 and 160 s per map (the default walks 480 s).
difficulty: [0.5, 1.0]

sets:
  train60: {maps: 60, seed: 60}          # the improved model's 60 maps
  train12: {maps: 12, subset_of: train60} # the baseline's 12: the first 12 of train60
  val: {maps: 16, seed: 16}              # early stopping and model selection
  test: {maps: 24, seed: 24}             # held out: its own seeds, every family 3 times

# Families, dealt round-robin into every set in this order. Each severity parameter is an
# [easy, hard] pair interpolated by the map's difficulty; other ranges are drawn at random.
families:
  hills:
    slope_deg: [0.0, 60.0]   # steepest local slope; the robot climbs 25 deg, not 30
    feature_m: 1.5
  slopes:
    slope_deg: [0.0, 40.0]
    run_m: [2.5, 4.0]
    plateau_m: [1.0, 3.0]
  stairs:
    step_m: [0.0, 0.30]
    tread_m: [0.25, 0.40]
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
