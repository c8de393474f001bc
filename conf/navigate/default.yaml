# The navigate stage (python -m quadtrav.navigate): the MuJoCo quadruped walks from seeded
# start to goal pairs on the test terrains, following the DWA planner (conf/dwa) every
# dwa.dt, with each cost source in turn. Units: SI (m, s, degrees where named _deg).
terrain_set: test           # data/terrains/<terrain_set>/; the maps stage's maps of it
sources: [none, geometric, baseline, improved]  # none: the goal alone; else data/maps/<source>/
episodes_per_terrain: 8     # start-goal pairs per terrain, the same for every source
seed: 0                     # episode seed (combined with each terrain's own seed)
timeout_s: 60.0             # an episode that has not reached the goal by then times out
stuck_window_s: 15.0        # stuck: the distance to the goal has not dropped by
stuck_progress_m: 0.25      #   stuck_progress_m over the last stuck_window_s
workers: 0                  # processes, one terrain each at a time; 0: one per core

# Episode sampling, from the heightmap's geometry alone (never from a classifier): a grid
# of cells the robot can cross, start and goal on free cells of one connected component.
episodes:
  cell_m: 0.25              # occupancy grid spacing
  footprint_m: 0.8          # a cell is judged on the square patch of this side around it
  max_slope_deg: 25.0       # free: plane slope within the robot's envelope (25 deg)
  max_step_m: 0.2           #   and no step (residual range in 0.1 m) above 0.20 m
  edge_margin_m: 1.0        # cells nearer the map's edge are not free
  min_distance_m: 4.0       # straight-line start-goal distance range
  max_distance_m: 7.0
  candidates: 400           # pairs drawn; those whose straight line crosses a non-free
                            # cell (something to go around) are taken first

# Planner settings chosen on episodes of another set, never on test: every combination of
# the candidates walks tune.set's episodes with every map source (the same episode rules),
# and the one with the highest success rate over the map sources (then SPL, then the first
# listed) is the one the test episodes use. An empty list keeps conf/dwa's value.
tune:
  set: val                  # the maps stage maps this set too
  reject_below: [0.3, 0.5, 0.7]  # calibrated P below which a trajectory is rejected
  risk_gain: [0.0, 1.0]     # 0: the paper's plain cost; 1: the worst pose weighs as the mean
