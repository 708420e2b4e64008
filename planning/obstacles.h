// Obstacle geometry from a Gaussian splat. Each Gaussian that planning/obstacle_model.h calls solid becomes an
// ellipsoid: centre = mean, axes = its rotation, semi-axes = k_sigma * scale (clamped below by
// min_radius so that flat "surfel" Gaussians, which make up walls and floors, stay thick enough for stable
// distance queries). The room's floor, walls and ceiling are Gaussians like any other, so they are obstacles.
// Everything is in the world frame W, metres.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "planning/obstacle_model.h"
#include "render/gaussian_cloud.h"

namespace gradnav::planning {

// Which Gaussians are solid (the shared filter), and the ellipsoid each one becomes.
struct ObstacleOptions : SolidGaussianFilter {
  double k_sigma = 2.0;      // semi-axis = k_sigma * sigma
  double min_radius = 0.01;  // m, lower clamp of each semi-axis
};

struct Ellipsoid {
  Eigen::Vector3d center_W = Eigen::Vector3d::Zero();
  Eigen::Matrix3d R_WE = Eigen::Matrix3d::Identity();  // columns: the ellipsoid's axes in W
  Eigen::Vector3d radii = Eigen::Vector3d::Ones();     // semi-axes along those columns, m

  // Half extents of the axis-aligned box around the ellipsoid in W.
  Eigen::Vector3d aabb_half_extent() const { return R_WE.cwiseAbs() * radii; }
};

struct ObstacleSet {
  std::vector<Ellipsoid> ellipsoids;
  std::size_t num_gaussians = 0;          // Gaussians considered
  std::size_t num_dropped_opacity = 0;    // below min_opacity
  std::size_t num_dropped_size = 0;       // outside [min_scale, max_scale], non-finite, or no rotation
  ObstacleOptions options;

  std::size_t size() const { return ellipsoids.size(); }
  bool empty() const { return ellipsoids.empty(); }
  Eigen::AlignedBox3d bounds() const;  // union of the ellipsoids' boxes (empty box if none)
};

// Throws gradnav::Error for invalid options (k_sigma <= 0, min_scale > max_scale, ...).
ObstacleSet extract_obstacles(const GaussianCloud& cloud, const ObstacleOptions& options = {});

// Signed distance from p_W to one ellipsoid's surface, and the nearest surface point. Outside: the exact
// Euclidean distance (Newton on the standard 1-D root problem). Inside: a negative value whose magnitude is a
// lower bound of the depth (e_min * (1 - |E^-1 p|)); the surface point is then only approximate.
double signed_distance(const Ellipsoid& e, const Eigen::Vector3d& p_W, Eigen::Vector3d* nearest_W = nullptr);

// Point-cloud export for other tools (viewers, the authors' A* planner): a binary little-endian PLY with
// float x y z and uchar red green blue per point. Points are the ellipsoid centres plus, for ellipsoids larger
// than `spacing`, samples on their two major axes' disc, so that big flat Gaussians (walls) export as surfaces.
// Written atomically. Throws gradnav::Error naming the path on failure.
void write_obstacle_ply(const std::string& path, const ObstacleSet& obstacles, double spacing = 0.1);
// The points write_obstacle_ply writes (also used for figures).
std::vector<Eigen::Vector3f> obstacle_points(const ObstacleSet& obstacles, double spacing = 0.1);

}  // namespace gradnav::planning
