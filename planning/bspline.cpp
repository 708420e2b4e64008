#include "planning/bspline.h"

#include <algorithm>
#include <cmath>

#include "core/error.h"

namespace gradnav::planning {

namespace {
// Basis matrix of the uniform quintic B-spline (Qin 2000), rows = powers of u, columns = control points.
constexpr double kM[6][6] = {{1, 26, 66, 26, 1, 0},     {-5, -50, 0, 50, 5, 0},  {10, 20, -60, 20, 10, 0},
                             {-10, 20, 0, -20, 10, 0},  {5, -20, 30, -20, 5, 0}, {-1, 5, -10, 10, -5, 1}};
}  // namespace

std::array<double, 6> quintic_bspline_weights(double u, int order) {
  if (order < 0 || order > 5) throw Error("quintic B-spline: derivative order must be 0..5");
  // d^order/du^order of u^i = i!/(i-order)! u^(i-order).
  double powers[6] = {0, 0, 0, 0, 0, 0};
  for (int i = order; i < 6; ++i) {
    double c = 1.0;
    for (int k = 0; k < order; ++k) c *= double(i - k);
    powers[i] = c * std::pow(u, i - order);
  }
  std::array<double, 6> w{};
  for (int j = 0; j < 6; ++j) {
    double s = 0.0;
    for (int i = 0; i < 6; ++i) s += powers[i] * kM[i][j];
    w[j] = s / 120.0;
  }
  return w;
}

Eigen::Vector3d QuinticBSpline::evaluate(double t, int order) const {
  const int n = num_segments();
  if (n < 1) throw Error("quintic B-spline: needs at least 6 control points");
  if (!(knot_dt > 0.0)) throw Error("quintic B-spline: knot_dt must be > 0");
  const double x = std::clamp(t / knot_dt, 0.0, double(n));
  const int s = std::min(n - 1, int(std::floor(x)));
  const std::array<double, 6> w = quintic_bspline_weights(x - s, order);
  Eigen::Vector3d r = Eigen::Vector3d::Zero();
  for (int j = 0; j < 6; ++j) r += w[j] * control_points[s + j];
  return r / std::pow(knot_dt, order);
}

}  // namespace gradnav::planning
