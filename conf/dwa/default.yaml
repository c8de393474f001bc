# Dynamic Window Approach local planner (quadtrav.navigate.dwa, Fox, Burgard & Thrun 1997).
# Every control period it samples (v, w) velocity pairs reachable within one period, rolls
# each out as a constant-velocity unicycle arc over the horizon, rejects the arcs that pass
# a lethal pose of the traversability map and commands the cheapest of the others.
# Units: SI (m, s, rad). v is forward speed along the heading, w the yaw rate
# (counter-clockwise positive). Every key is required.

# Velocity limits
v_min: 0.0          # m/s, slowest forward speed; 0 = no reversing (<= 0: the robot can stop)
v_max: 0.45         # m/s, fastest: the walking speed commanded in rollouts (speed_mps)
w_max: 0.8          # rad/s, fastest turn either way (|w| <= w_max)

# Acceleration limits: the dynamic window is what these reach from the current (v, w) in dt
a_max: 0.5          # m/s^2, linear (0 -> v_max in 0.9 s; stops from v_max within 0.21 m)
alpha_max: 1.6      # rad/s^2, angular (0 -> w_max in 0.5 s)

# Time
dt: 0.1             # s, control period: each command is held this long
horizon_s: 3.0      # s, rollout length (a multiple of dt: 30 steps); 1.35 m ahead at v_max

# Sampling of the window: v_samples x w_samples pairs, evenly spaced over it (the samples
# nearest v = 0 and w = 0 snap to exactly 0 when the window contains them)
v_samples: 20
w_samples: 20

# Cost gains: every term is normalised to [0, 1]; the planner minimises their weighted sum.
# Heading must stay well below speed (here 0.2 : 1): with heading >= ~0.3 x speed, braking
# straight at an obstacle beats curving round it, and DWA stops in front of a wall or pit
# for good (tests/navigate: pit, wall end 2 m off the line, gap). PythonRobotics' dwa has
# a similar balance: to-goal gain 0.15 per radian against 1.0 per m/s of speed.
heading_gain: 0.2          # |bearing to goal - heading| / pi at the trajectory's end
progress_gain: 1.0         # change in distance to goal over the trajectory, / (v_max horizon_s)
speed_gain: 1.0            # (v_max - v) / (v_max - v_min): prefer fast
traversability_gain: 1.0   # 1 - mean P(traversable) along the trajectory: the paper's cost
risk_gain: 0.0             # 1 - least P along it, its worst pose, so one bad cell is not
                           # averaged away (0: the paper's plain traversability cost).
                           # The navigate stage chooses it and reject_below on val episodes
                           # among navigate.tune's candidates; these values are used where
                           # that lists none, and by any other caller of the planner

# Hard reject: a trajectory that walks through any pose with P(traversable) below this is
# inadmissible, like a lethal cell of a ROS costmap (turning on the spot is never rejected:
# the robot already stands there). The navigate stage gives the planner calibrated P
# (data/evaluation/calibration.json, fitted on val), so one threshold means the same
# chance of success for every source.
reject_below: 0.5

goal_tolerance: 0.5  # m, the goal counts as reached within this distance: the robot stops
