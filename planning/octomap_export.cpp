#include "planning/octomap_export.h"

#include <cmath>
#include <unordered_set>

#include <octomap/OcTree.h>

#include "core/error.h"

namespace gradnav::planning {

std::size_t write_obstacle_octomap(const std::string& path, const ObstacleSet& obstacles, double res) {
  if (!(res >= 0.01 && res <= 10.0)) throw Error("octomap export: resolution must be in [0.01, 10] m");
  octomap::OcTree tree(res);
  std::unordered_set<octomap::OcTreeKey, octomap::OcTreeKey::KeyHash> occupied;
  auto mark = [&](double x, double y, double z) {
    octomap::OcTreeKey key;
    if (tree.coordToKeyChecked(x, y, z, key)) occupied.insert(key);
  };
  for (const Ellipsoid& e : obstacles.ellipsoids) {
    const Eigen::Vector3d h = e.aabb_half_extent();
    const Eigen::Vector3d lo = e.center_W - h, hi = e.center_W + h;
    for (double z = (std::floor(lo.z() / res) + 0.5) * res; z <= hi.z(); z += res)
      for (double y = (std::floor(lo.y() / res) + 0.5) * res; y <= hi.y(); y += res)
        for (double x = (std::floor(lo.x() / res) + 0.5) * res; x <= hi.x(); x += res) {
          const Eigen::Vector3d q = e.R_WE.transpose() * (Eigen::Vector3d(x, y, z) - e.center_W);
          if ((q.array() / e.radii.array()).square().sum() <= 1.0) mark(x, y, z);
        }
  }
  for (const Eigen::Vector3f& p : obstacle_points(obstacles, 0.5 * res)) mark(p.x(), p.y(), p.z());
  for (const octomap::OcTreeKey& key : occupied) tree.updateNode(key, true, true);
  tree.updateInnerOccupancy();
  tree.prune();
  if (!tree.writeBinary(path)) throw Error(path + ": cannot write the OctoMap");
  return occupied.size();
}

}  // namespace gradnav::planning
