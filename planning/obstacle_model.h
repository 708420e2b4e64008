// The obstacle model of a splat scene, owned here for planning/ and sim/ alike: which Gaussians are solid (the
// opacity and size cut-offs), the paper's success thresholds (Sec. IV-B) and the planner's drone sphere. Units m,
// world frame W.
//
// The same solid Gaussians are represented twice, on purpose:
//  - planning/obstacles.h: each one an ellipsoid (semi-axes k_sigma * sigma) with an exact signed distance, for
//    FCL and the distance field. Built once per scene; a plan keeps the drone *sphere* off the splat's surfaces,
//    so its clearance is kPlanDroneRadius + kPlanMargin from ellipsoid surfaces.
//  - sim/obstacle_index.h: their means, as points in a KD-tree. The env asks for every env's nearest point at
//    every step, which must cost about a microsecond; and the paper's obstacle reward and success clearance are
//    distances to the scene's points. So the env's thresholds (termination.drone_radius, the success clearance
//    kSuccessMinClearance) are distances to means, not to surfaces, and are not interchangeable with the plan's.
// Only the filter below decides what is solid, so the two representations always describe the same Gaussians.
#pragma once

#include <cstddef>

#include "render/gaussian_cloud.h"

namespace gradnav::planning {

// Paper Sec. IV-B: a flight succeeds when it passes each waypoint within this radius, in order ...
inline constexpr double kSuccessWaypointRadius = 0.3;  // m
// ... and keeps at least this distance to the scene's obstacle points throughout.
inline constexpr double kSuccessMinClearance = 0.2;  // m
// The planner's drone: a sphere of this radius that must keep kPlanMargin off every ellipsoid.
inline constexpr double kPlanDroneRadius = 0.15;  // m
inline constexpr double kPlanMargin = 0.05;       // m

// Which Gaussians are solid.
struct SolidGaussianFilter {
  double min_opacity = 0.5;  // activated opacity; fainter Gaussians (haze, floaters) are not solid
  double min_scale = 0.0;    // m, largest sigma below this -> not solid (specks)
  double max_scale = 2.0;    // m, largest sigma above this -> not solid (background blobs of a capture)
};

enum class Solidity { kSolid, kTooFaint, kBadSize };  // kBadSize also for a non-finite mean or scale

Solidity solidity(const GaussianCloud& cloud, std::size_t i, const SolidGaussianFilter& filter);

}  // namespace gradnav::planning
