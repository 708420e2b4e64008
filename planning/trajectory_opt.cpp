#include "planning/trajectory_opt.h"

#include <algorithm>
#include <chrono>
#include <cmath>

#include <ceres/ceres.h>

#include "core/error.h"

namespace gradnav::planning {

namespace {

// The distance field as a Ceres cost: value and gradient of its trilinear interpolant.
class DistanceFieldCost : public ceres::SizedCostFunction<1, 3> {
 public:
  explicit DistanceFieldCost(const DistanceField& field) : field_(field) {}
  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override {
    const Eigen::Vector3d p(parameters[0][0], parameters[0][1], parameters[0][2]);
    Eigen::Vector3d g;
    residuals[0] = field_.distance(p, &g);
    if (jacobians && jacobians[0]) {
      jacobians[0][0] = g.x();
      jacobians[0][1] = g.y();
      jacobians[0][2] = g.z();
    }
    return true;
  }

 private:
  const DistanceField& field_;
};

struct SegmentWeights {
  std::array<double, 6> w[4];  // position, d/du, d2/du2, d3/du3
};

SegmentWeights weights_at(double u) {
  SegmentWeights s;
  for (int k = 0; k < 4; ++k) s.w[k] = quintic_bspline_weights(u, k);
  return s;
}

// One cost sample on one segment: clearance, bounds, speed and acceleration limits, and jerk.
struct SampleFunctor {
  static constexpr int kResiduals = 9;
  SampleFunctor(const DistanceField& field, const SegmentWeights& w, const Eigen::AlignedBox3d& box, double target,
                const TrajectoryOptOptions& o)
      : field_(new DistanceFieldCost(field)), w_(w), lo_(box.min()), hi_(box.max()), target_(target),
        sqrt_wc_(std::sqrt(o.w_clearance)), sqrt_wl_(std::sqrt(o.w_limits)),
        vlim_(o.limit_fraction * o.v_max), alim_(o.limit_fraction * o.a_max),
        wj_(o.w_jerk / o.samples_per_segment) {}

  template <typename T>
  bool operator()(const T* p0, const T* p1, const T* p2, const T* p3, const T* p4, const T* p5, const T* dt,
                  T* r) const {
    const T* P[6] = {p0, p1, p2, p3, p4, p5};
    T d[4][3];
    for (int k = 0; k < 4; ++k)
      for (int c = 0; c < 3; ++c) {
        d[k][c] = T(0);
        for (int j = 0; j < 6; ++j) d[k][c] += w_.w[k][j] * P[j][c];
      }
    const T inv = T(1) / dt[0];
    T dist;
    field_(d[0], &dist);
    r[0] = dist < T(target_) ? sqrt_wc_ * (T(target_) - dist) : T(0);
    for (int c = 0; c < 3; ++c) {
      const T below = T(lo_[c]) - d[0][c], above = d[0][c] - T(hi_[c]);
      r[1 + c] = below > T(0) ? sqrt_wc_ * below : (above > T(0) ? sqrt_wc_ * above : T(0));
    }
    T v2 = T(0), a2 = T(0);
    for (int c = 0; c < 3; ++c) {
      const T v = d[1][c] * inv, a = d[2][c] * inv * inv;
      v2 += v * v;
      a2 += a * a;
    }
    r[4] = v2 > T(vlim_ * vlim_) ? sqrt_wl_ * (v2 - T(vlim_ * vlim_)) / T(vlim_) : T(0);
    r[5] = a2 > T(alim_ * alim_) ? sqrt_wl_ * (a2 - T(alim_ * alim_)) / T(alim_) : T(0);
    const T sj = ceres::sqrt(T(wj_) * dt[0]) * inv * inv * inv;
    for (int c = 0; c < 3; ++c) r[6 + c] = sj * d[3][c];
    return true;
  }

  ceres::CostFunctionToFunctor<1, 3> field_;
  SegmentWeights w_;
  Eigen::Vector3d lo_, hi_;
  double target_, sqrt_wc_, sqrt_wl_, vlim_, alim_, wj_;
};

// The spline must pass a route point at the start of segment s (u = 0).
struct WaypointFunctor {
  WaypointFunctor(const Eigen::Vector3d& p, double w) : p_(p), sw_(std::sqrt(w)), w_(quintic_bspline_weights(0.0, 0)) {}
  template <typename T>
  bool operator()(const T* p0, const T* p1, const T* p2, const T* p3, const T* p4, T* r) const {
    const T* P[5] = {p0, p1, p2, p3, p4};
    for (int c = 0; c < 3; ++c) {
      T x = T(0);
      for (int j = 0; j < 5; ++j) x += w_[j] * P[j][c];
      r[c] = sw_ * (x - T(p_[c]));
    }
    return true;
  }
  Eigen::Vector3d p_;
  double sw_;
  std::array<double, 6> w_;
};

// w_time * T with T = n_segments * dt, as half a squared residual.
struct TimeFunctor {
  explicit TimeFunctor(double scale) : scale_(scale) {}
  template <typename T>
  bool operator()(const T* dt, T* r) const {
    r[0] = ceres::sqrt(T(scale_) * dt[0]);
    return true;
  }
  double scale_;
};

}  // namespace

ReferenceTrajectory sample_trajectory(const QuinticBSpline& spline, double dt) {
  if (!(dt > 0.0)) throw Error("sample_trajectory: dt must be > 0");
  const double T = spline.duration();
  const int n = int(std::ceil(T / dt - 1e-6));
  ReferenceTrajectory tr;
  tr.samples.reserve(n + 1);
  for (int k = 0; k <= n; ++k) {
    TrajectorySample s;
    s.t = std::min(T, k * dt);
    s.p_W = spline.evaluate(s.t, 0);
    s.v_W = spline.evaluate(s.t, 1);
    s.a_W = spline.evaluate(s.t, 2);
    tr.samples.push_back(s);
  }
  return tr;
}

OptimizedTrajectory optimize_trajectory(const std::vector<Eigen::Vector3d>& path,
                                        const std::vector<std::size_t>& route_index, const DistanceField& field,
                                        const Eigen::AlignedBox3d& bounds, const TrajectoryOptOptions& o) {
  using Clock = std::chrono::steady_clock;
  const auto t0 = Clock::now();
  if (path.size() < 2 || route_index.size() < 2 || route_index.front() != 0 || route_index.back() + 1 != path.size())
    throw Error("trajectory optimization: the path needs a start and a goal, and route indices that span it");
  if (!(o.v_max > 0 && o.a_max > 0 && o.control_spacing > 0 && o.init_speed_fraction > 0 && o.samples_per_segment > 0 &&
        o.output_dt > 0 && o.limit_fraction > 0 && o.limit_fraction <= 1))
    throw Error("trajectory optimization: v_max, a_max, control_spacing, init_speed_fraction, samples_per_segment, "
                "output_dt must be > 0 and limit_fraction in (0, 1]");

  // 1. Resample each leg of the polyline at <= control_spacing; route points stay exact samples.
  std::vector<Eigen::Vector3d> q{path.front()};
  std::vector<std::size_t> q_route{0};
  for (std::size_t m = 0; m + 1 < route_index.size(); ++m) {
    std::vector<Eigen::Vector3d> leg(path.begin() + route_index[m], path.begin() + route_index[m + 1] + 1);
    std::vector<double> cum{0.0};
    for (std::size_t i = 1; i < leg.size(); ++i) cum.push_back(cum.back() + (leg[i] - leg[i - 1]).norm());
    const double L = cum.back();
    const int n = std::max(1, int(std::ceil(L / o.control_spacing)));
    std::size_t seg = 0;
    for (int k = 1; k <= n; ++k) {
      const double s = L * k / n;
      while (seg + 2 < cum.size() && cum[seg + 1] < s) ++seg;
      const double len = cum[seg + 1] - cum[seg];
      const double f = len > 0 ? std::clamp((s - cum[seg]) / len, 0.0, 1.0) : 1.0;
      q.push_back(k == n ? leg.back() : Eigen::Vector3d(leg[seg] + f * (leg[seg + 1] - leg[seg])));
    }
    q_route.push_back(q.size() - 1);
  }
  const std::size_t M = q.size() - 1;

  // 2. Control points: start x5, interior samples, goal x5 (rest at both ends).
  OptimizedTrajectory result;
  QuinticBSpline& sp = result.spline;
  for (int i = 0; i < 5; ++i) sp.control_points.push_back(q.front());
  for (std::size_t i = 1; i < M; ++i) sp.control_points.push_back(q[i]);
  for (int i = 0; i < 5; ++i) sp.control_points.push_back(q.back());
  sp.knot_dt = o.control_spacing / (o.init_speed_fraction * o.v_max);
  const int nseg = sp.num_segments();
  result.initial_spline = sp;

  // 3. The problem.
  ceres::Problem problem;
  double dt = sp.knot_dt;
  const int N = int(sp.control_points.size());
  for (int j = 0; j < N; ++j) {
    problem.AddParameterBlock(sp.control_points[j].data(), 3);
    if (j < 5 || j >= N - 5) problem.SetParameterBlockConstant(sp.control_points[j].data());
  }
  problem.AddParameterBlock(&dt, 1);
  problem.SetParameterLowerBound(&dt, 0, 0.02);
  problem.SetParameterUpperBound(&dt, 0, 10.0);
  const double target = o.clearance + o.clearance_buffer;
  for (int s = 0; s < nseg; ++s) {
    for (int k = 0; k < o.samples_per_segment; ++k) {
      const double u = (k + 0.5) / o.samples_per_segment;
      auto* cost = new ceres::AutoDiffCostFunction<SampleFunctor, SampleFunctor::kResiduals, 3, 3, 3, 3, 3, 3, 1>(
          new SampleFunctor(field, weights_at(u), bounds, target, o));
      std::vector<double*> blocks;
      for (int j = 0; j < 6; ++j) blocks.push_back(sp.control_points[s + j].data());
      blocks.push_back(&dt);
      problem.AddResidualBlock(cost, nullptr, blocks);
    }
  }
  for (std::size_t m = 1; m + 1 < q_route.size(); ++m) {
    const int s = 2 + int(q_route[m]);  // control point 4 + i belongs to the start of segment 2 + i
    auto* cost = new ceres::AutoDiffCostFunction<WaypointFunctor, 3, 3, 3, 3, 3, 3>(
        new WaypointFunctor(q[q_route[m]], o.w_waypoint));
    std::vector<double*> blocks;
    for (int j = 0; j < 5; ++j) blocks.push_back(sp.control_points[s + j].data());
    problem.AddResidualBlock(cost, nullptr, blocks);
  }
  problem.AddResidualBlock(new ceres::AutoDiffCostFunction<TimeFunctor, 1, 1>(new TimeFunctor(2.0 * o.w_time * nseg)),
                           nullptr, &dt);

  ceres::Solver::Options so;
  so.linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY;
  so.max_num_iterations = o.max_iterations;
  so.num_threads = 1;  // deterministic, and the machine is small
  so.logging_type = ceres::SILENT;
  so.minimizer_progress_to_stdout = false;
  so.function_tolerance = 1e-7;
  ceres::Solver::Summary summary;
  ceres::Solve(so, &problem, &summary);
  if (!summary.IsSolutionUsable())
    throw Error("trajectory optimization: Ceres failed: " + summary.message);
  sp.knot_dt = dt;
  result.iterations = int(summary.iterations.size());
  result.initial_cost = summary.initial_cost;
  result.final_cost = summary.final_cost;

  // 4. Stretch time until the limits hold on a dense sampling (against 0.998 of each limit, so that a maximum
  //    between dense samples cannot exceed it), then round the duration up to whole output steps.
  double ratio = 1.0;
  const double vl = 0.998 * o.v_max, al = 0.998 * o.a_max;
  for (int s = 0; s < nseg; ++s)
    for (int k = 0; k <= 32; ++k) {
      const double t = (s + k / 32.0) * sp.knot_dt;
      ratio = std::max(ratio, sp.evaluate(t, 1).norm() / vl);
      ratio = std::max(ratio, std::sqrt(sp.evaluate(t, 2).norm() / al));
    }
  result.time_stretch = ratio;
  sp.knot_dt *= ratio;
  const double T = std::ceil(sp.duration() / o.output_dt - 1e-9) * o.output_dt;
  sp.knot_dt = T / nseg;
  for (std::size_t m = 0; m < q_route.size(); ++m)
    result.route_times.push_back(m == 0 ? 0.0 : (m + 1 == q_route.size() ? T : (2.0 + q_route[m]) * sp.knot_dt));
  result.seconds = std::chrono::duration<double>(Clock::now() - t0).count();
  return result;
}

}  // namespace gradnav::planning
