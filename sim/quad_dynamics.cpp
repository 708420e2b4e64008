#include "sim/quad_dynamics.h"

#include <vector>

#include <ATen/ATen.h>
#include <ATen/CPUGeneratorImpl.h>

#include "core/conventions.h"
#include "core/error.h"

namespace gradnav::sim {

namespace {

at::Tensor column_tensor(const std::vector<double>& values, int64_t n, int64_t k, at::ScalarType dtype) {
  return at::from_blob(const_cast<double*>(values.data()), {n, k}, at::kDouble).to(dtype).clone();
}

at::Tensor mask_column(const at::Tensor& mask) { return mask.to(at::kBool).reshape({-1, 1}); }

}  // namespace

// ---------------------------------------------------------------------------------------------- parameters

at::Tensor QuadParams::hover_thrust() const { return mass * kGravity / max_thrust; }

void QuadParams::assign_where(const at::Tensor& mask, const QuadParams& o) {
  const at::Tensor m = mask_column(mask);
  mass = at::where(m, o.mass, mass);
  max_thrust = at::where(m, o.max_thrust, max_thrust);
  inertia = at::where(m, o.inertia, inertia);
  kp = at::where(m, o.kp, kp);
  kd = at::where(m, o.kd, kd);
  drag_k = at::where(m, o.drag_k, drag_k);
  beta_rate = at::where(m, o.beta_rate, beta_rate);
  beta_thrust = at::where(m, o.beta_thrust, beta_thrust);
}

void QuadParams::assign_rows(const at::Tensor& rows, const QuadParams& o) {
  mass = mass.index_copy(0, rows, o.mass);
  max_thrust = max_thrust.index_copy(0, rows, o.max_thrust);
  inertia = inertia.index_copy(0, rows, o.inertia);
  kp = kp.index_copy(0, rows, o.kp);
  kd = kd.index_copy(0, rows, o.kd);
  drag_k = drag_k.index_copy(0, rows, o.drag_k);
  beta_rate = beta_rate.index_copy(0, rows, o.beta_rate);
  beta_thrust = beta_thrust.index_copy(0, rows, o.beta_thrust);
}

QuadParams QuadParams::to(at::ScalarType dtype) const {
  return {mass.to(dtype),   max_thrust.to(dtype), inertia.to(dtype),   kp.to(dtype),
          kd.to(dtype),     drag_k.to(dtype),     beta_rate.to(dtype), beta_thrust.to(dtype)};
}

QuadParams QuadParams::select(int64_t i) const {
  return {mass.narrow(0, i, 1), max_thrust.narrow(0, i, 1), inertia.narrow(0, i, 1),   kp.narrow(0, i, 1),
          kd.narrow(0, i, 1),   drag_k.narrow(0, i, 1),     beta_rate.narrow(0, i, 1), beta_thrust.narrow(0, i, 1)};
}

QuadParams make_params(const QuadConfig& c, const DomainRandomizationConfig& dr, int64_t n, std::mt19937_64* rng,
                       at::ScalarType dtype) {
  if (n < 0) throw Error("make_params: negative number of environments " + std::to_string(n));
  const bool randomize = dr.enabled && rng != nullptr;
  // Gains follow the inertia the rate loop was tuned for (see quad_config.h).
  const Eigen::Vector3d I_ref =
      randomize ? Eigen::Vector3d(dr.inertia_xy.mid(), dr.inertia_xy.mid(), dr.inertia_z.mid()) : c.inertia;
  const Eigen::Vector3d kp = c.rate_kp_over_inertia.cwiseProduct(I_ref);
  const Eigen::Vector3d kd = c.rate_kd_over_inertia.cwiseProduct(I_ref);
  std::vector<double> mass(n), thrust(n), inertia(3 * n), kpv(3 * n), kdv(3 * n), drag(n), br(n), bt(n);
  auto uniform = [&](const Range& r) { return std::uniform_real_distribution<double>(r.lo, r.hi)(*rng); };
  for (int64_t i = 0; i < n; ++i) {
    double cd = c.drag_coefficient;
    if (randomize) {
      mass[i] = uniform(dr.mass);
      thrust[i] = uniform(dr.max_thrust);
      inertia[3 * i + 0] = uniform(dr.inertia_xy);
      inertia[3 * i + 1] = uniform(dr.inertia_xy);
      inertia[3 * i + 2] = uniform(dr.inertia_z);
      bt[i] = uniform(dr.thrust_delay);
      br[i] = uniform(dr.body_rate_delay);
      cd = uniform(dr.drag_coefficient);
    } else {
      mass[i] = c.mass;
      thrust[i] = c.max_thrust;
      for (int k = 0; k < 3; ++k) inertia[3 * i + k] = c.inertia[k];
      bt[i] = c.thrust_delay;
      br[i] = c.body_rate_delay;
    }
    drag[i] = 0.5 * cd * c.drag_area * c.air_density;
    for (int k = 0; k < 3; ++k) {
      kpv[3 * i + k] = kp[k];
      kdv[3 * i + k] = kd[k];
    }
  }
  QuadParams p;
  p.mass = column_tensor(mass, n, 1, dtype);
  p.max_thrust = column_tensor(thrust, n, 1, dtype);
  p.inertia = column_tensor(inertia, n, 3, dtype);
  p.kp = column_tensor(kpv, n, 3, dtype);
  p.kd = column_tensor(kdv, n, 3, dtype);
  p.drag_k = column_tensor(drag, n, 1, dtype);
  p.beta_rate = column_tensor(br, n, 1, dtype);
  p.beta_thrust = column_tensor(bt, n, 1, dtype);
  return p;
}

// ---------------------------------------------------------------------------------------------- state

QuadState QuadState::detached() const {
  return {p_W.detach(),     v_W.detach(),        q_WB.detach(),       omega_B.detach(),
          alpha_B.detach(), cmd_rate_B.detach(), cmd_thrust.detach(), a_W.detach()};
}

QuadState QuadState::where(const at::Tensor& mask, const QuadState& o) const {
  const at::Tensor m = mask_column(mask);
  return {at::where(m, o.p_W, p_W),         at::where(m, o.v_W, v_W),
          at::where(m, o.q_WB, q_WB),       at::where(m, o.omega_B, omega_B),
          at::where(m, o.alpha_B, alpha_B), at::where(m, o.cmd_rate_B, cmd_rate_B),
          at::where(m, o.cmd_thrust, cmd_thrust), at::where(m, o.a_W, a_W)};
}

QuadState QuadState::with_rows(const at::Tensor& rows, const QuadState& o) const {
  return {p_W.index_copy(0, rows, o.p_W),         v_W.index_copy(0, rows, o.v_W),
          q_WB.index_copy(0, rows, o.q_WB),       omega_B.index_copy(0, rows, o.omega_B),
          alpha_B.index_copy(0, rows, o.alpha_B), cmd_rate_B.index_copy(0, rows, o.cmd_rate_B),
          cmd_thrust.index_copy(0, rows, o.cmd_thrust), a_W.index_copy(0, rows, o.a_W)};
}

QuadState QuadState::select(int64_t i) const {
  return {p_W.narrow(0, i, 1),     v_W.narrow(0, i, 1),        q_WB.narrow(0, i, 1),       omega_B.narrow(0, i, 1),
          alpha_B.narrow(0, i, 1), cmd_rate_B.narrow(0, i, 1), cmd_thrust.narrow(0, i, 1), a_W.narrow(0, i, 1)};
}

at::Tensor pack_state(const QuadState& s) {
  return at::cat({s.p_W, s.v_W, s.q_WB, s.omega_B, s.alpha_B, s.cmd_rate_B, s.cmd_thrust, s.a_W}, 1);
}

at::Tensor pack_params(const QuadParams& p) {
  return at::cat({p.mass, p.max_thrust, p.inertia, p.kp, p.kd, p.drag_k, p.beta_rate, p.beta_thrust}, 1);
}

QuadParams unpack_params(const at::Tensor& x) {
  if (x.dim() != 2 || x.size(1) != kParamsDim)
    throw Error("unpack_params: expected [N, " + std::to_string(kParamsDim) + "], got " + std::to_string(x.dim()) +
                " dims");
  // The packed layout (quad_dynamics.h) as column blocks, in member order.
  const std::vector<at::Tensor> c = x.split_with_sizes({1, 1, 3, 3, 3, 1, 1, 1}, 1);
  return {c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7]};
}

QuadState unpack_state(const at::Tensor& x) {
  if (x.dim() != 2 || (x.size(1) != kStateDim && x.size(1) != kStateInputDim))
    throw Error("unpack_state: expected [N, " + std::to_string(kStateDim) + "] or [N, " +
                std::to_string(kStateInputDim) + "], got " + std::to_string(x.dim()) + " dims");
  // The packed layout (quad_dynamics.h) as column blocks, in member order; an input state has no a_W (zero).
  const std::vector<at::Tensor> c = x.narrow(1, 0, kStateInputDim).split_with_sizes({3, 3, 4, 3, 3, 3, 1}, 1);
  const at::Tensor a_W =
      x.size(1) == kStateDim ? x.narrow(1, kStateInputDim, 3) : at::zeros({x.size(0), 3}, x.options());
  return {c[0], c[1], c[2], c[3], c[4], c[5], c[6], a_W};
}

QuadState hover_state(const QuadParams& params, const at::Tensor& p_W, const at::Tensor& q_WB) {
  const auto opts = p_W.options();
  const int64_t n = p_W.size(0);
  QuadState s;
  s.p_W = p_W;
  s.v_W = at::zeros({n, 3}, opts);
  s.q_WB = q_WB;
  s.omega_B = at::zeros({n, 3}, opts);
  s.alpha_B = at::zeros({n, 3}, opts);
  s.cmd_rate_B = at::zeros({n, 3}, opts);
  s.cmd_thrust = params.hover_thrust().to(opts.dtype());
  s.a_W = at::zeros({n, 3}, opts);
  return s;
}

// ---------------------------------------------------------------------------------------------- rotations

at::Tensor quat_multiply(const at::Tensor& a, const at::Tensor& b) {
  const at::Tensor aw = a.narrow(1, 0, 1), av = a.narrow(1, 1, 3);
  const at::Tensor bw = b.narrow(1, 0, 1), bv = b.narrow(1, 1, 3);
  return at::cat({aw * bw - (av * bv).sum(1, true), aw * bv + bw * av + at::linalg_cross(av, bv, 1)}, 1);
}

at::Tensor body_z_axis(const at::Tensor& q) {
  const at::Tensor w = q.narrow(1, 0, 1), x = q.narrow(1, 1, 1), y = q.narrow(1, 2, 1), z = q.narrow(1, 3, 1);
  return at::cat({2.0 * (x * z + w * y), 2.0 * (y * z - w * x), 1.0 - 2.0 * (x * x + y * y)}, 1);
}

at::Tensor body_x_axis(const at::Tensor& q) {
  const at::Tensor w = q.narrow(1, 0, 1), x = q.narrow(1, 1, 1), y = q.narrow(1, 2, 1), z = q.narrow(1, 3, 1);
  return at::cat({1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y + w * z), 2.0 * (x * z - w * y)}, 1);
}

// ---------------------------------------------------------------------------------------------- dynamics

struct QuadDynamics::Rng {
  at::Generator gen;
};

QuadDynamics::QuadDynamics(const QuadConfig& config, uint64_t noise_seed)
    : config_(config), rng_(std::make_unique<Rng>(Rng{at::make_generator<at::CPUGeneratorImpl>(noise_seed)})) {}
QuadDynamics::~QuadDynamics() = default;

at::Tensor QuadDynamics::rng_state() const { return rng_->gen.get_state(); }

void QuadDynamics::set_rng_state(const at::Tensor& state) {
  // Into a new generator first: a rejected state leaves this one as it was.
  if (!state.defined()) throw Error("QuadDynamics: undefined actuator-noise generator state");
  // A new generator rather than gen.clone(): LibTorch 1.13's Generator::clone() leaks the copy (refcount 2).
  at::Generator g = at::make_generator<at::CPUGeneratorImpl>();
  try {
    g.set_state(state);
  } catch (const std::exception& e) {
    const std::string what = e.what();
    throw Error("QuadDynamics: not an actuator-noise generator state (" + what.substr(0, what.find('\n')) + ")");
  }
  rng_->gen = g;
}
QuadDynamics::QuadDynamics(QuadDynamics&&) noexcept = default;
QuadDynamics& QuadDynamics::operator=(QuadDynamics&&) noexcept = default;

at::Tensor QuadDynamics::command_from_action(const at::Tensor& action) const {
  if (action.dim() != 2 || action.size(1) != 4)
    throw Error("QuadDynamics: action must be [N, 4], got " + std::to_string(action.dim()) + " dims");
  const at::Tensor a = action.clamp(-1.0, 1.0);
  const auto opts = action.options();
  const auto& r = config_.max_body_rate;
  const double lo = config_.thrust_range.lo, span = config_.thrust_range.hi - config_.thrust_range.lo;
  const at::Tensor scale = at::tensor({r[0], r[1], r[2], 0.5 * span}, opts.dtype(at::kDouble)).to(opts.dtype());
  const at::Tensor offset = at::tensor({0.0, 0.0, 0.0, lo + 0.5 * span}, opts.dtype(at::kDouble)).to(opts.dtype());
  return a * scale + offset;
}

at::Tensor QuadDynamics::action_from_command(const at::Tensor& u) const {
  const auto opts = u.options();
  const auto& r = config_.max_body_rate;
  const double lo = config_.thrust_range.lo, span = config_.thrust_range.hi - config_.thrust_range.lo;
  const at::Tensor scale = at::tensor({r[0], r[1], r[2], 0.5 * span}, opts.dtype(at::kDouble)).to(opts.dtype());
  const at::Tensor offset = at::tensor({0.0, 0.0, 0.0, lo + 0.5 * span}, opts.dtype(at::kDouble)).to(opts.dtype());
  return (u - offset) / scale;
}

QuadState QuadDynamics::step(const QuadState& s, const QuadParams& params, const at::Tensor& action) {
  return step_command(s, params, command_from_action(action));
}

QuadState QuadDynamics::step_command(const QuadState& s, const QuadParams& P, const at::Tensor& u) {
  const int64_t n = s.size();
  if (u.dim() != 2 || u.size(0) != n || u.size(1) != 4)
    throw Error("QuadDynamics: command must be [" + std::to_string(n) + ", 4]");
  if (P.size() != n)
    throw Error("QuadDynamics: " + std::to_string(P.size()) + " parameter rows for " + std::to_string(n) + " envs");
  const auto opts = s.p_W.options();
  const double dt = kPolicyDt / kPhysicsSubsteps;

  QuadState out;
  // First-order command delays, once per policy step.
  out.cmd_rate_B = P.beta_rate * u.narrow(1, 0, 3) + (1.0 - P.beta_rate) * s.cmd_rate_B;
  out.cmd_thrust = P.beta_thrust * u.narrow(1, 3, 1) + (1.0 - P.beta_thrust) * s.cmd_thrust;

  const at::Tensor inv_I = P.inertia.reciprocal();
  const at::Tensor thrust_per_mass = P.max_thrust / P.mass;  // [N, 1]
  const at::Tensor drag_per_mass = P.drag_k / P.mass;        // [N, 1]
  const at::Tensor g = at::tensor({0.0, 0.0, -kGravity}, opts.dtype(at::kDouble)).to(opts.dtype());
  const bool noisy = noise_enabled_ && (config_.thrust_noise_std > 0.0 || config_.body_rate_noise_std > 0.0);
  // |v| is smoothed by a tiny epsilon so that its gradient is defined at rest.
  const double speed_eps2 = 1e-12;

  at::Tensor p = s.p_W, v = s.v_W, q = s.q_WB, w = s.omega_B, alpha = s.alpha_B, acc = s.a_W;
  for (int k = 0; k < kPhysicsSubsteps; ++k) {
    at::Tensor c = out.cmd_thrust, wd = out.cmd_rate_B;
    if (noisy) {
      const at::Tensor nz = at::randn({n, 4}, rng_->gen, opts);
      c = c + config_.thrust_noise_std * nz.narrow(1, 3, 1);
      wd = wd + config_.body_rate_noise_std * nz.narrow(1, 0, 3);
    }
    // Rate loop and Euler's rotation equation.
    const at::Tensor tau = P.kp * (wd - w) - P.kd * alpha;
    alpha = (tau - at::linalg_cross(w, P.inertia * w, 1)) * inv_I;
    w = w + alpha * dt;
    // q <- normalize(q + dt/2 q (x) (0, w)), with the new w (semi-implicit).
    const at::Tensor qw = q.narrow(1, 0, 1), qv = q.narrow(1, 1, 3);
    const at::Tensor dq = at::cat({-(qv * w).sum(1, true), qw * w + at::linalg_cross(qv, w, 1)}, 1);
    q = q + (0.5 * dt) * dq;
    q = q / q.norm(2, {1}, true);
    // Thrust along +z_B, quadratic drag, gravity; semi-implicit Euler for v then p.
    const at::Tensor speed = ((v * v).sum(1, true) + speed_eps2).sqrt();
    acc = (c * thrust_per_mass) * body_z_axis(q) - (drag_per_mass * speed) * v + g;
    v = v + acc * dt;
    p = p + v * dt;
  }
  out.p_W = p;
  out.v_W = v;
  out.q_WB = q;
  out.omega_B = w;
  out.alpha_B = alpha;
  out.a_W = acc;
  return out;
}

}  // namespace gradnav::sim
