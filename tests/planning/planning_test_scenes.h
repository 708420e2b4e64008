// Small hand-built scenes for the planning tests: rooms whose floor, walls and ceiling are tiled with flat
// Gaussians (as in a real capture), plus walls with holes and closed boxes.
#pragma once

#include <functional>

#include "planning/planner.h"
#include "render/gaussian_cloud.h"
#include "render/scene.h"

namespace gradnav::planning::test {

// Tiles the axis-aligned rectangle [lo, hi] (one axis has zero extent: the normal) with flat Gaussians whose
// 2-sigma footprint has radius `spacing`. `skip(centre, radius)` drops tiles (for holes).
inline void add_panel(GaussianCloud& c, const Eigen::Vector3f& lo, const Eigen::Vector3f& hi, float spacing = 0.2f,
                      const std::function<bool(const Eigen::Vector3f&, float)>& skip = {}) {
  int normal = 0;
  for (int a = 0; a < 3; ++a)
    if (hi[a] - lo[a] < 1e-6f) normal = a;
  Eigen::Vector3i n;
  for (int a = 0; a < 3; ++a) n[a] = a == normal ? 0 : int(std::ceil((hi[a] - lo[a]) / spacing));
  for (int i = 0; i <= n.x(); ++i)
    for (int j = 0; j <= n.y(); ++j)
      for (int k = 0; k <= n.z(); ++k) {
        Eigen::Vector3f p;
        const int idx[3] = {i, j, k};
        for (int a = 0; a < 3; ++a) p[a] = n[a] == 0 ? lo[a] : lo[a] + (hi[a] - lo[a]) * idx[a] / n[a];
        if (skip && skip(p, spacing)) continue;
        Eigen::Vector3f s = Eigen::Vector3f::Constant(spacing / 2.0f);
        s[normal] = 0.01f;
        c.add(p, s, Eigen::Quaternionf::Identity(), 0.9f, Eigen::Vector3f(0.6f, 0.6f, 0.6f));
      }
}

// A closed box room [lo, hi] (floor, ceiling, four walls).
inline void add_room(GaussianCloud& c, const Eigen::Vector3f& lo, const Eigen::Vector3f& hi, float spacing = 0.2f) {
  add_panel(c, lo, {hi.x(), hi.y(), lo.z()}, spacing);
  add_panel(c, {lo.x(), lo.y(), hi.z()}, hi, spacing);
  add_panel(c, lo, {hi.x(), lo.y(), hi.z()}, spacing);
  add_panel(c, {lo.x(), hi.y(), lo.z()}, hi, spacing);
  add_panel(c, lo, {lo.x(), hi.y(), hi.z()}, spacing);
  add_panel(c, {hi.x(), lo.y(), lo.z()}, hi, spacing);
}

// Corridor 10 m x 2 m x 2 m; start at x = 1, goal at x = 9, both at mid-height on the axis.
inline SceneSpec corridor_spec() {
  SceneSpec s;
  s.name = "corridor";
  s.bounds_W = Eigen::AlignedBox3d(Eigen::Vector3d(0, -1, 0), Eigen::Vector3d(10, 1, 2));
  s.start_W = {1, 0, 1};
  s.goal_W = {9, 0, 1};
  return s;
}
inline GaussianCloud corridor_cloud() {
  GaussianCloud c;
  add_room(c, {0, -1, 0}, {10, 1, 2});
  return c;
}

// The corridor, cut by a wall at x = 5 with a 1 m square hole centred at (5, 0.3, 1.1).
inline const Eigen::Vector3d kHoleCentre{5.0, 0.3, 1.1};
inline GaussianCloud wall_with_hole_cloud() {
  GaussianCloud c = corridor_cloud();
  add_panel(c, {5, -1, 0}, {5, 1, 2}, 0.2f, [](const Eigen::Vector3f& p, float r) {
    return std::abs(p.y() - float(kHoleCentre.y())) < 0.5f + r && std::abs(p.z() - float(kHoleCentre.z())) < 0.5f + r;
  });
  return c;
}
inline SceneSpec wall_with_hole_spec() {
  SceneSpec s = corridor_spec();
  s.name = "wall_with_hole";
  s.start_W = {1, -0.5, 0.7};
  s.goal_W = {9, -0.5, 0.7};
  return s;
}

// Options that keep the tests quick on two cores.
inline PlanOptions test_options() {
  PlanOptions o;
  o.search.time_limit = 10.0;
  return o;
}

}  // namespace gradnav::planning::test
