// Batched differentiable quadrotor (paper Sec. III-A.1, eq. for tau, omega_dot, q and a; DESIGN §4) on LibTorch
// tensors, [num_envs, ...], any floating dtype (float32 for training, float64 for gradient checks). Every
// operation is recorded by autograd, through all substeps; nothing is detached, so autograd Jacobians match
// finite differences of `QuadDynamics::step` exactly.
//
// One policy step (kPolicyDt = 0.05 s) from action a in [-1, 1]^4 (clamped):
//   command    u = (omega_d, c): omega_d = a[0:3] * max_body_rate (rad/s, body), c = lo + (a[3] + 1)/2 (hi - lo)
//   delay      x_t = beta u_t + (1 - beta) x_{t-1}, separately for body rates and thrust (state cmd_*)
//   then kPhysicsSubsteps substeps of dt = kPolicyDt / kPhysicsSubsteps with x_t held, semi-implicit Euler:
//     T     = (c_x + n_c) T_max                                    n_c ~ N(0, thrust_noise_std^2)
//     tau   = K_p (omega_x + n_w - omega) - K_d omega_dot_prev      n_w ~ N(0, body_rate_noise_std^2)
//     omega_dot = I^-1 (tau - omega x I omega);   omega += omega_dot dt
//     q     = normalize(q + dt/2 q (x) (0, omega))                 (uses the new omega)
//     a     = (T R(q) e_z - k_drag |v| v) / m + g,  k_drag = 1/2 C_d A rho;   v += a dt;   p += v dt
// omega_dot_prev is the previous substep's omega_dot (state alpha_B, per env): the D term of the rate loop.
// R(q) is the correct Hamilton rotation matrix (reference §2.4's sign error is not copied): its third column is
// (2(xz + wy), 2(yz - wx), 1 - 2(x^2 + y^2)); a positive pitch rate tips the thrust toward +x_W (FLU).
#pragma once

#include <cstdint>
#include <memory>
#include <random>

#include <ATen/core/Tensor.h>

#include "sim/quad_config.h"

namespace gradnav::sim {

// Per-environment physical parameters, all [N, 1] or [N, 3], no gradient.
struct QuadParams {
  at::Tensor mass;          // [N, 1] kg
  at::Tensor max_thrust;    // [N, 1] N
  at::Tensor inertia;       // [N, 3] kg m^2 (diagonal)
  at::Tensor kp;            // [N, 3] N m s (rate-loop P gain)
  at::Tensor kd;            // [N, 3] N m s^2 (rate-loop D gain on omega_dot)
  at::Tensor drag_k;        // [N, 1] 1/2 C_d A rho, N / (m/s)^2
  at::Tensor beta_rate;     // [N, 1] body-rate delay factor
  at::Tensor beta_thrust;   // [N, 1] thrust (motor) delay factor

  int64_t size() const { return mass.defined() ? mass.size(0) : 0; }
  at::Tensor hover_thrust() const;  // [N, 1] m g / T_max
  // Rows where `mask` [N] (bool) is true are replaced by the rows of `other` (same N).
  void assign_where(const at::Tensor& mask, const QuadParams& other);
  // Rows `rows` (int64 [k]) are replaced by the k rows of `sub` (out of place: tensors already saved by autograd
  // are not modified).
  void assign_rows(const at::Tensor& rows, const QuadParams& sub);
  QuadParams to(at::ScalarType dtype) const;
  QuadParams select(int64_t index) const;  // one env, as N = 1
};

// Nominal parameters for n envs, or randomized per `dr` when dr.enabled and rng != nullptr.
QuadParams make_params(const QuadConfig& config, const DomainRandomizationConfig& dr, int64_t n, std::mt19937_64* rng,
                       at::ScalarType dtype = at::kFloat);

// Packed layout [N, kParamsDim]: mass(1) max_thrust(1) inertia(3) kp(3) kd(3) drag_k(1) beta_rate(1)
// beta_thrust(1) (saving the randomized parameters in a checkpoint).
inline constexpr int64_t kParamsDim = 14;
at::Tensor pack_params(const QuadParams& p);
QuadParams unpack_params(const at::Tensor& packed);  // views into `packed`

// Dynamic state, all [N, k], world-frame position/velocity, body-frame rates, q_WB [w, x, y, z].
struct QuadState {
  at::Tensor p_W;         // [N, 3] m
  at::Tensor v_W;         // [N, 3] m/s
  at::Tensor q_WB;        // [N, 4] unit quaternion [w, x, y, z]
  at::Tensor omega_B;     // [N, 3] rad/s
  at::Tensor alpha_B;     // [N, 3] rad/s^2, omega_dot of the last substep (feeds the D term)
  at::Tensor cmd_rate_B;  // [N, 3] rad/s, delayed body-rate command x_t
  at::Tensor cmd_thrust;  // [N, 1] delayed normalized thrust command x_t
  at::Tensor a_W;         // [N, 3] m/s^2, linear acceleration of the last substep (output only)

  int64_t size() const { return p_W.defined() ? p_W.size(0) : 0; }
  QuadState detached() const;
  // Rows where `mask` [N] is true come from `other`; the others keep their autograd history.
  QuadState where(const at::Tensor& mask, const QuadState& other) const;
  // Rows `rows` (int64 [k]) come from the k rows of `sub`, out of place.
  QuadState with_rows(const at::Tensor& rows, const QuadState& sub) const;
  QuadState select(int64_t index) const;  // one env, as N = 1
};

// Packed layout [N, kStateDim]: p(3) v(3) q(4) omega(3) alpha(3) cmd_rate(3) cmd_thrust(1) a(3).
// The first kStateInputDim entries determine the next state; a_W is an output only.
inline constexpr int64_t kStateDim = 23;
inline constexpr int64_t kStateInputDim = 20;
at::Tensor pack_state(const QuadState& s);
QuadState unpack_state(const at::Tensor& packed);  // views into `packed`; a_W zero if packed has 20 columns

// Hovering at rest at p_W with attitude q_WB ([N, 3], [N, 4]); commands at hover thrust.
QuadState hover_state(const QuadParams& params, const at::Tensor& p_W, const at::Tensor& q_WB);

class QuadDynamics {
 public:
  explicit QuadDynamics(const QuadConfig& config, uint64_t noise_seed = 0);
  ~QuadDynamics();
  QuadDynamics(QuadDynamics&&) noexcept;
  QuadDynamics& operator=(QuadDynamics&&) noexcept;

  const QuadConfig& config() const { return config_; }
  // Turns actuator noise off (tests) or on (the config's standard deviations).
  void set_noise(bool enabled) { noise_enabled_ = enabled; }
  bool noise_enabled() const { return noise_enabled_; }
  // The actuator-noise generator's state (a uint8 tensor) and its restoration (checkpoints): set_rng_state
  // throws gradnav::Error, leaving the generator unchanged, for a tensor that is not such a state.
  at::Tensor rng_state() const;
  void set_rng_state(const at::Tensor& state);

  // a [N, 4] in [-1, 1] (clamped) -> u [N, 4] = (omega_d rad/s, c).
  at::Tensor command_from_action(const at::Tensor& action) const;
  // The inverse of the affine map (no clamping): the action that commands u.
  at::Tensor action_from_command(const at::Tensor& command) const;

  // One policy step from an action (command_from_action, delay, substeps).
  QuadState step(const QuadState& state, const QuadParams& params, const at::Tensor& action);
  // The same from an undelayed command u [N, 4].
  QuadState step_command(const QuadState& state, const QuadParams& params, const at::Tensor& command);

 private:
  QuadConfig config_;
  bool noise_enabled_ = true;
  struct Rng;
  std::unique_ptr<Rng> rng_;
};

// The body z axis in W, R(q) e_z, for [N, 4] quaternions; and the body x axis R(q) e_x.
at::Tensor body_z_axis(const at::Tensor& q_WB);
at::Tensor body_x_axis(const at::Tensor& q_WB);
// Hamilton product of [N, 4] quaternions.
at::Tensor quat_multiply(const at::Tensor& a, const at::Tensor& b);

}  // namespace gradnav::sim
