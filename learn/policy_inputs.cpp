#include "learn/policy_inputs.h"

#include <string>

#include <ATen/ATen.h>

#include "core/error.h"

namespace gradnav::learn {

at::Tensor PolicyInputs::obs(const at::Tensor& obs_raw) const {
  if (velocity || !obs_raw.defined()) return obs_raw;
  at::Tensor mask = at::ones({obs_raw.size(1)}, obs_raw.options().requires_grad(false));
  mask.slice(0, velocity_col, velocity_col + 3).zero_();
  return obs_raw * mask;
}

at::Tensor PolicyInputs::image(const sim::Observation& o) const {
  if (!depth_image) return o.rgb;
  if (!o.depth.defined()) return at::Tensor();
  return (o.depth.to(at::kFloat) / float(depth_max)).clamp(0.0, 1.0).unsqueeze(-1).expand({-1, -1, -1, 3}).contiguous();
}

void check_policy_inputs(const PolicyInputs& in, int64_t obs_dim) {
  if (!in.velocity && (in.velocity_col < 0 || in.velocity_col + 3 > obs_dim))
    throw Error("observation.velocity: false, but velocity columns " + std::to_string(in.velocity_col) + ".." +
                std::to_string(in.velocity_col + 2) + " do not fit the env's observation of " +
                std::to_string(obs_dim) + " columns");
}

sim::Observation PolicyInputs::view(const sim::Observation& o) const {
  sim::Observation v = o;
  v.obs = obs(o.obs);
  v.rgb = image(o);
  return v;
}

}  // namespace gradnav::learn
