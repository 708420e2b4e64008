// The reference-trajectory pipeline: splat -> obstacles -> FCL world + distance field -> OMPL path through the
// route (start, waypoints with the gate centre, goal) -> Ceres-optimized quintic B-spline -> samples every
// kPolicyDt -> FCL validation. Failures throw gradnav::Error saying which constraint failed and where.
//
//   PlanningScene scene = load_planning_scene("scenes/gate_mid.yaml", options);
//   PlanResult plan = plan_reference(scene, options);
//   write_trajectory_csv("traj.csv", plan.trajectory);  write_plan_yaml("traj.yaml", scene, options, plan);
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "planning/collision_world.h"
#include "planning/distance_field.h"
#include "planning/obstacle_model.h"
#include "planning/obstacles.h"
#include "planning/path_search.h"
#include "planning/trajectory.h"
#include "planning/trajectory_opt.h"
#include "planning/validate.h"
#include "render/gaussian_cloud.h"
#include "render/scene.h"

namespace gradnav::planning {

struct PlanOptions {
  ObstacleOptions obstacles;
  DistanceFieldOptions field;
  double drone_radius = kPlanDroneRadius;  // m
  double margin = kPlanMargin;              // m; required centre clearance = drone_radius + margin
  double search_slack = 0.05;        // m added to the clearance the path search demands of the distance field
  PathSearchOptions search;          // its `clearance` is set from the three values above
  TrajectoryOptOptions optimizer;    // its `clearance`, limits and output_dt are set from this struct
  double v_max = 2.0;                // m/s
  double a_max = 3.0;                // m/s^2
  double waypoint_tolerance = kSuccessWaypointRadius;  // m
  bool pass_gate_centre = true;      // insert the gate centre into the route unless a waypoint is on it
  int max_attempts = 3;              // optimizer re-runs with stiffer penalties when validation fails
};

// Geometry of one scene, built once and shared by every plan in it.
struct PlanningScene {
  SceneSpec spec;
  ObstacleSet obstacles;
  std::unique_ptr<CollisionWorld> world;
  DistanceField field;
  double seconds_obstacles = 0.0, seconds_world = 0.0, seconds_field = 0.0;
};

// Builds the geometry from a cloud already in W (the spec's transform already applied).
PlanningScene build_planning_scene(const SceneSpec& spec, const GaussianCloud& cloud_W, const PlanOptions& options);
// Reads the scene YAML and its splat file, applies the scene's transform, builds the geometry.
PlanningScene load_planning_scene(const std::string& scene_yaml, const PlanOptions& options);

// start, waypoints (and the gate centre, inserted where it lengthens the route least), goal.
std::vector<Eigen::Vector3d> plan_route(const SceneSpec& spec, bool pass_gate_centre);

struct PlanResult {
  std::vector<Eigen::Vector3d> route_W;
  PathSearchResult path;
  OptimizedTrajectory optimized;
  ReferenceTrajectory trajectory;    // sampled every kPolicyDt
  ValidationReport validation;
  int attempts = 0;
  double seconds_search = 0.0, seconds_optimize = 0.0, seconds_validate = 0.0;
};

// Throws gradnav::Error: a route point not in free space (named, with its clearance), no path for a leg, or a
// trajectory that still violates a constraint after max_attempts (the violation, with t and p).
PlanResult plan_reference(const PlanningScene& scene, const PlanOptions& options);

// The parameters a trajectory came from, written beside its CSV.
void write_plan_yaml(const std::string& path, const PlanningScene& scene, const PlanOptions& options,
                     const PlanResult& result);

}  // namespace gradnav::planning
