// Trajectory optimization with Ceres: a uniform quintic B-spline (bspline.h says why) initialised from the
// OMPL polyline, minimising
//   w_jerk * integral |jerk|^2 dt  +  w_time * T
//   + penalties for clearance below (clearance + clearance_buffer) read from the distance field,
//     for leaving the scene bounds, for |v| above limit_fraction * v_max and |a| above limit_fraction * a_max,
//     and for missing each route point (waypoints; start and goal are held exactly at rest).
// All costs are autodiff functors; the distance field enters through a ceres::CostFunction that supplies its
// trilinear value and gradient (wrapped with ceres::CostFunctionToFunctor).
// After the solve the timing is stretched, if needed, so that the speed and acceleration limits hold exactly
// on a dense sampling (stretching time keeps the shape, hence the clearance), and rounded up so that the
// duration is a whole number of output steps.
#pragma once

#include <cstddef>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "planning/bspline.h"
#include "planning/distance_field.h"
#include "planning/trajectory.h"

namespace gradnav::planning {

struct TrajectoryOptOptions {
  double v_max = 2.0;              // m/s
  double a_max = 3.0;              // m/s^2
  double limit_fraction = 0.9;     // the optimizer aims below the limits by this factor
  double clearance = 0.2;          // m, required obstacle distance of the centre (drone radius + margin)
  double clearance_buffer = 0.08;  // m, optimizer target above `clearance` (covers the field's error)
  double control_spacing = 0.4;    // m between initial control points along the path
  double init_speed_fraction = 0.5;  // initial timing: this fraction of v_max
  int samples_per_segment = 5;     // cost samples per knot interval
  double w_jerk = 0.05;
  double w_time = 1.0;
  double w_clearance = 2000.0;
  double w_limits = 200.0;
  double w_waypoint = 2000.0;
  int max_iterations = 100;
  double output_dt = 0.05;         // s, sampling step of the result (kPolicyDt)
};

struct OptimizedTrajectory {
  QuinticBSpline spline;
  std::vector<double> route_times;     // time at which the spline passes each route point (nominal)
  QuinticBSpline initial_spline;       // the initial guess (for figures and comparisons)
  double seconds = 0.0;                // wall time of the solve
  int iterations = 0;
  double initial_cost = 0.0, final_cost = 0.0;
  double time_stretch = 1.0;           // factor applied after the solve to respect the limits
};

// path_W: polyline from the path search; route_index: its indices of the route points (start, waypoints, goal).
// Throws gradnav::Error for a degenerate path or options.
OptimizedTrajectory optimize_trajectory(const std::vector<Eigen::Vector3d>& path_W,
                                        const std::vector<std::size_t>& route_index, const DistanceField& field,
                                        const Eigen::AlignedBox3d& bounds_W, const TrajectoryOptOptions& options);

// Samples the spline every dt from 0 to its duration (inclusive; the duration is a multiple of dt when it came
// from optimize_trajectory).
ReferenceTrajectory sample_trajectory(const QuinticBSpline& spline, double dt);

}  // namespace gradnav::planning
