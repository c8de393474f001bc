# Rollout labeling: the quadruped walks every terrain at a constant commanded velocity.
# Trials of up to 20 s (IDSIA drove 20 s trials) from seeded random starts; a trial ends
# early when the robot leaves the map (about 9 s on average from a random start on a 10 m
# map), falls or the simulation blows up. Every map gets at least trials_per_map trials and
# then more until they add up to simulated_s_per_map: hard maps, where the robot falls
# within a second or two, would otherwise yield a fraction of the data of easy ones.
# 60 maps x 480 s = 28,800 s = 576,000 samples at 20 Hz for train60. Not every sample gets
# a label (the warm-up, and a window cut short by the trial's end), so 320 s gave 241,604
# labeled train60 patches; 480 s is for the paper's ~350,000.
seed: 0
sets: [train60, train12, val, test]   # a map in several sets is simulated once
trials_per_map: 24
simulated_s_per_map: 480.0
max_trials_per_map: 400
set_budget: {}      # a set's share of the two budgets above (1 if not named): docs/development.md
repeats: 3          # each seeded start walked this many times (trials share it in turn),
jitter_m: 0.02      # each from the start offset by up to this in x and y,
jitter_deg: 2.0     # up to this in heading, and at a seeded random gait phase
duration_s: 20.0
speed_mps: 0.45
yaw_rate: 0.0
record_hz: 20.0
start_margin_m: 1.0
batch_size: 48      # trials stepped in lockstep per process (32+ amortise the controller)
workers: 0          # processes; 0 = one per core
end:
  edge_margin_m: 0.6
  max_tilt_deg: 50.0     # falls: roll or pitch beyond this, or the body (base) touches the terrain
  max_speed_mps: 5.0
