#include "planning/obstacles.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <sstream>

#include "core/error.h"
#include "core/file_io.h"

namespace gradnav::planning {

Eigen::AlignedBox3d ObstacleSet::bounds() const {
  Eigen::AlignedBox3d box;
  for (const Ellipsoid& e : ellipsoids) {
    const Eigen::Vector3d h = e.aabb_half_extent();
    box.extend(e.center_W - h);
    box.extend(e.center_W + h);
  }
  return box;
}

ObstacleSet extract_obstacles(const GaussianCloud& cloud, const ObstacleOptions& o) {
  auto bad = [](const std::string& what) { throw Error("obstacle options: " + what); };
  if (!(o.k_sigma > 0.0 && std::isfinite(o.k_sigma))) bad("k_sigma must be > 0, got " + std::to_string(o.k_sigma));
  if (!(o.min_opacity >= 0.0 && o.min_opacity <= 1.0)) bad("min_opacity must be in [0, 1], got " + std::to_string(o.min_opacity));
  if (!(o.min_scale >= 0.0 && o.max_scale > o.min_scale)) bad("need 0 <= min_scale < max_scale");
  if (!(o.min_radius > 0.0)) bad("min_radius must be > 0");
  ObstacleSet set;
  set.options = o;
  set.num_gaussians = cloud.size();
  set.ellipsoids.reserve(cloud.size());
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const Solidity solid = solidity(cloud, i, o);
    if (solid == Solidity::kTooFaint) {
      ++set.num_dropped_opacity;
      continue;
    }
    // An ellipsoid also needs its axes.
    if (solid != Solidity::kSolid || !cloud.rotations[i].allFinite() || cloud.rotations[i].norm() < 1e-12f) {
      ++set.num_dropped_size;
      continue;
    }
    const Eigen::Vector3f s = cloud.scale(i);
    Ellipsoid e;
    e.center_W = cloud.means[i].cast<double>();
    e.R_WE = cloud.rotation(i).cast<double>().toRotationMatrix();
    e.radii = (o.k_sigma * s.cast<double>()).cwiseMax(o.min_radius);
    set.ellipsoids.push_back(e);
  }
  return set;
}

double signed_distance(const Ellipsoid& e, const Eigen::Vector3d& p_W, Eigen::Vector3d* nearest_W) {
  const Eigen::Vector3d y = e.R_WE.transpose() * (p_W - e.center_W);
  const Eigen::Vector3d& r = e.radii;
  const double s2 = (y.array() / r.array()).square().sum();
  if (s2 < 1.0) {
    const double s = std::sqrt(s2);
    if (nearest_W) *nearest_W = s > 1e-12 ? Eigen::Vector3d(e.center_W + e.R_WE * (y / s)) : e.center_W;
    return -r.minCoeff() * (1.0 - s);
  }
  // Outside: nearest point x_i = r_i^2 y_i / (t + r_i^2), where t > 0 solves
  // f(t) = sum (r_i y_i / (t + r_i^2))^2 - 1 = 0. f is convex and decreasing, so Newton from a point left of
  // the root climbs monotonically to it. Start at a lower bound of the root.
  const Eigen::Array3d a = (r.array() * y.array()).square();
  const Eigen::Array3d b = r.array().square();
  double t = std::max(0.0, std::sqrt(a.sum()) - b.maxCoeff());
  for (int it = 0; it < 60; ++it) {
    const Eigen::Array3d inv = 1.0 / (t + b);
    const double f = (a * inv.square()).sum() - 1.0;
    if (f <= 1e-12) break;
    const double df = -2.0 * (a * inv.cube()).sum();
    const double step = -f / df;
    t += step;
    if (step <= 1e-14 * (1.0 + t)) break;
  }
  const Eigen::Vector3d x = (b * y.array() / (t + b)).matrix();
  if (nearest_W) *nearest_W = e.center_W + e.R_WE * x;
  return (y - x).norm();
}

std::vector<Eigen::Vector3f> obstacle_points(const ObstacleSet& obstacles, double spacing) {
  if (!(spacing > 0.0)) throw Error("obstacle points: spacing must be > 0");
  std::vector<Eigen::Vector3f> pts;
  pts.reserve(obstacles.size());
  constexpr int kMaxPerAxis = 20;  // bounds the output for huge ellipsoids
  for (const Ellipsoid& e : obstacles.ellipsoids) {
    int order[3] = {0, 1, 2};
    std::sort(order, order + 3, [&](int i, int j) { return e.radii[i] > e.radii[j]; });
    const double ra = e.radii[order[0]], rb = e.radii[order[1]];
    const int na = std::min(kMaxPerAxis, int(ra / spacing)), nb = std::min(kMaxPerAxis, int(rb / spacing));
    if (na == 0) {
      pts.push_back(e.center_W.cast<float>());
      continue;
    }
    const Eigen::Vector3d ua = e.R_WE.col(order[0]), ub = e.R_WE.col(order[1]);
    for (int i = -na; i <= na; ++i)
      for (int j = -nb; j <= nb; ++j) {
        const double fa = double(i) / (na + 0.5), fb = nb == 0 ? 0.0 : double(j) / (nb + 0.5);
        if (fa * fa + fb * fb > 1.0) continue;
        pts.push_back((e.center_W + fa * ra * ua + fb * rb * ub).cast<float>());
      }
  }
  return pts;
}

void write_obstacle_ply(const std::string& path, const ObstacleSet& obstacles, double spacing) {
  const std::vector<Eigen::Vector3f> pts = obstacle_points(obstacles, spacing);
  write_file_atomic(path, [&](const std::string& tmp) {
    std::ofstream out(tmp, std::ios::binary);
    if (!out) throw Error(path + ": cannot open for writing");
    out << "ply\nformat binary_little_endian 1.0\ncomment gradnav obstacle points (ellipsoids at "
        << obstacles.options.k_sigma << " sigma)\nelement vertex " << pts.size()
        << "\nproperty float x\nproperty float y\nproperty float z\nproperty uchar red\nproperty uchar green\n"
           "property uchar blue\nend_header\n";
    for (const Eigen::Vector3f& p : pts) {
      out.write(reinterpret_cast<const char*>(p.data()), 3 * sizeof(float));
      // Colour by height so a viewer shows structure.
      const std::uint8_t c = std::uint8_t(std::clamp(p.z() / 3.0f, 0.0f, 1.0f) * 255.0f);
      const std::uint8_t rgb[3] = {c, std::uint8_t(255 - c), 128};
      out.write(reinterpret_cast<const char*>(rgb), 3);
    }
    if (!out) throw Error(path + ": write failed");
  });
}

}  // namespace gradnav::planning
