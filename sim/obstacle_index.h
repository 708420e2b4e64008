// Nearest-obstacle queries for the navigation environment: a KD-tree (nanoflann) over obstacle points, the
// means of the splat's solid Gaussians (planning/obstacle_model.h says which are solid, and why the env uses
// points where planning uses ellipsoids). Two queries, batched over environments (OpenMP-parallel only for
// thousands of queries):
//  - nearest: the closest point in any direction (collision termination at the drone radius, clearance for the
//    success criterion);
//  - nearest_in_cone: the closest point within `max_distance` whose direction from the query lies within a cone
//    of half angle acos(cos_half_angle) around `forward` (the obstacle-avoidance reward's FOV distance, paper
//    Sec. III-C.4: 120 deg cone ahead, threshold 0.5 m). Only points closer than max_distance matter to the
//    reward, so this is a bounded radius search whose radius shrinks to the best hit so far.
// Each query is O(log M + hits), not O(M) (about a microsecond for 40k points). Units metres, world frame W. Read-only after construction, so
// concurrent queries are safe.
#pragma once

#include <cstddef>
#include <memory>
#include <vector>

#include <Eigen/Core>

#include "planning/obstacle_model.h"
#include "render/gaussian_cloud.h"

namespace gradnav::sim {

// Means of the Gaussians that `filter` calls solid.
std::vector<Eigen::Vector3f> obstacle_points_from_cloud(const GaussianCloud& cloud,
                                                        const planning::SolidGaussianFilter& filter = {});

class ObstacleIndex {
 public:
  static constexpr float kNone = 1e30f;  // distance reported when no point qualifies (index -1)

  explicit ObstacleIndex(std::vector<Eigen::Vector3f> points);
  ~ObstacleIndex();
  ObstacleIndex(ObstacleIndex&&) noexcept;
  ObstacleIndex& operator=(ObstacleIndex&&) noexcept;

  std::size_t size() const;
  const std::vector<Eigen::Vector3f>& points() const;

  // One query. Return the point index (or -1 with *distance = kNone).
  int nearest(const Eigen::Vector3f& p_W, float* distance) const;
  int nearest_in_cone(const Eigen::Vector3f& p_W, const Eigen::Vector3f& forward_W, float cos_half_angle,
                      float max_distance, float* distance) const;

  // Batched over n queries: p_W and forward_W are [n, 3] row-major; distance and index are [n].
  void nearest(const float* p_W, std::size_t n, float* distance, int* index) const;
  void nearest_in_cone(const float* p_W, const float* forward_W, std::size_t n, float cos_half_angle,
                       float max_distance, float* distance, int* index) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace gradnav::sim
