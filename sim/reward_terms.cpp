#include "sim/reward_terms.h"

#include <ATen/ATen.h>

#include "sim/quad_dynamics.h"

namespace gradnav::sim {

namespace {

// Smooth |x| over dim 1: its gradient stays defined at 0.
at::Tensor smooth_norm(const at::Tensor& x, double eps2 = 1e-12) { return ((x * x).sum(1) + eps2).sqrt(); }

at::Tensor survival(const RewardInputs& in) { return 1.0 - in.terminated.to(in.p_W.scalar_type()); }

at::Tensor linear_velocity(const RewardInputs& in) { return (in.v_W * in.v_W).sum(1); }

// q and -q are the same attitude.
at::Tensor pose(const RewardInputs& in) {
  const at::Tensor q0 = in.q0_WB.expand_as(in.q_WB);
  return at::minimum(smooth_norm(in.q_WB - q0), smooth_norm(in.q_WB + q0));
}

at::Tensor height(const RewardInputs& in) {
  if (in.rewards->target_height_from_reference) return (in.p_W.select(1, 2) - in.p_ref_W.select(1, 2)).pow(2);
  return (in.p_W.select(1, 2) - in.target_height).pow(2);
}

at::Tensor action(const RewardInputs& in) {
  const at::Tensor thrust_dev = in.u.narrow(1, 3, 1) - in.hover_thrust;
  return (in.u.narrow(1, 0, 3) * in.u.narrow(1, 0, 3)).sum(1) + thrust_dev.squeeze(1).pow(2);
}

at::Tensor action_rate(const RewardInputs& in) {
  const at::Tensor du = in.u - in.u_prev;
  return (du * du).sum(1);
}

at::Tensor smoothness(const RewardInputs& in) {
  const at::Tensor ddu = in.u - 2.0 * in.u_prev + in.u_prev2;
  return (ddu * ddu).sum(1);
}

at::Tensor yaw_alignment(const RewardInputs& in) {
  const double eps2 = in.rewards->velocity_eps * in.rewards->velocity_eps;
  const at::Tensor v_xy = in.v_W.narrow(1, 0, 2);
  const at::Tensor v_hat = v_xy / ((v_xy * v_xy).sum(1, true) + eps2).sqrt();
  const at::Tensor x_B = body_x_axis(in.q_WB).narrow(1, 0, 2);
  const at::Tensor heading = x_B / ((x_B * x_B).sum(1, true) + 1e-6).sqrt();
  return (v_hat * heading).sum(1);
}

at::Tensor waypoint(const RewardInputs& in) { return at::exp(-smooth_norm(in.p_W - in.w_next_W)); }

// min(d_obst, d_th), and d_th where no obstacle point is that close.
at::Tensor obstacle(const RewardInputs& in) {
  const double d_th = in.rewards->obstacle_threshold;
  const at::Tensor d = smooth_norm(in.p_W - in.cone_point_W).clamp_max(d_th);
  return at::where(in.has_cone, d, at::full_like(d, d_th));
}

at::Tensor out_of_map(const RewardInputs& in) {
  const auto dt = in.p_W.scalar_type();
  const Eigen::AlignedBox3d& B = in.bounds_W;
  const at::Tensor lo = at::tensor({B.min().x(), B.min().y()}, at::kDouble).to(dt);
  const at::Tensor hi = at::tensor({B.max().x(), B.max().y()}, at::kDouble).to(dt);
  const at::Tensor xy = in.p_W.narrow(1, 0, 2);
  const at::Tensor out = at::relu(lo - xy) + at::relu(xy - hi);
  return (out * out).sum(1);
}

at::Tensor ref_tracking(const RewardInputs& in) {
  const double eps2 = in.rewards->velocity_eps * in.rewards->velocity_eps;
  const at::Tensor v_des = in.v_ref_W + in.position_gain * (in.p_ref_W - in.p_W);
  const at::Tensor v_des_norm = smooth_norm(v_des);
  const at::Tensor d_hat = v_des / v_des_norm.clamp_min(1e-6).unsqueeze(1);
  const at::Tensor v_hat = in.v_W / ((in.v_W * in.v_W).sum(1, true) + eps2).sqrt();
  const at::Tensor r = smooth_norm(v_hat - d_hat);
  // No desired direction at the end of the trajectory, hovering on its last point.
  return at::where(v_des_norm.detach() > 1e-3, r, at::zeros_like(r));
}

}  // namespace

const std::vector<RewardTerm>& reward_terms() {
  // A term's name is its RewardConfig field and its function above: spelled once, they cannot drift apart.
#define GRADNAV_REWARD_TERM(term) RewardTerm{#term, &RewardConfig::term, term}
  static const std::vector<RewardTerm> table{
      GRADNAV_REWARD_TERM(survival),   GRADNAV_REWARD_TERM(linear_velocity), GRADNAV_REWARD_TERM(pose),
      GRADNAV_REWARD_TERM(height),     GRADNAV_REWARD_TERM(action),          GRADNAV_REWARD_TERM(action_rate),
      GRADNAV_REWARD_TERM(smoothness), GRADNAV_REWARD_TERM(yaw_alignment),   GRADNAV_REWARD_TERM(waypoint),
      GRADNAV_REWARD_TERM(obstacle),   GRADNAV_REWARD_TERM(out_of_map),      GRADNAV_REWARD_TERM(ref_tracking),
  };
#undef GRADNAV_REWARD_TERM
  return table;
}

}  // namespace gradnav::sim
