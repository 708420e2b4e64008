// The navigation reward as one table (the paper's reward table, DESIGN §4; sim/nav_env.h states each term's
// formula): per term its name -- also the YAML key of its weight under `rewards:` --, the RewardConfig field that
// holds the weight, and its unweighted value. NavEnv::reward_term_names(), the weight keys the config parser
// reads and the columns of StepResult::reward_terms all come from this table, in its order, and
//   r_t = sum_k weight_k * value_k(inputs)   (summed in table order).
//
// Inputs: the state after the step and the commands, tensors [N, ...] of the env's dtype, world frame W, SI units;
// each value is [N] and differentiable w.r.t. the state and the commands (the per-env constants are detached).
#pragma once

#include <vector>

#include <ATen/core/Tensor.h>
#include <Eigen/Geometry>

#include "sim/nav_env_config.h"

namespace gradnav::sim {

struct RewardInputs {
  at::Tensor p_W, v_W, q_WB;      // [N, 3], [N, 3], [N, 4] (w x y z)
  at::Tensor u, u_prev, u_prev2;  // [N, 4] applied commands u_t, u_{t-1}, u_{t-2} (omega_d rad/s x3, c)
  at::Tensor hover_thrust;        // [N, 1] each vehicle's hover command c
  at::Tensor q0_WB;               // [1, 4] level attitude at the start yaw
  at::Tensor terminated;          // [N] bool: early termination this step
  at::Tensor w_next_W;            // [N, 3] the rewarded waypoint (the one approached before this step's progress)
  at::Tensor cone_point_W;        // [N, 3] nearest obstacle point in the FOV cone (0 where none)
  at::Tensor has_cone;            // [N] bool: one lies within rewards.obstacle_threshold
  at::Tensor p_ref_W, v_ref_W;    // [N, 3] the nearest reference-trajectory sample
  double target_height = 0.0;     // m, the height term's target (unless rewards.target_height_from_reference)
  Eigen::AlignedBox3d bounds_W;   // the scene's map; its x/y extent bounds the out-of-map term
  double position_gain = 1.0;     // 1/s, reference.position_gain
  const RewardConfig* rewards = nullptr;  // the terms' shape parameters (threshold, eps); weights are applied outside
};

struct RewardTerm {
  const char* name;                           // the term, and its weight's key under `rewards:`
  double RewardConfig::*weight;               // where that weight lives
  at::Tensor (*value)(const RewardInputs&);   // [N], unweighted
};

// The twelve terms, in reward_term_names() order.
const std::vector<RewardTerm>& reward_terms();

}  // namespace gradnav::sim
