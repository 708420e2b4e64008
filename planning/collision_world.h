// The FCL collision world: every obstacle ellipsoid in a dynamic AABB-tree broadphase manager. This is the
// ground truth for collision in planning: the distance field (distance_field.h) approximates it for speed, and
// every final result is validated against it. FCL types stay inside the .cpp.
// Thread-safe: queries are serialised by an internal mutex (FCL's managers are not const-correct).
#pragma once

#include <cstddef>
#include <memory>

#include <Eigen/Core>

#include "planning/obstacles.h"

namespace gradnav::planning {

class CollisionWorld {
 public:
  explicit CollisionWorld(const ObstacleSet& obstacles);
  ~CollisionWorld();
  CollisionWorld(const CollisionWorld&) = delete;
  CollisionWorld& operator=(const CollisionWorld&) = delete;

  // Gap between a sphere of radius r (>= 0) centred at p_W and the nearest obstacle, metres; 0 when the sphere
  // touches or penetrates one. +infinity for an empty world. `nearest` (optional) receives the obstacle index.
  double clearance(const Eigen::Vector3d& p_W, double r = 0.0, std::size_t* nearest = nullptr) const;
  // True when a sphere of radius r at p_W overlaps an obstacle (a collision query: cheaper than clearance).
  bool in_collision(const Eigen::Vector3d& p_W, double r) const;

  std::size_t size() const;
  const ObstacleSet& obstacles() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace gradnav::planning
