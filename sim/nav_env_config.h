// Configuration of the visual navigation environment (sim/nav_env.h), read from YAML. Every key is optional
// (defaults below: the paper where it speaks, reference §2-§9 otherwise); unknown keys are rejected, and bad
// values raise gradnav::Error naming the file and key.
//
//   scene: long_traj_mid          # a named scene (synthesized into scene_cache_dir on first use) or a scene YAML
//   scene_cache_dir: ""           # "" = $GRADNAV_SCENE_DIR or ./scenes
//   num_envs: 128
//   episode_length: 600           # policy steps (30 s) before a time-out (truncation)
//   seed: 1                       # resets, domain randomization, actuator and observation noise
//   dtype: float32                # float32 | float64
//   num_threads: 0                # renderer, KD-tree and LibTorch intra-op threads; 0 = all cores
//   render: {enabled: true, rgb: true, width: 0, height: 0, depth_max: 10.0}
//                                 # width/height 0 = the scene's camera; depth_max clamps depth (m) and stands in
//                                 # for pixels that see nothing; enabled: false -> no images, d_t = depth_max
//   reference: {source: plan, csv: "", speed: 1.0, position_gain: 1.0, plan: {...}}
//                                 # plan: planning/ in-process with the options `plan`; csv: a `gradnav plan` CSV
//                                 # (path relative to this file); route: the straight start-waypoints-goal
//                                 # polyline at `speed` m/s (tests, no planning)
//     plan:                       # planning::PlanOptions (planning/planner.h); defaults = the planner's own
//       drone_radius: 0.15  margin: 0.05  search_slack: 0.05  v_max: 2.0  a_max: 3.0  waypoint_tolerance: 0.3
//       pass_gate_centre: true  max_attempts: 3
//       planner: informed  seed: 1  iterations: 0  time_limit: 2.0   # path search (rrtstar | informed | bitstar;
//                                                                     # iterations 0 = the planner's default)
//       resolution: 0.1           # m, distance field
//       k_sigma: 2.0  min_radius: 0.01   # ellipsoids; which Gaussians are solid comes from `obstacles` below
//   start: {position_range: 1.0, attitude_range: 0.25, velocity_range: 0.0, body_rate_range: 0.0}
//                                 # paper Sec. IV-B: uniform in a cube of this side (m) around the scene start;
//                                 # roll, pitch, yaw offsets uniform in [-r, r] rad; velocities in [-r, r]
//   observation_noise: 0.1        # uniform noise in [-n/2, n/2] on h, q and v of o_t (reference §4.1)
//   dynamics: {...}  domain_randomization: {...}     # sim/quad_config.h
//   rewards:
//     survival: 8.0  linear_velocity: -0.5  pose: -0.5  height: -2.0  action: -1.0  action_rate: -1.0
//     smoothness: -1.0  yaw_alignment: 0.25  waypoint: 2.0  obstacle: 1.0  out_of_map: -2.0
//     ref_tracking: -2.0           # the paper's reward table (weights)
//     obstacle_threshold: 0.5      # m, d_th: the obstacle term is min(d_obst, d_th)
//     fov_deg: 120                 # full cone angle of the FOV obstacle distance, around x_B
//     target_height: null          # m | reference; default (null): the scene's start height; reference: the
//                                  # height of the nearest reference-trajectory sample, so that waypoints far
//                                  # above or below the start (long_traj_* wp3 at 0.9 / 0.7 m) are not fought
//     velocity_eps: 0.1            # m/s, smoothing of v / |v| (so its gradient stays bounded at rest)
//     waypoint_advance: passed     # when the waypoint reward's w_next moves on: passed (paper eq. 3: reached, or
//                                  # past the plane through it normal to the leg) | reached (only within
//                                  # success.waypoint_radius, so a drone that cuts a waypoint is still pulled to it)
//   termination:
//     ceiling: 3.0  floor: 0.0  max_speed: 20.0  out_of_map: 3.0  drone_radius: 0.1  collision: true
//   success:
//     waypoint_radius: 0.3  min_clearance: 0.2  end_on_goal: false
//                                 # end_on_goal: end the episode (as a time-out, with success) once every
//                                 # waypoint has been reached
//   obstacles: {min_opacity: 0.5, min_scale: 0.0, max_scale: 2.0}
//                                 # which Gaussians are solid (planning/obstacle_model.h): their means are the
//                                 # env's obstacle points, and the planned reference avoids their ellipsoids
#pragma once

#include <cstdint>
#include <string>

#include "core/yaml_reader.h"
#include "planning/obstacle_model.h"
#include "planning/planner.h"
#include "sim/quad_config.h"

namespace gradnav::sim {

struct RewardConfig {
  double survival = 8.0;
  double linear_velocity = -0.5;
  double pose = -0.5;
  double height = -2.0;
  double action = -1.0;
  double action_rate = -1.0;
  double smoothness = -1.0;
  double yaw_alignment = 0.25;
  double waypoint = 2.0;
  double obstacle = 1.0;
  double out_of_map = -2.0;
  double ref_tracking = -2.0;
  double obstacle_threshold = 0.5;
  double fov_deg = 120.0;
  bool has_target_height = false;
  double target_height = 0.0;
  bool target_height_from_reference = false;  // target_height: reference
  double velocity_eps = 0.1;
  bool waypoint_advance_on_pass = true;  // waypoint_advance: passed (true) | reached (false)
};

struct TerminationConfig {
  double ceiling = 3.0;
  double floor = 0.0;
  double max_speed = 20.0;
  double out_of_map = 3.0;
  double drone_radius = 0.1;
  bool collision = true;
};

struct SuccessConfig {
  double waypoint_radius = planning::kSuccessWaypointRadius;
  double min_clearance = planning::kSuccessMinClearance;
  bool end_on_goal = false;
};

struct ReferenceConfig {
  enum class Source { kPlan, kCsv, kRoute };
  Source source = Source::kPlan;
  std::string csv;  // absolute after from_yaml
  double speed = 1.0;
  double position_gain = 1.0;  // s^-1
  // Source plan: the planner's options. Their obstacle filter is not used: the plan takes NavEnvConfig::obstacles,
  // so that it avoids the Gaussians the env collides with (reference_plan_options).
  planning::PlanOptions plan;
};

struct StartConfig {
  double position_range = 1.0;
  double attitude_range = 0.25;
  double velocity_range = 0.0;
  double body_rate_range = 0.0;
};

struct RenderConfig {
  bool enabled = true;
  bool rgb = true;
  int width = 0, height = 0;
  double depth_max = 10.0;
};

struct NavEnvConfig {
  std::string scene = "long_traj_mid";
  std::string scene_cache_dir;
  int num_envs = 128;
  int episode_length = 600;
  std::uint64_t seed = 1;
  bool float64 = false;
  int num_threads = 0;
  RenderConfig render;
  ReferenceConfig reference;
  StartConfig start;
  double observation_noise = 0.1;
  QuadConfig dynamics;
  DomainRandomizationConfig domain_randomization;
  RewardConfig rewards;
  TerminationConfig termination;
  SuccessConfig success;
  planning::SolidGaussianFilter obstacles;

  // Reads a mapping with the keys above (e.g. the `env` section of an experiment config). Relative paths
  // (a scene YAML, the reference CSV) are resolved against the folder of node.file.
  static NavEnvConfig from_yaml(const yaml::Reader& node);
  static NavEnvConfig load(const std::string& yaml_path);
};

// The options NavEnv plans its reference with (source plan): reference.plan with the env's obstacle filter.
planning::PlanOptions reference_plan_options(const NavEnvConfig& config);
// Text that differs whenever two configs' reference_plan_options() differ in a field the YAML reaches (a cache key
// for planned references, beside the scene and reference source).
std::string reference_plan_key(const NavEnvConfig& config);

}  // namespace gradnav::sim
