// Geometric path search with OMPL in R^3: start -> ordered waypoints -> goal, one planning problem per leg,
// each leg simplified (vertex reduction + shortcutting), legs joined.
//
// Validity: a position is valid when it lies inside the scene bounds and the distance field reports a
// clearance of at least `clearance` (drone radius + margin + a slack for the field's interpolation error);
// edges are checked every `check_resolution` metres. The final result is validated with FCL by the caller
// (planner.h), since the distance field only approximates the geometry.
//
// Determinism: OMPL draws every random number from generators seeded by one process-wide seed generator. Each
// call re-seeds that generator with `seed` before creating any OMPL object, and the search stops after a fixed
// number of planner iterations, so the same inputs and seed give the same path, in the same process or
// another. `time_limit` is only a safety net: when it cuts a search short the result depends on timing (the
// result's `hit_time_limit` says so). Not thread-safe across concurrent calls (OMPL's seed is global).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "planning/distance_field.h"
#include "planning/planner_kind.h"

namespace gradnav::planning {

// Iterations per leg when PathSearchOptions::iterations_per_leg is 0. A BIT* iteration (one queue step) is
// far cheaper than an RRT* iteration (one sample with rewiring): 20000 vs 1500 cost about the same time.
unsigned default_iterations(PlannerKind kind);

struct PathSearchOptions {
  // Informed RRT* is the default: in bench_plan (legs whose straight segment is blocked: the named scenes
  // flown start -> goal directly, and a slalom of three walls) it solved every problem, as fast as RRT* and
  // 3-4x faster than BIT* at their default budgets, with the shortest paths of the three.
  PlannerKind planner = PlannerKind::kInformedRRTstar;
  std::uint32_t seed = 1;               // > 0
  unsigned iterations_per_leg = 0;      // planner iterations per leg (the deterministic budget); 0 = default_iterations()
  double time_limit = 2.0;              // s, safety limit for the whole search
  double clearance = 0.25;              // m, required distance-field value along the path
  double check_resolution = 0.05;       // m between validity checks along an edge
  bool try_straight_first = true;       // a leg whose straight segment is valid skips the planner
};

struct PathSearchResult {
  std::vector<Eigen::Vector3d> path_W;   // simplified polyline, starts at route.front(), ends at route.back()
  std::vector<std::size_t> route_index;  // path_W[route_index[m]] == route[m]
  double seconds = 0.0;                  // wall time of the search
  bool hit_time_limit = false;
  int legs_planned = 0;                  // legs that needed the planner (others were straight)
};

// Throws gradnav::Error naming the leg and its end points when a route point is invalid or a leg has no path.
PathSearchResult search_path(const std::vector<Eigen::Vector3d>& route_W, const Eigen::AlignedBox3d& bounds_W,
                             const DistanceField& field, const PathSearchOptions& options);

// Polyline helpers.
double polyline_length(const std::vector<Eigen::Vector3d>& path_W);

}  // namespace gradnav::planning
