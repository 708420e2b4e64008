# The navigation environment's configuration with every key at its default (sim/nav_env_config.h documents
# each; tests/sim pin that this file and the built-in defaults agree). Copy it as the `env` section of an
# experiment config and change what you need; unknown keys are rejected.
scene: long_traj_mid          # named scene (synthesized on first use) or a scene YAML path
scene_cache_dir: ""           # "" = $GRADNAV_SCENE_DIR or ./scenes
num_envs: 128
episode_length: 600           # steps of 0.05 s (30 s); then a time-out (truncated)
seed: 1
dtype: float32                # float32 | float64
num_threads: 0                # 0 = all cores
render:
  enabled: true
  rgb: true
  width: 0                    # 0 = the scene's camera (64 x 36 for the named scenes)
  height: 0
  depth_max: 10.0             # m
reference:
  source: plan                # plan | csv | route
  csv: ""                     # with source csv: a `gradnav plan` CSV, relative to this file
  speed: 1.0                  # m/s along the straight route (source route)
  position_gain: 1.0          # 1/s: v_des = v_ref + gain (p_ref - p)
  plan:                       # source plan: the planner's options (planning/planner.h)
    drone_radius: 0.15        # m, the planner's drone sphere ...
    margin: 0.05              # m, ... kept this far off every ellipsoid
    search_slack: 0.05        # m the path search adds to that clearance
    v_max: 2.0                # m/s
    a_max: 3.0                # m/s^2
    waypoint_tolerance: 0.3   # m, each route point passed this close
    pass_gate_centre: true    # route through the gate centre
    max_attempts: 3           # optimizer re-runs with stiffer penalties
    planner: informed         # rrtstar | informed | bitstar
    seed: 1
    iterations: 0             # per leg; 0 = the planner's default
    time_limit: 2.0           # s, safety limit of the path search
    resolution: 0.1           # m, distance field
    k_sigma: 2.0              # ellipsoid semi-axes = k_sigma sigma (which Gaussians are solid: `obstacles`)
    min_radius: 0.01          # m, lower clamp of each semi-axis
start:                        # paper Sec. IV-B
  position_range: 1.0         # m, side of the start cube
  attitude_range: 0.25        # rad, roll/pitch/yaw offsets in [-r, r]
  velocity_range: 0.0         # m/s
  body_rate_range: 0.0        # rad/s
observation_noise: 0.1        # uniform in [-n/2, n/2] on h, q, v
dynamics:
  mass: 1.1
  max_thrust: 26.0
  inertia: [0.01, 0.012, 0.025]
  rate_kp_over_inertia: [100.0, 100.0, 100.0]
  rate_kd_over_inertia: [0.1, 0.08333333333333333, 0.08]
  drag_coefficient: 0.5
  drag_area: 0.1
  air_density: 1.225
  body_rate_delay: 0.8
  thrust_delay: 0.7
  thrust_noise_std: 0.01
  body_rate_noise_std: 0.01
  max_body_rate: [0.5, 0.5, 0.5]
  thrust_range: [0.0, 1.0]
domain_randomization:         # the paper's domain-randomization table
  enabled: true
  mass: [1.0, 1.5]
  max_thrust: [22.0, 30.0]
  inertia_xy: [0.075, 0.125]
  inertia_z: [0.15, 0.25]
  thrust_delay: [0.5, 0.8]
  body_rate_delay: [0.5, 0.8]
  drag_coefficient: [0.4, 0.6]
rewards:                      # the paper's reward table
  survival: 8.0
  linear_velocity: -0.5
  pose: -0.5
  height: -2.0
  action: -1.0
  action_rate: -1.0
  smoothness: -1.0
  yaw_alignment: 0.25
  waypoint: 2.0
  obstacle: 1.0
  out_of_map: -2.0
  ref_tracking: -2.0
  obstacle_threshold: 0.5     # m
  fov_deg: 120.0
  target_height: null         # null = the scene's start height | a height in m | reference (the nearest reference sample's)
  velocity_eps: 0.1           # m/s
  waypoint_advance: passed    # passed (paper) | reached
termination:
  ceiling: 3.0
  floor: 0.0
  max_speed: 20.0
  out_of_map: 3.0
  drone_radius: 0.1
  collision: true
success:                      # paper Sec. IV-B
  waypoint_radius: 0.3
  min_clearance: 0.2
  end_on_goal: false
obstacles:                    # which Gaussians are solid: the env's obstacle points and the plan's ellipsoids
  min_opacity: 0.5
  min_scale: 0.0              # m, largest sigma
  max_scale: 2.0              # m, largest sigma
