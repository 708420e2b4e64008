// Physics of the batched quadrotor (sim/quad_dynamics.h): hover, free fall, drag, yaw and pitch responses,
// quaternion norm, the command delay, domain randomization, and batched == one-env-at-a-time.
#include "tests/sim/torch_catch.h"

#include <cmath>
#include <random>

#include <Eigen/Geometry>

#include "core/conventions.h"
#include "sim/quad_dynamics.h"
#include "tests/sim/quad_test_util.h"

using namespace gradnav;
using namespace gradnav::sim;

namespace {

using gradnav::test::quiet_config;
using gradnav::test::randomized_params;

DomainRandomizationConfig no_dr() {
  DomainRandomizationConfig d;
  d.enabled = false;
  return d;
}

at::Tensor identity_quats(int64_t n, at::ScalarType dtype) {
  return at::tensor({1.0, 0.0, 0.0, 0.0}, at::kDouble).to(dtype).repeat({n, 1});
}

// The action that commands body rates `rates` and normalized thrust `c` for every env.
at::Tensor action_for(const QuadDynamics& dyn, int64_t n, const Eigen::Vector3d& rates, const at::Tensor& c) {
  const auto dtype = c.scalar_type();
  const at::Tensor r = at::tensor({rates.x(), rates.y(), rates.z()}, at::kDouble).to(dtype).repeat({n, 1});
  return dyn.action_from_command(at::cat({r, c}, 1));
}

double yaw_of(const at::Tensor& q_row) {
  const auto q = q_row.to(at::kDouble).contiguous();
  const double* d = q.data_ptr<double>();
  const Eigen::Vector3d x_B = quat_from_wxyz(d).toRotationMatrix().col(0);
  return std::atan2(x_B.y(), x_B.x());
}

}  // namespace

TEST_CASE("the thrust axis is the third column of the correct Hamilton rotation matrix", "[sim][dynamics]") {
  std::mt19937_64 rng(3);
  std::normal_distribution<double> n01;
  for (int trial = 0; trial < 20; ++trial) {
    Eigen::Quaterniond q(n01(rng), n01(rng), n01(rng), n01(rng));
    q.normalize();
    const at::Tensor qt = at::tensor({q.w(), q.x(), q.y(), q.z()}, at::kDouble).reshape({1, 4});
    const Eigen::Matrix3d R = q.toRotationMatrix();
    const at::Tensor z = body_z_axis(qt), x = body_x_axis(qt);
    for (int k = 0; k < 3; ++k) {
      CHECK(z[0][k].item<double>() == Approx(R(k, 2)).margin(1e-12));
      CHECK(x[0][k].item<double>() == Approx(R(k, 0)).margin(1e-12));
    }
  }
  // FLU: a positive pitch (nose down) tips the thrust axis toward +x_W.
  const Eigen::Quaterniond pitched = quat_from_rpy(0.0, 0.3, 0.0);
  const at::Tensor qp = at::tensor({pitched.w(), pitched.x(), pitched.y(), pitched.z()}, at::kDouble).reshape({1, 4});
  CHECK(body_z_axis(qp)[0][0].item<double>() == Approx(std::sin(0.3)));
}

TEST_CASE("hovering at c = m g / T_max stays still", "[sim][dynamics]") {
  for (const auto dtype : {at::kFloat, at::kDouble}) {
    QuadDynamics dyn(quiet_config());
    const int64_t n = 4;
    const QuadParams params = randomized_params(dyn, n, 7, dtype);
    const at::Tensor p0 = at::tensor({0.0, 0.0, 1.3}, at::kDouble).to(dtype).repeat({n, 1});
    QuadState s = hover_state(params, p0, identity_quats(n, dtype));
    const at::Tensor action = action_for(dyn, n, Eigen::Vector3d::Zero(), params.hover_thrust());
    for (int t = 0; t < 200; ++t) s = dyn.step(s, params, action);  // 10 s
    const double tol = dtype == at::kFloat ? 1e-3 : 1e-9;
    CHECK((s.p_W - p0).abs().max().item<double>() < tol);
    CHECK(s.v_W.abs().max().item<double>() < tol);
    CHECK(s.omega_B.abs().max().item<double>() < tol);
  }
}

TEST_CASE("free fall matches g t^2 / 2", "[sim][dynamics]") {
  QuadConfig cfg = quiet_config();
  cfg.drag_coefficient = 0.0;
  QuadDynamics dyn(cfg);
  const QuadParams params = make_params(cfg, no_dr(), 1, nullptr, at::kDouble);
  QuadState s = hover_state(params, at::zeros({1, 3}, at::kDouble), identity_quats(1, at::kDouble));
  s.cmd_thrust = at::zeros({1, 1}, at::kDouble);  // motors already off
  const at::Tensor action = action_for(dyn, 1, Eigen::Vector3d::Zero(), at::zeros({1, 1}, at::kDouble));
  const int steps = 40;  // 2 s
  for (int t = 0; t < steps; ++t) s = dyn.step(s, params, action);
  const double t_end = steps * kPolicyDt, h = kPolicyDt / kPhysicsSubsteps;
  const double drop = -s.p_W[0][2].item<double>();
  // Semi-implicit Euler: exactly g h^2 n (n + 1) / 2, which tends to g t^2 / 2 with an O(h) error.
  const int n_sub = steps * kPhysicsSubsteps;
  CHECK(drop == Approx(kGravity * h * h * n_sub * (n_sub + 1) / 2.0).epsilon(1e-12));
  CHECK(drop == Approx(kGravity * t_end * t_end / 2.0).epsilon(0.005));
  CHECK(-s.v_W[0][2].item<double>() == Approx(kGravity * t_end).epsilon(1e-12));
  CHECK(std::abs(s.p_W[0][0].item<double>()) < 1e-12);
}

TEST_CASE("quadratic drag gives the terminal speed sqrt(m g / k)", "[sim][dynamics]") {
  QuadDynamics dyn(quiet_config());
  const QuadParams params = make_params(dyn.config(), no_dr(), 1, nullptr, at::kDouble);
  QuadState s = hover_state(params, at::zeros({1, 3}, at::kDouble), identity_quats(1, at::kDouble));
  s.cmd_thrust = at::zeros({1, 1}, at::kDouble);
  const at::Tensor action = action_for(dyn, 1, Eigen::Vector3d::Zero(), at::zeros({1, 1}, at::kDouble));
  for (int t = 0; t < 800; ++t) s = dyn.step(s, params, action);  // 40 s of falling
  const double k = 0.5 * 0.5 * 0.1 * 1.225;
  CHECK(-s.v_W[0][2].item<double>() == Approx(std::sqrt(1.1 * kGravity / k)).epsilon(1e-3));
}

TEST_CASE("a pure yaw-rate command turns the heading at that rate", "[sim][dynamics]") {
  QuadDynamics dyn(quiet_config());
  const QuadParams params = make_params(dyn.config(), no_dr(), 1, nullptr, at::kDouble);
  const at::Tensor p0 = at::tensor({0.0, 0.0, 1.0}, at::kDouble).reshape({1, 3});
  QuadState s = hover_state(params, p0, identity_quats(1, at::kDouble));
  const double rate = 0.4;
  const at::Tensor action = action_for(dyn, 1, Eigen::Vector3d(0, 0, rate), params.hover_thrust());
  for (int t = 0; t < 20; ++t) s = dyn.step(s, params, action);  // settle the delay and the rate loop
  const double yaw1 = yaw_of(s.q_WB[0]);
  const int steps = 20;
  for (int t = 0; t < steps; ++t) s = dyn.step(s, params, action);
  double dyaw = yaw_of(s.q_WB[0]) - yaw1;
  CHECK(dyaw / (steps * kPolicyDt) == Approx(rate).epsilon(1e-3));
  CHECK(s.omega_B[0][2].item<double>() == Approx(rate).epsilon(1e-4));
  // Level yaw does not move the drone.
  CHECK((s.p_W - p0).abs().max().item<double>() < 1e-9);
  CHECK(std::abs(body_z_axis(s.q_WB)[0][2].item<double>() - 1.0) < 1e-12);
}

TEST_CASE("a positive pitch rate tips the thrust toward +x_W (FLU)", "[sim][dynamics]") {
  QuadDynamics dyn(quiet_config());
  const QuadParams params = make_params(dyn.config(), no_dr(), 1, nullptr, at::kDouble);
  QuadState s = hover_state(params, at::zeros({1, 3}, at::kDouble), identity_quats(1, at::kDouble));
  const at::Tensor action = action_for(dyn, 1, Eigen::Vector3d(0, 0.5, 0), params.hover_thrust());
  for (int t = 0; t < 10; ++t) s = dyn.step(s, params, action);
  const at::Tensor z_B = body_z_axis(s.q_WB);
  CHECK(z_B[0][0].item<double>() > 0.05);
  CHECK(std::abs(z_B[0][1].item<double>()) < 1e-12);
  CHECK(s.v_W[0][0].item<double>() > 0.0);
  CHECK(std::abs(s.v_W[0][1].item<double>()) < 1e-12);
  // ... and a positive roll rate tips it toward -y_W.
  QuadState r = hover_state(params, at::zeros({1, 3}, at::kDouble), identity_quats(1, at::kDouble));
  const at::Tensor roll = action_for(dyn, 1, Eigen::Vector3d(0.5, 0, 0), params.hover_thrust());
  for (int t = 0; t < 10; ++t) r = dyn.step(r, params, roll);
  CHECK(body_z_axis(r.q_WB)[0][1].item<double>() < -0.05);
  CHECK(r.v_W[0][1].item<double>() < 0.0);
}

TEST_CASE("the rate loop tracks a step in commanded body rate within a few substeps", "[sim][dynamics]") {
  QuadConfig cfg = quiet_config();
  cfg.body_rate_delay = 1.0;  // no command delay: isolate the PD loop
  QuadDynamics dyn(cfg);
  const QuadParams params = make_params(cfg, no_dr(), 1, nullptr, at::kDouble);
  QuadState s = hover_state(params, at::zeros({1, 3}, at::kDouble), identity_quats(1, at::kDouble));
  const at::Tensor action = action_for(dyn, 1, Eigen::Vector3d(0.3, -0.2, 0.1), params.hover_thrust());
  s = dyn.step(s, params, action);  // 50 ms = 5 time constants of K_p / I = 100 s^-1
  CHECK(s.omega_B[0][0].item<double>() == Approx(0.3).epsilon(0.02));
  CHECK(s.omega_B[0][1].item<double>() == Approx(-0.2).epsilon(0.02));
  CHECK(s.omega_B[0][2].item<double>() == Approx(0.1).epsilon(0.02));
}

TEST_CASE("command delays are first order: x_t = beta u_t + (1 - beta) x_{t-1}", "[sim][dynamics]") {
  QuadDynamics dyn(quiet_config());
  const QuadParams params = make_params(dyn.config(), no_dr(), 1, nullptr, at::kDouble);
  QuadState s = hover_state(params, at::zeros({1, 3}, at::kDouble), identity_quats(1, at::kDouble));
  const double c0 = s.cmd_thrust.item<double>(), c1 = 0.9, beta_t = dyn.config().thrust_delay;
  const double beta_r = dyn.config().body_rate_delay;
  const at::Tensor action = action_for(dyn, 1, Eigen::Vector3d(0.2, 0, 0), at::full({1, 1}, c1, at::kDouble));
  for (int t = 1; t <= 4; ++t) {
    s = dyn.step(s, params, action);
    const double decay_t = std::pow(1.0 - beta_t, t), decay_r = std::pow(1.0 - beta_r, t);
    CHECK(s.cmd_thrust.item<double>() == Approx(c1 + (c0 - c1) * decay_t).epsilon(1e-12));
    CHECK(s.cmd_rate_B[0][0].item<double>() == Approx(0.2 * (1.0 - decay_r)).epsilon(1e-12));
  }
}

TEST_CASE("the action maps affinely onto body rates and normalized thrust", "[sim][dynamics]") {
  QuadDynamics dyn(quiet_config());
  const at::Tensor a = at::tensor({-1.0, 0.0, 1.0, -1.0, 0.5, -0.5, 0.25, 1.0, 3.0, -3.0, 0.0, 0.0}, at::kDouble)
                           .reshape({3, 4});
  const at::Tensor u = dyn.command_from_action(a);
  CHECK(u[0][0].item<double>() == Approx(-0.5));
  CHECK(u[0][2].item<double>() == Approx(0.5));
  CHECK(u[0][3].item<double>() == Approx(0.0));  // c = 0 at a = -1
  CHECK(u[1][3].item<double>() == Approx(1.0));  // c = 1 at a = +1
  CHECK(u[2][0].item<double>() == Approx(0.5));  // clamped to [-1, 1]
  CHECK(u[2][1].item<double>() == Approx(-0.5));
  CHECK(u[2][3].item<double>() == Approx(0.5));
  CHECK((dyn.action_from_command(u.narrow(0, 0, 2)) - a.narrow(0, 0, 2)).abs().max().item<double>() < 1e-12);
}

TEST_CASE("the quaternion stays normalized over long rollouts", "[sim][dynamics]") {
  QuadDynamics dyn(QuadConfig{}, 11);  // with actuator noise
  std::mt19937_64 rng(5);
  const int64_t n = 16;
  const QuadParams params = make_params(dyn.config(), DomainRandomizationConfig{}, n, &rng, at::kFloat);
  QuadState s = hover_state(params, at::zeros({n, 3}), identity_quats(n, at::kFloat));
  at::manual_seed(3);
  for (int t = 0; t < 2000; ++t) {  // 100 s of aggressive random rates
    const at::Tensor action = at::rand({n, 4}) * 2.0 - 1.0;
    s = dyn.step(s, params, action);
  }
  CHECK((s.q_WB.norm(2, {1}) - 1.0).abs().max().item<double>() < 1e-5);
  CHECK(at::isfinite(pack_state(s)).all().item<bool>());
}

TEST_CASE("a batched run equals one-environment runs", "[sim][dynamics]") {
  for (const auto dtype : {at::kFloat, at::kDouble}) {
    QuadDynamics batched(quiet_config());
    const int64_t n = 5;
    const QuadParams params = randomized_params(batched, n, 9, dtype);
    at::manual_seed(1);
    const at::Tensor p0 = at::rand({n, 3}).to(dtype);
    const at::Tensor q0 = (identity_quats(n, dtype) + 0.2 * at::rand({n, 4}).to(dtype));
    const at::Tensor q0n = q0 / q0.norm(2, {1}, true);
    std::vector<at::Tensor> actions;
    for (int t = 0; t < 40; ++t) actions.push_back((at::rand({n, 4}) * 2.0 - 1.0).to(dtype));
    QuadState s = hover_state(params, p0, q0n);
    for (const auto& a : actions) s = batched.step(s, params, a);
    const at::Tensor all = pack_state(s);
    for (int64_t i = 0; i < n; ++i) {
      QuadDynamics single(quiet_config());
      const QuadParams pi = params.select(i);
      QuadState si = hover_state(pi, p0.narrow(0, i, 1), q0n.narrow(0, i, 1));
      for (const auto& a : actions) si = single.step(si, pi, a.narrow(0, i, 1));
      const double tol = dtype == at::kFloat ? 1e-5 : 1e-12;
      CHECK((pack_state(si) - all.narrow(0, i, 1)).abs().max().item<double>() < tol);
    }
  }
}

TEST_CASE("domain randomization samples the paper's ranges and is reproducible by seed", "[sim][dynamics]") {
  const QuadConfig cfg;
  const DomainRandomizationConfig dr;
  std::mt19937_64 a(42), b(42), c(43);
  const int64_t n = 256;
  const QuadParams pa = make_params(cfg, dr, n, &a, at::kDouble), pb = make_params(cfg, dr, n, &b, at::kDouble);
  const QuadParams pc = make_params(cfg, dr, n, &c, at::kDouble);
  CHECK(at::equal(pa.mass, pb.mass));
  CHECK(at::equal(pa.inertia, pb.inertia));
  CHECK(!at::equal(pa.mass, pc.mass));
  auto in = [](const at::Tensor& t, const Range& r) {
    return t.min().item<double>() >= r.lo && t.max().item<double>() <= r.hi;
  };
  CHECK(in(pa.mass, dr.mass));
  CHECK(in(pa.max_thrust, dr.max_thrust));
  CHECK(in(pa.inertia.narrow(1, 0, 2), dr.inertia_xy));
  CHECK(in(pa.inertia.narrow(1, 2, 1), dr.inertia_z));
  CHECK(in(pa.beta_rate, dr.body_rate_delay));
  CHECK(in(pa.beta_thrust, dr.thrust_delay));
  CHECK(in(pa.drag_k / (0.5 * cfg.drag_area * cfg.air_density), dr.drag_coefficient));
  // Values spread over the range (not stuck at a bound).
  CHECK(pa.mass.std().item<double>() > 0.1);
  // The rate loop's K_p / I stays near the reference's 100 s^-1 for every randomized inertia.
  const at::Tensor ratio = pa.kp / pa.inertia;
  CHECK(ratio.min().item<double>() >= 79.9);
  CHECK(ratio.max().item<double>() <= 133.4);
  // Every randomized vehicle can hover inside the thrust range.
  CHECK(pa.hover_thrust().max().item<double>() < cfg.thrust_range.hi);
  // Without randomization: the nominal vehicle, K_p = 100 s^-1 * I.
  const QuadParams nominal = make_params(cfg, dr, 3, nullptr, at::kDouble);
  CHECK(nominal.mass[2][0].item<double>() == Approx(1.1));
  CHECK(nominal.kp[0][1].item<double>() == Approx(1.2));
  CHECK(nominal.hover_thrust()[0][0].item<double>() == Approx(1.1 * kGravity / 26.0));
}
