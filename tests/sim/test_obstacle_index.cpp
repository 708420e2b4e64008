// KD-tree obstacle queries (sim/obstacle_index.h) against brute-force scans, and the obstacle points against
// planning's ellipsoids (one solid-Gaussian filter, planning/obstacle_model.h).
#include <catch2/catch.hpp>

#include <cmath>
#include <random>
#include <tuple>

#include "planning/obstacles.h"
#include "sim/obstacle_index.h"

using namespace gradnav::sim;
using Eigen::Vector3f;

namespace {

std::vector<Vector3f> random_points(int n, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> U(-2.0f, 2.0f);
  std::vector<Vector3f> pts;
  for (int i = 0; i < n; ++i) pts.emplace_back(U(rng), U(rng), U(rng));
  return pts;
}

}  // namespace

TEST_CASE("nearest and nearest-in-cone agree with brute force", "[sim][obstacles]") {
  const auto pts = random_points(5000, 1);
  const ObstacleIndex index(pts);
  std::mt19937 rng(2);
  std::uniform_real_distribution<float> U(-1.5f, 1.5f);
  const float cos_half = std::cos(60.0f * float(M_PI) / 180.0f);
  const float max_d = 0.25f;  // about the point spacing: some cones catch a point, some do not
  int cone_hits = 0, cone_misses = 0;
  for (int q = 0; q < 300; ++q) {
    const Vector3f p(U(rng), U(rng), U(rng));
    const Vector3f f = Vector3f(U(rng), U(rng), U(rng)).normalized();
    float best = 1e30f, best_cone = 1e30f;
    for (const auto& x : pts) {
      const Vector3f d = x - p;
      best = std::min(best, d.norm());
      if (d.norm() < max_d && d.dot(f) >= cos_half * d.norm()) best_cone = std::min(best_cone, d.norm());
    }
    float d = 0, dc = 0;
    const int i = index.nearest(p, &d);
    REQUIRE(i >= 0);
    CHECK(d == Approx(best).epsilon(1e-5));
    CHECK((pts[i] - p).norm() == Approx(best).epsilon(1e-5));
    const int ic = index.nearest_in_cone(p, f, cos_half, max_d, &dc);
    if (best_cone < 1e30f) {
      ++cone_hits;
      REQUIRE(ic >= 0);
      CHECK(dc == Approx(best_cone).epsilon(1e-5));
    } else {
      ++cone_misses;
      CHECK(ic == -1);
      CHECK(dc == ObstacleIndex::kNone);
    }
  }
  CHECK(cone_hits > 50);  // both branches exercised
  CHECK(cone_misses > 0);
}

TEST_CASE("the cone excludes obstacles behind and beside the drone", "[sim][obstacles]") {
  const ObstacleIndex index({Vector3f(-0.2f, 0, 0), Vector3f(0, 0.3f, 0), Vector3f(0.4f, 0.1f, 0)});
  const float cos60 = 0.5f;
  float d = 0;
  CHECK(index.nearest(Vector3f::Zero(), &d) == 0);
  CHECK(d == Approx(0.2f));
  CHECK(index.nearest_in_cone(Vector3f::Zero(), Vector3f::UnitX(), cos60, 0.5f, &d) == 2);
  CHECK(d == Approx(std::sqrt(0.17f)));
  CHECK(index.nearest_in_cone(Vector3f::Zero(), Vector3f::UnitX(), cos60, 0.4f, &d) == -1);  // beyond max distance
  CHECK(index.nearest_in_cone(Vector3f::Zero(), -Vector3f::UnitX(), cos60, 0.5f, &d) == 0);
}

TEST_CASE("batched queries equal single queries; empty index reports none", "[sim][obstacles]") {
  const auto pts = random_points(2000, 3);
  const ObstacleIndex index(pts);
  const int n = 64;
  std::vector<float> p(3 * n), f(3 * n), d(n), dc(n);
  std::vector<int> idx(n), idxc(n);
  std::mt19937 rng(4);
  std::uniform_real_distribution<float> U(-1.0f, 1.0f);
  for (auto& x : p) x = U(rng);
  for (auto& x : f) x = U(rng);
  index.nearest(p.data(), n, d.data(), idx.data());
  index.nearest_in_cone(p.data(), f.data(), n, 0.5f, 0.5f, dc.data(), idxc.data());
  for (int i = 0; i < n; ++i) {
    float di = 0, dci = 0;
    CHECK(index.nearest(Vector3f(p[3 * i], p[3 * i + 1], p[3 * i + 2]), &di) == idx[i]);
    CHECK(di == d[i]);
    CHECK(index.nearest_in_cone(Vector3f(p[3 * i], p[3 * i + 1], p[3 * i + 2]),
                                Vector3f(f[3 * i], f[3 * i + 1], f[3 * i + 2]), 0.5f, 0.5f, &dci) == idxc[i]);
    CHECK(dci == dc[i]);
  }
  const ObstacleIndex empty({});
  float de = 0;
  CHECK(empty.nearest(Vector3f::Zero(), &de) == -1);
  CHECK(de == ObstacleIndex::kNone);
}

TEST_CASE("the env's obstacle points are the centres of planning's ellipsoids: one filter decides what is solid",
          "[sim][obstacles]") {
  gradnav::GaussianCloud cloud;
  const Eigen::Quaternionf level = Eigen::Quaternionf::Identity();
  const Eigen::Vector3f grey(0.5f, 0.5f, 0.5f);
  cloud.add({1, 0, 0}, Vector3f::Constant(0.05f), level, 0.9f, grey);   // solid
  cloud.add({2, 0, 0}, Vector3f::Constant(0.05f), level, 0.2f, grey);   // haze: too faint
  cloud.add({3, 0, 0}, Vector3f::Constant(3.0f), level, 0.9f, grey);    // a background blob: too large
  cloud.add({4, 0, 0}, Vector3f::Constant(0.001f), level, 0.9f, grey);  // a speck
  cloud.add({5, 0, 0}, Vector3f(0.3f, 0.01f, 0.2f), level, 0.6f, grey); // a flat surfel
  for (const auto& [min_opacity, min_scale, max_scale] :
       {std::tuple{0.5, 0.0, 2.0}, std::tuple{0.1, 0.0, 5.0}, std::tuple{0.7, 0.01, 2.0}}) {
    gradnav::planning::ObstacleOptions o;
    o.min_opacity = min_opacity;
    o.min_scale = min_scale;
    o.max_scale = max_scale;
    const std::vector<Vector3f> points = obstacle_points_from_cloud(cloud, o);  // the env's filter is the same type
    const gradnav::planning::ObstacleSet set = gradnav::planning::extract_obstacles(cloud, o);
    INFO("min_opacity " << min_opacity << ", scale in [" << min_scale << ", " << max_scale << "]");
    REQUIRE(points.size() == set.size());
    for (std::size_t i = 0; i < points.size(); ++i) CHECK(points[i] == set.ellipsoids[i].center_W.cast<float>());
  }
  // The defaults keep the solid Gaussian, the speck and the surfel.
  CHECK(obstacle_points_from_cloud(cloud).size() == 3);
}
