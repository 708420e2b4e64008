// The obstacle set as an OctoMap occupancy tree (.bt), for tools that take occupancy maps (ROS, MoveIt, the
// octovis viewer). A voxel is occupied when its centre lies inside an ellipsoid or an obstacle point
// (obstacle_points at half the resolution) falls into it, so thin wall surfels are kept. Planning itself uses
// the ellipsoids (collision_world.h, distance_field.h); this is an export.
#pragma once

#include <cstddef>
#include <string>

#include "planning/obstacles.h"

namespace gradnav::planning {

// Writes the tree; returns the number of occupied voxels at full resolution. Throws gradnav::Error for a
// resolution outside [0.01, 10] m or a file that cannot be written.
std::size_t write_obstacle_octomap(const std::string& path, const ObstacleSet& obstacles, double resolution = 0.1);

}  // namespace gradnav::planning
