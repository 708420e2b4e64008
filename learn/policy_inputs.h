// What the actor and CENet see of an environment observation: the ablation switches of the experiment config
// (learn/train_config.h: `observation.velocity`, `visual.input`). One owner, so the trainers' rollouts
// (learn/shac.h, bptt.h, ppo.h), the deterministic policy step (learn/networks.h policy_act) and the exported
// TorchScript policy all see the same inputs.
//
//   velocity: false   the velocity columns of o_t ([N, obs_dim], columns velocity_col .. velocity_col + 2; for the
//                     navigation env sim::obs_layout::kVelocity) are zeroed - in the actor input, the CENet history
//                     and CENet's reconstruction target o_{t+1}. The privileged s_t (critic) keeps them.
//   depth_image       the visual encoder's image is the depth [N, H, W] (m) divided by depth_max, clamped to [0, 1]
//                     and replicated to 3 channels -> [N, H, W, 3], into the same frozen backbone; otherwise rgb.
#pragma once

#include <cstdint>

#include <ATen/core/Tensor.h>

#include "sim/nav_env.h"

namespace gradnav::learn {

struct PolicyInputs {
  bool velocity = true;
  int64_t velocity_col = sim::obs_layout::kVelocity;
  bool depth_image = false;
  double depth_max = 10.0;  // m (the env's render.depth_max)

  // o_t as the policy sees it (a new tensor when masked; gradients flow through the kept columns).
  at::Tensor obs(const at::Tensor& obs_raw) const;
  // The encoder's image [N, H, W, 3] in [0, 1]; undefined when the observation has none (e_t = 0 then).
  at::Tensor image(const sim::Observation& o) const;
  // A copy of `o` with obs = obs(o.obs) and rgb = image(o); privileged and depth unchanged.
  sim::Observation view(const sim::Observation& o) const;
};

// Throws gradnav::Error when the velocity columns do not fit an observation of obs_dim columns.
void check_policy_inputs(const PolicyInputs& in, int64_t obs_dim);

}  // namespace gradnav::learn
