#include "planning/distance_field.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include <omp.h>

#include "core/error.h"

namespace gradnav::planning {

namespace {
constexpr float kInf = std::numeric_limits<float>::infinity();
}

DistanceField DistanceField::build(const ObstacleSet& obstacles, const Eigen::AlignedBox3d& region_W,
                                   const DistanceFieldOptions& options) {
  const double h = options.resolution;
  if (!(h > 0.0) || !std::isfinite(h)) throw Error("distance field: resolution must be > 0, got " + std::to_string(h));
  if (!(options.padding >= 0.0)) throw Error("distance field: padding must be >= 0");
  if (region_W.isEmpty() || !region_W.min().allFinite() || !region_W.max().allFinite())
    throw Error("distance field: the region (scene bounds) is empty or not finite");
  DistanceField f;
  f.h_ = h;
  f.origin_ = region_W.min() - Eigen::Vector3d::Constant(options.padding);
  const Eigen::Vector3d extent = region_W.sizes() + Eigen::Vector3d::Constant(2.0 * options.padding);
  double total = 1.0;
  for (int a = 0; a < 3; ++a) {
    const double n = std::ceil(extent[a] / h - 1e-9) + 1.0;
    total *= n;
    if (total > double(options.max_nodes))
      throw Error("distance field: grid of resolution " + std::to_string(h) + " m over the scene bounds needs more than " +
                  std::to_string(options.max_nodes) + " nodes; use a coarser resolution");
    f.dims_[a] = std::max(2, int(n));
  }
  f.box_ = Eigen::AlignedBox3d(f.origin_, f.origin_ + h * (f.dims_ - Eigen::Vector3i::Ones()).cast<double>());
  const Eigen::Vector3i& d = f.dims_;
  const std::size_t n_nodes = std::size_t(d.x()) * d.y() * d.z();
  f.values_.assign(n_nodes, kInf);
  std::vector<Eigen::Vector3f> site(n_nodes, Eigen::Vector3f::Zero());

  // 1. Narrow band: exact distances for nodes within `band` of each ellipsoid. Each thread owns a slab of
  //    k (z) indices, so writes never race and the result does not depend on the thread count.
  const double band = 1.5 * h;
  const auto& E = obstacles.ellipsoids;
#pragma omp parallel
  {
    const int nt = omp_get_num_threads(), tid = omp_get_thread_num();
    const int k_begin = int(std::size_t(d.z()) * tid / nt), k_end = int(std::size_t(d.z()) * (tid + 1) / nt);
    for (const Ellipsoid& e : E) {
      const Eigen::Vector3d he = e.aabb_half_extent() + Eigen::Vector3d::Constant(band);
      const Eigen::Vector3d lo = (e.center_W - he - f.origin_) / h, hi = (e.center_W + he - f.origin_) / h;
      const int k0 = std::max(k_begin, int(std::ceil(lo.z()))), k1 = std::min(k_end - 1, int(std::floor(hi.z())));
      if (k0 > k1) continue;
      const int j0 = std::max(0, int(std::ceil(lo.y()))), j1 = std::min(d.y() - 1, int(std::floor(hi.y())));
      const int i0 = std::max(0, int(std::ceil(lo.x()))), i1 = std::min(d.x() - 1, int(std::floor(hi.x())));
      if (j0 > j1 || i0 > i1) continue;
      const Eigen::Array3d reach = e.radii.array() + band;
      for (int k = k0; k <= k1; ++k)
        for (int j = j0; j <= j1; ++j)
          for (int i = i0; i <= i1; ++i) {
            const Eigen::Vector3d q = f.origin_ + h * Eigen::Vector3d(i, j, k);
            const Eigen::Vector3d y = e.R_WE.transpose() * (q - e.center_W);
            if ((y.array().abs() > reach).any()) continue;  // farther than band along an axis
            // The ellipsoid lies in its box, so the distance to the box is a lower bound: skip the exact
            // computation when a nearer obstacle is already known (overlapping surfels of a wall).
            const std::size_t idx = f.index(i, j, k);
            const double box_lb = (y.array().abs() - e.radii.array()).maxCoeff();
            if (box_lb >= f.values_[idx]) continue;
            Eigen::Vector3d nearest;
            const double sd = signed_distance(e, q, &nearest);
            if (sd < f.values_[idx]) {
              f.values_[idx] = float(sd);
              site[idx] = nearest.cast<float>();
            }
          }
    }
  }

  // 2. Propagate nearest surface points to the rest: raster sweeps forward and backward, each node trying
  //    its already-visited neighbours' sites (a vector distance transform). Interior nodes keep their values.
  auto relax = [&](int i, int j, int k, int di, int dj, int dk) {
    const int ni = i + di, nj = j + dj, nk = k + dk;
    if (ni < 0 || nj < 0 || nk < 0 || ni >= d.x() || nj >= d.y() || nk >= d.z()) return;
    const std::size_t nidx = f.index(ni, nj, nk);
    if (!(f.values_[nidx] >= 0.0f) || f.values_[nidx] == kInf) return;  // no site (or interior)
    const std::size_t idx = f.index(i, j, k);
    const Eigen::Vector3f q = (f.origin_ + h * Eigen::Vector3d(i, j, k)).cast<float>();
    const float dist = (q - site[nidx]).norm();
    if (dist < f.values_[idx]) {
      f.values_[idx] = dist;
      site[idx] = site[nidx];
    }
  };
  static const int kNeighbours[13][3] = {{-1, 0, 0}, {0, -1, 0}, {-1, -1, 0}, {1, -1, 0}, {0, 0, -1},
                                         {-1, 0, -1}, {1, 0, -1}, {0, -1, -1}, {0, 1, -1}, {-1, -1, -1},
                                         {1, -1, -1}, {-1, 1, -1}, {1, 1, -1}};
  if (!E.empty()) {
    for (int round = 0; round < 2; ++round) {
      for (int k = 0; k < d.z(); ++k)
        for (int j = 0; j < d.y(); ++j)
          for (int i = 0; i < d.x(); ++i) {
            if (f.values_[f.index(i, j, k)] < 0.0f) continue;
            for (const auto& o : kNeighbours) relax(i, j, k, o[0], o[1], o[2]);
          }
      for (int k = d.z() - 1; k >= 0; --k)
        for (int j = d.y() - 1; j >= 0; --j)
          for (int i = d.x() - 1; i >= 0; --i) {
            if (f.values_[f.index(i, j, k)] < 0.0f) continue;
            for (const auto& o : kNeighbours) relax(i, j, k, -o[0], -o[1], -o[2]);
          }
    }
  }
  for (float& v : f.values_)
    if (v == kInf) v = kNoObstacleDistance;
  return f;
}

template <typename T>
T DistanceField::interpolate(const T* p, T* grad) const {
  if (values_.empty()) throw Error("distance field: query on an empty (unbuilt) field");
  int i0[3];
  T fr[3];
  bool clamped[3];
  for (int a = 0; a < 3; ++a) {
    const T g = (p[a] - T(origin_[a])) / T(h_);
    const T gmax = T(dims_[a] - 1);
    T gc = g;
    clamped[a] = !(g > T(0)) || !(g < gmax);
    if (!(gc > T(0))) gc = T(0);  // also catches NaN
    if (gc > gmax) gc = gmax;
    int i = int(gc);
    if (i >= dims_[a] - 1) i = dims_[a] - 2;
    i0[a] = i;
    fr[a] = gc - T(i);
  }
  const std::size_t sx = 1, sy = std::size_t(dims_.x()), sz = sy * std::size_t(dims_.y());
  const float* c = values_.data() + index(i0[0], i0[1], i0[2]);
  const T c000 = c[0], c100 = c[sx], c010 = c[sy], c110 = c[sy + sx];
  const T c001 = c[sz], c101 = c[sz + sx], c011 = c[sz + sy], c111 = c[sz + sy + sx];
  const T x = fr[0], y = fr[1], z = fr[2];
  const T c00 = c000 + (c100 - c000) * x, c10 = c010 + (c110 - c010) * x;
  const T c01 = c001 + (c101 - c001) * x, c11 = c011 + (c111 - c011) * x;
  const T c0 = c00 + (c10 - c00) * y, c1 = c01 + (c11 - c01) * y;
  if (grad) {
    const T inv_h = T(1) / T(h_);
    const T dx0 = (c100 - c000) + ((c110 - c010) - (c100 - c000)) * y;
    const T dx1 = (c101 - c001) + ((c111 - c011) - (c101 - c001)) * y;
    grad[0] = clamped[0] ? T(0) : (dx0 + (dx1 - dx0) * z) * inv_h;
    grad[1] = clamped[1] ? T(0) : ((c10 - c00) + ((c11 - c01) - (c10 - c00)) * z) * inv_h;
    grad[2] = clamped[2] ? T(0) : (c1 - c0) * inv_h;
  }
  return c0 + (c1 - c0) * z;
}

double DistanceField::distance(const Eigen::Vector3d& p_W) const { return interpolate<double>(p_W.data(), nullptr); }

double DistanceField::distance(const Eigen::Vector3d& p_W, Eigen::Vector3d* gradient_W) const {
  return interpolate<double>(p_W.data(), gradient_W ? gradient_W->data() : nullptr);
}

void DistanceField::distance(const float* p_W, std::size_t n, float* out, float* gradient_W) const {
  if (values_.empty()) throw Error("distance field: query on an empty (unbuilt) field");
#pragma omp parallel for schedule(static) if (n > 8192)
  for (std::ptrdiff_t q = 0; q < std::ptrdiff_t(n); ++q)
    out[q] = interpolate<float>(p_W + 3 * q, gradient_W ? gradient_W + 3 * q : nullptr);
}

void DistanceField::distance(const double* p_W, std::size_t n, double* out, double* gradient_W) const {
  if (values_.empty()) throw Error("distance field: query on an empty (unbuilt) field");
#pragma omp parallel for schedule(static) if (n > 8192)
  for (std::ptrdiff_t q = 0; q < std::ptrdiff_t(n); ++q)
    out[q] = interpolate<double>(p_W + 3 * q, gradient_W ? gradient_W + 3 * q : nullptr);
}

}  // namespace gradnav::planning
