// A Euclidean distance field (ESDF) of the obstacle set on a regular grid, for fast batched queries: the
// planner's validity checks, the trajectory optimizer's clearance cost and the simulator's collision and
// obstacle-distance terms all read it.
//
//  - Values are stored at grid nodes p = origin + h * (i, j, k) and interpolated trilinearly; gradient() is the
//    exact gradient of that interpolant (so value and gradient are consistent for optimizers).
//  - Outside obstacles the node values are the exact distance to the nearest ellipsoid surface (exact within a
//    narrow band around every ellipsoid, then propagated by nearest-surface-point sweeps). Inside an obstacle
//    the value is negative; its magnitude is only a lower bound of the depth.
//  - Agreement with CollisionWorld::clearance(p, 0) is within one grid resolution (tests/planning pin it).
//  - Queries outside box() are clamped to the box: the value is that of the nearest point in the box.
//  - No obstacle in reach: kNoObstacleDistance.
// Units: metres, world frame W. Thread-safe for concurrent queries (read-only after build).
#pragma once

#include <cstddef>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "planning/obstacles.h"

namespace gradnav::planning {

struct DistanceFieldOptions {
  double resolution = 0.1;            // m, node spacing h
  double padding = 0.5;               // m added around the requested region on every side
  std::size_t max_nodes = 40000000;   // refuse larger grids (memory: 16 bytes per node while building)
};

class DistanceField {
 public:
  static constexpr float kNoObstacleDistance = 1.0e3f;

  DistanceField() = default;
  // Builds the field over region_W (usually the scene bounds) plus padding. Throws gradnav::Error for an empty
  // region, a non-positive resolution or a grid above max_nodes.
  static DistanceField build(const ObstacleSet& obstacles, const Eigen::AlignedBox3d& region_W,
                             const DistanceFieldOptions& options = {});

  double distance(const Eigen::Vector3d& p_W) const;
  double distance(const Eigen::Vector3d& p_W, Eigen::Vector3d* gradient_W) const;
  // Batched: p_W is [n, 3] row-major (x y z per point); out is [n]; gradient_W (optional) is [n, 3].
  void distance(const float* p_W, std::size_t n, float* out, float* gradient_W = nullptr) const;
  void distance(const double* p_W, std::size_t n, double* out, double* gradient_W = nullptr) const;

  bool empty() const { return values_.empty(); }
  const Eigen::AlignedBox3d& box() const { return box_; }
  bool contains(const Eigen::Vector3d& p_W) const { return box_.contains(p_W); }
  double resolution() const { return h_; }
  Eigen::Vector3i dims() const { return dims_; }
  // Node value at integer indices (no bounds check beyond an assert).
  float node(int i, int j, int k) const { return values_[index(i, j, k)]; }

 private:
  std::size_t index(int i, int j, int k) const {
    return (std::size_t(k) * std::size_t(dims_.y()) + std::size_t(j)) * std::size_t(dims_.x()) + std::size_t(i);
  }
  template <typename T>
  T interpolate(const T* p, T* grad) const;

  Eigen::AlignedBox3d box_;
  Eigen::Vector3d origin_ = Eigen::Vector3d::Zero();
  double h_ = 0.1;
  Eigen::Vector3i dims_ = Eigen::Vector3i::Zero();
  std::vector<float> values_;
};

}  // namespace gradnav::planning
