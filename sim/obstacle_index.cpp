#include "sim/obstacle_index.h"

#include <cmath>

#include <nanoflann.hpp>

#include "core/error.h"

namespace gradnav::sim {

std::vector<Eigen::Vector3f> obstacle_points_from_cloud(const GaussianCloud& cloud,
                                                        const planning::SolidGaussianFilter& filter) {
  std::vector<Eigen::Vector3f> points;
  points.reserve(cloud.size());
  for (std::size_t i = 0; i < cloud.size(); ++i)
    if (planning::solidity(cloud, i, filter) == planning::Solidity::kSolid) points.push_back(cloud.means[i]);
  return points;
}

namespace {

struct PointAdaptor {
  const std::vector<Eigen::Vector3f>* pts;
  std::size_t kdtree_get_point_count() const { return pts->size(); }
  float kdtree_get_pt(std::size_t i, std::size_t d) const { return (*pts)[i][int(d)]; }
  template <class Box>
  bool kdtree_get_bbox(Box&) const {
    return false;
  }
};

using Tree = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<float, PointAdaptor>, PointAdaptor, 3,
                                                 unsigned>;

// Result set for the cone query: keeps the closest point inside the cone; its worst distance is the best hit
// so far, so the tree prunes everything farther.
struct ConeResult {
  using DistanceType = float;
  using IndexType = unsigned;
  const std::vector<Eigen::Vector3f>& pts;
  Eigen::Vector3f p, f;
  float cos_half;
  float best_d2;
  int best = -1;

  void init() {}
  std::size_t size() const { return best >= 0 ? 1 : 0; }
  bool full() const { return true; }
  float worstDist() const { return best_d2; }
  bool addPoint(float d2, unsigned i) {
    if (d2 >= best_d2) return true;
    const Eigen::Vector3f d = pts[i] - p;
    // Inside the cone: d . f >= cos(half) |d|; a point at the query itself counts.
    if (d.dot(f) >= cos_half * std::sqrt(d2)) {
      best_d2 = d2;
      best = int(i);
    }
    return true;
  }
};

}  // namespace

struct ObstacleIndex::Impl {
  std::vector<Eigen::Vector3f> pts;
  PointAdaptor adaptor;
  std::unique_ptr<Tree> tree;
};

ObstacleIndex::ObstacleIndex(std::vector<Eigen::Vector3f> points) : impl_(std::make_unique<Impl>()) {
  for (const auto& p : points)
    if (!p.allFinite()) throw Error("ObstacleIndex: obstacle points must be finite");
  impl_->pts = std::move(points);
  impl_->adaptor.pts = &impl_->pts;
  // The tree keeps a reference to the adaptor, which lives in the heap-allocated Impl (stable across moves).
  impl_->tree = std::make_unique<Tree>(3, impl_->adaptor, nanoflann::KDTreeSingleIndexAdaptorParams(16));
}

ObstacleIndex::~ObstacleIndex() = default;
ObstacleIndex::ObstacleIndex(ObstacleIndex&&) noexcept = default;
ObstacleIndex& ObstacleIndex::operator=(ObstacleIndex&&) noexcept = default;

std::size_t ObstacleIndex::size() const { return impl_->pts.size(); }
const std::vector<Eigen::Vector3f>& ObstacleIndex::points() const { return impl_->pts; }

int ObstacleIndex::nearest(const Eigen::Vector3f& p, float* distance) const {
  if (impl_->pts.empty() || !p.allFinite()) {
    *distance = kNone;
    return -1;
  }
  unsigned idx = 0;
  float d2 = 0.0f;
  nanoflann::KNNResultSet<float, unsigned> result(1);
  result.init(&idx, &d2);
  impl_->tree->findNeighbors(result, p.data(), nanoflann::SearchParams());
  *distance = std::sqrt(d2);
  return int(idx);
}

int ObstacleIndex::nearest_in_cone(const Eigen::Vector3f& p, const Eigen::Vector3f& forward, float cos_half_angle,
                                   float max_distance, float* distance) const {
  const float fn = forward.norm();
  if (impl_->pts.empty() || !p.allFinite() || !(fn > 0.0f) || !(max_distance > 0.0f)) {
    *distance = kNone;
    return -1;
  }
  ConeResult result{impl_->pts, p, forward / fn, cos_half_angle, max_distance * max_distance};
  impl_->tree->findNeighbors(result, p.data(), nanoflann::SearchParams());
  if (result.best < 0) {
    *distance = kNone;
    return -1;
  }
  *distance = std::sqrt(result.best_d2);
  return result.best;
}

// A query costs about a microsecond: threads only pay off for large batches (waking a team on a busy machine
// costs milliseconds).
constexpr std::ptrdiff_t kParallelMinQueries = 4096;

void ObstacleIndex::nearest(const float* p, std::size_t n, float* distance, int* index) const {
#pragma omp parallel for schedule(static) if (std::ptrdiff_t(n) >= kParallelMinQueries)
  for (std::ptrdiff_t i = 0; i < std::ptrdiff_t(n); ++i)
    index[i] = nearest(Eigen::Vector3f(p[3 * i], p[3 * i + 1], p[3 * i + 2]), &distance[i]);
}

void ObstacleIndex::nearest_in_cone(const float* p, const float* f, std::size_t n, float cos_half_angle,
                                    float max_distance, float* distance, int* index) const {
#pragma omp parallel for schedule(static) if (std::ptrdiff_t(n) >= kParallelMinQueries)
  for (std::ptrdiff_t i = 0; i < std::ptrdiff_t(n); ++i)
    index[i] = nearest_in_cone(Eigen::Vector3f(p[3 * i], p[3 * i + 1], p[3 * i + 2]),
                               Eigen::Vector3f(f[3 * i], f[3 * i + 1], f[3 * i + 2]), cos_half_angle, max_distance,
                               &distance[i]);
}

}  // namespace gradnav::sim
