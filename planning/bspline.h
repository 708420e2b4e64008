// Uniform quintic B-spline in R^3, the representation of optimized reference trajectories.
//
// Why a uniform quintic B-spline: it is C4 (continuous position through snap), so the jerk we penalise is a
// continuous function and a quadrotor tracking it sees continuous body rates (jerk) and torques (snap);
// every point depends on only six control points, which keeps the Ceres problem banded and sparse; uniform
// knots make the whole timing one scalar (the knot interval dt), so "total time" is a single variable;
// and repeating a control point five times pins the curve there at rest (v = a = jerk = snap = 0), which is
// how start and goal are held fixed without constraints.
//
// Segment s in [0, n_segments) spans t in [s dt, (s+1) dt] and uses control points s..s+5; with
// u = t/dt - s: p(u) = [1 u u^2 u^3 u^4 u^5] M [P_s .. P_{s+5}]^T. Control point j "belongs" to t = (j-2) dt.
#pragma once

#include <array>
#include <vector>

#include <Eigen/Core>

namespace gradnav::planning {

// Weights of the six control points of a segment for the derivative of order `order` (0..5) with respect to
// u at local parameter u in [0, 1] (divide by dt^order for time derivatives).
std::array<double, 6> quintic_bspline_weights(double u, int order);

struct QuinticBSpline {
  std::vector<Eigen::Vector3d> control_points;  // at least 6
  double knot_dt = 0.1;                         // s

  int num_segments() const { return int(control_points.size()) - 5; }
  double duration() const { return num_segments() * knot_dt; }
  // Derivative of order 0..5 with respect to time at t (clamped to [0, duration()]).
  Eigen::Vector3d evaluate(double t, int order = 0) const;
};

}  // namespace gradnav::planning
