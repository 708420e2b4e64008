#include "planning/obstacle_model.h"

namespace gradnav::planning {

Solidity solidity(const GaussianCloud& cloud, std::size_t i, const SolidGaussianFilter& f) {
  if (cloud.opacity(i) < f.min_opacity) return Solidity::kTooFaint;
  const Eigen::Vector3f s = cloud.scale(i);
  const float smax = s.maxCoeff();
  if (!s.allFinite() || !cloud.means[i].allFinite() || smax < f.min_scale || smax > f.max_scale)
    return Solidity::kBadSize;
  return Solidity::kSolid;
}

}  // namespace gradnav::planning
