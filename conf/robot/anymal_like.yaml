# ANYmal-C-like quadruped: geometry, masses, actuation and trot-controller parameters.
# Loaded by quadtrav.robot.RobotConfig.from_dict; every key is required.
# Units: SI (m, kg, s, rad, N, Nm). Leg order everywhere: LF, RF, LH, RH.
name: anymal_like

body:
  mass: 19.2                       # kg (base incl. battery/electronics)
  inertia_size: [1.05, 0.32, 0.18] # m, box used for the base inertia
  collision_size: [0.78, 0.30, 0.18]  # m, shorter collision box so legs do not hit it
  haa_pos: [0.30, 0.104, 0.0]      # m, LF hip abduction joint in base frame (mirrored for others)
  hfe_offset: [0.06, 0.086, 0.0]   # m, HFE joint relative to HAA (LF; mirrored)

leg:
  hip_mass: 2.8
  thigh_mass: 3.1
  shank_mass: 0.6
  thigh_length: 0.285
  shank_length: 0.3275             # knee to foot-sphere centre
  thigh_radius: 0.04
  shank_radius: 0.025
  foot_radius: 0.03
  touch_site_scale: 1.3            # touch-sensor sphere radius / foot radius
  haa_range: [-0.72, 0.49]         # rad, left legs (mirrored for right legs)
  hfe_range: [-1.6, 1.6]           # rad
  kfe_range: [0.15, 2.8]           # rad, magnitude; front knees negative (point back), hind positive
  armature: 0.03                   # kg m^2 reflected rotor inertia per joint
  damping: 0.3                     # Nm s/rad passive joint damping
  frictionloss: 0.1                # Nm

actuator:
  torque_limit: 80.0               # Nm, each of the 12 joints
  kp: 120.0                        # Nm/rad, MuJoCo position actuator stiffness
  kv: 3.0                          # Nm s/rad, MuJoCo position actuator damping

sim:
  timestep: 0.002                  # s, physics step (500 Hz)
  control_decimation: 5            # physics steps per controller tick (100 Hz control)
  integrator: implicitfast
  solver_iterations: 30
  ls_iterations: 10
  foot_friction: 0.9
  terrain_friction: 1.0
  contact_timeconst: 0.015         # s, contact solref time constant (stiff enough that feet do not sink into hfield cells)
  hfield_base: 0.5                 # m, thickness of the heightfield box below its lowest sample

gait:
  height: 0.48                     # m, base height above the ground (foot-sphere centre + radius)
  stance_width: 0.20               # m, nominal |y| of the feet in the horizontal frame
  stance_x_offset: 0.0             # m, nominal foot x relative to the HAA joint x
  period: 0.8                      # s, trot cycle
  duty: 0.6                        # stance fraction of the cycle
  swing_height: 0.18               # m, swing apex above the higher of lift-off / touch-down height
  stumble_height: 0.10             # m, extra apex after an early (stumble) contact in swing
  lift_fraction: 0.25              # swing phase fraction of the near-vertical lift / drop
  touchdown_min_phase: 0.6         # swing phase after which a contact ends the swing early
  stumble_window: [0.05, 0.5]      # swing phases in which a contact triggers the stumble reflex
  raibert_gain: 0.12               # s, foot placement feedback on velocity error
  max_step: 0.25                   # m, clip of the touch-down offset from the nominal foot
  search_speed: 0.6                # m/s, leg extension speed of a late touch-down
  search_depth: 0.15               # m, max extra extension while searching
  contact_threshold: 15.0          # N, touch-sensor force counted as contact
  stop_threshold: 0.02             # |v| (m/s) and |w| (rad/s) below which the robot stands still
  # virtual-model stance controller (gait.stance: virtual_model; ki_xy / kv_xy also sets the MPC's
  # velocity integral action, friction_coef its cones)
  kp_height: 60.0                  # 1/s^2
  kd_height: 12.0                  # 1/s
  kv_xy: 3.0                       # 1/s, horizontal velocity tracking
  ki_xy: 4.0                       # 1/s^2, integral of the horizontal velocity error
  vel_integral_max: 0.5            # m, clip of that integral
  stance_feedforward: 3.0          # stance feet targets shift back by this many ticks of commanded motion
  kp_attitude: 80.0                # 1/s^2
  kd_attitude: 10.0                # 1/s
  kp_yaw: 16.0                     # 1/s^2, heading (integrated yaw-rate command) tracking
  kd_yaw: 8.0                      # 1/s, yaw-rate tracking
  heading_error_max: 0.3           # rad, clip of the heading error
  body_inertia: [0.9, 2.5, 2.8]    # kg m^2, approx. whole-body inertia (roll, pitch, yaw)
  friction_coef: 0.6               # friction cone used to clip planned foot forces
  slope_follow: 0.6                # fraction of estimated ground pitch/roll adopted by the body
  stance: mpc                      # stance forces: mpc (convex MPC below) or virtual_model (PD wrench, least squares)
  ground_filter: 5.0               # 1/s, low-pass rate of the ground height / slope estimate
  height_filter: 6.0               # 1/s, low-pass rate of the body height target

# Convex model-predictive stance control (quadtrav.robot.mpc): single rigid body, pyramid
# friction cones around the estimated ground normal (gait.friction_coef), solved with DAQP.
mpc:
  horizon: 10                      # prediction steps
  dt: 0.04                         # s, prediction step (horizon 0.4 s = half a trot cycle)
  decimation: 2                    # controller ticks per QP (2 x 0.01 s = 50 Hz); forces held between
  # state-error weights: roll, pitch, yaw, x, y, z, omega x, y, z, velocity x, y, z
  weights: [200.0, 200.0, 50.0, 0.0, 0.0, 200.0, 2.0, 2.0, 2.0, 20.0, 20.0, 5.0]
  force_weight: 1.0e-5             # weight on |f|^2 (N^-2)
  f_min: 5.0                       # N, least normal force of a stance foot
  f_max: 600.0                     # N, largest normal force of a stance foot

# What the robot sees of the terrain (quadtrav.robot.perceptive): the blind trot reads
# nothing; the perceptive one reads the exact heightmap it walks on (plus noise_m of height
# noise) to swing over what lies on a foot's path, land at the map's height and move each
# foothold off edges, slopes and rough cells within a small window.
perception:
  controller: blind                # blind (proprioception only) or perceptive
  clearance_m: 0.08                # swing apex above the highest terrain on the foot's path
  swing_samples: 8                 # points of the lift-off to touch-down segment looked at
  foothold_window_m: 0.10          # side of the square searched around the nominal foothold
  foothold_cells: 5                # candidates a side in that window (odd: the nominal one in the middle)
  distance_weight: 10.0            # cost per metre away from the nominal foothold
  slope_weight: 1.0                # cost per unit surface gradient (rise per metre)
  edge_weight: 2.0                 # cost of a cell with a discontinuity within edge_radius_m
  rough_weight: 20.0               # cost per metre of height spread around the cell
  edge_step_m: 0.04                # m, a local height range above this is an edge
  edge_radius_m: 0.06              # m, how close to an edge a foot may land
  noise_m: 0.0                     # m, std of the height noise on the perceived map
  foot_normals: true               # each foot's friction cone about the map's normal under it
