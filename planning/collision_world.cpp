#include "planning/collision_world.h"

#include <limits>
#include <mutex>
#include <vector>

#include <fcl/broadphase/broadphase_dynamic_AABB_tree.h>
#include <fcl/broadphase/default_broadphase_callbacks.h>
#include <fcl/geometry/shape/ellipsoid.h>
#include <fcl/geometry/shape/sphere.h>
#include <fcl/narrowphase/collision_object.h>

namespace gradnav::planning {

struct CollisionWorld::Impl {
  ObstacleSet obstacles;
  std::vector<std::unique_ptr<fcl::CollisionObjectd>> objects;
  fcl::DynamicAABBTreeCollisionManagerd manager;
  std::mutex mutex;
};

CollisionWorld::CollisionWorld(const ObstacleSet& obstacles) : impl_(std::make_unique<Impl>()) {
  impl_->obstacles = obstacles;
  impl_->objects.reserve(obstacles.size());
  std::vector<fcl::CollisionObjectd*> raw;
  raw.reserve(obstacles.size());
  for (std::size_t i = 0; i < obstacles.size(); ++i) {
    const Ellipsoid& e = obstacles.ellipsoids[i];
    auto shape = std::make_shared<fcl::Ellipsoidd>(e.radii.x(), e.radii.y(), e.radii.z());
    fcl::Transform3d tf = fcl::Transform3d::Identity();
    tf.linear() = e.R_WE;
    tf.translation() = e.center_W;
    auto obj = std::make_unique<fcl::CollisionObjectd>(shape, tf);
    obj->setUserData(reinterpret_cast<void*>(i + 1));  // 0 = the probe
    raw.push_back(obj.get());
    impl_->objects.push_back(std::move(obj));
  }
  impl_->manager.registerObjects(raw);
  impl_->manager.setup();
}

CollisionWorld::~CollisionWorld() = default;

std::size_t CollisionWorld::size() const { return impl_->objects.size(); }
const ObstacleSet& CollisionWorld::obstacles() const { return impl_->obstacles; }

namespace {
fcl::CollisionObjectd make_probe(const Eigen::Vector3d& p_W, double r) {
  // FCL needs a non-degenerate sphere; 1e-6 m stands in for a point.
  auto sphere = std::make_shared<fcl::Sphered>(std::max(r, 1e-6));
  fcl::Transform3d tf = fcl::Transform3d::Identity();
  tf.translation() = p_W;
  return fcl::CollisionObjectd(sphere, tf);
}
}  // namespace

bool CollisionWorld::in_collision(const Eigen::Vector3d& p_W, double r) const {
  if (impl_->objects.empty()) return false;
  fcl::CollisionObjectd probe = make_probe(p_W, r);
  fcl::DefaultCollisionData<double> data;
  std::lock_guard<std::mutex> lock(impl_->mutex);
  impl_->manager.collide(&probe, &data, fcl::DefaultCollisionFunction<double>);
  return data.result.isCollision();
}

double CollisionWorld::clearance(const Eigen::Vector3d& p_W, double r, std::size_t* nearest) const {
  if (impl_->objects.empty()) return std::numeric_limits<double>::infinity();
  fcl::CollisionObjectd probe = make_probe(p_W, r);
  struct Data {
    fcl::DistanceRequestd request;
    double min_distance = std::numeric_limits<double>::max();
    std::size_t index = 0;
    bool done = false;
  } data;
  // Our own callback: FCL's default one keeps the result struct, which we do not need, and we want the index.
  auto callback = [](fcl::CollisionObjectd* o1, fcl::CollisionObjectd* o2, void* cdata, double& dist) -> bool {
    auto* d = static_cast<Data*>(cdata);
    if (d->done) {
      dist = d->min_distance;
      return true;
    }
    fcl::DistanceResultd result;
    fcl::distance(o1, o2, d->request, result);
    const double di = std::max(0.0, result.min_distance);  // FCL reports -1 for penetration
    if (di < d->min_distance) {
      d->min_distance = di;
      fcl::CollisionObjectd* obstacle = o1->getUserData() ? o1 : o2;
      d->index = reinterpret_cast<std::size_t>(obstacle->getUserData()) - 1;
    }
    dist = d->min_distance;
    if (di <= 0.0) d->done = true;
    return d->done;
  };
  {
    std::lock_guard<std::mutex> lock(impl_->mutex);
    impl_->manager.distance(&probe, &data, callback);
  }
  if (nearest) *nearest = data.index;
  return data.min_distance;
}

}  // namespace gradnav::planning
